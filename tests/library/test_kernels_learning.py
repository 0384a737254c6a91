"""The learning kernels (thinning, chamfer, K-means, eq. 4.5) against plain numpy references."""

import naive
import numpy as np
import pytest
from conftest import blocky_frame

import hdloc
from hdloc.percepts.learning import kmeans_sparse, prune_and_merge, stack_features, thin_frame
from hdloc.recognition._kernels import area_distances, mixture_costs


@pytest.fixture
def feats(rng):
    return hdloc.extract_features(blocky_frame(rng, 75, 105, n_colours=8))


def test_nearest_other_matches_reference(feats):
    keep, nearest = thin_frame(feats, 20.0)
    ref = naive.nearest_other_dot(feats.to_dense())
    np.testing.assert_allclose(nearest, np.sqrt(np.maximum(2 - 2 * ref, 0)), atol=1e-6)
    thr = nearest.mean() / 20
    np.testing.assert_array_equal(keep, np.flatnonzero(nearest <= thr))


def test_thinning_by_share_keeps_the_nearest_twins(feats):
    ref = np.sqrt(np.maximum(2 - 2 * naive.nearest_other_dot(feats.to_dense()), 0))
    for share in (0.1, 1 / 3, 1.0):
        keep, _ = thin_frame(feats, keep=share)
        n_keep = int(np.ceil(share * feats.n_patches))
        assert keep.size == n_keep and np.all(np.diff(keep) > 0)
        dropped = np.setdiff1d(np.arange(feats.n_patches), keep)
        if dropped.size:
            assert ref[keep].max() <= ref[dropped].min() + 1e-6


def test_scaled_percept_settings_prune_by_the_thinned_database():
    thesis = hdloc.LocationConfig.for_tour(600, 360, 240, percepts="literal").percepts
    scaled = hdloc.LocationConfig.for_tour(600, 360, 240, percepts="scaled").percepts
    assert thesis.thin_keep is None and scaled.thin_keep == pytest.approx(1 / 3)
    assert scaled.min_members(150_000) == 200  # the thesis's 1,000 of 750,000
    with pytest.raises(ValueError, match="percepts must be one of"):
        hdloc.LocationConfig.for_tour(600, 360, 240, percepts="broad")
    with pytest.raises(ValueError, match="thin_keep"):
        hdloc.PerceptConfig(thin_keep=1.5)


def test_thinning_keeps_duplicates_and_drops_outliers():
    frame = np.zeros((15, 45, 3), np.uint8)
    frame[:, :30] = (200, 30, 30)  # two identical patches
    frame[:, 30:] = (10, 200, 10)  # one unique patch
    f = hdloc.extract_features(frame, hdloc.FeatureConfig(hop=15))
    keep, nearest = thin_frame(f)
    assert keep.tolist() == [0, 1]
    assert nearest[2] == pytest.approx(np.sqrt(2))


def test_thinning_that_keeps_too_few_vectors_says_what_to_change(rng):
    """Frames without near-twin patches (noise here; textured or small frames in practice) leave
    the thesis's rule fewer vectors than clusters: a clear error naming the share alternative,
    which then learns."""
    from hdloc.percepts.learning import learn_percepts

    frames = [hdloc.extract_features(rng.integers(0, 256, (64, 96, 3), dtype=np.uint8)) for _ in range(3)]
    cfg = hdloc.PerceptConfig(k=8, min_cluster_size=0.01)
    assert sum(thin_frame(f)[0].size for f in frames) < cfg.k
    with pytest.raises(ValueError, match="thin_keep"):
        learn_percepts(frames, cfg, np.random.default_rng(0))
    p = learn_percepts(frames, hdloc.PerceptConfig(k=8, min_cluster_size=0.01, thin_keep=0.3), np.random.default_rng(0))
    assert p.means.shape[0] >= 1 and p.n_database >= cfg.k


def test_chamfer_matches_brute_force(rng):
    a = hdloc.extract_features(blocky_frame(rng, 45, 65))
    b = hdloc.extract_features(blocky_frame(rng, 45, 65))
    assert hdloc.regions.chamfer_distance(a, b) == pytest.approx(naive.chamfer(a.to_dense(), b.to_dense()), rel=1e-6)
    assert hdloc.regions.chamfer_distance(a, a) < 1e-3 * 2 * a.n_patches  # float32 rounding only
    assert hdloc.regions.chamfer_distance(a, b) == pytest.approx(hdloc.regions.chamfer_distance(b, a), rel=1e-9)


def test_kmeans_one_step_matches_reference(feats, rng):
    indptr, indices, values = stack_features([feats])
    dense = feats.to_dense().astype(np.float64)
    means, counts, labels, it = kmeans_sparse(
        indptr, indices, values, feats.n_features, 5, np.random.default_rng(3), max_iter=1
    )
    pick = np.sort(np.random.default_rng(3).choice(feats.n_patches, 5, replace=False))
    ref_labels, ref_means = naive.kmeans_step(dense, dense[pick])
    np.testing.assert_array_equal(labels, ref_labels)
    np.testing.assert_allclose(means, ref_means, atol=1e-6)
    assert counts.sum() == feats.n_patches


