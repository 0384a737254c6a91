"""Many experiments at once: every (world, training day, test day, seed) cell of a grid as a Ray task.

A cell renders its two tours (or finds them in the tour cache, keyed by the hash of their
``TourSpec``), trains each method on the training tour, scores it on the test tour and returns one
row of metrics. :func:`run_sweep` runs the cells on a local Ray instance (or joins a cluster with
``address``), writes each finished row at once (a temporary file, then renamed), so a sweep that is
interrupted and started again runs only the cells it had not finished, and writes ``results.csv``,
``summary.json`` and a report with pictures. Ray is an optional extra: ``pip install -e ".[scale]"``.

Tours are rendered through ``sim_worlds``, imported lazily (hdloc never imports it at module level).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import shutil
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from ._core.errors import HdlocError, MissingDependencyError
from ._core.outputs import MANIFEST, OutputDir, write_json
from ._core.tours import sim_worlds as _sim

__all__ = ["METHODS", "Cell", "SweepConfig", "run_cell", "run_sweep", "tour_path", "parse_worlds"]

#: method name -> what it is (the columns of ``results.csv`` are ``<name>_accuracy`` and so on)
METHODS = {
    "places": "hdloc places: remembered frames, cell histograms, HMM filter; labelled by the training tour",
    "thesis": "the thesis's method: percepts, discovered regions, A_j; regions named by the training tour",
    "seqslam": "SeqSLAM-style sequences of contrast-normalised thumbnails (labelled training frames)",
    "orb": "ORB bag of words, tf-idf (labelled training frames)",
    "histogram": "global HSV histogram, nearest frame (labelled training frames)",
}
DEFAULT_METHODS = ("places", "thesis", "seqslam")
SWEEP_FORMAT = "hdloc-sweep"
SWEEP_VERSION = 1
#: what a sweep writes in its directory (its --force clears these, and nothing else)
OWN_FILES = ("sweep.json", "results.csv", "summary.json", "report.md", "attempts.log", "cells/", "figures/", "tours/")


@dataclass(frozen=True)
class Cell:
    """One experiment of the grid: train on ``train_day``'s tour of ``world``, test on ``test_day``'s.
    ``seed`` picks the two tours' wobble and the model's random seed."""

    world: str
    train_day: str
    test_day: str
    seed: int

    @property
    def name(self) -> str:
        return f"{self.world}__{self.train_day}__{self.test_day}__s{self.seed}"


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

    def __post_init__(self) -> None:
        for name in ("worlds", "train_days", "test_days", "methods"):
            v = getattr(self, name)
            if isinstance(v, str) or not v:
                raise HdlocError(f"SweepConfig.{name} must be a non-empty tuple of names; got {v!r}")
            object.__setattr__(self, name, tuple(v))
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown:
            raise HdlocError(f"unknown method {unknown[0]!r}; choose from {', '.join(METHODS)}")
        if not isinstance(self.seeds, int) or self.seeds < 1:
            raise HdlocError(f"SweepConfig.seeds must be an int >= 1 (how many); got {self.seeds!r}")
        for name in ("cpus", "cell_cpus"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, int) or v < 1):
                raise HdlocError(f"SweepConfig.{name} must be an int >= 1; got {v!r}")
        if self.cell_memory_gb is not None and not self.cell_memory_gb > 0:
            raise HdlocError(f"SweepConfig.cell_memory_gb must be > 0; got {self.cell_memory_gb!r}")
        if self.by not in ("hallway", "stretch"):
            raise HdlocError(f"SweepConfig.by must be 'hallway' or 'stretch'; got {self.by!r}")

    def cells(self) -> list[Cell]:
        return [
            Cell(w, a, b, s)
            for w in self.worlds
            for a in self.train_days
            for b in self.test_days
            for s in range(self.seeds)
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
                raise HdlocError(f"--worlds: the range {part!r} is empty (write the smaller number first)")
            names += [f"{m.group(1)}{k}{m.group(4)}" for k in range(a, b + 1)]
        else:
            names.append(part)
    if not names:
        raise HdlocError("--worlds names no world")
    return tuple(dict.fromkeys(names))


def parse_days(text: str) -> tuple[str, ...]:
    """``"sunny,cloudy"`` or ``"all"`` → day names."""
    days = _sim().list_days()
    names = days if text.strip() == "all" else [d.strip() for d in text.split(",") if d.strip()]
    for d in names:
        if d not in days:
            raise HdlocError(f"unknown day {d!r}; choose from {', '.join(days)} or 'all'")
    if not names:
        raise HdlocError("no day named")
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

    return spec(cell.train_day, 2 * cell.seed + 1), spec(cell.test_day, 2 * cell.seed + 2)


def tour_path(spec, tours_dir: str | os.PathLike) -> Path:
    """Where the tour cache keeps ``spec``'s tour: the hash of the spec."""
    return Path(tours_dir) / _digest(spec.to_json())[:16]


