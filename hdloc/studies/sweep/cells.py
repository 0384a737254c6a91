"""The grid of a sweep and one cell of it: :class:`SweepConfig`, :class:`Cell`, the tours a cell needs
(cached by the hash of their ``TourSpec``) and :func:`run_cell`, which trains every method on the
training tour and scores it on the test tour. Tours are rendered through ``sim_worlds``, imported
lazily."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from ...errors import InputError
from ..tours import sim_worlds as _sim
from .conditions import condition_changes, with_condition

__all__ = [
    "METHODS",
    "DEFAULT_METHODS",
    "Cell",
    "SweepConfig",
    "cell_file",
    "cached_tour",
    "parse_days",
    "parse_worlds",
    "run_cell",
    "tour_path",
    "tour_specs",
]

#: method name -> what it is (the columns of ``results.csv`` are ``<name>_accuracy`` and so on)
METHODS = {
    "places": "hdloc places: remembered frames, cell histograms, HMM filter; labelled by the training tour",
    "thesis": "the thesis's method: percepts, discovered regions, A_j; regions named by the training tour",
    "seqslam": "SeqSLAM-style sequences of contrast-normalised thumbnails (labelled training frames)",
    "orb": "ORB bag of words, tf-idf (labelled training frames)",
    "histogram": "global HSV histogram, nearest frame (labelled training frames)",
}
DEFAULT_METHODS = ("places", "thesis", "seqslam")


@dataclass(frozen=True)
class Cell:
    """One experiment of the grid: train on ``train_day``'s tour of ``world``, test on ``test_day``'s
    under ``condition``. ``seed`` picks the two tours' wobble and the model's random seed."""

    world: str
    train_day: str
    test_day: str
    seed: int
    condition: str = "plain"  # what changes in the test tour (:data:`~hdloc.studies.sweep.conditions.CONDITIONS`)

    @property
    def name(self) -> str:
        base = f"{self.world}__{self.train_day}__{self.test_day}__s{self.seed}"
        return base if self.condition == "plain" else f"{base}__{self.condition}"


@dataclass(frozen=True)
class SweepConfig:
    """A sweep: every world × training day × test day × seed (``seeds`` of them: 0 .. seeds-1).

    ``frames`` per tour (``None``: the whole route), at ``width`` × ``height``, through the
    ``camera`` model; ``methods`` from :data:`METHODS`, scored against the ``by`` label. ``out``
    holds the results (and the tour cache, unless ``tours`` names another directory). ``address``
    joins a Ray cluster (``None``: start Ray on this machine with ``cpus`` CPUs, default all);
    each cell declares ``cell_cpus`` CPUs and ``cell_memory_gb`` of memory (``None``: estimated
    from the frame size and count). ``force`` clears what an earlier sweep wrote in ``out``.
    """

    worlds: tuple[str, ...] = ("thesis_floor3",)
    train_days: tuple[str, ...] = ("sunny",)
    test_days: tuple[str, ...] = ("cloudy",)
    seeds: int = 1
    frames: int | None = 200
    width: int = 360
    height: int = 240
    methods: tuple[str, ...] = DEFAULT_METHODS
    by: str = "hallway"
    camera: str = "robot"
    out: str = "runs/sweep"
    tours: str | None = None
    address: str | None = None
    cpus: int | None = None
    cell_cpus: int = 1
    cell_memory_gb: float | None = None
    force: bool = False
    conditions: tuple[str, ...] = ("plain",)

    def __post_init__(self) -> None:
        for name in ("worlds", "train_days", "test_days", "methods", "conditions"):
            v = getattr(self, name)
            if isinstance(v, str) or not v:
                raise InputError(f"SweepConfig.{name} must be a non-empty tuple of names; got {v!r}")
            object.__setattr__(self, name, tuple(v))
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown:
            raise InputError(f"unknown method {unknown[0]!r}; choose from {', '.join(METHODS)}")
        if not isinstance(self.seeds, int) or self.seeds < 1:
            raise InputError(f"SweepConfig.seeds must be an int >= 1 (how many); got {self.seeds!r}")
        for name in ("cpus", "cell_cpus"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, int) or v < 1):
                raise InputError(f"SweepConfig.{name} must be an int >= 1; got {v!r}")
        if self.cell_memory_gb is not None and not self.cell_memory_gb > 0:
            raise InputError(f"SweepConfig.cell_memory_gb must be > 0; got {self.cell_memory_gb!r}")
        if self.by not in ("hallway", "stretch"):
            raise InputError(f"SweepConfig.by must be 'hallway' or 'stretch'; got {self.by!r}")
        for c in self.conditions:
            condition_changes(c)

    def cells(self) -> list[Cell]:
        return [
            Cell(w, a, b, s, c)
            for w in self.worlds
            for a in self.train_days
            for b in self.test_days
            for s in range(self.seeds)
            for c in self.conditions
        ]

    @property
    def settings(self) -> dict:
        """What a cell's result depends on besides the cell itself (a changed setting is another cell)."""
        keys = ("frames", "width", "height", "methods", "by", "camera")
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(self).items() if k in keys}

    @property
    def settings_key(self) -> str:
        return _digest(self.settings)[:10]

    @property
    def tours_dir(self) -> Path:
        return Path(self.tours) if self.tours else Path(self.out) / "tours"

    def memory_bytes(self) -> int:
        """Memory a cell declares to Ray (``cell_memory_gb``, or an estimate): a Ray worker's own
        ~0.4 GB and twice the growth of the peaks measured in a plain process (0.39 GB at 360x240,
        0.56 GB at 720x480, 200 frames a tour, every method: ~3.4 bytes more per pixel of a tour)."""
        if self.cell_memory_gb is not None:
            return int(self.cell_memory_gb * 2**30)
        frames = self.frames or 700
        return int(2**30 + 8 * self.width * self.height * frames)

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(self).items()}


