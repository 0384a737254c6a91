"""Novel objects, moved objects and novel regions."""

import numpy as np
import pytest
from conftest import WORLD_H, WORLD_W

import hdloc
from hdloc import MovedObjectDetector, NovelObjectDetector, NovelRegionDetector, NoveltyConfig
from hdloc.novelty.detectors import components, novel_cell_mask
from sim_worlds import TourGenerator, TourSpec

W, H = WORLD_W, WORLD_H


def test_mask_erodes_only_the_bottom_half():
    d = np.zeros((10, 10))
    d[1:3, 1:3] = 1.0  # a small blob in the top half: kept
    d[6:8, 1:3] = 1.0  # the same in the bottom half: eroded away
    m = novel_cell_mask(d, 0.5, erode_iterations=1)
    assert m[1:3, 1:3].all() and not m[5:].any()


def test_components_are_8_connected_and_sized():
    m = np.zeros((8, 8), bool)
    m[0, 0] = m[1, 1] = m[2, 2] = True  # diagonal: one 8-connected component of 3
    m[5:8, 5:8] = True  # 9 cells
    comps = components(m, min_cells=3)
    assert [len(c) for c in comps] == [9, 3]
    assert [len(c) for c in components(m, min_cells=4)] == [9]


def test_detector_thresholds_and_mean_vectors(world_model):
    model, frames = world_model
    assert model.novelty_threshold_ > 0 and model.region_threshold_ > 0
    det = NovelObjectDetector(model, NoveltyConfig(multiplier=2.0))
    assert det.threshold == pytest.approx(model.info_.novelty_median + 2.0 * model.info_.novelty_spread)
    d = np.zeros(model.recognize(frames[0]).patch_distances.shape)
    d[2:6, 3:9] = 2.0  # a 24-cell blob in the top half (no erosion there)
    objs = det.detect(d, model.features(frames[0]))
    assert len(objs) == 1 and objs[0].n_cells == 24 and objs[0].bbox == (2, 3, 5, 8)
    assert abs(np.linalg.norm(objs[0].mean_vector) - 1) < 1e-5
    with pytest.raises(hdloc.NotFittedError):
        NovelObjectDetector(hdloc.LocationModel())


class _FakeModel:
    """Just what NovelObjectDetector reads of a model: a threshold and the 47×71 grid."""

    novelty_threshold_ = 0.5
    info_ = hdloc.recognition.ModelInfo()  # not calibrated: the threshold above is used
    frame_shape = (480, 720)
    config = hdloc.LocationConfig()


def test_tracking_confirms_persistent_blobs_only():
    det = NovelObjectDetector(_FakeModel(), NoveltyConfig(confirm_frames=3, min_cells=50))
    blob = np.zeros((47, 71))
    blob[3:12, 10:20] = 1.0  # 90 cells
    flash = np.zeros((47, 71))
    flash[3:12, 40:50] = 1.0
    seq = [blob, blob, flash, blob, blob, blob]
    for d in seq:
        det.step(d)
    assert len(det.confirmed) == 1 and det.confirmed[0].centroid[1] == pytest.approx(14.5)
    det.reset()
    assert det.confirmed == []


def test_learning_a_percept_removes_its_novelty(world_model):
    model, frames = world_model
    import copy

    m = copy.deepcopy(model)
    f = m.features(frames[5])
    q = int(np.argmax(m.recognize_features(f).patch_distances.ravel()))
    idx, val = f.patch(q)
    v = np.zeros(f.n_features, np.float32)
    v[idx] = val
    label = m.add_percept(v, regions=[0])
    assert label == model.n_percepts and m.local_means_.shape[1] == model.n_percepts + 1
    r = m.recognize_features(f)
    assert r.patch_distances.ravel()[q] < 1e-3
    with pytest.raises(ValueError, match="non-zero vector"):
        m.add_percept(np.zeros(f.n_features))


def test_moved_objects_lookup_table():
    det = MovedObjectDetector(n_labels=3, n_reference=2, min_cells=7)
    base = np.zeros((10, 10), int)
    assert det.step(base) == [] and det.step(base) == []
    moved = base.copy()
    moved[2:5, 2:5] = 2  # 9 cells with a label never seen there
    comps = det.step(moved)
    assert len(comps) == 1 and len(comps[0]) == 9
    small = base.copy()
    small[0, 0:3] = 1
    assert det.step(small) == []
    det.reset()
    assert not det.ready