def _timed_tour(spec, tours_dir) -> tuple[Path, float]:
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
    from ._core.tours import open_tour

    t0 = time.perf_counter()
    paths = []
    for spec in tour_specs(config, cell):
        path, seconds = _timed_tour(spec, config.tours_dir)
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
            f"{m}_ms_per_frame": ms,
            f"{m}_fit_s": fit_s,
            f"{m}_s": time.perf_counter() - t,
        }
    row |= {"render_s": render_s, "cell_s": time.perf_counter() - t0}
    return row


def _accuracy(pred, truth) -> dict:
    from .evaluation.metrics import accuracy_table

    return accuracy_table(pred, truth)


def _places(train, test, config, cell):
    from .config import PlaceConfig
    from .recognition.places import PlaceRecognizer

    names = sorted(set(train.column(config.by)))
    t = time.perf_counter()
    r = PlaceRecognizer(PlaceConfig()).fit(train.frames(), [names.index(x) for x in train.column(config.by)])
    fit_s = time.perf_counter() - t
    t = time.perf_counter()
    pred = [names[m.label] for m in r.match(test.frames())]
    return pred, fit_s, (time.perf_counter() - t) / len(test) * 1000


def _thesis(train, test, config, cell):
    from .config import LocationConfig
    from .evaluation.metrics import region_mapping
    from .recognition.training import train_location_model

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
        b.fit_described([b.describe(f) for f in train.frames()], train.column(config.by))
        fit_s = time.perf_counter() - t
        t = time.perf_counter()
        pred = [b.predict_described(b.describe(f)) for f in test.frames()]
        return pred, fit_s, (time.perf_counter() - t) / len(test) * 1000

    return runner


def _seqslam():
    from .comparison.baselines import SeqSLAM

    return SeqSLAM()


def _orb():
    from .comparison.baselines import OrbBagOfWords

    return OrbBagOfWords()


def _histogram():
    from .comparison.baselines import GlobalHistogram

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


# ---------------------------------------------------------------------------------------- the sweep


def run_sweep(config: SweepConfig, progress: bool = True) -> list[dict]:
    """Run every cell of ``config`` not finished by an earlier run into the same ``out``, on Ray;
    write each row as it arrives, then ``results.csv``, ``summary.json`` and ``report.md``. Returns
    one dict per cell, in the order of :meth:`SweepConfig.cells`; a cell that failed twice has
    ``status`` ``"failed"`` and its ``error``."""
    ray = _import_ray()
    cells = config.cells()
    _check_tours(config, cells)
    resume = _check_out(config)  # nothing is written before Ray is up: a bad address leaves no trace
    rows = {c: _finished(config, c) if resume else None for c in cells}
    todo = [c for c in cells if rows[c] is None]
    started = _start_ray(ray, config) if todo else False
    t0 = time.perf_counter()
    try:
        out = _prepare(config, resume)
        try:
            if todo:
                _run_cells(ray, config, todo, rows, progress)
        finally:
            wall = time.perf_counter() - t0
            done = [rows[c] for c in cells if rows[c] is not None]
            from .evaluation.sweep_report import write_results

            write_results(out, config, done, len(cells), {"wall_s": wall, "cells_run": len(todo)})
            _record(out)
    finally:
        if started:
            ray.shutdown()
    return [rows[c] for c in cells]


def _import_ray():
    try:
        import ray
    except ImportError:
        raise MissingDependencyError("ray", "hdloc sweep", extra="scale") from None
    return ray


def _check_tours(config: SweepConfig, cells: list[Cell]) -> None:
    """Every cell's tours can be made (names, days, sizes, frames), before any work."""
    seen: set = set()
    for c in cells:
        for spec in tour_specs(config, c):  # TourSpec checks the world, the day, the size and the camera
            if spec.world in seen:
                continue
            seen.add(spec.world)
            n = spec.route_frames()
            if config.frames is not None and config.frames > n:
                raise HdlocError(
                    f"--frames {config.frames}: the route of {spec.world} has only {n} frames; ask for at most {n}"
                )


