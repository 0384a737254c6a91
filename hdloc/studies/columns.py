"""The main job's columns, built tour by tour: each tour is read once (frames decoded once, every
method's description of them made in the same pass), then the thesis's method, hdloc's place
recogniser and the baselines learn it, and the columns are scored after 1, 3 and 4 tours."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .._core.threads import map_threads
from ..config import LocationConfig, PlaceConfig, RecognitionConfig
from ..evaluation import metrics as ev
from ..evaluation.metrics import region_mapping
from ..evaluation.scoring import recognize_readings, scored_recognitions
from ..features.extract import FeatureExtractor
from ..recognition.model import LocationModel
from ..recognition.places import PlaceRecognizer

#: frames described at once, over threads
_BLOCK = 64

__all__ = ["TourPass", "TourReader", "ThesisColumns", "PlacesColumns", "baseline_columns", "baselines"]


def baselines() -> list:
    from ..comparison.baselines import GlobalHistogram, OrbBagOfWords, SeqSLAM

    return [GlobalHistogram("mean"), GlobalHistogram("frame"), OrbBagOfWords(), SeqSLAM()]


@dataclass
class TourPass:
    """One tour as every method sees it: the thesis's patch features, the place descriptors, each
    baseline's descriptors, the truth rows, and what each description cost a frame (ms)."""

    feats: list
    places: list
    base: list
    truth: list
    ms: dict = field(default_factory=dict)

    def column(self, name: str) -> list:
        return [t[name] for t in self.truth]


class TourReader:
    """Reads a tour once (:class:`TourPass`) with the thesis's features of ``config``, the place
    recogniser's descriptors and every baseline's."""

    def __init__(self, config: LocationConfig, base: list) -> None:
        self.extractor = FeatureExtractor(config.features)
        self.describer = PlaceRecognizer(PlaceConfig())  # its describe() needs no fitting
        self.base = base

    def __call__(self, tour, name: str) -> TourPass:
        """Every frame of ``tour`` described, a block at a time over ``hdloc.set_threads`` threads
        (decoding, OpenCV and the kernels release the GIL); ms a frame is each frame's own time."""
        from tqdm.auto import tqdm

        n = len(tour)
        rows: list = []
        with tqdm(total=n, desc=f"read {name}", unit="frame", leave=False) as bar:
            for a in range(0, n, _BLOCK):
                rows.extend(map_threads(lambda i: self._one(tour, i), range(a, min(n, a + _BLOCK))))
                bar.update(min(n, a + _BLOCK) - a)
        base = [[r[2][k] for r in rows] for k in range(len(self.base))]
        out = TourPass([r[0] for r in rows], [r[1] for r in rows], base, [r[3] for r in rows])
        ms = np.sum([r[4] for r in rows], axis=0) / max(n, 1) * 1000
        out.ms = {"features": ms[0], "places": ms[1]} | {b.name: ms[2 + k] for k, b in enumerate(self.base)}
        return out

    def _one(self, tour, i: int) -> tuple:
        frame, truth = tour[i]
        t = [time.perf_counter()]
        feats = self.extractor.extract(frame)
        t.append(time.perf_counter())
        place = self.describer.describe(frame)
        t.append(time.perf_counter())
        base = []
        for b in self.base:
            base.append(b.describe(frame))
            t.append(time.perf_counter())
        return feats, place, base, truth, np.diff(t)


class ThesisColumns:
    """The thesis's method after 1, 3 and 4 tours with its other readings of eq. 4.5, smoothed, and
    with oracle regions (the true hallways as regions, to separate discovery from recognition)."""

    def __init__(self, config: LocationConfig, seed: int, by: str, test: TourPass, timings: dict) -> None:
        self.config, self.seed, self.by, self.test, self.timings = config, seed, by, test, timings
        # A_j summed over the percepts present (the literal sum; the default gives an absent percept the
        # mean of the present ones), and the frequency-weighted likelihood score beyond the thesis
        self.variants = {
            "hdloc sum of A_j": RecognitionConfig(normalize_by_present=False),
            "hdloc likelihood score": RecognitionConfig(score="likelihood"),
        }
        self.columns: dict = {}

    def _recognize(self, model, readings) -> tuple[list[list], float]:
        """The test tour recognised under each of ``readings`` in one pass, and its ms per frame."""
        t = time.perf_counter()
        recs, ms = recognize_readings(model, readings, self.test.feats)
        self.timings["score_s"] = self.timings.get("score_s", 0.0) + time.perf_counter() - t
        return recs, ms + self.test.ms["features"]

    def _table(self, recs, mapping, ms: float, smoothing: int = 0) -> dict:
        return scored_recognitions(self.test.truth, recs, mapping, self.by, ms, smoothing)

    def first(self, tour0, first: TourPass) -> None:
        """Train on the first tour (the model, its region mapping, the oracle)."""
        t = time.perf_counter()
        self.model = LocationModel(self.config, seed=self.seed).fit_features(first.feats, progress=True)
        self.timings["train_s"] = time.perf_counter() - t
        self.mapping = region_mapping(self.model, tour0, self.by)
        t = time.perf_counter()
        labels0 = first.column(self.by)
        self.names = sorted(set(labels0))
        self.oracle = LocationModel(self.config, seed=self.seed).fit_features(
            first.feats, progress=True, regions=[self.names.index(x) for x in labels0]
        )
        self.timings["oracle_s"] = time.perf_counter() - t

    def add(self, tour: TourPass) -> None:
        """Learn a further tour: the model by its own assignment, the oracle by the true labels."""
        t = time.perf_counter()
        self.model.update_features(tour.feats)
        self.timings["update_s"] = self.timings.get("update_s", 0.0) + time.perf_counter() - t
        t = time.perf_counter()
        labels = [self.names.index(x) if x in self.names else 0 for x in tour.column(self.by)]
        self.oracle.update_features(tour.feats, labels=labels)
        self.timings["oracle_s"] += time.perf_counter() - t

    def score(self, n: int) -> None:
        """The model after ``n`` tours under its reading of eq. 4.5 and the others, one pass for all."""
        tours = f"{n} tour{'s' if n > 1 else ''}"
        names = ["hdloc", *self.variants]
        readings = [self.model.config.recognition, *self.variants.values()]
        recs, ms = self._recognize(self.model, readings)
        for name, r in zip(names, recs):
            self.columns[f"{name}, {tours}"] = self._table(r, self.mapping, ms)
        self._latest = recs[0], ms  # the fourth tour's are smoothed in finish

    def finish(self) -> dict:
        """Every column, after the fourth tour's: sorted, then smoothed and oracle."""
        cols = {k: self.columns[k] for k in sorted(self.columns, key=lambda c: (c.rsplit(", ", 1)[0] != "hdloc", c))}
        cols["hdloc smoothed over 9 frames, 4 tours"] = self._table(self._latest[0], self.mapping, self._latest[1], 9)
        oracle_map = dict(enumerate(self.names))
        likelihood = self.variants["hdloc likelihood score"]
        recs, ms = self._recognize(self.oracle, [self.oracle.config.recognition, likelihood])
        cols["hdloc, oracle regions, 4 tours"] = self._table(recs[0], oracle_map, ms)
        cols["hdloc likelihood score, oracle regions, 4 tours"] = self._table(recs[1], oracle_map, ms)
        return cols


