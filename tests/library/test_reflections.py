"""Percept blobs, tracking, reflections and behaviour classes on synthetic label grids with known motion."""

import numpy as np
import pytest

from hdloc.reflections import BlobTracker, PerceptClassifier, ReflectionDetector, extract_blobs

R, C = 47, 71


def grid_with(blocks, background=-1):
    g = np.full((R, C), background, np.int32)
    for lab, r0, r1, c0, c1 in blocks:
        g[r0:r1, c0:c1] = lab
    return g


def test_extract_blobs_fill_rule_and_components():
    g = grid_with([(1, 20, 30, 25, 40), (1, 35, 45, 50, 60), (2, 5, 6, 5, 6)])
    blobs = extract_blobs(g, 3, filter_size=5, p1=0.5, p2=0.5)
    ones = sorted((b for b in blobs if b.label == 1), key=lambda b: b.centroid[0])
    assert len(ones) == 2
    assert ones[0].centroid == pytest.approx((24.5, 32.0)) and ones[0].width == 15 and ones[0].height == 10
    assert not any(b.label == 2 for b in blobs)  # a single cell fills 1/25 of the filter < P1
    only = extract_blobs(g, 3, filter_size=5, p1=0.5, p2=0.5, only=[1])
    assert [(b.label, b.centroid) for b in only] == [(b.label, b.centroid) for b in blobs if b.label == 1]
    window = np.zeros((R, C), np.float32)
    window[33:] = 1
    assert [b.label for b in extract_blobs(g, 3, 5, window=window)].count(1) == 1


def test_tracker_ids_split_and_merge():
    tr = BlobTracker(max_jump=3)
    b1 = extract_blobs(grid_with([(1, 20, 30, 20, 40)]), 2, 5)
    ids = tr.step(b1)
    assert list(ids) == [0]
    moved = extract_blobs(grid_with([(1, 21, 31, 20, 40)]), 2, 5)
    assert list(tr.step(moved)) == [0]  # same track
    split = extract_blobs(grid_with([(1, 21, 31, 20, 28), (1, 21, 31, 32, 40)]), 2, 5)
    ids = tr.step(split)
    assert 0 in ids and len(ids) == 2
    t_new = tr.active[max(ids)]
    assert ("split", 2) in t_new.events
    merged = extract_blobs(grid_with([(1, 21, 31, 20, 40)]), 2, 5)
    ids = tr.step(merged)
    assert len(ids) == 1 and any(e[0] == "merge" for t in tr.active.values() for e in t.events)


def test_static_blob_is_a_reflection_moving_blob_is_not():
    fpm = 20 / 0.3048  # 20 frames per foot
    det = ReflectionDetector(n_labels=3, grid_shape=(R, C), frames_per_metre=fpm, persistence_m=0.3048)  # 20 frames
    found_static, found_moving = set(), set()
    for i in range(40):
        g = grid_with([(1, 28, 40, 28, 44), (2, 16 + i % 25, 28 + i % 25, 10, 24)])
        for tid, b in det.step(g).items():
            (found_static if b.label == 1 else found_moving).add(tid)
    assert len(found_static) == 1 and not found_moving
    det.reset()
    assert det.reflections == {}
    with pytest.raises(ValueError, match="differs"):
        det.step(np.zeros((10, 10), np.int32))


def _run(pc, frames):
    for g in frames:
        pc.step(g)
    return pc.classify_all()


def test_classes_from_known_motion():
    pc = PerceptClassifier(3, (R, C), long_frames=30)
    # a blob entering high (row ~22) and moving down off the bottom: a normal percept (1a)
    frames = [grid_with([(1, 20 + k, 26 + k, 30, 40)]) for k in range(0, 22)]
    classes = _run(pc, frames + [grid_with([])])
    assert list(classes.values()) == ["1a"]
    pc.reset()
    # a blob starting low (row ~40) and moving up: aberration of light (4)
    frames = [grid_with([(1, 38 - k, 43 - k, 30, 40)]) for k in range(0, 10)]
    assert list(_run(pc, frames + [grid_with([])]).values()) == ["4"]
    pc.reset()
    # starting late (row ~30) and moving down to the bottom: late starting percept (2a)
    frames = [grid_with([(1, 28 + k, 33 + k, 30, 40)]) for k in range(0, 15)]
    assert list(_run(pc, frames + [grid_with([])]).values()) == ["2a"]
    pc.reset()
    # starting normal, moving down, then vanishing mid-image: 3d
    frames = [grid_with([(1, 22 + k, 27 + k, 30, 40)]) for k in range(10)] + [grid_with([])]
    assert list(_run(pc, frames).values()) == ["3d"]
    pc.reset()
    # far away, starting and ending above row 28: 3c
    frames = [grid_with([(1, 21, 25, 30, 40)]) for _ in range(6)] + [grid_with([])]
    assert list(_run(pc, frames).values()) == ["3c"]


