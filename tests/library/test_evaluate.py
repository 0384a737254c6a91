"""Evaluation arithmetic on hand-made examples, and the baselines on tiny synthetic frames."""

import numpy as np
import pytest

from hdloc.comparison.baselines import GlobalHistogram, OrbBagOfWords, SeqSLAM
from hdloc.evaluation import metrics as ev


def test_map_regions_majority():
    assert ev.map_regions([0, 0, 0, 1, 1, 2], ["a", "a", "b", "b", "b", "c"]) == {0: "a", 1: "b", 2: "c"}
    with pytest.raises(ValueError, match="same length"):
        ev.map_regions([0, 1], ["a"])


def test_accuracy_table_hand_made():
    t = ev.accuracy_table(["a", "a", "b", "b", "c"], ["a", "b", "b", "b", "c"])
    assert t["per_label"]["a"] == {"frames": 1, "correct": 1, "accuracy": 1.0}
    assert t["per_label"]["b"]["accuracy"] == pytest.approx(2 / 3)
    assert t["overall"] == pytest.approx(4 / 5)
    assert t["macro"] == pytest.approx((1 + 2 / 3 + 1) / 3)
    with pytest.raises(ValueError, match="empty"):
        ev.accuracy_table([], [])


def test_confusion_matrix():
    m, classes = ev.confusion_matrix(["a", "b", "b"], ["a", "a", "b"])
    assert classes == ["a", "b"]
    assert m.tolist() == [[1, 1], [0, 1]]


def test_border_scores_greedy_one_to_one():
    s = ev.border_scores([10, 12, 50, 90], [11, 48, 70], tolerance=3)
    assert s["matched"] == 2  # 10 or 12 -> 11 (only one), 50 -> 48; 90 and 70 unmatched
    assert s["precision"] == pytest.approx(2 / 4) and s["recall"] == pytest.approx(2 / 3)
    assert np.isnan(ev.border_scores([], [5], 2)["precision"])


def test_true_transitions_and_purity():
    labels = ["a", "a", "b", "b", "b", "c"]
    assert ev.true_transitions(labels) == [2, 5]
    p = ev.region_purity([0, 0, 0, 1, 1, 1], labels)
    assert p["per_region"][0]["purity"] == pytest.approx(2 / 3)
    assert p["per_region"][1]["purity"] == pytest.approx(2 / 3)
    assert p["mean"] == pytest.approx(2 / 3)


def _scenes(rng, n_per=6):
    """Three 'places' with distinct colours and textures; frames of a place differ by noise."""
    frames, labels = [], []
    from conftest import blocky_frame

    bases = [blocky_frame(rng, 120, 160, n_colours=8, block=16).astype(int) for _ in range(3)]
    for k, b in enumerate(bases):
        for _ in range(n_per):
            frames.append(np.clip(b + rng.integers(-10, 11, b.shape), 0, 255).astype(np.uint8))
            labels.append(f"p{k}")
    return frames, labels


@pytest.mark.parametrize(
    "make",
    [
        lambda: GlobalHistogram("mean"),
        lambda: GlobalHistogram("frame"),
        lambda: OrbBagOfWords(vocabulary=32),
        lambda: SeqSLAM(length=2),
    ],
)
def test_baselines_recognise_distinct_places(rng, make):
    frames, labels = _scenes(rng)
    b = make().fit(frames[::2], labels[::2])
    pred = [b.predict(f) for f in frames[1::2]]
    assert np.mean([p == t for p, t in zip(pred, labels[1::2])]) >= 0.8


def test_bad_baseline_mode():
    with pytest.raises(ValueError, match="mode"):
        GlobalHistogram("median")


def test_novel_stretches_are_runs_of_one_novel_label():
    labels = list("aabbbXXXccXXd")
    assert ev.novel_stretches(labels, {"X", "b"}, 2) == [("b", 2, 5), ("X", 5, 8), ("X", 10, 12)]
    assert ev.novel_stretches(labels, {"X", "b"}, 3) == [("b", 2, 5), ("X", 5, 8)]
    assert ev.novel_stretches(list("XXYY"), lambda h: h != "a") == [("X", 0, 2), ("Y", 2, 4)]
    assert ev.novel_stretches([], {"X"}) == []


class _Tour:
    """What the novelty judge reads of a tour: its world, speed and poses."""

    def __init__(self, world, n, fpm=1.0):
        self.meta = {"world": world, "frames_per_metre": fpm}
        self._cols = {"x": [float(i) for i in range(n)], "y": [0.0] * n}

    def column(self, name):
        return self._cols[name]

    def masks(self):
        raise ValueError("no masks")


