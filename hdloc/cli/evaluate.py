"""``hdloc evaluate``: per-hallway accuracy of a model on tours with ground truth."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from ..errors import InputError
from ..evaluation import metrics as ev
from ..evaluation.scoring import scored
from ..recognition.model import load_model
from ..studies.tours import read_labels_csv, training_tour
from ._common import METRICS_VERSION, OutputDir, check_size, open_tour, print_table, region_mapping, write_json
from .recognize import recognize_tour


def score(model, tour, mapping: dict, by: str) -> dict:
    results, ms = recognize_tour(model, tour)
    return scored([t for t, _, _ in results], [r for _, r, _ in results], results, mapping, by, ms)


def cmd_evaluate(
    model_path: str, tours: Sequence[str], train_tour: str | None, report: str | None, force: bool, by: str
) -> dict:
    if report:
        OutputDir(report, force).check()  # refused before any work, not after it
    model = load_model(model_path)
    trained = training_tour(model, train_tour, "to map its regions to hallways")
    mapping = region_mapping(model, open_tour(trained, need_truth=True), by)
    out = {}
    for t in tours:
        tour = check_size(open_tour(t, need_truth=True), t, model)
        s = score(model, tour, mapping, by)
        out[str(t)] = {k: v for k, v in s.items() if k not in ("predicted", "truth", "results")}
        print_table(f"{t}: the thesis's A_j", s["table"], by)
        recs = [r for _, r, _ in s["results"]]
        if recs and recs[0].place is not None:  # the model remembers its training frames (hdloc train)
            table = ev.accuracy_table([mapping.get(r.place.label, "?") for r in recs], s["truth"])
            out[str(t)]["places"] = {"table": table}
            print_table(f"{t}: hdloc places (remembered frames, the same regions)", table, by)
    if report:
        rep = OutputDir(report, force)
        try:
            write_json(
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


def _labels_csv(tour) -> list | None:
    """``labels.csv`` beside a folder's frames (:func:`~hdloc.studies.tours.read_labels_csv`), or ``None``."""
    p = Path(tour.path) / "labels.csv" if Path(tour.path).is_dir() else None
    if p is None or not p.exists():
        return None
    names = [f.name for f in tour._files] if tour._files is not None else []
    return read_labels_csv(p, names, len(tour), tour.path)


def cmd_correspondence(
    model_path: str | None,
    queries: Sequence[str],
    reference: str,
    tolerance: int | None,
    report: str | None,
    force: bool,
) -> dict:
    """``hdloc evaluate --reference REF QUERY...``: every method matches each query traversal's
    frames to the reference's (:mod:`hdloc.evaluation.correspondence`); ``tolerance`` None is the
    default 3 (and, with labels, no warning that it goes unused)."""
    rep = OutputDir(report, force) if report else None
    if rep is not None:
        rep.check()
    model = load_model(model_path) if model_path else None
    ref = open_tour(reference)
    if model is not None:
        check_size(ref, reference, model)
    ref_frames, ref_labels = list(ref.frames()), _labels_csv(ref)
    out = {str(q): _correspondence(model, q, reference, ref_frames, ref_labels, tolerance) for q in queries}
    if rep is not None:
        root = rep.prepare()
        try:
            meta = {"format": "hdloc-correspondence", "format_version": METRICS_VERSION, "model": model_path}
            meta |= {"reference": str(reference), "tolerance": 3 if tolerance is None else tolerance}
            meta |= {"labels": ref_labels is not None, "queries": out, "best": out[str(queries[0])]["best"]}
            write_json(root / "metrics.json", meta)
        finally:
            rep.close()
    return out


def _correspondence(model, q, reference, ref_frames, ref_labels, tolerance: int | None) -> dict:
    """One query traversal against the reference: every method's figures, the best, and the caveats
    (printed, and kept for ``metrics.json``)."""
    from ..evaluation.correspondence import Correspondence, best_method, run_methods

    tour = open_tour(q)
    if model is not None:
        check_size(tour, q, model)
    q_labels = _labels_csv(tour)
    if (ref_labels is None) != (q_labels is None):
        raise InputError(f"labels.csv is beside only one of {reference} and {q}: give it for both or neither")
    truth = Correspondence(len(ref_frames), 3 if tolerance is None else tolerance, ref_labels, q_labels)
    res = run_methods(ref_frames, list(tour.frames()), truth, model)
    best = best_method(res)
    caveats = truth.caveats(len(tour), res[best]["recall_at_1"])
    if ref_labels is not None and tolerance is not None:
        caveats.insert(0, "--tolerance is not used: labels.csv says which frames are right")
    _print_correspondence(q, reference, res, best, truth.tolerance if ref_labels is None else None)
    for c in caveats:
        print(f"warning: {c}", file=sys.stderr)
    return {"methods": res, "best": best, "warnings": caveats}


def _print_correspondence(q, reference, res: dict, best: str, tolerance) -> None:
    how = f"±{tolerance} frames" if tolerance is not None else "by labels.csv"
    print(f"\n{q} against {reference} ({how})")
    print(f"{'method':<34} {'recall@1':>9} {'recall@5':>9} {'PR AUC':>7} {'region acc':>11} {'ms/frame':>9}")

    def f(x):
        return f"{x:.3f}" if x is not None else "-"

    for name, r in res.items():
        mark = "  <- best" if name == best else ""
        print(
            f"{name:<34} {f(r['recall_at_1']):>9} {f(r['recall_at_5']):>9} {f(r['pr_auc']):>7} "
            f"{f(r['region_accuracy']):>11} {r['ms_per_frame']:>9.2f}{mark}"
        )


def run(a) -> None:
    """``hdloc evaluate`` with parsed arguments: against ground truth, or against a reference traversal."""
    if a.reference is not None:
        cmd_correspondence(a.model, a.tours, a.reference, a.tolerance, a.report, a.force)
    else:
        cmd_evaluate(a.model, a.tours, a.train_tour, a.report, a.force, a.by)
