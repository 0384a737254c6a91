"""``hdloc evaluate``: per-hallway accuracy of a model on tours with ground truth."""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence

from .._core.errors import HdlocError
from ..evaluation import metrics as ev
from ..recognition.model import load_model
from ._common import METRICS_VERSION, OutputDir, _check_size, _print_table, _write_json, open_tour, region_mapping
from .recognize import recognize_tour


def score(model, tour, mapping: dict, by: str) -> dict:
    results, ms = recognize_tour(model, tour)
    return _scored([t for t, _, _ in results], [r for _, r, _ in results], results, mapping, by, ms)


def _scored(truths, recs, results, mapping, by, ms) -> dict:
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
    """Score a model on pre-extracted test features (ms/frame includes the extraction)."""
    t = time.perf_counter()
    recs = [model.recognize_features(f) for f in feats]
    ms = (time.perf_counter() - t) / max(len(feats), 1) * 1000 + extract_ms
    if smoothing > 1:
        from ..recognition.model import Recognition

        regions = _causal_majority([r.region for r in recs], smoothing)
        recs = [Recognition(g, r.distances, r.labels, r.patch_distances, r.n_present) for g, r in zip(regions, recs)]
    results = [(tr, r, float("nan")) for tr, r in zip(truths, recs)]
    return _scored(truths, recs, results, mapping, by, ms)


def _causal_majority(seq, window: int) -> list[int]:
    out = []
    for i in range(len(seq)):
        w = seq[max(0, i - window + 1) : i + 1]
        c = Counter(w)
        top = max(c.values())
        out.append(seq[i] if c[seq[i]] == top else min(k for k, v in c.items() if v == top))
    return out


def cmd_evaluate(
    model_path: str, tours: Sequence[str], train_tour: str | None, report: str | None, force: bool, by: str
) -> dict:
    if report:
        OutputDir(report, force).check()  # refused before any work, not after it
    model = load_model(model_path)
    trained = train_tour or (model.info_.get("trained_on") or [None])[0]
    if trained is None:
        raise HdlocError(
            "the model does not say which tour it was trained on; pass --train-tour to map its regions to hallways"
        )
    mapping = region_mapping(model, open_tour(trained, need_truth=True), by)
    out = {}
    for t in tours:
        tour = _check_size(open_tour(t, need_truth=True), t, model)
        s = score(model, tour, mapping, by)
        out[str(t)] = {k: v for k, v in s.items() if k not in ("predicted", "truth", "results")}
        _print_table(f"{t}", s["table"], by)
    if report:
        rep = OutputDir(report, force)
        try:
            _write_json(
                rep.prepare() / "metrics.json",
                {
                    "format": "hdloc-metrics",
                    "format_version": METRICS_VERSION,
                    "model": model_path,
                    "by": by,
                    "mapping": {str(k): v for k, v in mapping.items()},
                    "tours": out,
                },
            )
        finally:
            rep.close()
    return out