def test_kmeans_converges_and_is_reproducible(feats):
    indptr, indices, values = stack_features([feats])
    a = kmeans_sparse(indptr, indices, values, feats.n_features, 6, np.random.default_rng(1), max_iter=200)
    b = kmeans_sparse(indptr, indices, values, feats.n_features, 6, np.random.default_rng(1), max_iter=200, threads=1)
    assert a[3] < 200  # converged: assignments stopped changing
    np.testing.assert_array_equal(a[2], b[2])
    np.testing.assert_array_equal(a[0], b[0])
    with pytest.raises(ValueError, match="at least k=10000"):
        kmeans_sparse(indptr, indices, values, feats.n_features, 10_000, np.random.default_rng(1))


def test_prune_and_merge_hand_made():
    d = 4
    means = np.array([[1, 0, 0, 0], [0.9, 0.1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], float)
    counts = np.array([10, 30, 5, 1])
    m, c = prune_and_merge(means, counts, min_members=2, merge_distance=1.0)
    # cluster 3 pruned; 0 and 1 merged (distance ~0.08 < 1), count-weighted; 2 alone
    assert c.tolist() == [40, 5]
    expect = 10 * means[0] + 30 * means[1] / np.linalg.norm(means[1])
    np.testing.assert_allclose(m[0], expect / np.linalg.norm(expect), atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(m, axis=1), 1, atol=1e-6)
    assert m.shape == (2, d)
    with pytest.raises(hdloc.HdlocError, match="min_cluster_size"):
        prune_and_merge(means, counts, min_members=100)


def _local_models(feats, rng, j, k):
    """``j`` regions of ``k`` unit local means, each near one of the frame's patches."""
    dense = feats.to_dense()
    local = []
    for _ in range(j):
        pick = rng.choice(feats.n_patches, k, replace=False)
        m = dense[pick] + 0.1 * rng.random(dense[pick].shape) * (dense[pick] > 0)
        local.append(m / np.linalg.norm(m, axis=1, keepdims=True))
    return dense, np.array(local, np.float32)


def test_area_distances_match_reference(feats, rng):
    j, k = 3, 4
    dense, local = _local_models(feats, rng, j, k)
    means_t = np.ascontiguousarray(local.reshape(j * k, -1).T)
    labels = np.empty((j, feats.n_patches), np.int32)
    best = np.empty((j, feats.n_patches))
    present = np.zeros(j, np.int64)
    ones = np.ones(feats.n_patches, np.uint8)
    none = np.empty((0, 0))
    area = area_distances(
        feats.indptr, feats.indices, feats.values, means_t, j, k, labels, best, present, False, ones, none
    )
    for r in range(j):
        assert area[r] == pytest.approx(naive.area_distance(dense, local[r]), rel=1e-5)
        np.testing.assert_array_equal(labels[r], naive.nearest_mean(dense, local[r])[0])
    area_n = area_distances(
        feats.indptr, feats.indices, feats.values, means_t, j, k, labels, best, present, True, ones, none
    )
    np.testing.assert_allclose(area_n, area / present)
    # excluded patches are left out of the image means: the same as removing them
    keep = np.ones(feats.n_patches, np.uint8)
    keep[: feats.n_patches // 3] = 0
    area_x = area_distances(
        feats.indptr, feats.indices, feats.values, means_t, j, k, labels, best, present, False, keep, none
    )
    for r in range(j):
        assert area_x[r] == pytest.approx(naive.area_distance(dense[keep == 1], local[r]), rel=1e-5)


def test_mixture_costs_match_reference(feats, rng):
    j, k = 3, 4
    dense, local = _local_models(feats, rng, j, k)
    counts = rng.integers(0, 50, (j, k))
    counts[0, 1] = 0
    means_t = np.ascontiguousarray(local.reshape(j * k, -1).T)
    labels = np.empty((j, feats.n_patches), np.int32)
    best = np.empty((j, feats.n_patches))
    present = np.zeros(j, np.int64)
    n = feats.n_patches
    ones = np.ones(n, np.uint8)
    dots = np.empty((n, j * k))
    area = area_distances(
        feats.indptr, feats.indices, feats.values, means_t, j, k, labels, best, present, False, ones, dots
    )
    np.testing.assert_allclose(dots, dense @ local.reshape(j * k, -1).T.astype(np.float64), atol=1e-5)
    c = counts + 1.0
    logf = np.log(c / c.sum(axis=1, keepdims=True)).ravel()
    for temperature in (0.5, 2.0):
        cost = mixture_costs(dots, j, k, logf, ones, temperature)
        np.testing.assert_allclose(cost, naive.mixture_cost(dense, local, counts, temperature), rtol=1e-5)
    # excluded patches are left out, the same as removing them
    keep = np.ones(n, np.uint8)
    keep[: n // 3] = 0
    cost_x = mixture_costs(dots, j, k, logf, keep, 1.0)
    np.testing.assert_allclose(cost_x, naive.mixture_cost(dense[keep == 1], local, counts, 1.0), rtol=1e-5)
    assert area.shape == cost_x.shape == (j,)


def test_merge_rules_ball_against_chain():
    """Three means in a chain: a~b and b~c closer than 1, a and c farther apart. The thesis's rule
    (a mean averaged with the means within the distance of it, largest first) makes a ball around the
    largest, b, which takes both; started from a, a ball takes a and b and leaves c. Connected
    components chain all three whichever comes first."""
    t = np.deg2rad([0.0, 40.0, 80.0])  # chord of 40 degrees: 0.68; of 80: 1.29
    means = np.stack([np.cos(t), np.sin(t), np.zeros(3), np.zeros(3)], axis=1)
    far = np.array([[0.0, 0.0, 1.0, 0.0]])
    means = np.vstack([means, far])
    m, c = prune_and_merge(means, np.array([10, 30, 20, 5]), 1, 1.0, rule="neighbours")
    assert c.tolist() == [60, 5]  # b is largest: its ball holds a and c
    m, c = prune_and_merge(means, np.array([30, 10, 20, 5]), 1, 1.0, rule="neighbours")
    assert c.tolist() == [40, 20, 5]  # a is largest: its ball holds b, not c (1.29 away)
    expect = 30 * means[0] + 10 * means[1]
    np.testing.assert_allclose(m[0], expect / np.linalg.norm(expect), atol=1e-6)
    m, c = prune_and_merge(means, np.array([30, 10, 20, 5]), 1, 1.0, rule="components")
    assert c.tolist() == [60, 5]  # the chain a-b-c is one component
    with pytest.raises(ValueError, match="rule must be one of"):
        prune_and_merge(means, np.array([30, 10, 20, 5]), 1, 1.0, rule="chains")


def test_thinning_divisor_keeps_the_share():
    """The calibrated divisor keeps the asked share of the tour under the thesis's rule, and is the
    thesis's rule itself: a frame keeps the patches within its mean nearest distance / divisor."""
    from hdloc.percepts.learning import thinning_divisor

    rng = np.random.default_rng(3)
    nearest = [rng.uniform(0.0, 1.0, 300) for _ in range(5)] + [np.full(300, 0.5)]  # the last: pure noise
    d = thinning_divisor(nearest, 1 / 3)
    kept = sum(int((n <= n.mean() / d).sum()) for n in nearest)
    assert abs(kept / 1800 - 1 / 3) < 0.01
    # a frame whose patches are all alike keeps all or none, never a share of its own
    assert (nearest[-1] <= nearest[-1].mean() / d).all() or not (nearest[-1] <= nearest[-1].mean() / d).any()
    # the share moves the divisor the right way
    assert thinning_divisor(nearest, 0.1) > d > thinning_divisor(nearest, 0.6)


def test_calibrated_merge_distance_reaches_the_count():
    """The merge distance nearest the thesis's 1.0 that leaves a number of percepts in the range the
    thesis states; 1.0 itself when it already does."""
    from hdloc.percepts.learning import MERGE_DISTANCES, calibrated_merge_distance

    # four triples in orthogonal planes; within a triple, unit vectors at 0, 35 and 70 degrees (chords
    # 0.60 between neighbours, 1.15 between the ends)
    means = []
    for b in range(4):
        for deg in (0.0, 35.0, 70.0):
            v = np.zeros(8)
            v[2 * b], v[2 * b + 1] = np.cos(np.deg2rad(deg)), np.sin(np.deg2rad(deg))
            means.append(v)
    means = np.array(means)
    counts = np.array([30, 20, 10] * 4)

    def n_at(d):
        return prune_and_merge(means, counts, 1, d, "neighbours")[0].shape[0]

    assert (n_at(0.5), n_at(1.0), n_at(1.2)) == (12, 8, 4)  # the ball of the 0-degree mean: 35, then 70 too
    assert calibrated_merge_distance(means, counts, 1, (6, 9), 1.0) == 1.0  # 1.0 already gives 8
    d = calibrated_merge_distance(means, counts, 1, (4, 5), 1.0)
    assert d > 1.0 and n_at(d) == 4
    assert d == min((x for x in MERGE_DISTANCES if n_at(x) == 4), key=lambda x: (abs(x - 1.0), x))
    d = calibrated_merge_distance(means, counts, 1, (10, 12), 1.0)
    assert d < 1.0 and n_at(d) == 12
    # a count no distance reaches: the distance whose count comes nearest
    assert n_at(calibrated_merge_distance(means, counts, 1, (20, 30), 1.0)) == 12
    # learn_percepts merges at the distance it chose and records it
    frame = np.zeros((40, 60, 3), np.uint8)
    frame[:, :20], frame[:, 20:40], frame[:, 40:] = (200, 40, 40), (40, 200, 40), (40, 40, 200)
    feats = [hdloc.extract_features(np.roll(frame, s, axis=1)) for s in range(0, 30, 3)]
    cfg = hdloc.PerceptConfig(thin=False, k=6, min_cluster_size=1, merge="neighbours", merge_percepts=(2, 3))
    p = hdloc.percepts.learn_percepts(feats, cfg, np.random.default_rng(0))
    assert 2 <= p.means.shape[0] <= 3 and p.merge_distance in MERGE_DISTANCES + (1.0,)