def test_a_moved_bin_is_found_by_a_stationary_camera_in_the_world(world_model):
    """Costello (2011), Ch. V §II.D and §IV.A on rendered frames: the camera stands in H1 (its pose jittered
    by millimetres, as
    a robot standing still); the table of labels comes from 10 frames of the unchanged scene."""
    from sim_worlds import ObjectPlacement
    from sim_worlds.truth import frame_masks

    model, _ = world_model
    base = TourGenerator(TourSpec(route="partial", frames=40, width=WORLD_W, height=WORLD_H, masks=False))
    x, y, yaw = (float(v[30]) for v in (base.poses.x, base.poses.y, base.poses.yaw))
    ahead = lambda d, side: (x + d * np.cos(yaw) - side * np.sin(yaw), y + d * np.sin(yaw) + side * np.cos(yaw))  # noqa: E731
    at = {
        k: TourGenerator(
            TourSpec(
                route="partial",
                frames=40,
                width=WORLD_W,
                height=WORLD_H,
                masks=False,
                objects=(ObjectPlacement("bin", *ahead(*p)),),
            )
        )
        for k, p in (("left", (2.5, 0.6)), ("right", (3.0, -0.6)))
    }

    def shots(g, n, seed):
        r = np.random.default_rng(seed)
        out = []
        for _ in range(n):
            px, py, pyaw = x + r.normal(0, 0.005), y + r.normal(0, 0.005), yaw + r.normal(0, 0.002)
            g.world.set_camera(px, py, pyaw)
            out.append((g.renderer.rgb().copy(), frame_masks(g.world, g.renderer, px, py, pyaw)[1]["object_grid"] >= 0))
        return out

    det = MovedObjectDetector.for_model(model)
    for f, _ in shots(base, 10, 1):
        assert det.step_frame(f) == []  # learning the table
    assert det.ready
    assert all(det.step_frame(f) == [] for f, _ in shots(base, 3, 2))  # unchanged: nothing
    for f, obj in shots(at["left"], 3, 3):  # a bin put down: found where the truth says
        (comp,) = det.step_frame(f)
        assert obj[comp[:, 0], comp[:, 1]].mean() > 0.8  # on the bin (not all of it: the table saw blue walls there)
        rows, cols = np.nonzero(obj)
        assert rows.min() <= comp[:, 0].mean() <= rows.max() and cols.min() <= comp[:, 1].mean() <= cols.max()
    # the bin moved from the left to the right: the floor and wall it uncovered are found every time,
    # and nothing but the old and the new place (the bin's new place only where its blue differs from
    # what the table saw there: 8 cells in one of these frames, under the 7-cell minimum in the others)
    det = MovedObjectDetector.for_model(model)
    for f, was in shots(at["left"], 10, 4):  # noqa: B007 - the last frame's mask is used below
        det.step_frame(f)
    for f, now in shots(at["right"], 3, 5):
        comps = det.step_frame(f)
        assert any(was[c[:, 0], c[:, 1]].mean() > 0.8 for c in comps)
        cells = np.concatenate(comps)
        assert (now | was)[cells[:, 0], cells[:, 1]].mean() > 0.8
    with pytest.raises(hdloc.HdlocError, match="for_model"):
        MovedObjectDetector(3).step_frame(f)
    with pytest.raises(ValueError, match=">= 1"):
        MovedObjectDetector(0)


class _R:
    def __init__(self, d, region):
        self.distances, self.region = np.array([d]), region


def test_novel_region_three_criteria():
    # the strict reading: (b) is a run of min_frames consecutive frames, the first frame under ends it
    det = NovelRegionDetector(threshold=1.0, min_frames=5, max_dominance=0.7, min_fraction=1.0)
    # over the threshold but always the same region: a known region, not novel (criterion c) —
    # one that should be split
    assert [det.step(_R(2.0, 0)) for _ in range(8)] == [None] * 4 + ["split"] + [None] * 3 and det.events == []
    det.reset()
    events = [det.step(_R(2.0, k % 3)) for k in range(8)] + [det.step(_R(0.5, 0))]
    assert events[4] == "start" and events[-1] == "end"
    assert det.events[0].start == 0 and det.events[0].end == 8
    det.reset()
    # too short a run (criterion b)
    assert all(det.step(_R(2.0, k % 3)) is None for k in range(4))
    with pytest.raises(hdloc.HdlocError):
        NovelRegionDetector(float("nan"))
    with pytest.raises(ValueError):
        NovelRegionDetector(1.0, min_fraction=0)


def test_novel_region_counts_frames_over_in_a_window():
    # min_fraction 0.5: 5 over-threshold frames among the last 10; dips under do not restart it
    det = NovelRegionDetector(threshold=1.0, min_frames=5, max_dominance=0.7, min_fraction=0.5)
    assert det.window == 10
    seq = [2.0, 0.5] * 6  # over every other frame
    out = [det.step(_R(d, k % 3)) for k, d in enumerate(seq)]
    assert out.index("start") == 8 and det.events[0].declared == 8  # the 5th over frame
    assert det.events[0].start == 0 and det.events[0].frames[:5] == [0, 2, 4, 6, 8]
    strict = NovelRegionDetector(threshold=1.0, min_frames=5, max_dominance=0.7, min_fraction=1.0)
    assert all(strict.step(_R(d, k % 3)) is None for k, d in enumerate(seq))
    # it ends when fewer than min_fraction / 2 of the window are over
    ends = [det.step(_R(0.5, 0)) for _ in range(10)]
    assert "end" in ends and det.active is None


