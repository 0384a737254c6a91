"""NoveltyMonitor: novel objects and regions found, confirmed and learned on rendered tours."""

import copy
import json

import numpy as np
import pytest
from conftest import WORLD_H, WORLD_W

import hdloc
from sim_worlds import ObjectPlacement, TourGenerator, TourSpec


@pytest.fixture
def monitor(world_model):
    model, frames = world_model
    return hdloc.NoveltyMonitor(copy.deepcopy(model)).fit(frames)  # it teaches its model


def _drive(mon, seed):
    """One pass of the partial route (H1, H2, H3; trained on H1 and the start of H2)."""
    g = TourGenerator(TourSpec(route="partial", frames=300, width=WORLD_W, height=WORLD_H, seed=seed))
    mon.reset()
    halls, steps = [], []
    for i in range(len(g)):
        frame, truth, _ = g.render(i, False)
        steps.append(mon.step(frame))
        halls.append(truth["hallway"])
    return np.array(halls), steps


@pytest.mark.slow  # about a minute: the default suite stays under ten
def test_an_untrained_hallway_is_declared_learned_and_then_recognised(monitor):
    trained = set(range(monitor.model.n_regions))
    halls, steps = _drive(monitor, seed=7)
    assert set(halls) == {"H1", "H2", "H3"}
    h3 = np.flatnonzero(halls == "H3")
    # declared over H3 (orange walls, never seen), not over H1
    assert any(e.declared <= h3[len(h3) // 4] and (e.end is None or e.end > h3[-1] - 5) for e in monitor.events)
    assert not any(halls[e.declared] == "H1" for e in monitor.events)
    assert steps[h3[-1]].in_novel_region
    learned = [r for s in steps for r in s.learned_regions] + monitor.finish()
    assert learned and set(learned).isdisjoint(trained) and monitor.model.n_regions == len(trained) + len(learned)
    assert len(monitor.frames_) == 120 + len(monitor.learned_frames) and len(monitor.lighting_) == len(monitor.frames_)
    idx = [k for k, _ in monitor.learned_frames]
    assert idx == sorted(set(idx)) and {r for _, r in monitor.learned_frames} == set(learned)
    assert np.isin(h3, idx).mean() >= 0.9  # H3's frames were learned
    assert monitor.lighting_.bright_[120:].any()  # with their lamps, for the lighting test there
    blank, n = (
        monitor.lighting_.patches.features(np.zeros((WORLD_H, WORLD_W, 3), np.uint8)),
        len(monitor.lighting_.patches),
    )
    with pytest.raises(ValueError, match="one .* grid per frame"):
        monitor.lighting_.remember([blank], 0, bright=np.zeros((2, 1, 1), bool))
    assert len(monitor.lighting_) == len(monitor.frames_) and len(monitor.lighting_.patches) == n  # nothing changed
    # the next pass: H3 is known now, and recognised as the regions learned from it
    halls, steps = _drive(monitor, seed=8)
    region = np.array([s.region for s in steps])
    assert not [e for e in monitor.events if np.mean(halls[e.frames] == "H3") > 0.5]
    assert np.mean(np.isin(region[halls == "H3"], learned)) >= 0.9  # measured 1.00
    assert np.mean(np.isin(region[halls == "H1"], list(trained))) >= 0.9  # measured 1.00


def test_a_placed_object_is_confirmed_where_the_truth_says_learned_and_not_found_unchanged(monitor):
    spec = dict(route="partial", frames=40, width=WORLD_W, height=WORLD_H, seed=4)
    # an orange cone, a colour the hallway lacks (a red chair is the colour of the fittings' doors)
    g = TourGenerator(TourSpec(objects=(ObjectPlacement("cone", 12, 0.3),), **spec))
    n_percepts, n_words = monitor.model.n_percepts, len(monitor.patches_)
    learned = []
    for i in range(len(g)):
        frame, _, masks = g.render(i)
        step = monitor.step(frame)
        for o in step.learned_objects:
            learned.append((i, o, masks["object_grid"], frame))
    assert len(learned) == 1  # the cone, once
    i, obj, og, frame = learned[0]
    assert obj.confirmed and np.mean(og[obj.cells[:, 0], obj.cells[:, 1]] >= 0) >= 0.8  # on the cone
    assert monitor.model.n_percepts == n_percepts + 1 and len(monitor.patches_) > n_words
    np.testing.assert_allclose(monitor.model.percepts_[-1], obj.mean_vector, atol=1e-6)
    # learned: the cone's cells are no longer novel in the frame it was confirmed in
    grid = monitor.patches_.distances(frame)
    assert not [o for o in monitor.objects_.detect(grid) if np.mean(og[o.cells[:, 0], o.cells[:, 1]] >= 0) >= 0.5]


def test_nothing_is_found_on_the_unchanged_drive(world_model):
    model, frames = world_model
    mon = hdloc.NoveltyMonitor(copy.deepcopy(model)).fit(frames)
    g = TourGenerator(TourSpec(route="partial", frames=40, width=WORLD_W, height=WORLD_H, seed=4))
    steps = [mon.step(g.render(i, False)[0]) for i in range(len(g))]
    assert not any(s.objects for s in steps) and not mon.events and mon.finish() == []
    assert mon.model.n_percepts == model.n_percepts and mon.model.n_regions == model.n_regions


def test_monitor_rejects_bad_input(world_model):
    model, frames = world_model
    mon = hdloc.NoveltyMonitor(copy.deepcopy(model), hdloc.MonitorConfig(lighting=False)).fit(frames[:40])
    assert mon.lighting_ is None and mon.objects_.lighting is None
    with pytest.raises(ValueError, match="uint8"):
        mon.step(frames[0].astype(np.float32))
    with pytest.raises(hdloc.HdlocError, match="trained on"):
        mon.step(np.zeros((WORLD_H // 2, WORLD_W // 2, 3), np.uint8))
    with pytest.raises(hdloc.HdlocError, match="none"):
        hdloc.NoveltyMonitor(model).fit([])
    with pytest.raises(hdloc.HdlocError, match="at least"):  # too few to calibrate on held-out frames
        hdloc.NoveltyMonitor(model).fit(frames[:8])
    with pytest.raises(hdloc.HdlocError, match="trained on"):
        hdloc.NoveltyMonitor(model).fit([f[::2, ::2] for f in frames[:40]])
    other = hdloc.memory.PatchMemory().fit(frames[:40])
    with pytest.raises(hdloc.HdlocError, match="same patch memory"):
        hdloc.NoveltyMonitor(model, patches=other, frames=mon.frames_)
    with pytest.raises(hdloc.HdlocError, match="own features"):
        plain = [model.features(f) for f in frames[:20]]
        pm = hdloc.memory.PatchMemory().fit_features(plain)
        hdloc.NoveltyMonitor(
            model, patches=pm, frames=hdloc.memory.FrameMemory(pm, calibrate=False).fit_features(plain)
        )
    light = hdloc.memory.FrameMemory(calibrate=False).fit(frames[:20])
    with pytest.raises(hdloc.HdlocError, match="same frames"):
        hdloc.NoveltyMonitor(model, patches=mon.patches_, frames=mon.frames_, lighting=light)


def test_a_long_new_place_is_learned_in_pieces_of_at_most_max_buffer_frames(world_model):
    model, frames = world_model
    mon = hdloc.NoveltyMonitor(copy.deepcopy(model), hdloc.MonitorConfig(lighting=False, max_buffer=20)).fit(frames)
    g = TourGenerator(TourSpec(route="partial", frames=300, width=WORLD_W, height=WORLD_H, seed=7))
    sizes = []
    for i in range(120, 300):  # from the end of the trained frames on
        before = len(mon.learned_frames)
        mon.step(g.render(i, False)[0])
        sizes.append(len(mon.learned_frames) - before)
        assert len(mon._open) < 20
    # learned as it went, in bounded pieces (the first holds the detector's window before the start)
    assert max(sizes) <= max(20, mon.regions_.window + 1) and sum(s > 0 for s in sizes) >= 3
    with pytest.raises(ValueError, match="max_buffer"):
        hdloc.MonitorConfig(max_buffer=0)


def test_a_saved_monitor_loads_with_what_it_learned(world_model, tmp_path):
    model, frames = world_model
    cfg = hdloc.MonitorConfig(objects=hdloc.NoveltyConfig(multiplier=2.5, erode_iterations=1), max_buffer=40)
    mon = hdloc.NoveltyMonitor(copy.deepcopy(model), cfg).fit(frames)
    g = TourGenerator(TourSpec(route="partial", frames=240, width=WORLD_W, height=WORLD_H, seed=7))
    tour = [g.render(i, False)[0] for i in range(120, 240)]
    for f in tour:
        mon.step(f)
    mon.finish()
    assert mon.learned_regions  # something to keep
    path = mon.save(tmp_path / "mon")
    back = hdloc.NoveltyMonitor.load(path)
    assert (
        back.model.n_regions == mon.model.n_regions
        and len(back.frames_) == len(mon.frames_)
        and len(back.patches_) == len(mon.patches_)
    )
    assert (
        back.config == mon.config == cfg
        and back.objects_.config == cfg.objects
        and back.max_buffer == 40
        and back.objects_.threshold == mon.objects_.threshold
    )
    mon.reset()
    for f in tour[80:]:
        a, b = mon.step(f), back.step(f)
        assert (a.region, a.match, a.region_event, [o.bbox for o in a.objects]) == (
            b.region,
            b.match,
            b.region_event,
            [o.bbox for o in b.objects],
        )
    assert (
        mon.save(path) == path and hdloc.NoveltyMonitor.load(path).model.n_regions == mon.model.n_regions
    )  # over an earlier save
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "x.txt").write_text("not a monitor")
    with pytest.raises(FileExistsError, match="not a saved NoveltyMonitor"):
        mon.save(tmp_path / "other")
    with pytest.raises(FileNotFoundError, match="no saved NoveltyMonitor"):
        hdloc.NoveltyMonitor.load(tmp_path / "other")
    (path / "monitor.json").write_text('{"format": "something else"}')
    with pytest.raises(hdloc.ModelFormatError, match="not a saved NoveltyMonitor"):
        hdloc.NoveltyMonitor.load(path)
    (path / "monitor.json").write_text("{not json")
    with pytest.raises(hdloc.ModelFormatError, match="not readable JSON"):
        hdloc.NoveltyMonitor.load(path)


def test_monitor_config_checks_and_round_trips():
    cfg = hdloc.MonitorConfig(objects=hdloc.NoveltyConfig(multiplier=2.5), max_buffer=40, lighting=False)
    assert hdloc.MonitorConfig.from_dict(cfg.to_dict()) == cfg
    indexed = hdloc.MonitorConfig(index=hdloc.memory.IndexConfig(probe=3))
    assert hdloc.MonitorConfig.from_dict(json.loads(json.dumps(indexed.to_dict()))) == indexed
    with pytest.raises(TypeError, match="IndexConfig"):
        hdloc.MonitorConfig(index={"probe": 3})
    assert json.loads(json.dumps(cfg.to_dict()))["objects"]["multiplier"] == 2.5  # plain JSON
    for bad in (dict(max_buffer=0), dict(track_length=0), dict(min_fraction=0.0), dict(radius=2.5)):
        with pytest.raises(ValueError):
            hdloc.MonitorConfig(**bad)
    with pytest.raises(TypeError, match="NoveltyConfig"):
        hdloc.MonitorConfig(objects={"multiplier": 3})


def test_an_unfitted_monitor_and_memories_say_what_to_call(world_model, tmp_path):
    model, frames = world_model
    mon = hdloc.NoveltyMonitor(model)
    assert "not fitted" in repr(mon)
    with pytest.raises(hdloc.NotFittedError, match="fit"):
        mon.step(frames[0])
    with pytest.raises(TypeError, match="MonitorConfig"):
        hdloc.NoveltyMonitor(model, hdloc.NoveltyConfig())
    mem = hdloc.memory.PatchMemory()
    assert len(mem) == 0 and "not fitted" in repr(mem)
    with pytest.raises(hdloc.NotFittedError, match="fit"):
        mem.distances_features(model.features(frames[0]))
    with pytest.raises(hdloc.NotFittedError, match="fitted PatchMemory"):
        hdloc.memory.FrameMemory(mem).fit_features([model.features(frames[0])])
    with pytest.raises(hdloc.NotFittedError, match="fit"):
        hdloc.memory.FrameMemory().match_features(None)
    with pytest.raises(ValueError, match="radius"):
        hdloc.memory.PatchMemory(radius=3.0)
    fitted = hdloc.memory.PatchMemory(0.5).fit(frames[:20], calibrate=False)
    assert fitted.config == hdloc.memory.FOLDED_FEATURES and fitted.radius == 0.5 and len(fitted) > 0


def test_a_loaded_monitor_can_be_told_not_to_learn(world_model, tmp_path):
    model, frames = world_model
    mon = hdloc.NoveltyMonitor(copy.deepcopy(model), hdloc.MonitorConfig(lighting=False)).fit(frames[:40])
    path = mon.save(tmp_path / "mon")
    assert hdloc.NoveltyMonitor.load(path).learn
    quiet = hdloc.NoveltyMonitor.load(path, learn=False)
    assert not quiet.learn and quiet.config.lighting is False and quiet.lighting_ is None


def test_one_bad_frame_one_error_whichever_call(monitor):
    """A float frame is an ``InputTypeError`` and a frame of another size an
    ``IncompatibleFramesError`` from the model, the monitor's step and its split check alike."""
    from hdloc.errors import IncompatibleFramesError, InputTypeError

    model = monitor.model
    h, w = model.frame_shape_
    floats = np.zeros((h, w, 3), np.float32)
    small = np.zeros((h // 2, w // 2, 3), np.uint8)
    for call in (model.recognize, monitor.step, lambda f: monitor.find_splits([f])):
        with pytest.raises(InputTypeError, match="dtype uint8"):
            call(floats)
        with pytest.raises(IncompatibleFramesError, match=f"{w // 2}x{h // 2}"):
            call(small)
