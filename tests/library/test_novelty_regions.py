"""Novel regions (hdloc.novelty.regions): the three criteria, split candidates, learning them."""

import numpy as np
import pytest
from conftest import WORLD_H, WORLD_W

import hdloc
from hdloc.novelty import NovelRegionDetector
from sim_worlds import TourGenerator, TourSpec

W, H = WORLD_W, WORLD_H


class _R:  # what the detector reads of a Recognition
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


def test_frame_memory_tells_a_new_hallway_from_the_trained_one(world_model):
    """Rendered frames: trained on the first 120 frames of the partial route (H1, the start of
    H2); on a further drive of the loop H1 stays under the threshold and H3 (orange walls, a
    window) goes over it, and the streaming detector declares a novel region there."""
    model, frames = world_model
    mem = hdloc.memory.PatchMemory().fit(frames)
    fm = hdloc.memory.FrameMemory(mem).fit_features([mem.features(f) for f in frames], model.frame_region_)
    g = TourGenerator(TourSpec(route="loop", frames=300, width=W, height=H, seed=7))
    det = NovelRegionDetector.for_frame_memory(fm, min_frames=5)
    assert det.threshold == fm.threshold() and det.max_dominance == 1.0
    scores, halls = [], []
    for i in range(0, 300, 3):
        f, t, _ = g.render(i, False)
        m = fm.match(f)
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
    out = [det.step(hdloc.memory.FrameMatch(1.5, 0, 3)) for _ in range(6)]  # one label throughout: (c) off
    assert out[4] == "start"
    seeded = NovelRegionDetector(threshold=1.0, min_frames=5, max_dominance=0.7, min_fraction=1.0)
    assert [seeded.step(hdloc.memory.FrameMatch(1.5, 0, -1)) for _ in range(6)][
        4
    ] == "split" and seeded.events == []  # (c) on: one label
    # score= replaces min A_j
    det2 = NovelRegionDetector(threshold=1.0, min_frames=2, max_dominance=1.0, min_fraction=1.0)
    assert [det2.step(_R(0.1, 0), score=5.0) for _ in range(2)][-1] == "start"
    with pytest.raises(TypeError, match="Recognition or a FrameMatch"):
        det.step(0.5)
    with pytest.raises(ValueError, match="not finite"):
        det.step(hdloc.memory.FrameMatch(float("nan"), 0, 0))


def test_add_regions_returns_the_frames_assignment(world_model):
    import copy

    model, frames = world_model
    m = copy.deepcopy(model)
    new, asg = m.add_regions(frames[:30], return_assignment=True)
    assert asg.shape == (30,) and set(asg.tolist()) <= set(new) and new[0] == model.n_regions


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
