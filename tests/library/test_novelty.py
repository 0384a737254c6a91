"""Novel and moved objects (hdloc.novelty.detectors)."""

import numpy as np
import pytest
from conftest import WORLD_H, WORLD_W

import hdloc
from hdloc import NoveltyConfig
from hdloc.novelty import MovedObjectDetector, NovelObjectDetector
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
    frame_shape_ = (480, 720)
    config = hdloc.LocationConfig()


def test_tracking_confirms_persistent_blobs_only():
    det = NovelObjectDetector(_FakeModel(), NoveltyConfig(confirm_frames=3, min_cells=50))
    blob = np.zeros((47, 71))
    blob[3:12, 10:20] = 1.0  # 90 cells
    flash = np.zeros((47, 71))
    flash[3:12, 40:50] = 1.0
    seq = [blob, blob, flash, blob, blob, blob]
    for d in seq:
        det.step_distances(d)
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
    assert det.step_labels(base) == [] and det.step_labels(base) == []
    moved = base.copy()
    moved[2:5, 2:5] = 2  # 9 cells with a label never seen there
    comps = det.step_labels(moved)
    assert len(comps) == 1 and len(comps[0]) == 9
    small = base.copy()
    small[0, 0:3] = 1
    assert det.step_labels(small) == []
    det.reset()
    assert not det.ready


def test_a_moved_bin_is_found_by_a_stationary_camera_in_the_world(plain_world_model):
    """Costello (2011), Ch. V §II.D and §IV.A on rendered frames: the camera stands in H1 (its pose jittered
    by millimetres, as
    a robot standing still); the table of labels comes from 10 frames of the unchanged scene. On the
    plain world the thesis describes: with the fittings the found bin is 62 % bin (8 of 13 cells)."""
    from sim_worlds import ObjectPlacement
    from sim_worlds.tours.masks import frame_masks

    model, _ = plain_world_model
    plain = dict(masks=False, details=False)
    base = TourGenerator(TourSpec(route="partial", frames=40, width=WORLD_W, height=WORLD_H, **plain))
    x, y, yaw = (float(v[30]) for v in (base.poses.x, base.poses.y, base.poses.yaw))
    ahead = lambda d, side: (x + d * np.cos(yaw) - side * np.sin(yaw), y + d * np.sin(yaw) + side * np.cos(yaw))  # noqa: E731
    at = {
        k: TourGenerator(
            TourSpec(
                route="partial",
                frames=40,
                width=WORLD_W,
                height=WORLD_H,
                objects=(ObjectPlacement("bin", *ahead(*p)),),
                **plain,
            )
        )
        for k, p in (("left", (2.5, 0.6)), ("right", (3.0, -0.6)))
    }

    def shots(g, n, seed):
        r = np.random.default_rng(seed)
        out = []
        g.world.set_day(g.day)  # the world is shared (cached): another tour may have left its day
        for _ in range(n):
            px, py, pyaw = x + r.normal(0, 0.005), y + r.normal(0, 0.005), yaw + r.normal(0, 0.002)
            g.world.set_camera(px, py, pyaw)
            out.append((g.renderer.rgb().copy(), frame_masks(g.world, g.renderer, px, py, pyaw)[1]["object_grid"] >= 0))
        return out

    det = MovedObjectDetector.for_model(model)
    for f, _ in shots(base, 10, 1):
        assert det.step(f) == []  # learning the table
    assert det.ready
    assert all(det.step(f) == [] for f, _ in shots(base, 3, 2))  # unchanged: nothing
    for f, obj in shots(at["left"], 3, 3):  # a bin put down: found where the truth says
        (comp,) = det.step(f)
        assert obj[comp[:, 0], comp[:, 1]].mean() > 0.8  # on the bin (not all of it: the table saw blue walls there)
        rows, cols = np.nonzero(obj)
        assert rows.min() <= comp[:, 0].mean() <= rows.max() and cols.min() <= comp[:, 1].mean() <= cols.max()
    # the bin moved from the left to the right: the floor and wall it uncovered are found every time,
    # and nothing but the old and the new place (the bin's new place only where its blue differs from
    # what the table saw there: 8 cells in one of these frames, under the 7-cell minimum in the others)
    det = MovedObjectDetector.for_model(model)
    for f, was in shots(at["left"], 10, 4):  # noqa: B007 - the last frame's mask is used below
        det.step(f)
    for f, now in shots(at["right"], 3, 5):
        comps = det.step(f)
        assert any(was[c[:, 0], c[:, 1]].mean() > 0.8 for c in comps)
        cells = np.concatenate(comps)
        assert (now | was)[cells[:, 0], cells[:, 1]].mean() > 0.8
    with pytest.raises(hdloc.HdlocError, match="for_model"):
        MovedObjectDetector(3).step(f)
    with pytest.raises(ValueError, match=">= 1"):
        MovedObjectDetector(0)


