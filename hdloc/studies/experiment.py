"""The main job: Table 4-3 of the thesis on a world, beside the baselines, with a report.

``cmd_experiment`` renders four training tours on different days and a held-out test tour,
trains on the first, updates with the others, scores every column on the test tour and
writes ``metrics.json``, ``report.md`` and pictures. Tours are rendered through ``sim_worlds``,
imported lazily (hdloc never imports it at module level)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import LocationConfig
from ..errors import InputError
from ..evaluation import metrics as ev
from .columns import PlacesColumns, ThesisColumns, TourReader, baseline_columns, baselines
from .outputs import METRICS_VERSION, OutputDir
from .outputs import write_json as _write_json
from .reports.experiment import best_columns, collapse, experiment_report, print_experiment
from .sweep.conditions import condition_changes, with_condition
from .tours import open_tour
from .tours import sim_worlds as _sim

TRAIN_DAYS = (("sunny", 1), ("overcast", 2), ("evening", 3), ("sunny", 4))
TEST_DAY = ("cloudy", 9)


def _write_one(job):
    spec, out = job
    import sim_worlds

    return sim_worlds.write_tour(spec, out, progress=False)


def render_tours(jobs: list, workers: int = 2) -> list[Path]:
    """Write several tours, in ``workers`` processes (spawned: a forked process cannot render
    after its parent has), with a progress bar over the tours."""
    return list(rendered_tours(jobs, workers))


def rendered_tours(jobs: list, workers: int = 2) -> Iterator[Path]:
    """:func:`render_tours`, each tour's folder given in the jobs' order as soon as it is written,
    so a caller can learn the first tours while the last ones render."""
    from tqdm.auto import tqdm

    if workers <= 1:
        for spec, out in jobs:
            yield _sim().write_tour(spec, out, progress=True)
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))
    try:
        yield from tqdm(pool.map(_write_one, jobs), total=len(jobs), desc="render tours", unit="tour")
    finally:  # done, or the caller stopped early: tours not started are not rendered
        pool.shutdown(wait=True, cancel_futures=True)


@dataclass(frozen=True)
class ExperimentConfig:
    """The main job's settings. ``quick`` means 360x240 frames; ``frames`` per tour (``None``: the
    whole loop); ``by`` the label recognition is scored against; ``workers`` render the tours;
    ``camera`` the camera model of every tour (``"robot"``: auto white balance and exposure,
    noise, JPEG; ``"ideal"``: the rendered picture); ``details`` renders the building with its
    fittings (doors, boards, signs, finer textures: ``sim_worlds.plan.fittings``; the default), False the
    plain world; ``real`` a folder of images or a video of real footage: the report compares the
    held-out tour's frames with it (:func:`hdloc.evaluation.realism.compare_footage`) and shows them
    side by side."""

    out: str = "runs/experiment"
    world: str = "thesis_floor3"
    width: int = 720
    height: int = 480
    quick: bool = False
    frames: int | None = None
    by: str = "hallway"
    seed: int = 0
    baselines: bool = True
    workers: int = 2
    force: bool = False
    camera: str = "robot"
    details: bool = True
    real: str | None = None
    condition: str = "plain"

    @property
    def size(self) -> tuple[int, int]:
        return (360, 240) if self.quick else (self.width, self.height)


@dataclass
class ExperimentResult:
    """What :func:`run_experiment` measured: ``metrics`` (as in ``metrics.json``), the scored
    ``columns`` (with per-frame predictions), the directory it wrote."""

    metrics: dict
    columns: dict
    root: Path


def tour_jobs(config: ExperimentConfig) -> list[tuple]:
    """The main job's tours: ``(TourSpec, folder)`` for the four training days and the held-out day,
    the held-out one under ``config.condition``."""
    sim = _sim()
    width, height = config.size
    condition_changes(config.condition)  # checked before any tour is made
    jobs = []
    for k, (day, s) in enumerate(TRAIN_DAYS + (TEST_DAY,)):
        test = k == len(TRAIN_DAYS)
        spec = sim.TourSpec(
            world=config.world,
            day=day,
            seed=s,
            width=width,
            height=height,
            frames=config.frames,
            masks=False,
            camera=config.camera,
            details=config.details,
        )
        name = f"{'test' if test else f'train{k + 1}'}_{day}"
        if test and config.condition != "plain":  # the held-out tour only
            spec, name = with_condition(spec, config.condition), f"{name}_{config.condition}"
        jobs.append((spec, Path(config.out) / "tours" / name))
    return jobs


def run_experiment(
    config: ExperimentConfig, render: Callable[[list, int], Iterable[Path]] | None = None
) -> ExperimentResult:
    """Table 4-3 on ``config.world``: render the tours (``render(jobs, workers)``: their folders in
    the jobs' order, default :func:`rendered_tours`), train, update, score every column, write the report."""
    jobs = tour_jobs(config)
    if config.real is not None:  # before hours of work: the footage must be there and readable
        if not Path(config.real).exists():
            raise InputError(f"--real {config.real}: no such folder or video of real footage")
        open_tour(config.real)
    out_dir = OutputDir(config.out, config.force)
    root = out_dir.prepare()  # after the specs are checked: a bad world loses nothing
    try:
        return _run(config, jobs, root, render or rendered_tours)
    finally:
        out_dir.close()


def _timed(timings: dict, key: str, fn, *args):
    """``fn(*args)``, its time added to ``timings[key]``."""
    t = time.perf_counter()
    try:
        return fn(*args)
    finally:
        timings[key] = timings.get(key, 0.0) + time.perf_counter() - t


def _run(config: ExperimentConfig, jobs: list, root: Path, render) -> ExperimentResult:
    width, height = config.size
    by = config.by
    t_start = time.perf_counter()
    timings: dict = {}
    # the held-out tour first, then the training tours in order: each is read as soon as it is
    # written, so the first ones are learned while the last renders (on a core the pool leaves free)
    tours = iter(render([jobs[-1], *jobs[:-1]], config.workers))
    next_tour = lambda: _timed(timings, "render_wait_s", next, tours)  # noqa: E731
    test_path, train_paths = next_tour(), [next_tour()]
    train0 = open_tour(train_paths[0], need_truth=True)
    test = open_tour(test_path, need_truth=True)
    cfg = LocationConfig.for_tour(len(train0), width, height)
    base = baselines() if config.baselines else []
    read = TourReader(cfg, base)
    test_pass, passes = _timed(timings, "read_s", lambda: (read(test, "test"), [read(train0, "train1")]))
    thesis = ThesisColumns(cfg, config.seed, by, test_pass, timings)
    thesis.first(train0, passes[0])
    model, mapping = thesis.model, thesis.mapping
    model.save(root / "model_1tour.npz")
    places = PlacesColumns(by, test_pass, model, mapping)
    _timed(timings, "places_s", places.first, passes[0], model.frame_shape_)
    thesis.score(1)
    passes[0].feats = []  # learned: from here on only the baselines need a training tour's pass
    for k in range(2, len(jobs)):
        train_paths.append(next_tour())
        passes.append(_timed(timings, "read_s", read, open_tour(train_paths[-1], need_truth=True), f"train{k}"))
        thesis.add(passes[-1])
        _timed(timings, "places_s", places.add, passes[-1])
        if k in (3, 4):
            _timed(timings, "places_s", places.score, k)
            thesis.score(k)
        passes[-1].feats = []
    model.save(root / "model_4tours.npz")
    columns = places.finish() | thesis.finish()
    if base:
        columns.update(baseline_columns(base, passes, test_pass, by, timings))
    true_h = ev.true_transitions(train0.column("hallway"))
    true_s = ev.true_transitions(train0.column("stretch"))
    timings["total_s"] = time.perf_counter() - t_start
    metrics = _metrics(config, model, mapping, columns, train0, train_paths, test, true_h, true_s, timings)
    metrics["thesis_protocol"] = _thesis_protocol(columns, model, train0, test_pass.truth)
    metrics["best"] = best_columns(metrics)
    if config.real is not None:
        metrics["realism"] = _realism(root, test, config.real, width)
    _write_json(root / "metrics.json", metrics)
    experiment_report(root, metrics, columns, model, train0, test, true_h, true_s, config.world, by)
    print_experiment(metrics)
    print(f"\nreport: {root / 'report.md'}")
    return ExperimentResult(metrics, columns, root)


#: frames of each side the realism comparison reads, evenly spaced
REALISM_FRAMES = 30


def _realism(root: Path, test, real_path: str, width: int) -> dict:
    """The held-out tour beside real footage: the statistics hdloc is built on and their
    histogram distances (``metrics["realism"]``), and ``realism_sheet.png`` (footage on top)."""

    from ..evaluation.realism import compare_footage, frame_sheet, resize_to_width

    real = open_tour(real_path)

    def pick(tour, n=REALISM_FRAMES):
        return [int(i) for i in np.unique(np.linspace(0, len(tour) - 1, min(n, len(tour))).round())]

    sim_frames = [test.frame(i) for i in pick(test)]
    real_frames = [resize_to_width(real.frame(i), width) for i in pick(real)]
    out = {"footage": str(real_path), "n_frames": [len(sim_frames), len(real_frames)], "width": width}
    out |= compare_footage(sim_frames, real_frames)
    rows = [[f[i] for i in (0, len(f) // 3, 2 * len(f) // 3)] for f in (real_frames, sim_frames)]
    sheet = frame_sheet(rows, width // 2, sim_frames[0].shape[0] // 2)
    from .reports.plots import write_image

    write_image(root / "realism_sheet.png", sheet)
    return out


def _metrics(config, model, mapping, columns, train0, train_paths, test, true_h, true_s, timings) -> dict:
    """``metrics.json``: every column's figures, the model, borders and purity on the first training tour."""
    width, height = config.size
    by = config.by
    tol = 10
    borders = {
        "hallway": ev.border_scores(model.borders_, collapse(true_h, 5), tol),
        "stretch": ev.border_scores(model.borders_, collapse(true_s, 5), tol),
    }
    purity = ev.region_purity(
        list(model.frame_region_), train0.column(by)
    )  # the model was trained here: it has frame_region_
    metrics = {
        "format": "hdloc-metrics",
        "format_version": METRICS_VERSION,
        "world": config.world,
        "resolution": [width, height],
        "by": by,
        "camera": config.camera,
        "details": config.details,
        "train_tours": [f"{d} (seed {s})" for d, s in TRAIN_DAYS],
        "test_tour": f"{TEST_DAY[0]} (seed {TEST_DAY[1]})",
        "test_condition": config.condition,
        "n_frames": {"train": [len(open_tour(p)) for p in train_paths], "test": len(test)},
        "model": {
            "percepts": model.n_percepts,
            "regions": model.n_regions,
            "borders": model.borders_.tolist(),
            "mapping": {str(k): v for k, v in mapping.items()},
            "thinning_kept": model.info_.n_database / max(model.info_.n_vectors, 1),
            "merge_distance": model.info_.merge_distance,
        },
        "columns": {
            k: {
                "overall": v["table"]["overall"],
                "macro": v["table"]["macro"],
                "per_label": v["table"]["per_label"],
                "ms_per_frame": v["ms_per_frame"],
                "confusion": v["confusion"],
                "classes": v["classes"],
            }
            for k, v in columns.items()
        },
        "borders": borders,
        "border_tolerance_frames": tol,
        "purity": purity,
        "timings": timings,
        "notes": "Regions map to labels by majority overlap on the first training tour. Tours are split by day, "
        "never by frame. Baselines label their training frames (all four tours) with the true labels; "
        "'hdloc places' is labelled by the first tour only (the further tours take the labels they are recognised "
        "as), 'hdloc places, discovered regions' by no labels at all.",
    }
    return metrics


def _thesis_protocol(columns: dict, model, train0, test_truth) -> dict:
    """The thesis's method scored as the thesis scored it (Table 4-3): after 1, 3 and 4 tours, the
    recognised region of each test frame against the discovered region of the first training tour's
    nearest pose (:func:`hdloc.evaluation.metrics.thesis_protocol`), per area and overall."""
    train_xy = np.stack([train0.column("x"), train0.column("y")], 1)
    test_xy = np.array([[t["x"], t["y"]] for t in test_truth])
    out = {}
    for n in (1, 3, 4):
        col = columns[f"hdloc, {n} tour{'s' if n > 1 else ''}"]
        pred = [r.region for _, r, _ in col["results"]]
        t = ev.thesis_protocol(pred, train_xy, model.frame_region_, test_xy)
        out[str(n)] = {
            "overall": t["overall"],
            "macro": t["macro"],
            "chance": t["chance"],
            "per_area": {str(a): v for a, v in t["per_label"].items()},
        }
    return out