def parse_worlds(text: str) -> tuple[str, ...]:
    """``"thesis_floor3,procedural-1..20"`` → the world names (``A..B`` ranges are inclusive)."""
    names: list[str] = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        m = re.fullmatch(r"(.*?)(\d+)\.\.(\d+)(.*)", part)
        if m:
            a, b = int(m.group(2)), int(m.group(3))
            if b < a:
                raise InputError(f"--worlds: the range {part!r} is empty (write the smaller number first)")
            names += [f"{m.group(1)}{k}{m.group(4)}" for k in range(a, b + 1)]
        else:
            names.append(part)
    if not names:
        raise InputError("--worlds names no world")
    return tuple(dict.fromkeys(names))


def parse_days(text: str) -> tuple[str, ...]:
    """``"sunny,cloudy"`` or ``"all"`` (the days with daylight; ``night`` by name) → day names."""
    days = _sim().list_days()
    if text.strip() == "all":
        names = _sim().list_days(daylight=True)
    else:
        names = [d.strip() for d in text.split(",") if d.strip()]
    for d in names:
        if d not in days:
            raise InputError(f"unknown day {d!r}; choose from {', '.join(days)} or 'all'")
    if not names:
        raise InputError("no day named")
    return tuple(dict.fromkeys(names))


# ---------------------------------------------------------------------------------------- tours


def tour_specs(config: SweepConfig, cell: Cell):
    """The cell's training and test ``TourSpec``: the same (world, day, seed) gives the same tour in
    every cell that needs it, and a cell's two tours never share their wobble."""
    sim = _sim()

    def spec(day, seed):
        return sim.TourSpec(
            world=cell.world,
            day=day,
            seed=seed,
            width=config.width,
            height=config.height,
            frames=config.frames,
            masks=False,
            camera=config.camera,
        )

    return spec(cell.train_day, 2 * cell.seed + 1), with_condition(
        spec(cell.test_day, 2 * cell.seed + 2), cell.condition
    )


def tour_path(spec, tours_dir: str | os.PathLike) -> Path:
    """Where the tour cache keeps ``spec``'s tour: the hash of the spec."""
    return Path(tours_dir) / _digest(spec.to_json())[:16]


def timed_tour(spec, tours_dir) -> tuple[Path, float]:
    """The cached tour and how long it took to render now (0 when it was in the cache)."""
    t = time.perf_counter()
    cached = tour_path(spec, tours_dir).is_dir()
    path = cached_tour(spec, tours_dir)
    return path, 0.0 if cached else time.perf_counter() - t


def cached_tour(spec, tours_dir: str | os.PathLike) -> Path:
    """``spec``'s tour from the cache, rendered first if it is not there. It is written under a
    ``.partial`` name (resumed if an earlier render was interrupted) and renamed when complete, so the
    cache never holds half a tour."""
    final = tour_path(spec, tours_dir)
    if final.is_dir():
        return final
    final.parent.mkdir(parents=True, exist_ok=True)
    partial = final.with_name(final.name + ".partial")
    _sim().write_tour(spec, partial, resume=partial.is_dir(), progress=False)
    try:
        partial.rename(final)
    except OSError:
        if not final.is_dir():
            raise
        shutil.rmtree(partial)  # another sweep finished the same tour first: ours was a copy
    return final


