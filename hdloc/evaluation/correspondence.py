"""Any two traversals, the place-recognition way: a query frame is right when it is matched to a
reference frame it corresponds to — frame ``i`` to reference frames ``i ± tolerance`` (the
traversals were recorded so that frame ``i`` is the same place in both), or, with labels, a
reference frame of the same label. Figures: recall@1, recall@5 (a right frame among the five
best), the area under the precision-recall curve (queries ranked by confidence; every query has
a true match, as in VPR-Bench) and region accuracy (the region of the matched reference frame
against the region of the true one)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class Correspondence:
    """Which reference frames are right for each query frame.

    ``ref_labels``/``query_labels``: with labels, a match is right when the labels agree;
    without, query ``i`` corresponds to reference ``i`` (clipped to the reference's length)
    within ``tolerance`` frames."""

    n_reference: int
    tolerance: int = 3
    ref_labels: Sequence | None = None
    query_labels: Sequence | None = None

    def __post_init__(self) -> None:
        if (self.ref_labels is None) != (self.query_labels is None):
            raise InputError("Correspondence: give labels for both traversals or for neither")
        if not isinstance(self.tolerance, int) or self.tolerance < 0:
            raise InputError(f"Correspondence.tolerance must be an int >= 0; got {self.tolerance!r}")

    def right(self, i: int, j: int) -> bool:
        if self.ref_labels is not None:
            return self.query_labels[i] == self.ref_labels[j]
        return abs(min(i, self.n_reference - 1) - j) <= self.tolerance

    def constant_score(self, n_query: int) -> float:
        """The recall@1 of the best constant answer (the same reference frame for every query frame):
        a method scoring no better than this has learned nothing about where it is."""
        if n_query == 0 or self.n_reference == 0:
            return 0.0
        if self.ref_labels is not None:
            q = list(self.query_labels)
            return max(q.count(v) for v in set(self.ref_labels)) / n_query
        t = np.minimum(np.arange(n_query), self.n_reference - 1)
        lo = np.clip(t - self.tolerance, 0, self.n_reference - 1)
        hi = np.clip(t + self.tolerance, 0, self.n_reference - 1)
        cover = np.zeros(self.n_reference + 1, np.int64)  # frames k right for query i: lo_i..hi_i
        np.add.at(cover, lo, 1)
        np.add.at(cover, hi + 1, -1)
        return float(np.cumsum(cover)[:-1].max() / n_query)

    def caveats(self, n_query: int, best_recall: float | None = None) -> list[str]:
        """Why a score on these traversals may mean little, one sentence each (none when it means
        what it says): a reference shorter than the query, a tolerance that covers most of the
        reference, labels that do not overlap, a constant answer scoring as well as the best method."""
        out = []
        if self.ref_labels is None:
            if self.n_reference < n_query:
                out.append(
                    f"the reference has {self.n_reference} frames and the query {n_query}: query frames past the "
                    "reference's end all count its last frame as right"
                )
            if 2 * self.tolerance + 1 >= self.n_reference / 2:
                out.append(
                    f"--tolerance {self.tolerance} makes {min(2 * self.tolerance + 1, self.n_reference)} of the "
                    f"reference's {self.n_reference} frames right for each query frame"
                )
        else:
            ref = set(self.ref_labels)
            unknown = sum(v not in ref for v in self.query_labels)
            if unknown:
                out.append(f"{unknown} of {n_query} query labels occur nowhere in the reference: they cannot be right")
        chance = self.constant_score(n_query)
        if best_recall is not None and best_recall <= chance + 1e-9:
            out.append(f"one constant answer would score recall@1 {chance:.3f}, as well as the best method")
        return out

    def true_frame(self, i: int) -> int | None:
        """The reference frame query ``i`` corresponds to (the first of its label)."""
        if self.ref_labels is None:
            return min(i, self.n_reference - 1)
        hits = [j for j, lab in enumerate(self.ref_labels) if lab == self.query_labels[i]]
        return hits[0] if hits else None


def pr_auc(correct: np.ndarray, confidence: np.ndarray) -> float:
    """Area under precision against recall, queries taken in order of falling confidence (recall =
    right answers accepted / all queries); the average precision of VPR-Bench."""
    correct = np.asarray(correct, bool)
    if correct.size == 0:
        return float("nan")
    order = np.argsort(-np.asarray(confidence, np.float64), kind="stable")
    c = correct[order]
    tp = np.cumsum(c)
    precision = tp / np.arange(1, c.size + 1)
    # step integration: precision at each new right answer, times the recall it adds
    return float(np.sum(precision[c]) / c.size)


def correspondence_scores(
    top: Sequence[Sequence[int]],
    confidence: Sequence[float],
    truth: Correspondence,
    ref_regions: Sequence[int] | None = None,
    regions: Sequence[int] | None = None,
) -> dict:
    """Figures for one method: ``top[i]`` its best reference frames for query ``i`` (best first;
    empty for a method that names regions only), ``confidence[i]``; ``regions[i]`` the region it
    names (default: that of its best frame), ``ref_regions`` the region of every reference frame."""
    n = len(top) if regions is None else len(regions)
    out: dict = {"queries": n}
    if top and len(top[0]):
        r1 = np.array([truth.right(i, int(t[0])) for i, t in enumerate(top)])
        r5 = np.array([any(truth.right(i, int(j)) for j in t[:5]) for i, t in enumerate(top)])
        out.update(recall_at_1=float(r1.mean()), recall_at_5=float(r5.mean()), pr_auc=pr_auc(r1, confidence))
    else:
        out.update(recall_at_1=None, recall_at_5=None, pr_auc=None)
    if ref_regions is not None:
        named = list(regions) if regions is not None else [int(ref_regions[int(t[0])]) for t in top]
        want = [truth.true_frame(i) for i in range(n)]
        ok = [w is not None and named[i] == ref_regions[w] for i, w in enumerate(want)]
        out["region_accuracy"] = float(np.mean(ok))
    else:
        out["region_accuracy"] = None
    return out


def best_method(results: dict) -> str:
    """The method with the highest recall@1 (region accuracy for methods without frames)."""

    def key(name):
        r = results[name]
        return (r["recall_at_1"] if r["recall_at_1"] is not None else -1.0, r["region_accuracy"] or 0.0)

    return max(results, key=key)


def run_methods(reference: list, queries: list, truth: Correspondence, model=None, progress: bool = True) -> dict:
    """Every method on the same frames: hdloc places (with its filter and single frames), the
    thesis's region recogniser (``model``: regions only), and the baselines matching frames
    (global HSV histograms, ORB bag of words, SeqSLAM-style sequences). Returns name -> figures."""
    import time

    from .._core.progress import progress as _progress
    from ..comparison.baselines import GlobalHistogram, OrbBagOfWords, SeqSLAM
    from ..config import PlaceConfig
    from ..recognition.places import PlaceRecognizer

    ref_regions = None
    if model is not None:
        ref_regions = [int(r) for r in model.training_regions(len(reference))]
    results: dict = {}
    for name, cfg in (("hdloc places", PlaceConfig()), ("hdloc places, single frames", PlaceConfig(sequence="none"))):
        rec = PlaceRecognizer(cfg).fit(reference, ref_regions)
        t = time.perf_counter()
        ms = [rec.step(f) for f in _progress(queries, progress, name)]
        cost = (time.perf_counter() - t) / max(len(queries), 1) * 1000
        results[name] = correspondence_scores([m.top for m in ms], [m.frame_confidence for m in ms], truth, ref_regions)
        results[name]["ms_per_frame"] = cost
    if model is not None:
        stream = model.stream()
        t = time.perf_counter()
        regions = [stream.step(f).region for f in _progress(queries, progress, "the thesis's A_j")]
        cost = (time.perf_counter() - t) / max(len(queries), 1) * 1000
        results["the thesis's A_j"] = correspondence_scores([], [], truth, ref_regions, regions) | {
            "ms_per_frame": cost
        }
    for b in (GlobalHistogram("frame"), OrbBagOfWords(), SeqSLAM()):
        b.fit_features([b.describe(f) for f in reference], list(range(len(reference))))
        t = time.perf_counter()
        top, conf = [], []
        for f in _progress(queries, progress, b.name):
            sc = b.scores_features(b.describe(f))
            order = np.argsort(-sc)[:5]
            top.append(order)
            conf.append(float(sc[order[0]]))
        cost = (time.perf_counter() - t) / max(len(queries), 1) * 1000
        results[b.name] = correspondence_scores(top, conf, truth, ref_regions) | {"ms_per_frame": cost}
    return results