class PlacesColumns:
    """hdloc's place recogniser (remembered frames, cell histograms, HMM filter) after 1, 3 and 4
    tours: labelled by the first tour's hallways (the further tours unlabelled: each frame takes the
    label it is recognised as), and by the model's discovered regions (no labels at all); the
    single-frame variant as an ablation. One memory serves both labellings: they remember the same
    frames, so a frame is matched (and a further tour decoded) once for both."""

    def __init__(self, by: str, test: TourPass, model, mapping: dict) -> None:
        self.by, self.test, self.model, self.mapping = by, test, model, mapping
        self.truth = test.column(by)
        self.cols: dict = {}
        self.region_cols: dict = {}

    def _scored(self, pred: list, ms: float) -> dict:
        cm, classes = ev.confusion_matrix(pred, self.truth)
        table = ev.accuracy_table(pred, self.truth)
        return {"table": table, "confusion": cm.tolist(), "classes": classes, "ms_per_frame": ms,
                "predicted": pred, "truth": self.truth}  # fmt: skip

    def _match(self, r: PlaceRecognizer):
        t = time.perf_counter()
        matches = r.match_features(self.test.places)
        return matches, (time.perf_counter() - t) / len(self.test.truth) * 1000 + self.test.ms["places"]

    def first(self, first: TourPass, shape) -> None:
        self.names = sorted(set(first.column(self.by)))
        hallways = [self.names.index(x) for x in first.column(self.by)]
        self.memory = PlaceRecognizer(PlaceConfig()).fit_features(first.places, shape, hallways)
        self.regions = np.asarray(self.model.frame_region_, np.int64)  # each remembered frame's region
        single = PlaceRecognizer(PlaceConfig(sequence="none")).fit_features(first.places, shape, hallways)
        self.score(1)
        matches, ms = self._match(single)
        self.cols["hdloc places, single frames, 1 tour"] = self._scored([self.names[m.label] for m in matches], ms)

    def add(self, tour: TourPass) -> None:
        path = self.memory.decode_features(tour.places)  # as update_features(places) would label them
        self.memory.update_features(tour.places, labels=self.memory.labels_[path])
        self.regions = np.concatenate([self.regions, self.regions[path]])

    def score(self, n: int) -> None:
        tours = f"{n} tour{'s' if n > 1 else ''}"
        matches, ms = self._match(self.memory)
        self.cols[f"hdloc places, {tours}"] = self._scored([self.names[m.label] for m in matches], ms)
        by_region = [self.mapping.get(int(self.regions[m.frame]), "?") for m in matches]
        self.region_cols[f"hdloc places, discovered regions, {tours}"] = self._scored(by_region, ms)

    def finish(self) -> dict:
        return self.cols | self.region_cols


def baseline_columns(base: list, train: list[TourPass], test: TourPass, by: str, timings: dict) -> dict:
    """The baselines on the same split (their training frames carry true labels: more supervision than hdloc)."""
    columns: dict = {}
    train_labels = [x for p in train for x in p.column(by)]
    truth = test.column(by)
    for k, b in enumerate(base):
        t = time.perf_counter()
        b.fit_features([d for p in train for d in p.base[k]], train_labels)
        fit_s = time.perf_counter() - t
        t = time.perf_counter()
        pred = [b.predict_features(d) for d in test.base[k]]
        ms = (time.perf_counter() - t) / len(truth) * 1000 + test.ms[b.name]  # describing is part of the cost
        cm, classes = ev.confusion_matrix(pred, truth)
        columns[b.name] = {
            "table": ev.accuracy_table(pred, truth),
            "ms_per_frame": ms,
            "fit_s": fit_s,
            "confusion": cm.tolist(),
            "classes": classes,
            "predicted": pred,
            "truth": truth,
        }
    timings["baselines_s"] = timings.get("baselines_s", 0.0) + sum(c["fit_s"] for c in columns.values())
    return columns