def test_placed_object_found_where_the_truth_says_and_nothing_on_the_unchanged_frame(plain_world_model):
    """On the plain world the thesis describes. With the fittings, the patch memory alone finds a
    6-cell false object on frame 30 of this drive, with or without the chair (a fitting seen at
    another angle), and a chair coloured like the doors' wood is not novel in colour; the monitor's
    tests run on the fittings (tests/library/test_monitor.py)."""
    from sim_worlds import ObjectPlacement

    model, frames = plain_world_model
    mem = hdloc.memory.PatchMemory().fit_features([model.features(f) for f in frames])
    det = NovelObjectDetector(model, NoveltyConfig(multiplier=3.0), memory=mem)
    # another drive of the same hallway
    spec = dict(route="partial", frames=40, width=W, height=H, seed=4, details=False)
    with_obj = TourGenerator(TourSpec(objects=(ObjectPlacement("chair", 12, 0.3),), **spec))
    unchanged = TourGenerator(TourSpec(**spec))
    seen = 0
    for i in (30, 33, 36):
        frame, _, masks = with_obj.render(i)
        og = masks["object_grid"]
        assert (og >= 0).sum() >= det.min_cells  # the chair is in view
        f = model.features(frame)
        objs = det.detect(det.scores_features(f), f)
        assert objs, f"frame {i}: the chair was not found"
        seen += 1
        assert np.mean(og[objs[0].cells[:, 0], objs[0].cells[:, 1]] >= 0) >= 0.5  # on the chair's cells
        assert det.detect(det.scores_features(model.features(unchanged.render(i, False)[0]))) == []
    assert seen == 3
    # learned (the thesis's future work): remembering the confirmed object's patches ends its novelty
    n = len(mem)
    assert mem.remember(f, objs[0].cells) > 0 and len(mem) > n
    assert mem.threshold(3.0) == det.threshold
    assert not [o for o in det.detect(det.scores_features(f)) if np.mean(og[o.cells[:, 0], o.cells[:, 1]] >= 0) >= 0.5]


def test_steady_blobs_are_tracked_but_not_reported():
    det = NovelObjectDetector(_FakeModel(), NoveltyConfig(confirm_frames=3, min_cells=50, steady_frames=4))
    still = np.zeros((47, 71))
    still[3:12, 10:20] = 1.0  # a distant light: the same cells every frame
    reported = [len(det.step_distances(still)) for _ in range(10)]
    assert reported == [1, 1, 1] + [0] * 7 and det.confirmed == []
    det.reset()
    moving = []
    for k in range(10):  # an approached object: moves 2 cells and grows every frame
        d = np.zeros((47, 71))
        d[3 + 2 * k : 12 + 3 * k, 30 : 40 + k] = 1.0
        moving.append(len(det.step_distances(d)))
    assert moving == [1] * 10 and len(det.confirmed) == 1
    plain = NovelObjectDetector(_FakeModel(), NoveltyConfig(confirm_frames=3, min_cells=50))
    assert [len(plain.step_distances(still)) for _ in range(10)] == [1] * 10 and len(plain.confirmed) == 1
    with pytest.raises(ValueError):
        NoveltyConfig(steady_frames=1)


def test_lighting_changes_are_tracked_not_reported():
    det = NovelObjectDetector(_FakeModel(), NoveltyConfig(confirm_frames=2, min_cells=50))
    d = np.zeros((47, 71))
    d[3:12, 10:20] = 1.0
    known = np.zeros((47, 71), bool)
    known[3:12, 10:20] = True  # its colour, brightness aside, was seen there
    assert det.step_distances(d, known=known) == [] and len(det.lighting_changes) == 1
    assert det.step_distances(d, known=known) == [] and det.confirmed == []
    # the same blob not known: reported, then confirmed
    det.reset()
    assert len(det.step_distances(d, known=np.zeros_like(known))) == 1
    assert det.step_distances(d, known=np.zeros_like(known))[0].confirmed
    # a track lit in most of its frames stays a change of light when one frame is not
    det.reset()
    det.step_distances(d, known=known)
    det.step_distances(d, known=known)
    assert det.step_distances(d, known=np.zeros_like(known)) == []
    with pytest.raises(ValueError, match="shape"):
        det.step_distances(d, known=known[:10])
    with pytest.raises(hdloc.HdlocError, match="no lighting memory"):
        det.known_cells(np.zeros((480, 720, 3), np.uint8))


