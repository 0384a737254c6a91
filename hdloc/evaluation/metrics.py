"""Evaluation arithmetic: regions mapped to ground-truth labels, per-label accuracy, confusion
matrices, border precision/recall, region purity. Pure functions on plain sequences, so they
are tested on hand-made examples and work for any labelled frames."""

from __future__ import annotations

from collections import Counter
from collections.abc import Hashable, Sequence

import numpy as np

from ..errors import InputError

__all__ = [
    "map_regions",
    "region_mapping",
    "accuracy_table",
    "confusion_matrix",
    "border_scores",
    "region_purity",
    "regions_by_pose",
    "thesis_protocol",
    "true_transitions",
    "novel_stretches",
    "novel_region_scores",
]


def map_regions(frame_region: Sequence[int], labels: Sequence[Hashable]) -> dict[int, Hashable]:
    """Each region's majority ground-truth label over the frames assigned to it (ties: first seen)."""
    if len(frame_region) != len(labels):
        raise InputError(
            f"frame_region and labels must have the same length; got {len(frame_region)} and {len(labels)}"
        )
    by: dict[int, Counter] = {}
    for r, lab in zip(frame_region, labels):
        by.setdefault(int(r), Counter())[lab] += 1
    return {r: c.most_common(1)[0][0] for r, c in sorted(by.items())}


def accuracy_table(predicted: Sequence[Hashable], truth: Sequence[Hashable]) -> dict:
    """Per-label ``{label: {"frames", "correct", "accuracy"}}`` plus ``overall`` and ``macro``."""
    if len(predicted) != len(truth):
        raise InputError(f"predicted and truth must have the same length; got {len(predicted)} and {len(truth)}")
    if not truth:
        raise InputError("cannot score an empty tour")
    per: dict = {}
    for p, t in zip(predicted, truth):
        e = per.setdefault(t, {"frames": 0, "correct": 0})
        e["frames"] += 1
        e["correct"] += int(p == t)
    for e in per.values():
        e["accuracy"] = e["correct"] / e["frames"]
    overall = sum(e["correct"] for e in per.values()) / len(truth)
    macro = float(np.mean([e["accuracy"] for e in per.values()]))
    return {"per_label": dict(sorted(per.items(), key=lambda kv: str(kv[0]))), "overall": overall, "macro": macro}


def confusion_matrix(
    predicted: Sequence[Hashable], truth: Sequence[Hashable], classes: Sequence[Hashable] | None = None
) -> tuple[np.ndarray, list]:
    """``(counts[true, predicted], classes)``; classes default to the sorted union."""
    if classes is None:
        classes = sorted(set(truth) | set(predicted), key=str)
    idx = {c: i for i, c in enumerate(classes)}
    m = np.zeros((len(classes), len(classes)), np.int64)
    for p, t in zip(predicted, truth):
        if t in idx and p in idx:
            m[idx[t], idx[p]] += 1
    return m, list(classes)


def true_transitions(labels: Sequence[Hashable]) -> list[int]:
    """Frames where the label differs from the previous frame's."""
    return [i for i in range(1, len(labels)) if labels[i] != labels[i - 1]]


def border_scores(detected: Sequence[int], true: Sequence[int], tolerance: int) -> dict:
    """Precision and recall of detected borders against true transitions within ``±tolerance``
    frames, matching each true transition to at most one detection (greedy by distance)."""
    det = sorted(int(d) for d in detected)
    tru = sorted(int(t) for t in true)
    pairs = sorted((abs(d - t), i, j) for i, d in enumerate(det) for j, t in enumerate(tru) if abs(d - t) <= tolerance)
    used_d, used_t = set(), set()
    for _, i, j in pairs:
        if i not in used_d and j not in used_t:
            used_d.add(i)
            used_t.add(j)
    tp = len(used_d)
    return {
        "tolerance_frames": tolerance,
        "detected": len(det),
        "true": len(tru),
        "matched": tp,
        "precision": tp / len(det) if det else float("nan"),
        "recall": tp / len(tru) if tru else float("nan"),
    }


def region_purity(frame_region: Sequence[int], labels: Sequence[Hashable]) -> dict:
    """Per region the fraction of its frames carrying its majority label, and the frame-weighted mean."""
    mapping = map_regions(frame_region, labels)
    per = {}
    for r in mapping:
        labs = [lab for fr, lab in zip(frame_region, labels) if fr == r]
        per[int(r)] = {"label": mapping[r], "frames": len(labs), "purity": Counter(labs)[mapping[r]] / len(labs)}
    total = sum(p["frames"] for p in per.values())
    return {"per_region": per, "mean": sum(p["purity"] * p["frames"] for p in per.values()) / total}


