"""The thesis's earlier methods on hand-checkable examples."""

import numpy as np
import pytest
from conftest import blocky_frame

import hdloc
from hdloc.comparison import (
    ExactNearestNeighbour,
    LabelledVectors,
    SearchTree,
    auto_cuts,
    hunter_thinning,
    mst_clusters,
)


def _lv(vectors, labels):
    """LabelledVectors from dense rows."""
    rows, cols = np.nonzero(vectors)
    indptr = np.zeros(len(vectors) + 1, np.int64)
    np.add.at(indptr, rows + 1, 1)
    indptr = np.cumsum(indptr)
    return LabelledVectors(
        indptr, cols.astype(np.int32), vectors[rows, cols].astype(np.float32), np.asarray(labels), vectors.shape[1]
    )


def _unit(m):
    return m / np.linalg.norm(m, axis=1, keepdims=True)


@pytest.fixture
def frame_and_data(rng):
    f = hdloc.extract_features(blocky_frame(rng, 95, 125, n_colours=10))
    g = hdloc.extract_features(blocky_frame(rng, 95, 125, n_colours=10))
    # label training vectors by their dominant bin's hue band: a stand-in for hand labels
    dense = g.to_dense()
    labels = (dense.argmax(1) // 2000).astype(np.int64)
    return f, g, LabelledVectors.from_frames([g], [labels]), dense, labels


def test_exact_nn_matches_brute_force(frame_and_data):
    f, g, data, dense, labels = frame_and_data
    lab, dist = ExactNearestNeighbour(data).segment(f)
    d = f.to_dense().astype(np.float64) @ dense.astype(np.float64).T
    ref = labels[d.argmax(1)]
    np.testing.assert_array_equal(lab.ravel(), ref)
    np.testing.assert_allclose(dist.ravel(), np.sqrt(np.maximum(2 - 2 * d.max(1), 0)), atol=1e-5)


def test_tiny_tree_by_hand():
    # 4 vectors, 2 labels, each vector its own direction: the root splits them
    v = np.eye(4, 6, dtype=np.float32)
    data = _lv(v, [0, 0, 1, 1])
    tree = SearchTree(data, min_leaf=1, seed=0)
    assert tree.n_nodes >= 3 and tree.n_leaves >= 2
    q = hdloc.PatchFeatures(data.indptr, data.indices, data.values, (4, 1), (0, 0), 6)
    assert tree.classify(q).tolist() == [0, 0, 1, 1]
    # an impure leaf (min_leaf large): exact NN inside it, or the majority for the MLE tree
    big = SearchTree(data, min_leaf=100)
    assert big.n_nodes == 1
    assert big.classify(q).tolist() == [0, 0, 1, 1]
    mle = SearchTree(_lv(v, [0, 0, 0, 1]), min_leaf=100, mle=True)
    assert mle.classify(q).tolist() == [0, 0, 0, 0]


def test_tree_insertion_and_validation(frame_and_data):
    f, g, data, dense, labels = frame_and_data
    # a training vector descends the way it was sent while building: the tree finds it exactly
    tree, agreement, used = SearchTree.validated(data, g, agreement=0.98, tries=5, min_leaf=8)
    assert agreement >= 0.98 and used == 1
    n0 = len(tree.data)
    tree.insert(LabelledVectors.from_frames([f], [np.zeros(f.n_patches, np.int64)]))
    assert len(tree.data) == n0 + f.n_patches
    # the inserted vectors are found again: each is its own nearest neighbour
    assert np.mean(tree.classify(f) == 0) > 0.9


def test_mst_known_cut():
    # two tight groups far apart: one cut separates them
    a = _unit(np.array([[1, 0.05, 0, 0], [1, 0, 0.05, 0], [1, 0.04, 0.04, 0]], float))
    b = _unit(np.array([[0, 0, 0.05, 1], [0, 0.05, 0, 1]], float))
    data = _lv(np.vstack([a, b]).astype(np.float32), [0] * 5)
    clusters, cuts, edges = mst_clusters(data, cuts=1)
    assert cuts == 1
    assert len(set(clusters[:3])) == 1 and len(set(clusters[3:])) == 1 and clusters[0] != clusters[3]
    assert edges[0] == pytest.approx(np.sqrt(2 - 2 * (a[0] @ b[0])), abs=0.2)


def test_auto_cuts_finds_the_knee():
    tail = np.linspace(1.0, 0.5, 60)
    head = np.array([5.0, 4.0, 3.0])
    assert auto_cuts(np.concatenate([head, tail])) == 3


def test_hunter_thinning_removes_duplicates_and_outliers(rng):
    f = hdloc.extract_features(blocky_frame(rng, 65, 85, n_colours=4))
    ip, ix, vv = hunter_thinning([f, f])
    n = ip.shape[0] - 1
    assert 0 < n < f.n_patches  # the second frame's copies are gone, outliers dropped
    rows = {(tuple(ix[ip[q] : ip[q + 1]]), tuple(np.round(vv[ip[q] : ip[q + 1]], 5))) for q in range(n)}
    assert len(rows) == n


def test_auto_cuts_ignores_duplicate_edges():
    tail = np.linspace(1.0, 0.5, 60)
    edges = np.concatenate([[5.0, 4.0, 3.0], tail, np.zeros(500)])
    assert auto_cuts(edges) == 3
    assert auto_cuts(np.zeros(10)) == 1


def test_supervised_training_from_material_labels():
    """The thesis's first system was trained on hand labels; here the world's materials label the
    patches, a search tree learns them, and labels a frame of another tour."""
    from sim_worlds import TourGenerator, TourSpec
    from sim_worlds.tours.masks import material_grid

    def labelled(seed, idx):
        g = TourGenerator(TourSpec(seed=seed, frames=max(idx) + 1, width=160, height=120))
        feats, grids = [], []
        for i in idx:
            f = g.render(i, False)[0]
            feats.append(hdloc.extract_features(f))
            grids.append(material_grid(g.world, g.renderer.segmentation()))
        return feats, grids

    feats, grids = labelled(1, range(0, 40, 4))
    data = LabelledVectors.from_frames(feats, [np.maximum(gr, 0) for gr in grids])
    tree = SearchTree(data, min_leaf=20, seed=0)
    test_f, test_g = labelled(2, [20])
    pred = tree.segment(test_f[0])[0]
    truth = np.maximum(test_g[0], 0)
    assert pred.shape == truth.shape
    assert np.mean(pred == truth) > 0.6  # most patches get their true material


def test_location_model_on_an_earlier_segmenter():
    from sim_worlds import TourGenerator, TourSpec
    from sim_worlds.tours.masks import material_grid

    g = TourGenerator(TourSpec(route="partial", frames=60, width=128, height=96))
    frames, grids = [], []
    for i in range(60):
        f = g.render(i, False)[0]
        frames.append(f)
        if i % 6 == 0:
            grids.append(material_grid(g.world, g.renderer.segmentation()))
    feats = [hdloc.extract_features(frames[i]) for i in range(0, 60, 6)]
    data = LabelledVectors.from_frames(feats, [np.maximum(gr, 0) + 3 for gr in grids])  # ids need not be 0..M-1
    tree = SearchTree(data, min_leaf=20)
    cfg = hdloc.LocationConfig(regions=hdloc.RegionConfig(min_region_frames=10))
    model = hdloc.train_location_model(frames, cfg, segmenter=tree)
    assert model.n_percepts == np.unique(data.labels).size
    assert model.info_.segmenter == "SearchTree"
    r = model.recognize(frames[30])
    assert r.distances.shape == (model.n_regions,) and 0 <= r.region < model.n_regions
    with pytest.raises(TypeError, match="earlier-method"):
        hdloc.train_location_model(frames, cfg, segmenter=object())


def test_tree_centroids_are_kmeans_means(frame_and_data):
    # with K-means refinement each root centroid is the mean of the vectors sent to its child
    f, g, data, dense, labels = frame_and_data
    tree = SearchTree(data, min_leaf=8, seed=3, kmeans_iters=10)
    root = tree._cent[0]
    for c, child in zip(root, tree._child[0]):
        if c < 0:
            continue
        members, stack = [], [child]
        while stack:
            n = stack.pop()
            if tree._items[n] is not None:
                members += tree._items[n]
            else:
                stack += [k for k in tree._child[n] if k >= 0]
        bins, vals = tree._cvec[c]
        cent = np.zeros(data.n_features)
        cent[bins] = vals
        # converged K-means: the centroid is its cluster's mean (up to float32 storage of the data)
        np.testing.assert_allclose(cent, dense[members].astype(np.float64).mean(0), atol=1e-5)


def test_best_bin_first_with_all_checks_is_exact(frame_and_data):
    # comparing every training vector (checks = N) is exact nearest neighbour: the answer is
    # the label of one of the training vectors at the largest dot (ties are equally right)
    f, g, data, dense, labels = frame_and_data
    full = SearchTree(data, min_leaf=8, seed=0, checks=len(data)).classify(f)
    d = f.to_dense().astype(np.float64) @ dense.astype(np.float64).T
    at_max = d >= d.max(1, keepdims=True) - 1e-6
    right = lambda lab: np.mean([lab[p] in set(labels[at_max[p]].tolist()) for p in range(f.n_patches)])
    assert right(full) == 1.0
    # a partial search is right at least as often as the thesis's tree
    seed_tree = SearchTree(data, min_leaf=8, seed=0).classify(f)
    some = SearchTree(data, min_leaf=8, seed=0, checks=100).classify(f)
    assert right(some) >= right(seed_tree) and right(some) > 0.8
    with pytest.raises(ValueError):
        SearchTree(data, min_leaf=0)


def test_tree_reaches_the_validation_agreement_on_a_rendered_frame():
    """The thesis's criterion: a tree agreeing with exact NN on >= 98% of a rendered frame's
    patches (here a frame of another day), on a database labelled by the learnt percepts. On the
    plain world the thesis describes: with the fittings the best of five trees agrees on 97.97 %."""
    from hdloc.percepts.learning import stack_features
    from sim_worlds import TourGenerator, TourSpec

    g = TourGenerator(TourSpec(frames=40, width=240, height=160, details=False))
    feats = [hdloc.extract_features(g.render(i, False)[0]) for i in range(len(g))]
    perc = hdloc.percepts.learn_percepts(feats, hdloc.PerceptConfig(min_cluster_size=0.002), np.random.default_rng(0))
    ip, ix, vv = stack_features(feats, [hdloc.percepts.thin_frame(f)[0] for f in feats])
    db = hdloc.PatchFeatures(ip, ix, vv, (ip.size - 1, 1), (0, 0), feats[0].n_features)
    data = LabelledVectors(ip, ix, vv, hdloc.percepts.NearestMeanClassifier(perc.means).dots(db)[0], db.n_features)
    test = hdloc.extract_features(
        TourGenerator(TourSpec(frames=40, width=240, height=160, day="cloudy", seed=5, details=False)).render(
            17, False
        )[0]
    )
    tree, agreement, used = SearchTree.validated(data, test, agreement=0.98, tries=5, min_leaf=50, checks=200)
    assert agreement >= 0.98
    exact = ExactNearestNeighbour(data).segment(test)[0].ravel()
    assert np.mean(tree.classify(test) == exact) == pytest.approx(agreement)