def test_lighting_memory_keeps_a_placed_object_on_rendered_frames(world_model, tmp_path):
    """The hue-saturation memory knows the hallway's colours near where the robot is; an orange
    cone's are not among them, so the lighting test leaves it a novel object."""
    from sim_worlds import ObjectPlacement

    model, frames = world_model
    mem = hdloc.memory.PatchMemory().fit(frames)
    places = hdloc.memory.FrameMemory(mem, calibrate=False).fit_features([mem.features(f) for f in frames])
    lighting = hdloc.memory.FrameMemory(
        config=hdloc.FeatureConfig(val_bins=1, achromatic_saturation=0.15), calibrate=False
    ).fit(frames)
    assert lighting.bright_.shape == (len(frames), *model.recognize(frames[0]).patch_distances.shape)
    assert lighting.bright_.any()  # the lamps
    back = hdloc.memory.FrameMemory.load(lighting.save(tmp_path / "lighting.npz"))
    np.testing.assert_array_equal(back.bright_, lighting.bright_)
    assert back.patches.config == lighting.patches.config
    det = NovelObjectDetector(model, NoveltyConfig(multiplier=3.0, confirm_frames=2), memory=mem, lighting=lighting)
    spec = dict(route="partial", frames=40, width=W, height=H, seed=4)
    # an orange cone: a colour the hallway lacks (a red chair is the colour of the fittings' doors,
    # and colour novelty cannot see an object coloured like the building: the README's known limits)
    with_obj = TourGenerator(TourSpec(objects=(ObjectPlacement("cone", 12, 0.3),), **spec))
    tracker = hdloc.memory.FrameTracker(places)
    # the lighting test searched on every frame: step consults it only on frames with an
    # object, with the same answers
    eager = NovelObjectDetector(model, NoveltyConfig(multiplier=3.0, confirm_frames=2), memory=mem, lighting=lighting)
    skipped = 0
    for i in range(18, 38):
        frame, _, masks = with_obj.render(i)
        near = tracker.step_features(mem.features(frame)).frame
        assert i < 26 or abs(near - i) <= 12  # the same drive: the tracker follows it, once it has a stretch
        found = det.step(frame, near=near)
        d = mem.distances(frame)
        want = eager.step_distances(d, known=eager.known_cells(frame, near))
        assert [(o.track_id, o.confirmed, o.cells.tolist()) for o in found] == [
            (o.track_id, o.confirmed, o.cells.tolist()) for o in want
        ]
        assert [o.track_id for o in det.lighting_changes] == [o.track_id for o in eager.lighting_changes]
        skipped += not det.detect(d)
    assert skipped >= 3  # frames without an object: their lighting search skipped
    og = masks["object_grid"]
    assert det.confirmed and any(np.mean(og[o.cells[:, 0], o.cells[:, 1]] >= 0) >= 0.5 for o in found)
    # the unchanged frame's cells are mostly known here, brightness aside
    unchanged = TourGenerator(TourSpec(**spec)).render(36, False)[0]
    assert det.known_cells(unchanged, near).mean() >= 0.8
    coarse = hdloc.memory.FrameMemory(config=hdloc.FeatureConfig(val_bins=1, hop=15), calibrate=False).fit(frames[:30])
    with pytest.raises(hdloc.HdlocError, match="patch grid"):  # checked when the detector is made
        NovelObjectDetector(model, memory=mem, lighting=coarse)
    plain = [model.features(f) for f in frames[:20]]
    with pytest.raises(hdloc.HdlocError, match=r"fit\(frames\)"):  # a memory on the model's features cannot read frames
        NovelObjectDetector(
            model,
            memory=mem,
            lighting=hdloc.memory.FrameMemory(
                hdloc.memory.PatchMemory().fit_features(plain), calibrate=False
            ).fit_features(plain),
        )


def test_known_cells_falls_back_when_near_is_not_a_lighting_frame(world_model):
    model, frames = world_model
    lighting = hdloc.memory.FrameMemory(
        config=hdloc.FeatureConfig(val_bins=1, achromatic_saturation=0.15), calibrate=False
    ).fit(frames[:40])
    det = NovelObjectDetector(model, memory=hdloc.memory.PatchMemory().fit(frames[:40]), lighting=lighting)
    own = det.known_cells(frames[20])
    np.testing.assert_array_equal(det.known_cells(frames[20], near=500), own)  # 500: a frame only `places` has
    assert own.mean() > 0.9  # a training frame: its colours are known where it is