def _check_out(config: SweepConfig) -> bool:
    """Whether ``out`` holds a sweep to resume (True) or will be a new one (False); anything else
    there is refused now (``force`` clears only what hdloc wrote). Writes nothing."""
    out = Path(config.out)
    marker = out / "sweep.json"
    if marker.is_file() and not config.force:
        try:
            data = json.loads(marker.read_text())
        except ValueError:
            data = None
        if not isinstance(data, dict) or data.get("format") != SWEEP_FORMAT:
            raise HdlocError(f"{marker} is not an hdloc sweep file; choose another --out")
        if data.get("format_version") != SWEEP_VERSION:
            raise HdlocError(f"{out} holds a sweep of format version {data.get('format_version')}; use another --out")
        return True
    OutputDir(out, config.force).check()
    return False


def _prepare(config: SweepConfig, resume: bool) -> Path:
    """The output directory, made (or, with ``force``, cleared of hdloc's files) unless resumed."""
    out = Path(config.out)
    if not resume:
        OutputDir(out, config.force).prepare()
        write_json(
            out / "sweep.json", {"format": SWEEP_FORMAT, "format_version": SWEEP_VERSION, "created": time.time()}
        )
    (out / "cells").mkdir(exist_ok=True)
    return out


def _finished(config: SweepConfig, cell: Cell) -> dict | None:
    """The row an earlier run finished for ``cell`` (a failed cell runs again)."""
    p = cell_file(config, cell)
    if not p.is_file():
        return None
    try:
        row = json.loads(p.read_text())
    except ValueError:
        return None  # cannot happen through write_json's rename; a hand-edited file runs again
    return row if isinstance(row, dict) and row.get("status") == "ok" else None


def _record(out: Path) -> None:
    """List what the sweep wrote in the directory's manifest (so --force may clear it, and only it)."""
    files = sorted(
        q.relative_to(out).as_posix()
        for q in out.rglob("*")
        if q.is_file() and any(q.relative_to(out).as_posix().startswith(o) for o in OWN_FILES)
    )
    write_json(out / MANIFEST, {"format": "hdloc-outputs", "files": files})


