"""Scoring a location model's answers against ground truth per label (hallway or stretch): the
table, the confusion matrix and ms/frame, for ``hdloc evaluate`` and the main job."""

from __future__ import annotations

import time
from collections import Counter

from .._core.threads import map_threads
from . import metrics as ev

__all__ = ["score_features", "recognize_readings", "scored_recognitions"]


def scored(truths, recs, results, mapping, by, ms) -> dict:
    truth = [t[by] for t in truths]
    pred = [mapping.get(r.region, "?") for r in recs]
    table = ev.accuracy_table(pred, truth)
    cm, classes = ev.confusion_matrix(pred, truth)
    return {
        "table": table,
        "confusion": cm.tolist(),
        "classes": classes,
        "ms_per_frame": ms,
        "predicted": pred,
        "truth": truth,
        "results": results,
    }


def score_features(model, feats, truths, mapping: dict, by: str, extract_ms: float, smoothing: int = 0) -> dict:
    """Score a model on pre-extracted test features (ms/frame includes the extraction). The frames
    are recognised over ``hdloc.set_threads`` threads; ms/frame is each frame's own time."""
    recs, ms = recognize_readings(model, [model.config.recognition], feats)
    return scored_recognitions(truths, recs[0], mapping, by, ms + extract_ms, smoothing)


def recognize_readings(model, readings, feats) -> tuple[list[list], float]:
    """Every frame of ``feats`` recognised under each of ``readings`` (``RecognitionConfig``s) at once
    (:meth:`~hdloc.LocationModel.recognize_readings`, over ``hdloc.set_threads`` threads): per reading
    the frames' answers, and the ms per frame of that one pass (each frame's own time)."""

    def timed(f):
        t = time.perf_counter()
        return model.recognize_readings(f, readings), time.perf_counter() - t

    answers = map_threads(timed, feats)
    ms = sum(s for _, s in answers) / max(len(feats), 1) * 1000
    return [[a[i] for a, _ in answers] for i in range(len(readings))], ms


def scored_recognitions(truths, recs, mapping: dict, by: str, ms: float, smoothing: int = 0) -> dict:
    """:func:`scored` of a model's answers ``recs``, first smoothed by a causal majority over
    ``smoothing`` frames when ``smoothing > 1``."""
    if smoothing > 1:
        from ..recognition.results import Recognition

        regions = _causal_majority([r.region for r in recs], smoothing)
        recs = [Recognition(g, r.distances, r.labels, r.patch_distances, r.n_present) for g, r in zip(regions, recs)]
    results = [(tr, r, float("nan")) for tr, r in zip(truths, recs)]
    return scored(truths, recs, results, mapping, by, ms)


def _causal_majority(seq, window: int) -> list[int]:
    out = []
    for i in range(len(seq)):
        w = seq[max(0, i - window + 1) : i + 1]
        c = Counter(w)
        top = max(c.values())
        out.append(seq[i] if c[seq[i]] == top else min(k for k, v in c.items() if v == top))
    return out