def test_novelty_judge_splits_distinguishable_from_lookalike_stretches():
    from types import SimpleNamespace

    from hdloc.evaluation.novelty import novelty_truth
    from hdloc.novelty import NovelRegionEvent

    # another world than the training tour's: every frame is untrained; 1 frame per metre, so >= 25 frames is judged
    halls = ["Q1"] * 40 + ["Q2"] * 40 + ["Q3"] * 10 + ["Q4"] * 30
    like = [None] * 40 + ["H1"] * 40 + [None] * 10 + [None] * 10 + ["H3"] * 20  # Q4 is mostly a copy of H3
    monitor = SimpleNamespace(events=[NovelRegionEvent(0, 40, declared=6), NovelRegionEvent(82, 88, declared=82)])
    rows = [{"hallway": h} for h in halls]
    t = novelty_truth(_Tour("b", 120), _Tour("a", 50), rows, [], monitor, lookalike=like)
    assert t["distinguishable"] == {"declared": 1, "n_stretches": 1, "mean_latency": 6.0}
    assert t["lookalike"] == {"declared": 0, "n_stretches": 1, "mean_latency": None}
    kinds = [(s["hallway"], s["kind"], s["copies"], s["declared"]) for s in t["novel_stretches"]]
    assert kinds == [("Q1", "distinguishable", [], True), ("Q2", "lookalike", ["H1"], False)]
    # Q3 (10 m) and both halves of Q4 (10 m distinguishable, then 20 m copying H3) are too short to judge
    short = [(s["hallway"], s["kind"], s["stop"] - s["start"]) for s in t["short_stretches"]]
    assert short == [("Q3", "distinguishable", 10), ("Q4", "distinguishable", 10), ("Q4", "lookalike", 20)]
    assert t["false_events"] == 0 and t["min_stretch_m"] == 25.0
    plain = novelty_truth(_Tour("b", 120), _Tour("a", 50), rows, [], monitor)  # no look-alike column
    assert plain["distinguishable"]["n_stretches"] == 3 and plain["lookalike"]["n_stretches"] == 0
    with pytest.raises(ValueError, match="one entry per frame"):
        novelty_truth(_Tour("b", 120), _Tour("a", 50), rows, [], monitor, lookalike=like[:5])


def test_novel_region_scores_coverage_latency_and_false_events():
    from hdloc.novelty import NovelRegionEvent

    novel = np.zeros(100, bool)
    novel[20:60] = True
    stretches = [("X", 20, 40), ("Y", 40, 60)]
    events = [
        NovelRegionEvent(15, 50, declared=25),
        NovelRegionEvent(70, 90, declared=75),
    ]  # the second covers trained frames
    sc = ev.novel_region_scores(events, stretches, novel, 100)
    x, y = sc["stretches"]
    assert x["declared"] and x["latency"] == 5 and x["covered"] == pytest.approx(0.75)
    assert y["declared"] and y["latency"] == 0 and y["covered"] == pytest.approx(0.5)  # still open as Y starts
    assert sc["false_events"] == 1 and sc["declared"] == 2 and sc["n_stretches"] == 2
    late = ev.novel_region_scores([NovelRegionEvent(15, 48, declared=25)], stretches, novel, 100)["stretches"][1]
    assert not late["declared"] and late["covered"] == pytest.approx(0.4)
    open_event = [NovelRegionEvent(30, None, declared=35)]
    assert ev.novel_region_scores(open_event, stretches, novel, 100)["stretches"][1]["covered"] == 1.0
    with pytest.raises(ValueError, match="one entry per frame"):
        ev.novel_region_scores(events, stretches, novel[:50], 100)


def test_thesis_protocol_scores_against_the_nearest_training_pose():
    """Table 4-3's scoring: a test frame's truth is the discovered region of the nearest training pose."""
    from hdloc.evaluation.metrics import regions_by_pose, thesis_protocol

    train_xy = [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0)]
    train_regions = [0, 0, 1, 1, 2]
    test_xy = [(0.2, 0.3), (1.6, -0.1), (3.4, 0.0), (9.0, 0.0), (2.5, 0.0)]  # the last: a tie, the earlier pose
    truth = regions_by_pose(train_xy, train_regions, test_xy)
    assert truth.tolist() == [0, 1, 1, 2, 1]
    t = thesis_protocol([0, 1, 2, 2, 0], train_xy, train_regions, test_xy)
    assert t["overall"] == pytest.approx(3 / 5)
    assert t["per_label"][1] == {"frames": 3, "correct": 1, "accuracy": pytest.approx(1 / 3)}
    assert t["chance"] == pytest.approx(3 / 5)  # always answering area 1
    with pytest.raises(ValueError, match="one region per training pose"):
        regions_by_pose(train_xy, [0, 1], test_xy)