def _worker_setup(cpus: int) -> None:
    """A worker renders offscreen, with Mesa's rasteriser on the CPUs its task declared (it would
    otherwise start one thread per core of the machine beside every other worker's)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("LP_NUM_THREADS", str(cpus))


def _cell_task(config_dict: dict, cell_dict: dict, *tours: dict) -> dict:
    """A cell in a Ray worker: one thread per declared CPU, the attempt logged (``attempts.log``).
    ``tours`` are what its two tour tasks returned (Ray runs the cell after them): their render times."""
    import ray

    from ._core.threads import set_threads

    config, cell = SweepConfig(**config_dict), Cell(**cell_dict)
    cpus = max(1, int(ray.get_runtime_context().get_assigned_resources().get("CPU", 1)))
    _worker_setup(cpus)
    set_threads(cpus)
    run_id = uuid.uuid4().hex[:12]
    with open(Path(config.out) / "attempts.log", "a") as log:  # one short line: an atomic append
        log.write(f"{cell.name}__{config.settings_key} {run_id} {os.getpid()} {time.time():.3f}\n")
    row = run_cell(config, cell, render_s=sum(t["render_s"] for t in tours))
    _sim().clear_world_cache()  # when the cell had to render a tour itself
    import resource

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # kB: this worker's peak so far (workers are reused)
    node = ray.get_runtime_context().get_node_id()[:12]
    return row | {"run_id": run_id, "node": node, "pid": os.getpid(), "worker_peak_kb": peak}


def _tour_task(config_dict: dict, cell_dict: dict, k: int) -> dict:
    """Tour ``k`` (0: training, 1: test) of a cell, into the cache; its path and render time."""
    config = SweepConfig(**config_dict)
    _worker_setup(config.cell_cpus)
    path, seconds = _timed_tour(tour_specs(config, Cell(**cell_dict))[k], config.tours_dir)
    _sim().clear_world_cache()  # the worker renders other buildings next
    return {"path": str(path), "render_s": seconds}


def _start_ray(ray, config: SweepConfig) -> bool:
    """Ray on this machine (``cpus``) or the cluster at ``address``, checked to fit a cell; whether
    this call started it (a Ray the caller started is used as it is, and left running)."""
    if ray.is_initialized():
        _check_resources(ray, config)
        return False
    import logging

    if config.address:
        _check_reachable(config.address)
    kw = {"address": config.address} if config.address else {"num_cpus": config.cpus or os.cpu_count()}
    try:
        ray.init(**kw, include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        where = f"join the Ray cluster at {config.address}" if config.address else "start Ray on this machine"
        raise HdlocError(f"could not {where}: {_one_line(exc)}") from None
    try:
        _check_resources(ray, config)
    except BaseException:
        ray.shutdown()
        raise
    return True


def _run_cells(ray, config: SweepConfig, todo: list[Cell], rows: dict, progress: bool) -> None:
    """The cells ``todo`` as Ray tasks after the tasks rendering their tours; each row written as it
    arrives (into ``rows`` too); on an interrupt the cells still running are cancelled."""
    from tqdm.auto import tqdm

    opts = {"num_cpus": config.cell_cpus, "memory": config.memory_bytes(), "max_retries": 1, "retry_exceptions": True}
    render = ray.remote(_tour_task).options(**opts)
    cell_fn = ray.remote(_cell_task).options(**opts)
    pending: dict = {}
    tours: dict = {}  # tour path -> the task rendering it (or, when it is cached, what the task would return)
    try:
        for c in todo:
            refs = []
            for k, spec in enumerate(tour_specs(config, c)):
                p = tour_path(spec, config.tours_dir)
                if p not in tours:
                    cached = {"path": str(p), "render_s": 0.0}
                    tours[p] = cached if p.is_dir() else render.remote(config.to_dict(), dataclasses.asdict(c), k)
                refs.append(tours[p])
            pending[cell_fn.remote(config.to_dict(), dataclasses.asdict(c), *refs)] = c
        bar = tqdm(total=len(todo), desc="sweep", unit="cell", disable=not progress)
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            c = pending.pop(ready[0])
            try:
                row = ray.get(ready[0])
            except Exception as exc:  # failed twice (Ray retried it once): recorded, the sweep goes on
                row = {**dataclasses.asdict(c), "status": "failed", "error": _one_line(exc)}
            write_json(cell_file(config, c), row)
            rows[c] = row
            bar.update(1)
        bar.close()
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)


def _check_reachable(address: str) -> None:
    """A ``HOST:PORT`` (or ``ray://HOST:PORT``) that nothing answers at is refused at once (Ray
    itself would keep trying for minutes)."""
    import socket

    m = re.fullmatch(r"(?:ray://)?\[?([^\]/]+?)\]?:(\d+)", address)
    if m is None:
        return  # "auto", "local", ...: Ray's own names
    try:
        socket.create_connection((m.group(1), int(m.group(2))), timeout=5).close()
    except OSError as exc:
        raise HdlocError(
            f"nothing answers at {address} ({exc.strerror or exc}); is a Ray head running there (`ray start --head`)?"
        ) from None


def _check_resources(ray, config: SweepConfig) -> None:
    """A cell that no node can hold would wait for ever: refuse it, saying what to change."""
    nodes = [n["Resources"] for n in ray.nodes() if n.get("Alive")]
    cpus = max((n.get("CPU", 0) for n in nodes), default=0)
    memory = max((n.get("memory", 0) for n in nodes), default=0)
    if cpus < config.cell_cpus:
        raise HdlocError(f"each cell asks for {config.cell_cpus} CPUs but no Ray node has more than {cpus:g}")
    if memory < config.memory_bytes():
        raise HdlocError(
            f"each cell declares {config.memory_bytes() / 2**30:.1f} GiB but no Ray node offers more than "
            f"{memory / 2**30:.1f} GiB; pass --cell-memory-gb, fewer --frames or a smaller size"
        )


def _one_line(exc: BaseException) -> str:
    cause = getattr(exc, "cause", None) or exc  # a RayTaskError carries the task's own exception
    text = f"{type(cause).__name__}: {cause}"
    lines = [x for x in text.splitlines() if x.strip()]
    return " ".join(lines[-1:] if len(lines) > 3 else lines)[:500]