def test_learning_a_novel_region():
    """Train on H1 only; frames of H2 are then novel; after add_regions a further H2 tour is
    recognised as the new region."""
    g = TourGenerator(TourSpec(route="partial", frames=160, width=W, height=H, seed=1))
    frames, halls = zip(*[(f, t["hallway"]) for f, t, _ in (g.render(i, False) for i in range(160))])
    h1 = [f for f, h in zip(frames, halls) if h == "H1"]
    h2 = [f for f, h in zip(frames, halls) if h == "H2"]
    cfg = hdloc.LocationConfig(
        percepts=hdloc.PerceptConfig(k=16, min_cluster_size=0.005), regions=hdloc.RegionConfig(min_region_frames=200)
    )
    model = hdloc.train_location_model(h1, cfg)
    assert model.n_regions == 1
    new = model.add_regions(h2)
    assert new == [1] and model.n_regions == 2
    g2 = TourGenerator(TourSpec(route="partial", frames=160, width=W, height=H, seed=9, day="cloudy"))
    test = [(f, t["hallway"]) for f, t, _ in (g2.render(i, False) for i in range(100, 160))]
    pred = [model.recognize(f).region for f, h in test if h == "H2"]
    assert np.mean(np.array(pred) == 1) >= 0.7  # measured 0.77 (cloudy day; the first H2 frames still look like H1)
    with pytest.raises(hdloc.HdlocError, match="no frames"):
        model.add_regions([])


def test_split_region_keeps_count_when_nothing_to_split(world_model):
    import copy

    model, frames = world_model
    m = copy.deepcopy(model)
    n = m.n_regions
    assert m.split_region(0, frames[:5]) == [0] and m.n_regions == n
    with pytest.raises(ValueError, match="region must lie"):
        m.split_region(99, frames[:5])


# ---------------------------------------------------------------- the patch memory (beyond the thesis)
def _unit_rows(rng, n, d, nnz=4):
    m = np.zeros((n, d), np.float32)
    for r in range(n):
        m[r, rng.choice(d, nnz, replace=False)] = rng.random(nnz) + 0.1
    return m / np.linalg.norm(m, axis=1, keepdims=True)


def _features(dense, grid):
    rows, cols = np.nonzero(dense)
    indptr = np.zeros(dense.shape[0] + 1, np.int64)
    np.add.at(indptr, rows + 1, 1)
    return hdloc.PatchFeatures(
        np.cumsum(indptr), cols.astype(np.int32), dense[rows, cols], grid, (0, 0), dense.shape[1]
    )


def test_greedy_leaders_matches_a_plain_loop(rng):
    from hdloc.memory._kernels import greedy_leaders

    dense = _unit_rows(rng, 60, 12, nnz=2)
    f = _features(dense, (60, 1))
    cand = np.arange(60, dtype=np.int64)[::-1].copy()
    got = greedy_leaders(f.indptr, f.indices, f.values, cand, 0.8)
    kept = []
    for p in cand:
        if all(dense[p] @ dense[q] < 0.8 for q in kept):
            kept.append(p)
    np.testing.assert_array_equal(cand[got], kept)


def test_patch_memory_covers_its_frames_and_scores_exactly(rng, tmp_path):
    frames = [_features(np.vstack([_unit_rows(rng, 6, 40, 3) for _ in range(2)]), (3, 4)) for _ in range(12)]
    mem = hdloc.PatchMemory.fit(frames, radius=0.6)
    dense_all = np.vstack([f.to_dense() for f in frames]).astype(np.float64)
    dense_mem = (
        hdloc.PatchFeatures(mem.indptr, mem.indices, mem.values, (len(mem), 1), (0, 0), 40)
        .to_dense()
        .astype(np.float64)
    )
    # every training patch lies within the radius of a kept one; kept ones are >= radius apart
    d_all = np.sqrt(np.maximum(2 - 2 * dense_all @ dense_mem.T, 0))
    assert d_all.min(1).max() < 0.6 + 1e-6
    d_mem = np.sqrt(np.maximum(2 - 2 * dense_mem @ dense_mem.T, 0)) + 10 * np.eye(len(mem))
    assert d_mem.min() >= 0.6 - 1e-6
    # scores are the exact nearest-remembered distances
    q = _features(_unit_rows(rng, 12, 40, 3), (3, 4))
    ref = np.sqrt(np.maximum(2 - 2 * (q.to_dense().astype(np.float64) @ dense_mem.T).max(1), 0)).reshape(3, 4)
    np.testing.assert_allclose(mem.distances(q), ref, atol=1e-5)
    assert mem.threshold(2.0) == pytest.approx(mem.median + 2.0 * mem.spread)
    # persistence: a round trip, and clear errors for bad files and inputs
    path = mem.save(tmp_path / "mem.npz")
    back = hdloc.PatchMemory.load(path)
    np.testing.assert_allclose(back.distances(q), mem.distances(q))
    assert back.threshold() == mem.threshold()
    bad = tmp_path / "bad.npz"
    bad.write_bytes(path.read_bytes()[:100])
    with pytest.raises(hdloc.ModelFormatError, match="truncated or corrupt"):
        hdloc.PatchMemory.load(bad)
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(hdloc.ModelFormatError, match="not an hdloc patch memory"):
        hdloc.PatchMemory.load(tmp_path / "other.npz")
    with pytest.raises(hdloc.HdlocError, match="at least 10 frames"):
        hdloc.PatchMemory.fit(frames[:4])
    with pytest.raises(hdloc.HdlocError, match="bins"):
        mem.distances(_features(_unit_rows(rng, 12, 30, 3), (3, 4)))
    with pytest.raises(hdloc.HdlocError, match="not calibrated"):
        hdloc.PatchMemory.fit(frames[:4], calibrate=False).threshold()