# ---------------------------------------------------------------------------------------- cells


def run_cell(config: SweepConfig, cell: Cell, render_s: float = 0.0) -> dict:
    """One cell, in this process: its tours (from the cache, or rendered), every method trained on
    the training tour and scored on the test tour. Returns the cell's row (see ``results.csv``);
    its ``render_s`` is the time its tours took to render here, plus ``render_s`` (the time they
    took elsewhere: in a sweep, the tour tasks)."""
    from ..tours import open_tour

    t0 = time.perf_counter()
    paths = []
    for spec in tour_specs(config, cell):
        path, seconds = timed_tour(spec, config.tours_dir)
        paths.append(path)
        render_s += seconds
    train, test = open_tour(paths[0], need_truth=True), open_tour(paths[1], need_truth=True)
    truth = test.column(config.by)
    row: dict = {**dataclasses.asdict(cell), "status": "ok", "error": ""}
    row |= {"train_frames": len(train), "test_frames": len(test), "labels": len(set(train.column(config.by)))}
    for m in config.methods:
        t = time.perf_counter()
        pred, fit_s, ms = _METHOD_RUNNERS[m](train, test, config, cell)
        table = _accuracy(pred, truth)
        row |= {
            f"{m}_accuracy": table["overall"],
            f"{m}_macro": table["macro"],
            f"{m}_worst": min(v["accuracy"] for v in table["per_label"].values()),  # the worst label (hallway)
            f"{m}_ms_per_frame": ms,
            f"{m}_fit_s": fit_s,
            f"{m}_s": time.perf_counter() - t,
        }
    row |= {"render_s": render_s, "cell_s": time.perf_counter() - t0}
    return row


def _accuracy(pred, truth) -> dict:
    from ...evaluation.metrics import accuracy_table

    return accuracy_table(pred, truth)


def _places(train, test, config, cell):
    from ...config import PlaceConfig
    from ...recognition.places import PlaceRecognizer

    names = sorted(set(train.column(config.by)))
    t = time.perf_counter()
    r = PlaceRecognizer(PlaceConfig()).fit(train.frames(), [names.index(x) for x in train.column(config.by)])
    fit_s = time.perf_counter() - t
    t = time.perf_counter()
    pred = [names[m.label] for m in r.match(test.frames())]
    return pred, fit_s, (time.perf_counter() - t) / len(test) * 1000


def _thesis(train, test, config, cell):
    from ...config import LocationConfig
    from ...evaluation.metrics import region_mapping
    from ...recognition.model import train_location_model

    cfg = LocationConfig.for_tour(len(train), config.width, config.height)
    t = time.perf_counter()
    model = train_location_model(train.frames(), cfg, seed=cell.seed)
    mapping = region_mapping(model, train, config.by)
    fit_s = time.perf_counter() - t
    t = time.perf_counter()
    pred = [mapping.get(model.recognize(f).region, "?") for f in test.frames()]
    return pred, fit_s, (time.perf_counter() - t) / len(test) * 1000


def _baseline(make):
    def runner(train, test, config, cell):
        b = make()
        t = time.perf_counter()
        b.fit_features([b.describe(f) for f in train.frames()], train.column(config.by))
        fit_s = time.perf_counter() - t
        t = time.perf_counter()
        pred = [b.predict_features(b.describe(f)) for f in test.frames()]
        return pred, fit_s, (time.perf_counter() - t) / len(test) * 1000

    return runner


def _seqslam():
    from ...comparison.baselines import SeqSLAM

    return SeqSLAM()


def _orb():
    from ...comparison.baselines import OrbBagOfWords

    return OrbBagOfWords()


def _histogram():
    from ...comparison.baselines import GlobalHistogram

    return GlobalHistogram("frame")


_METHOD_RUNNERS = {
    "places": _places,
    "thesis": _thesis,
    "seqslam": _baseline(_seqslam),
    "orb": _baseline(_orb),
    "histogram": _baseline(_histogram),
}


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()


def cell_file(config: SweepConfig, cell: Cell) -> Path:
    """Where the finished row of ``cell`` is kept (one JSON file per cell and settings)."""
    return Path(config.out) / "cells" / f"{cell.name}__{config.settings_key}.json"
