"""Novel objects, moved objects and novel regions."""

import numpy as np
import pytest

import hdloc
from hdloc import MovedObjectDetector, NovelObjectDetector, NoveltyConfig, NovelRegionDetector
from hdloc._novelty import components, novel_cell_mask
from sim_worlds import TourGenerator, TourSpec

W, H = 240, 160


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


@pytest.fixture(scope="module")
def world_model():
    g = TourGenerator(TourSpec(route="partial", frames=120, width=W, height=H))
    frames = [g.render(i, False)[0] for i in range(120)]
    cfg = hdloc.LocationConfig(percepts=hdloc.PerceptConfig(k=16, min_cluster_size=0.005))
    return hdloc.train_location_model(frames, cfg), frames


def test_detector_thresholds_and_mean_vectors(world_model):
    model, frames = world_model
    assert model.novelty_threshold_ > 0 and model.region_threshold_ > 0
    det = NovelObjectDetector(model, NoveltyConfig(multiplier=2.0))
    assert det.threshold == pytest.approx(model.info_["novelty_median"] + 2.0 * model.info_["novelty_spread"])
    d = np.zeros(model.recognize(frames[0]).patch_distances.shape)
    d[2:6, 3:9] = 2.0  # a 24-cell blob in the top half (no erosion there)
    objs = det.detect(d, model.features(frames[0]))
    assert len(objs) == 1 and objs[0].n_cells == 24 and objs[0].bbox == (2, 3, 5, 8)
    assert abs(np.linalg.norm(objs[0].mean_vector) - 1) < 1e-5
    with pytest.raises(hdloc.NotFittedError):
        NovelObjectDetector(hdloc.LocationModel())


def test_tracking_confirms_persistent_blobs_only():
    class M:
        novelty_threshold_ = 0.5
        info_ = {}
        frame_shape = (480, 720)
        config = hdloc.LocationConfig()

    det = NovelObjectDetector(M(), NoveltyConfig(confirm_frames=3, min_cells=50))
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


class _R:
    def __init__(self, d, region):
        self.distances, self.region = np.array([d]), region


def test_novel_region_three_criteria():
    det = NovelRegionDetector(threshold=1.0, min_frames=5, max_dominance=0.7)
    # over the threshold but always the same region: a known region, not novel (criterion c)
    assert [det.step(_R(2.0, 0)) for _ in range(8)] == [None] * 8
    det.reset()
    events = [det.step(_R(2.0, k % 3)) for k in range(8)] + [det.step(_R(0.5, 0))]
    assert events[4] == "start" and events[-1] == "end"
    assert det.events[0].start == 0 and det.events[0].end == 8
    det.reset()
    # too short a run (criterion b)
    assert all(det.step(_R(2.0, k % 3)) is None for k in range(4))
    with pytest.raises(hdloc.HdlocError):
        NovelRegionDetector(float("nan"))


def test_learning_a_novel_region():
    """Train on H1 only; frames of H2 are then novel; after add_regions a further H2 tour is
    recognised as the new region."""
    g = TourGenerator(TourSpec(route="partial", frames=160, width=W, height=H, seed=1))
    frames, halls = zip(*[(f, t["hallway"]) for f, t, _ in (g.render(i, False) for i in range(160))])
    h1 = [f for f, h in zip(frames, halls) if h == "H1"]
    h2 = [f for f, h in zip(frames, halls) if h == "H2"]
    cfg = hdloc.LocationConfig(percepts=hdloc.PerceptConfig(k=16, min_cluster_size=0.005), regions=hdloc.RegionConfig(min_region_frames=200))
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