def test_tracker_continues_the_nearest_blob_not_the_first_found():
    tr = BlobTracker(max_jump=10)
    tr.step(extract_blobs(grid_with([(1, 30, 36, 30, 36)]), 2, 5))
    # the same label appears elsewhere, listed first (higher in the grid); the track stays put
    ids = tr.step(extract_blobs(grid_with([(1, 24, 30, 38, 44), (1, 31, 37, 30, 36)]), 2, 5))
    assert ids[0].centroid == pytest.approx((33.5, 32.5))


def test_tracker_gap_tolerance():
    blob = extract_blobs(grid_with([(1, 30, 36, 30, 36)]), 2, 5)
    for gap, same in ((3, True), (4, False)):
        tr = BlobTracker(max_jump=3, max_gap=3)
        first = list(tr.step(blob))
        for _ in range(gap):
            assert tr.step([]) == {}
        again = list(tr.step(blob))
        assert (again == first) is same
        if same:
            t = tr.active[first[0]]
            assert t.length == 2 and t.span == gap + 2
    with pytest.raises(ValueError):
        BlobTracker(max_gap=-1)


def test_light_labels_limit_the_search():
    fpm = 20 / 0.3048
    kw = dict(n_labels=3, grid_shape=(R, C), frames_per_metre=fpm, persistence_m=0.3048)
    plain, lights = ReflectionDetector(**kw), ReflectionDetector(**kw, light_labels=[2])
    seen = {0: set(), 1: set()}
    for _i in range(40):
        g = grid_with([(1, 28, 40, 28, 44)])  # a static blob of a percept that is not a light
        for k, det in enumerate((plain, lights)):
            seen[k] |= {b.label for b in det.step(g).values()}
    assert seen[0] == {1} and seen[1] == set()


def test_bright_percepts_pick_light_like_means():
    from types import SimpleNamespace

    from hdloc import FeatureConfig
    from hdloc.reflections import bright_percepts

    cfg = FeatureConfig()
    means = np.zeros((3, cfg.n_bins), np.float32)
    means[0, 5 * 100 + 3 * 10 + 9] = 1.0  # V bin 9: a lamp
    means[1, 5 * 100 + 3 * 10 + 4] = 1.0  # V bin 4: a wall
    means[2, [9, 5]] = 0.7  # half at V 0.95, half at V 0.55: mean 0.75
    model = SimpleNamespace(config=SimpleNamespace(features=cfg), percepts_=means)
    assert bright_percepts(model).tolist() == [0]
    assert bright_percepts(model, min_value=0.7).tolist() == [0, 2]


@pytest.mark.slow  # about a minute: the default suite stays under ten
def test_window_reflection_found_on_a_rendered_tour():
    """The thesis's experiment, shortened: a model of the polished floor (lights and their mirror
    images share a percept with achromatic folding), then H3 driven towards its window at 4
    frames per foot (the thesis's 20 ft persistence is 80 frames). The reflection is found on the
    mirror cells of the geometric ground truth, and at most one other steady light-like blob is."""
    import hdloc
    from sim_worlds import FEET, TourGenerator, TourSpec

    world, W, H = "thesis_floor3_polished", 360, 240
    g = TourGenerator(TourSpec(world=world, width=W, height=H, frames_per_metre=1.5, masks=False))
    cfg = hdloc.LocationConfig(
        features=hdloc.FeatureConfig(achromatic_saturation=0.15),
        percepts=hdloc.PerceptConfig(min_cluster_size=0.002),
        regions=hdloc.RegionConfig(min_region_frames=10),
    )
    model = hdloc.train_location_model([g.render(i, False)[0] for i in range(len(g))], cfg)
    fpm = 4 / FEET
    gen = TourGenerator(TourSpec(world=world, route="window", width=W, height=H, frames_per_metre=fpm))
    det = hdloc.reflections.ReflectionDetector.for_model(model, fpm)
    on_mirror: dict[int, list[float]] = {}
    for i in range(len(gen)):
        frame, _, masks = gen.render(i)
        for tid, b in det.step(model.recognize(frame).labels).items():
            on_mirror.setdefault(tid, []).append(float(masks["reflection_grid"][b.cells[:, 0], b.cells[:, 1]].mean()))
    true = [t for t, v in on_mirror.items() if np.mean(v) >= 0.5]
    assert len(true) >= 1
    assert len(on_mirror) - len(true) <= 1
