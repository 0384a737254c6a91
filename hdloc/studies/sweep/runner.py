"""Running a sweep on Ray: :func:`run_sweep` starts Ray (or joins a cluster), runs the unfinished
cells as tasks after the tasks that render their tours, writes each row as it arrives and then the
results and the report."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import time
import uuid
from pathlib import Path

from ...errors import InputError, MissingDependencyError
from ..outputs import OutputDir, write_json
from ..tours import sim_worlds as _sim
from .cells import Cell, SweepConfig, cell_file, run_cell, timed_tour, tour_path, tour_specs

__all__ = ["run_sweep"]

SWEEP_FORMAT = "hdloc-sweep"
SWEEP_VERSION = 1
#: what a sweep writes in its directory (its --force clears these, and nothing else)


def run_sweep(config: SweepConfig, progress: bool = True) -> list[dict]:
    """Run every cell of ``config`` not finished by an earlier run into the same ``out``, on Ray;
    write each row as it arrives, then ``results.csv``, ``summary.json`` and ``report.md``. Returns
    one dict per cell, in the order of :meth:`SweepConfig.cells`; a cell that failed twice has
    ``status`` ``"failed"`` and its ``error``."""
    ray = _import_ray()
    cells = config.cells()
    _check_tours(config, cells, progress)
    resume = _check_out(config)  # nothing is written before Ray is up: a bad address leaves no trace
    rows = {c: _finished(config, c) if resume else None for c in cells}
    todo = [c for c in cells if rows[c] is None]
    started = _start_ray(ray, config) if todo else False
    t0 = time.perf_counter()
    try:
        out_dir = _prepare(config, resume, cells)
        out = out_dir.path
        try:
            if todo:
                _run_cells(ray, config, todo, rows, progress, cancel=not started)
        finally:
            wall = time.perf_counter() - t0
            done = [rows[c] for c in cells if rows[c] is not None]
            from ..reports.sweep import write_results

            write_results(out, config, done, len(cells), {"wall_s": wall, "cells_run": len(todo)})
            out_dir.close()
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


def _check_tours(config: SweepConfig, cells: list[Cell], progress: bool = False) -> None:
    """Every cell's tours can be made (names, days, sizes, frames), before any work; with a bar
    when there are many worlds to check (each builds its plan)."""
    from tqdm.auto import tqdm

    seen: set = set()
    many = len({c.world for c in cells}) > 20
    for c in tqdm(cells, desc="checking the worlds", unit="cell", disable=not (progress and many), leave=False):
        for spec in tour_specs(config, c):  # TourSpec checks the world, the day, the size and the camera
            if spec.world in seen:
                continue
            seen.add(spec.world)
            n = spec.route_frames()
            if config.frames is not None and config.frames > n:
                raise InputError(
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
            raise InputError(f"{marker} is not an hdloc sweep file; choose another --out")
        if data.get("format_version") != SWEEP_VERSION:
            raise InputError(f"{out} holds a sweep of format version {data.get('format_version')}; use another --out")
        return True
    OutputDir(out, config.force).check()
    return False


def _prepare(config: SweepConfig, resume: bool, cells: list[Cell]) -> OutputDir:
    """The output directory, made (or, with ``force``, cleared of hdloc's files) unless resumed, its
    journal started: every file the sweep writes there is listed before it is written, the tour
    folders (rendered by Ray workers) and the attempts log ahead of the work."""
    out = Path(config.out)
    out_dir = OutputDir(out, config.force)
    out_dir.prepare(resume=resume)
    if not resume:
        write_json(
            out / "sweep.json", {"format": SWEEP_FORMAT, "format_version": SWEEP_VERSION, "created": time.time()}
        )
    out_dir.record(out / "attempts.log")
    for c in cells:
        for spec in tour_specs(config, c):
            p = tour_path(spec, config.tours_dir)
            out_dir.record_folder(p)
            out_dir.record_folder(p.with_name(p.name + ".partial"))
    (out / "cells").mkdir(exist_ok=True)
    return out_dir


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


def _worker_setup(cpus: int) -> None:
    """A worker renders offscreen, with Mesa's rasteriser on the CPUs its task declared (it would
    otherwise start one thread per core of the machine beside every other worker's)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("LP_NUM_THREADS", str(cpus))


def _cell_task(config_dict: dict, cell_dict: dict, *tours: dict) -> dict:
    """A cell in a Ray worker: one thread per declared CPU, the attempt logged (``attempts.log``).
    ``tours`` are what its two tour tasks returned (Ray runs the cell after them): their render times."""
    import ray

    from ..._core.threads import set_threads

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
    path, seconds = timed_tour(tour_specs(config, Cell(**cell_dict))[k], config.tours_dir)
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
        raise InputError(f"could not {where}: {_one_line(exc)}") from None
    try:
        _check_resources(ray, config)
    except BaseException:
        ray.shutdown()
        raise
    return True


def _run_cells(ray, config: SweepConfig, todo: list[Cell], rows: dict, progress: bool, cancel: bool = True) -> None:
    """The cells ``todo`` as Ray tasks after the tasks rendering their tours; each row written as it
    arrives (into ``rows`` too); on an interrupt the cells still running are cancelled on a cluster we
    joined (``cancel``). On Ray we started, ``ray.shutdown`` ends them: force-cancelling there raced the
    replies of tasks finishing at that moment and aborted Ray's core worker (a Ctrl-C ending in rc 1)."""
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
        for ref in pending if cancel else ():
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
        raise InputError(
            f"nothing answers at {address} ({exc.strerror or exc}); is a Ray head running there (`ray start --head`)?"
        ) from None


def _check_resources(ray, config: SweepConfig) -> None:
    """A cell that no node can hold would wait for ever: refuse it, saying what to change."""
    nodes = [n["Resources"] for n in ray.nodes() if n.get("Alive")]
    cpus = max((n.get("CPU", 0) for n in nodes), default=0)
    memory = max((n.get("memory", 0) for n in nodes), default=0)
    if cpus < config.cell_cpus:
        raise InputError(f"each cell asks for {config.cell_cpus} CPUs but no Ray node has more than {cpus:g}")
    if memory < config.memory_bytes():
        raise InputError(
            f"each cell declares {config.memory_bytes() / 2**30:.1f} GiB but no Ray node offers more than "
            f"{memory / 2**30:.1f} GiB; pass --cell-memory-gb, fewer --frames or a smaller size"
        )


def _one_line(exc: BaseException) -> str:
    cause = getattr(exc, "cause", None) or exc  # a RayTaskError carries the task's own exception
    text = f"{type(cause).__name__}: {cause}"
    lines = [x for x in text.splitlines() if x.strip()]
    return " ".join(lines[-1:] if len(lines) > 3 else lines)[:500]