def test_placed_object_found_where_the_truth_says_and_nothing_on_the_unchanged_frame(world_model):
    from sim_worlds import ObjectPlacement

    model, frames = world_model
    mem = hdloc.PatchMemory.fit([model.features(f) for f in frames])
    det = NovelObjectDetector(model, NoveltyConfig(multiplier=3.0), memory=mem)
    spec = dict(route="partial", frames=40, width=W, height=H, seed=4)  # another drive of the same hallway
    with_obj = TourGenerator(TourSpec(objects=(ObjectPlacement("chair", 12, 0.3),), **spec))
    unchanged = TourGenerator(TourSpec(**spec))
    seen = 0
    for i in (30, 33, 36):
        frame, _, masks = with_obj.render(i)
        og = masks["object_grid"]
        assert (og >= 0).sum() >= det.min_cells  # the chair is in view
        f = model.features(frame)
        objs = det.detect(det.scores(f), f)
        assert objs, f"frame {i}: the chair was not found"
        seen += 1
        assert np.mean(og[objs[0].cells[:, 0], objs[0].cells[:, 1]] >= 0) >= 0.5  # on the chair's cells
        assert det.detect(det.scores(model.features(unchanged.render(i, False)[0]))) == []
    assert seen == 3
    # learned (the thesis's future work): remembering the confirmed object's patches ends its novelty
    n = len(mem)
    assert mem.remember(f, objs[0].cells) > 0 and len(mem) > n
    assert mem.threshold(3.0) == det.threshold
    assert not [o for o in det.detect(det.scores(f)) if np.mean(og[o.cells[:, 0], o.cells[:, 1]] >= 0) >= 0.5]


def test_memory_with_its_own_features(world_model, tmp_path):
    model, frames = world_model
    mem = hdloc.PatchMemory.fit_frames(frames[:40])
    assert mem.config.achromatic_saturation == 0.15
    det = NovelObjectDetector(model, NoveltyConfig(multiplier=3.0), memory=mem)
    grid = det.score_frame(frames[41])
    ref = mem.distances(hdloc.FeatureExtractor(mem.config)(frames[41]))
    np.testing.assert_array_equal(grid, ref)
    assert not np.array_equal(
        grid, hdloc.PatchMemory.fit([model.features(f) for f in frames[:40]]).distances(model.features(frames[41]))
    )
    with pytest.raises(hdloc.HdlocError, match="score_frame"):
        det.scores(model.features(frames[41]))
    back = hdloc.PatchMemory.load(mem.save(tmp_path / "m.npz"))
    assert back.config == mem.config
    np.testing.assert_array_equal(back.distances_frame(frames[41]), grid)
    with pytest.raises(hdloc.HdlocError, match="fit_frames"):
        hdloc.PatchMemory.fit([model.features(f) for f in frames[:10]]).features(frames[0])
    # the thesis's path through score_frame: the model's D_p
    plain = NovelObjectDetector(model)
    np.testing.assert_array_equal(plain.score_frame(frames[41]), model.recognize(frames[41]).patch_distances)


def test_steady_blobs_are_tracked_but_not_reported():
    det = NovelObjectDetector(_FakeModel(), NoveltyConfig(confirm_frames=3, min_cells=50, steady_frames=4))
    still = np.zeros((47, 71))
    still[3:12, 10:20] = 1.0  # a distant light: the same cells every frame
    reported = [len(det.step(still)) for _ in range(10)]
    assert reported == [1, 1, 1] + [0] * 7 and det.confirmed == []
    det.reset()
    moving = []
    for k in range(10):  # an approached object: moves 2 cells and grows every frame
        d = np.zeros((47, 71))
        d[3 + 2 * k : 12 + 3 * k, 30 : 40 + k] = 1.0
        moving.append(len(det.step(d)))
    assert moving == [1] * 10 and len(det.confirmed) == 1
    plain = NovelObjectDetector(_FakeModel(), NoveltyConfig(confirm_frames=3, min_cells=50))
    assert [len(plain.step(still)) for _ in range(10)] == [1] * 10 and len(plain.confirmed) == 1
    with pytest.raises(ValueError):
        NoveltyConfig(steady_frames=1)


# ---------------------------------------------------------------- the frame memory (beyond the thesis)
def _l1_reference(train_desc, q):
    return np.abs(train_desc - q[None]).sum(1)