def regions_by_pose(train_xy, train_regions: Sequence[int], test_xy) -> np.ndarray:
    """The truth of the thesis's scoring (Costello (2011), Table 4-3, "autonomously predetermined
    areas"): each test frame's area is the discovered region of the training frame taken nearest to
    it (Euclidean distance of the ``(x, y)`` poses; ties: the earlier training frame)."""
    a = np.asarray(train_xy, np.float64).reshape(-1, 2)
    b = np.asarray(test_xy, np.float64).reshape(-1, 2)
    regions = np.asarray(train_regions)
    if regions.shape != (a.shape[0],):
        raise InputError(f"train_regions must have one region per training pose ({a.shape[0]}); got {regions.shape}")
    if a.shape[0] == 0:
        raise InputError("regions_by_pose needs at least one training pose")
    near = np.empty(b.shape[0], np.int64)
    for s in range(0, b.shape[0], 1024):  # blocks: memory stays small for long tours
        d = ((b[s : s + 1024, None, :] - a[None, :, :]) ** 2).sum(-1)
        near[s : s + 1024] = d.argmin(1)
    return regions[near]


def thesis_protocol(predicted: Sequence[int], train_xy, train_regions: Sequence[int], test_xy) -> dict:
    """Table 4-3 as the thesis scored it: the recognised region of each test frame against the
    discovered region of the nearest training pose (:func:`regions_by_pose`), per area and overall
    (:func:`accuracy_table`; areas are ints), plus ``chance`` — the accuracy of always answering the
    most frequent area."""
    truth = [int(v) for v in regions_by_pose(train_xy, train_regions, test_xy)]
    table = accuracy_table([int(p) for p in predicted], truth)
    table["chance"] = max(Counter(truth).values()) / len(truth) if truth else float("nan")
    return table


def novel_stretches(labels: Sequence[Hashable], novel, min_frames: int = 1) -> list[tuple[Hashable, int, int]]:
    """Runs of consecutive frames whose label is novel (``novel``: a set of labels, or a
    predicate), at least ``min_frames`` long: ``(label, start, stop)`` with ``stop`` exclusive."""
    is_novel = novel if callable(novel) else (lambda lab: lab in novel)
    out, start = [], None
    for i in range(len(labels) + 1):
        if i < len(labels) and is_novel(labels[i]) and (start is None or labels[i] == labels[start]):
            if start is None:
                start = i
            continue
        if start is not None and i - start >= min_frames:
            out.append((labels[start], start, i))
        start = i if i < len(labels) and is_novel(labels[i]) else None
    return out


def novel_region_scores(
    events, stretches: Sequence[tuple[Hashable, int, int]], novel_mask: Sequence[bool], n_frames: int
) -> dict:
    """Judge novel-region events (``NovelRegionEvent``: ``declared``, ``end``) against ground truth.

    An event *covers* the frames from its declaration to its end (the tour's end when open). A
    stretch is declared when events cover at least half of it; its latency is the frames from
    its start to the first covered frame (0 when an event declared earlier is still open). An
    event is false when most of the frames it covers are not novel (``novel_mask``)."""
    novel_mask = np.asarray(novel_mask, bool)
    if novel_mask.shape != (n_frames,):
        raise InputError(f"novel_mask must have one entry per frame ({n_frames}); got {novel_mask.shape}")
    covered = np.zeros(n_frames, bool)
    false = 0
    for e in events:
        if e.declared < 0:
            continue
        stop = n_frames if e.end is None else e.end
        covered[e.declared : stop] = True
        if stop > e.declared and novel_mask[e.declared : stop].mean() <= 0.5:
            false += 1
    per = []
    for label, s0, s1 in stretches:
        cov = covered[s0:s1]
        first = int(np.argmax(cov)) if cov.any() else None
        per.append(
            {
                "label": label,
                "start": s0,
                "stop": s1,
                "declared": bool(cov.mean() >= 0.5),
                "latency": first,
                "covered": float(cov.mean()),
            }
        )
    return {
        "stretches": per,
        "false_events": false,
        "declared": sum(p["declared"] for p in per),
        "n_stretches": len(per),
    }


def region_mapping(model, train_tour, by: str) -> dict:
    """Region → label by majority overlap on the first training tour."""
    if model.info_.region_names is not None:
        return dict(enumerate(model.info_.region_names))
    return map_regions(list(model.training_regions(len(train_tour))), train_tour.column(by))