def _place_tour(rng, n_places):
    """10 frames of 12 patches from each of ``n_places`` "places" (8 patches each, over bins 0..29
    of 40: bins 30.. unused), with a patch memory (radius 0.3) of them."""
    places = [np.pad(_unit_rows(rng, 8, 30, 3), ((0, 0), (0, 10))) for _ in range(n_places)]
    frames = [_features(places[k // 10][rng.integers(0, 8, 12)], (3, 4)) for k in range(10 * n_places)]
    return places, frames, hdloc.PatchMemory.fit(frames, radius=0.3)


def test_frame_memory_matches_a_plain_l1_search(rng, tmp_path):
    # 30 frames of 12 patches over 40 bins, each frame drawing its patches from one of 3 "places"
    places, frames, mem = _place_tour(rng, 3)
    labels = np.repeat([0, 1, 2], 10)
    fm = hdloc.FrameMemory.fit(mem, frames, labels, exclude=2)
    assert len(fm) == 30 and fm.threshold(2.0) == pytest.approx(fm.median + 2.0 * fm.spread)
    # descriptors: histograms of nearest remembered patches, column 0 the novel ones, summing to 1
    idx, dist = mem.nearest(frames[4])
    want = np.zeros(len(mem) + 1)
    for i, d in zip(idx.ravel(), dist.ravel()):
        want[0 if d > fm.novel_distance else i + 1] += 1 / 12
    np.testing.assert_allclose(fm.describe(frames[4]), want, atol=1e-6)
    # a query is matched to the nearest remembered frame by plain L1
    train = np.array([fm.describe(f) for f in frames])
    q = _features(places[1][rng.integers(0, 8, 12)], (3, 4))
    m = fm.match(q)
    ref = _l1_reference(train, fm.describe(q))
    assert m.distance == pytest.approx(ref.min(), abs=1e-5) and ref[m.frame] == pytest.approx(ref.min(), abs=1e-5)
    assert m.label == 1
    # a frame of bins no training patch uses is wholly novel: distance 2, over the threshold
    alien = np.zeros((12, 40), np.float32)
    alien[:, 35] = 1.0
    far = fm.match(_features(alien, (3, 4)))
    assert far.distance == pytest.approx(2.0) and far.distance > fm.threshold()
    # remembering it (label 7) makes it a known view of label 7
    assert fm.remember([_features(alien, (3, 4))], 7) == 31
    again = fm.match(_features(alien, (3, 4)))
    assert again.distance == pytest.approx(0.0, abs=1e-6) and again.label == 7
    # persistence
    back = hdloc.FrameMemory.load(fm.save(tmp_path / "fm.npz"))
    assert back.match(q) == fm.match(q) and back.threshold() == fm.threshold() and len(back) == 31
    bad = tmp_path / "bad.npz"
    bad.write_bytes((tmp_path / "fm.npz").read_bytes()[:200])
    with pytest.raises(hdloc.ModelFormatError):
        hdloc.FrameMemory.load(bad)
    with pytest.raises(hdloc.ModelFormatError, match="not an hdloc frame memory"):
        hdloc.FrameMemory.load(mem.save(tmp_path / "patches.npz"))
    # bad input
    with pytest.raises(ValueError, match="one label per frame"):
        hdloc.FrameMemory.fit(mem, frames, labels[:5])
    with pytest.raises(hdloc.HdlocError, match="at least"):
        hdloc.FrameMemory.fit(mem, frames[:8], exclude=2)
    with pytest.raises(hdloc.HdlocError, match="at least one frame"):
        hdloc.FrameMemory.fit(mem, [])


def test_frame_memory_tells_a_new_hallway_from_the_trained_one(world_model):
    """Rendered frames: trained on the first 120 frames of the partial route (H1, the start of
    H2); on a further drive of the loop H1 stays under the threshold and H3 (orange walls, a
    window) goes over it, and the streaming detector declares a novel region there."""
    model, frames = world_model
    mem = hdloc.PatchMemory.fit_frames(frames)
    fm = hdloc.FrameMemory.fit(mem, [mem.features(f) for f in frames], model.frame_region_)
    g = TourGenerator(TourSpec(route="loop", frames=300, width=W, height=H, seed=7))
    det = NovelRegionDetector.for_frame_memory(fm, min_frames=5)
    assert det.threshold == fm.threshold() and det.max_dominance == 1.0
    scores, halls = [], []
    for i in range(0, 300, 3):
        f, t, _ = g.render(i, False)
        m = fm.match_frame(f)
        scores.append(m.distance)
        halls.append(t["hallway"])
        det.step(m)  # FrameMatch: its distance for (a), its label for (c)
    scores, halls = np.array(scores), np.array(halls)
    assert set(halls) >= {"H1", "H3"}
    assert np.mean(scores[halls == "H1"] > det.threshold) <= 0.1
    assert np.mean(scores[halls == "H3"][2:] > det.threshold) >= 0.8  # after the turn into it
    # declared only past the trained frames (the rest of H2 is untrained too), and H3 is covered
    assert det.events and {halls[e.declared] for e in det.events} <= {"H2", "H3"}
    h3 = np.flatnonzero(halls == "H3")
    assert any(e.declared <= h3[0] and (e.end is None or e.end > h3[-1]) for e in det.events)


def test_novel_region_detector_reads_frame_matches_and_can_drop_criterion_c():
    det = NovelRegionDetector(threshold=1.0, min_frames=5, max_dominance=1.0, min_fraction=1.0)
    out = [det.step(hdloc.FrameMatch(1.5, 0, 3)) for _ in range(6)]  # one label throughout: (c) off
    assert out[4] == "start"
    seeded = NovelRegionDetector(threshold=1.0, min_frames=5, max_dominance=0.7, min_fraction=1.0)
    assert [seeded.step(hdloc.FrameMatch(1.5, 0, -1)) for _ in range(6)][
        4
    ] == "split" and seeded.events == []  # (c) on: one label
    # score= replaces min A_j
    det2 = NovelRegionDetector(threshold=1.0, min_frames=2, max_dominance=1.0, min_fraction=1.0)
    assert [det2.step(_R(0.1, 0), score=5.0) for _ in range(2)][-1] == "start"
    with pytest.raises(TypeError, match="Recognition or a FrameMatch"):
        det.step(0.5)
    with pytest.raises(ValueError, match="not finite"):
        det.step(hdloc.FrameMatch(float("nan"), 0, 0))


def test_add_regions_returns_the_frames_assignment(world_model):
    import copy

    model, frames = world_model
    m = copy.deepcopy(model)
    new, asg = m.add_regions(frames[:30], return_assignment=True)
    assert asg.shape == (30,) and set(asg.tolist()) <= set(new) and new[0] == model.n_regions


def test_frame_tracker_matches_a_stretch_of_frames(rng):
    _, frames, mem = _place_tour(rng, 4)
    fm = hdloc.FrameMemory.fit(mem, frames, exclude=2, calibrate=False)
    # restricted matching is the plain search over the window
    q = frames[25]
    full = np.array([np.abs(fm.describe(f) - fm.describe(q)).sum() for f in frames])
    m = fm.match(q, around=5, window=3)
    assert 2 <= m.frame <= 8 and m.distance == pytest.approx(full[2:9].min(), abs=1e-5)
    with pytest.raises(ValueError, match="outside"):
        fm.match(q, around=100, window=3)
    # the tracker against a plain reference: argmin_j sum_k d(t-k, j-k)
    tour = [frames[i] for i in range(12, 20)]
    d = np.array([[np.abs(fm.describe(f) - fm.describe(g)).sum() for g in frames] for f in tour])
    tr = hdloc.FrameTracker(fm, length=4)
    for t, f in enumerate(tour):
        got = tr.step(f)
        ref = np.full(40, np.inf)
        for j in range(40):
            ks = range(min(4, t + 1))
            if j - max(ks) >= 0:
                ref[j] = sum(d[t - k, j - k] for k in ks)
        assert got.frame == int(np.argmin(ref)) and got.distance == pytest.approx(d[t, got.frame], abs=1e-5)
        own = tr.nearest()  # the frame's own nearest, from the same distances: FrameMemory.match
        assert own == fm.match(f) and own.distance == pytest.approx(d[t].min(), abs=1e-5)
    assert tr.last.frame == 19  # driven in step with the memory: it lands on the same frame
    # a frame remembered since the tracker started: the old distances are padded
    fm.remember([frames[0]], 9)
    assert tr.step(frames[20]).frame <= 40
    tr.reset()
    with pytest.raises(hdloc.HdlocError, match="before any step"):
        tr.nearest()
    assert tr.last is None and tr.step(frames[33]).frame == 33
    with pytest.raises(ValueError):
        hdloc.FrameTracker(fm, length=0)


def test_local_distances_use_only_the_words_of_nearby_frames(rng):
    places, frames, mem = _place_tour(rng, 3)
    fm = hdloc.FrameMemory.fit(mem, frames, exclude=2, calibrate=False)
    dense_mem = (
        hdloc.PatchFeatures(mem.indptr, mem.indices, mem.values, (len(mem), 1), (0, 0), 40)
        .to_dense()
        .astype(np.float64)
    )
    q = _features(np.vstack([places[0][:6], places[2][:6]]), (3, 4))  # half from place 0, half from place 2
    span = 3
    words = sorted({int(i) for k in range(20 - span, 20 + span + 1) for i in mem.nearest(frames[k])[0].ravel()})
    ref = np.sqrt(np.maximum(2 - 2 * (q.to_dense().astype(np.float64) @ dense_mem[words].T).max(1), 0)).reshape(3, 4)
    got = fm.local_distances(q, 20, span)
    np.testing.assert_allclose(got, ref, atol=1e-5)
    assert got.ravel()[6:].max() < 0.3 and got.ravel()[:6].min() > 0.3  # place 2's patches known there, place 0's not
    with pytest.raises(ValueError, match="frame must lie"):
        fm.local_distances(q, 30)


def test_bright_cells_match_a_plain_loop(rng):
    cfg = hdloc.FeatureConfig(patch_size=5, hop=3)
    frame = (rng.random((20, 26, 3)) * 255).astype(np.uint8)
    frame[2:12, 4:15] = 255
    got = hdloc.bright_cells(frame, cfg)
    import cv2

    v = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV_FULL)[..., 2] >= 0.95 * 255
    rows, cols = cfg.grid_shape(20, 26)
    ref = np.array([[v[r * 3 : r * 3 + 5, c * 3 : c * 3 + 5].mean() >= 0.5 for c in range(cols)] for r in range(rows)])
    np.testing.assert_array_equal(got, ref)
    assert got.any() and not got.all()


def test_lighting_changes_are_tracked_not_reported():
    det = NovelObjectDetector(_FakeModel(), NoveltyConfig(confirm_frames=2, min_cells=50))
    d = np.zeros((47, 71))
    d[3:12, 10:20] = 1.0
    known = np.zeros((47, 71), bool)
    known[3:12, 10:20] = True  # its colour, brightness aside, was seen there
    assert det.step(d, known=known) == [] and len(det.lighting_changes) == 1
    assert det.step(d, known=known) == [] and det.confirmed == []
    # the same blob not known: reported, then confirmed
    det.reset()
    assert len(det.step(d, known=np.zeros_like(known))) == 1
    assert det.step(d, known=np.zeros_like(known))[0].confirmed
    # a track lit in most of its frames stays a change of light when one frame is not
    det.reset()
    det.step(d, known=known)
    det.step(d, known=known)
    assert det.step(d, known=np.zeros_like(known)) == []
    with pytest.raises(ValueError, match="shape"):
        det.step(d, known=known[:10])
    with pytest.raises(hdloc.HdlocError, match="no lighting memory"):
        det.known_cells(np.zeros((480, 720, 3), np.uint8))


def test_lighting_memory_keeps_a_placed_object_on_rendered_frames(world_model, tmp_path):
    """The hue-saturation memory knows the hallway's colours near where the robot is; a red
    chair is not among them, so the lighting test leaves it a novel object."""
    from sim_worlds import ObjectPlacement

    model, frames = world_model
    mem = hdloc.PatchMemory.fit_frames(frames)
    places = hdloc.FrameMemory.fit(mem, [mem.features(f) for f in frames], calibrate=False)
    lighting = hdloc.FrameMemory.fit_frames(
        frames, hdloc.FeatureConfig(val_bins=1, achromatic_saturation=0.15), calibrate=False
    )
    assert lighting.bright.shape == (len(frames), *model.recognize(frames[0]).patch_distances.shape)
    assert lighting.bright.any()  # the lamps
    back = hdloc.FrameMemory.load(lighting.save(tmp_path / "lighting.npz"))
    np.testing.assert_array_equal(back.bright, lighting.bright)
    assert back.patches.config == lighting.patches.config
    det = NovelObjectDetector(model, NoveltyConfig(multiplier=3.0, confirm_frames=2), memory=mem, lighting=lighting)
    spec = dict(route="partial", frames=40, width=W, height=H, seed=4)
    with_obj = TourGenerator(TourSpec(objects=(ObjectPlacement("chair", 12, 0.3),), **spec))
    tracker = hdloc.FrameTracker(places)
    for i in range(26, 38):
        frame, _, masks = with_obj.render(i)
        near = tracker.step(mem.features(frame)).frame
        assert abs(near - i) <= 12  # the same drive: the tracker follows it
        found = det.step_frame(frame, near=near)
    og = masks["object_grid"]
    assert det.confirmed and any(np.mean(og[o.cells[:, 0], o.cells[:, 1]] >= 0) >= 0.5 for o in found)
    # the unchanged frame's cells are mostly known here, brightness aside
    unchanged = TourGenerator(TourSpec(**spec)).render(36, False)[0]
    assert det.known_cells(unchanged, near).mean() >= 0.8
    plain = [model.features(f) for f in frames[:20]]
    with pytest.raises(hdloc.HdlocError, match="fit_frames"):  # a memory on the model's features cannot read frames
        NovelObjectDetector(
            model, memory=mem, lighting=hdloc.FrameMemory.fit(hdloc.PatchMemory.fit(plain), plain, calibrate=False)
        )


def test_known_cells_falls_back_when_near_is_not_a_lighting_frame(world_model):
    model, frames = world_model
    lighting = hdloc.FrameMemory.fit_frames(
        frames[:40], hdloc.FeatureConfig(val_bins=1, achromatic_saturation=0.15), calibrate=False
    )
    det = NovelObjectDetector(model, memory=hdloc.PatchMemory.fit_frames(frames[:40]), lighting=lighting)
    own = det.known_cells(frames[20])
    np.testing.assert_array_equal(det.known_cells(frames[20], near=500), own)  # 500: a frame only `places` has
    assert own.mean() > 0.9  # a training frame: its colours are known where it is


def test_a_dominated_stretch_over_the_threshold_is_a_split_candidate():
    det = NovelRegionDetector(threshold=1.0, min_frames=5, max_dominance=0.7, min_fraction=1.0)
    out = [det.step(_R(2.0, 4)) for _ in range(7)] + [det.step(_R(0.5, 4))]
    assert out[4] == "split" and out[-1] == "end" and det.events == []
    (sp,) = det.splits
    assert sp.kind == "split" and sp.region == 4 and sp.declared == 4 and sp.end == 7 and sp.frames == list(range(7))
    # with (c) off there are no splits: the same frames are a novel region
    # a split gives way to a novel region once the recognised regions spread (c)
    det.reset()
    out = [det.step(_R(2.0, 4)) for _ in range(5)] + [det.step(_R(2.0, k % 3)) for k in range(6)]
    assert out[4] == "split" and "start" in out and det.events and det.splits[0].end == det.events[0].declared
    off = NovelRegionDetector(threshold=1.0, min_frames=5, max_dominance=1.0, min_fraction=1.0)
    assert (
        [off.step(_R(2.0, 4)) for _ in range(5)][-1] == "start" and off.splits == [] and off.events[0].kind == "novel"
    )


def test_a_computed_nearest_search_stands_in_for_the_features(rng):
    _, frames, mem = _place_tour(rng, 3)
    fm = hdloc.FrameMemory.fit(mem, frames, exclude=2, calibrate=False)
    q = frames[17]
    nn = mem.nearest(q)
    np.testing.assert_array_equal(fm.describe(None, nn), fm.describe(q))
    assert fm.match(None, nearest=nn) == fm.match(q)
    a, b = hdloc.FrameTracker(fm), hdloc.FrameTracker(fm)
    assert [a.step(f) for f in frames[10:15]] == [b.step(None, mem.nearest(f)) for f in frames[10:15]]


def _remember_one_by_one(fm, features, labels):
    """The reference: each frame's patches remembered in turn, then every frame described against
    the grown memory (what ``FrameMemory.remember`` did before ``remember_frames``)."""
    added = [fm.patches.remember(f) for f in features]
    return fm.remember(features, labels, patches=False), added


def test_remembering_frames_at_once_equals_one_by_one(rng, world_model):
    import copy

    _, frames, _ = _place_tour(rng, 3)
    extra = _place_tour(rng, 2)[1]  # other "places": most of their patches are new rows
    model, world = world_model
    wm = hdloc.PatchMemory.fit_frames(world[:40:2])
    cases = [
        (hdloc.FrameMemory.fit(_place_tour(rng, 3)[2], frames, calibrate=False), extra),
        (
            hdloc.FrameMemory.fit(wm, [wm.features(f) for f in world[:40:2]], calibrate=False),
            [wm.features(f) for f in world[41:120:3]],
        ),
    ]
    zero = False  # some frame added no row (the numbering of the rows' frames must not slip)
    for fm, new in cases:
        a, b = copy.deepcopy(fm), copy.deepcopy(fm)
        n_rows, first = len(fm.patches), int(fm.patches.frame_of.max()) + 1
        size, added = _remember_one_by_one(a, new, 5)
        assert size == b.remember(new, 5) == len(fm) + len(new)
        assert len(b.patches) > n_rows  # rows were added
        zero = zero or 0 in added
        for attr in ("indptr", "indices", "values"):
            np.testing.assert_array_equal(getattr(a.patches, attr), getattr(b.patches, attr))
        # each row is credited to the frame of the batch that added it
        np.testing.assert_array_equal(b.patches.frame_of[n_rows:], np.repeat(first + np.arange(len(new)), added))
        np.testing.assert_array_equal(a._d, b._d)
        np.testing.assert_array_equal(a.labels, b.labels)
        # the nearest grids it returns are those of the grown memory
        c = copy.deepcopy(fm)
        for f, (idx, dist) in zip(new, c.patches.remember_frames(new)):
            ref_i, ref_d = c.patches.nearest(f)
            np.testing.assert_array_equal(idx, ref_i)
            np.testing.assert_array_equal(dist, ref_d)
    assert zero
    assert fm.patches.remember_frames([]) == []
    with pytest.raises(hdloc.HdlocError, match="bins per patch"):
        cases[0][0].patches.remember_frames([wm.features(world[0])])


@pytest.mark.parametrize("threads", [2, 3])
def test_the_nearest_patch_search_gives_the_same_answer_in_threads(world_model, monkeypatch, threads):
    from hdloc._core.sparse import nearest_neighbour
    from hdloc.memory import memory as _memory

    _, frames = world_model
    mem = hdloc.PatchMemory.fit_frames(frames[:60:3])
    f = mem.features(frames[100])
    assert f.n_patches >= 2 * _memory._MIN_ROWS  # it is split
    want = nearest_neighbour(f.indptr, f.indices, f.values, *mem._post, len(mem))
    monkeypatch.setattr(_memory, "SEARCH_THREADS", threads)
    idx, dist = mem.nearest(f)
    np.testing.assert_array_equal(idx.ravel(), want[0])
    np.testing.assert_array_equal(dist.ravel(), np.sqrt(np.maximum(2.0 - 2.0 * want[1], 0.0)).astype(np.float32))
    monkeypatch.setattr(_memory, "SEARCH_THREADS", 1)
    np.testing.assert_array_equal(mem.nearest(f)[0], idx)


def test_the_threaded_search_survives_a_fork(world_model):
    """A vector env forks workers after the parent searched: the child must not wait on the
    parent's (absent) search threads."""
    import multiprocessing as mp

    _, frames = world_model
    mem = hdloc.PatchMemory.fit_frames(frames[:40:4])
    f = mem.features(frames[50])
    want = mem.nearest(f)[0]  # the parent's pool exists now
    ctx = mp.get_context("fork")
    with ctx.Pool(1) as pool:
        got = pool.apply_async(_nearest_rows, (mem, f)).get(timeout=60)
    np.testing.assert_array_equal(got, want)


def _nearest_rows(mem, f):
    return mem.nearest(f)[0]


def test_set_search_threads_is_checked_and_returns_the_previous_number():
    from hdloc.memory import memory as _memory
    from hdloc.memory import set_search_threads

    prev = set_search_threads(3)
    try:
        assert _memory.SEARCH_THREADS == 3 and set_search_threads(1) == 3
        with pytest.raises(ValueError, match="int >= 1"):
            set_search_threads(0)
    finally:
        set_search_threads(prev)
