"""``hdloc novelty``: novel objects and novel regions on tours, learned as they are found."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

from .._core.atomic import write_text_atomic
from ..errors import InputError
from ..evaluation import metrics as ev
from ..evaluation.novelty import novelty_truth
from ..recognition.model import load_model
from ..studies.tours import hard_objects, lookalike_column, training_tour
from ._common import (
    METRICS_VERSION,
    OutputDir,
    check_distinct_outputs,
    check_new_file,
    check_size,
    open_tour,
    print_table,
    region_mapping,
    write_json,
)


def cmd_novelty(
    model_path: str | None,
    tours: Sequence[str],
    train_tour: str | None,
    report: str | None,
    force: bool,
    learn: bool = True,
    lighting: bool = True,
    save_model: str | None = None,
    monitor_path: str | None = None,
    save_monitor: str | None = None,
    split: bool = False,
    exact: bool = False,
) -> dict:
    """Novel objects and novel regions on each tour in turn, learned as they are found
    (:class:`~hdloc.NoveltyMonitor`, built from the model's training tour or loaded from
    ``monitor_path``); judged against ground truth when the tours carry it. With ``split``,
    after each tour the trained regions it shows should be two are split
    (:meth:`~hdloc.NoveltyMonitor.split_regions`; tours driving the training route). ``exact``: a
    monitor built here searches its memories exactly everywhere (``MonitorConfig(index=None)``)."""
    check_new_file(save_model, force)
    check_distinct_outputs({"--report": report, "--save-model": save_model, "--save-monitor": save_monitor})
    _check_save_monitor(save_monitor, force)
    rep = OutputDir(report, force) if report else None
    if rep is not None:
        rep.check()
    if (model_path is None) == (monitor_path is None):
        raise InputError("give either --model (the monitor is built from its training tour) or --monitor (a saved one)")
    if split and not learn:
        raise InputError("--split changes the model; --no-learn promises not to: drop one of them")
    monitor, model, trained, train = _open_monitor(model_path, monitor_path, train_tour, learn, lighting, exact)
    opened = [
        (name, check_size(open_tour(name), name, model)) for name in tours
    ]  # every input checked before anything is written
    # the regions the model had, by the training tour's hallways;
    # learned ones by the hallway most of their frames came from
    names = region_mapping(model, train, "hallway") if train is not None and train.has_truth else {}
    names.update({int(k): v for k, v in model.info_.learned_hallways.items()})  # a saved monitor's
    out: dict = {}
    root = rep.prepare() if rep is not None else None
    try:
        for name, tour in opened:
            res, rows, shots = _novelty_tour(monitor, model, name, tour, train, names, split)
            out[str(name)] = res
            _print_novelty(name, res)
            if root is not None:
                _novelty_report(root, Path(name).name, tour, rows, res, shots, monitor)
                write_json(root / f"{Path(name).name}.frames.json", rows)
        _save_learned(monitor, save_model, save_monitor)
        if root is not None:
            summary = {"model": model_path, "monitor": monitor_path, "learn": learn, "lighting": lighting}
            _write_summary(root, summary, trained, out)
    finally:
        if rep is not None:
            rep.close()
    return out


def _check_save_monitor(save_monitor: str | None, force: bool) -> None:
    """``--save-monitor``: a new folder, or (with ``--force``) a saved monitor to replace; never a user's folder."""
    if save_monitor is None or not Path(save_monitor).exists():
        return
    if not force:
        raise InputError(f"{save_monitor} exists; pass --force to overwrite it")
    if not (Path(save_monitor) / "monitor.json").is_file():
        raise InputError(f"{save_monitor} exists and is not a saved monitor; --force replaces only a saved monitor")


def _save_learned(monitor, save_model: str | None, save_monitor: str | None) -> None:
    """Write the taught model and/or the monitor, when asked."""
    if save_model is not None:
        monitor.model.save(save_model)
        print(
            f"wrote the taught model to {save_model} ({monitor.model.n_regions} regions, "
            f"{monitor.model.n_percepts} percepts)"
        )
    if save_monitor is not None:
        monitor.save(save_monitor)
        print(f"wrote the monitor, with what it learned, to {save_monitor} (reuse it with --monitor)")


def _write_summary(root: Path, summary: dict, trained, out: dict) -> None:
    """``novelty.json``: the run's settings and every tour's figures."""
    write_json(
        root / "novelty.json",
        {
            "format": "hdloc-novelty",
            "format_version": METRICS_VERSION,
            "model": summary["model"],
            "monitor": summary["monitor"],
            "train_tour": None if trained is None else str(trained),
            "learn": summary["learn"],
            "lighting": summary["lighting"],
            "tours": out,
        },
    )
    print(f"\nreport: {root / 'report.md'}")


def _open_monitor(model_path, monitor_path, train_tour, learn: bool, lighting: bool, exact: bool = False):
    """The monitor (loaded, or built from the model's training tour), its model, and that tour."""
    from ..novelty.monitor import MonitorConfig, NoveltyMonitor

    monitor = None
    if monitor_path is not None:
        monitor = NoveltyMonitor.load(monitor_path, learn=learn)
        model = monitor.model
        print(f"loaded {monitor}")
    else:
        model = load_model(model_path)
    if monitor_path is None or train_tour is not None or model.info_.trained_on:
        try:
            trained = training_tour(model, train_tour, "(the monitor remembers that tour's frames)")
        except InputError:
            if monitor_path is None:
                raise
            trained = None  # a saved monitor remembers the frames already
    else:
        trained = None
    train = check_size(open_tour(trained), trained, model) if trained is not None else None
    if monitor is None:
        t = time.perf_counter()
        print(f"remembering {len(train)} frames of {trained} ...", flush=True)
        search = {"index": None} if exact else {}
        monitor = NoveltyMonitor(model, MonitorConfig(learn=learn, lighting=lighting, **search)).fit(
            train.frames(), progress=True
        )
        print(f"{monitor} in {time.perf_counter() - t:.0f} s")
    return monitor, model, trained, train


def _stream_tour(monitor, name, tour):
    """Run the monitor over one tour: per-frame rows, every detection, pictures of newly confirmed objects."""
    from tqdm.auto import tqdm

    monitor.reset()
    rows, dets, shots, confirmed = [], [], [], {}
    for frame, truth in tqdm(tour, total=len(tour), desc=f"novelty {Path(name).name}", unit="frame"):
        s = monitor.step(frame)
        rows.append(
            {
                "frame": s.index,
                "region": s.region,
                "distance": s.match.distance,
                "over": s.match.distance > monitor.regions_.threshold,
                "event": s.region_event,
                "objects": [
                    {"track": o.track_id, "bbox": list(o.bbox), "cells": o.n_cells, "confirmed": o.confirmed}
                    for o in s.objects
                ],
                "hallway": truth.get("hallway"),
            }
        )
        for o in s.objects:
            dets.append((s.index, o.track_id, o.cells, o.confirmed))
            if o.confirmed and o.track_id not in confirmed:
                confirmed[o.track_id] = {
                    "frame": s.index,
                    "track": o.track_id,
                    "bbox": list(o.bbox),
                    "cells": o.n_cells,
                }
                if len(shots) < 24:  # a picture of each newly confirmed object (the first 24)
                    shots.append((s.index, o, frame.copy()))
    return rows, dets, shots, confirmed


def _novelty_tour(monitor, model, name, tour, train, names: dict, split: bool):
    t = time.perf_counter()
    rows, dets, shots, confirmed = _stream_tour(monitor, name, tour)
    learned = monitor.finish()
    ms = (time.perf_counter() - t) / max(len(tour), 1) * 1000
    res = {
        "frames": len(tour),
        "ms_per_frame": ms,
        "region_threshold": monitor.regions_.threshold,
        "object_threshold": monitor.objects_.threshold,
        "events": [
            {"start": e.start, "declared": e.declared, "end": e.end, "kind": e.kind}
            for e in monitor.events + monitor.splits
        ],
        "confirmed_objects": list(confirmed.values()),
        "learned_objects": len(monitor.learned_objects),
        "deferred_objects": len(monitor.deferred_objects),
        "learned_regions": list(monitor.learned_regions),
        "finished_regions": learned,
    }
    if tour.has_truth and train is not None and train.has_truth:
        res["truth"] = novelty_truth(
            tour, train, rows, dets, monitor, lookalike=lookalike_column(tour, train), hard_objects=hard_objects(tour)
        )
        learned_from = {}
        for k, r in monitor.learned_frames:
            learned_from.setdefault(r, []).append(rows[k]["hallway"])
        _name_regions(model, names, learned_from)
        res["recognition"] = ev.accuracy_table(
            [names.get(r["region"], "?") for r in rows], [r["hallway"] for r in rows]
        )
    if split:
        res["splits"] = _split_regions(monitor, tour, train, names)
    return res, rows, shots


def _name_regions(model, names: dict, hallways: dict) -> None:
    """Name each new region by the hallway most of its frames (``hallways[region]``) lie in, and
    keep the names in the model's info (so a saved monitor keeps them)."""
    new = {r: max(set(v), key=v.count) for r, v in hallways.items()}
    names.update(new)
    model.info_.learned_hallways |= {str(r): n for r, n in new.items()}


def _split_regions(monitor, tour, train, names: dict) -> list[dict]:
    """Split the regions ``tour`` shows should be two; a piece is named by its training frames' hallway."""
    cands = monitor.split_regions(tour.frames(), progress=True)
    hall = train.column("hallway") if train is not None and train.has_truth else None
    out = []
    for c in cands:
        edges = [c.training_start, *c.training_borders, c.training_end]
        if hall is not None:
            _name_regions(
                monitor.model, names, {r: list(hall[edges[k] : edges[k + 1]]) for k, r in enumerate(c.regions[1:], 1)}
            )
        out.append(
            {
                "region": c.region,
                "regions": c.regions,
                "tour_borders": list(c.borders),
                "training_borders": list(c.training_borders),
                "training_frames": [c.training_start, c.training_end],
            }
        )
    return out


def _print_novelty(name: str, res: dict) -> None:
    if "recognition" in res:
        print_table(
            f"{name}: recognised by the nearest remembered frames (a learned region counts as the hallway it was "
            "learned from)",
            res["recognition"],
            "hallway",
        )
    print(f"\n{name}: {res['frames']} frames, {res['ms_per_frame']:.1f} ms/frame (reading the frames included)")
    for e in res["events"]:
        print(
            f"  novel region ({e['kind']}): frames {e['start']}–{'end' if e['end'] is None else e['end']}, declared "
            f"at {e['declared']}"
        )
    print(
        f"  confirmed objects: {len(res['confirmed_objects'])} (learned {res['learned_objects']}, deferred "
        f"{res['deferred_objects']}); regions learned: {res['learned_regions']}"
    )
    for sp in res.get("splits", []):
        print(
            f"  split region {sp['region']} (training frames {sp['training_frames'][0]}–{sp['training_frames'][1]}) "
            f"at training frame(s) {sp['training_borders']} "
            f"(this tour's border(s) {sp['tour_borders']}): now regions {sp['regions']}"
        )
    if "splits" in res and not res["splits"]:
        print("  no region to split")
    tr = res.get("truth")
    if tr:
        for line in _stretch_lines(tr):
            print("  " + line)
        if "object_precision" in tr:
            rec = "n/a" if tr["object_recall"] is None else f"{tr['object_recall']:.2f}"
            print(
                f"  objects: {tr['objects_confirmed']} confirmed ({tr['objects_in_untrained_places']} in untrained "
                f"places, not judged); in trained places precision {tr['object_precision']:.2f}, "
                f"recall {rec} of {tr['objects_eligible']} placed, {tr['false_tracks_per_100_trained_frames']:.1f} "
                "false per 100 trained frames"
            )
            for h in tr.get("hard_objects", []):
                state = "found" if h["found"] else "missed" if h["large_enough"] else "never large enough to judge"
                print(
                    f"  {h['kind']} (object {h['object']}; a known hard case for colour features, not judged): {state}"
                )


def _kind_text(st: dict) -> str:
    return f"look-alike of {', '.join(st['copies'])}" if st["kind"] == "lookalike" else "distinguishable"


def _stretch_lines(tr: dict, markdown: bool = False) -> list[str]:
    """The judge's two figures — distinguishable untrained stretches (the target) and look-alikes
    (perceptual aliasing, no target) — then each stretch, and the ones too short to judge."""
    d, k = tr["distinguishable"], tr["lookalike"]
    lat = "" if d["mean_latency"] is None else f", mean latency {d['mean_latency']:.1f} frames"
    m = tr["min_stretch_m"]
    lines = [
        f"distinguishable untrained stretches >= {m:.0f} m declared: {d['declared']}/{d['n_stretches']}{lat}; "
        f"false events: {tr['false_events']}",
        f"look-alike untrained stretches (the same wall, floor and ceiling colours as a trained stretch: perceptual "
        f"aliasing, no target) declared: {k['declared']}/{k['n_stretches']}",
    ]
    item = "- " if markdown else "  "
    for st in tr["novel_stretches"]:
        kind = _kind_text(st)
        done = f"declared, latency {st['latency']}" if st["declared"] else "not declared"
        lines.append(f"{item}{st['hallway']:<10} {kind:<22} frames {st['start']}–{st['stop']}: {done}")
    for st in tr.get("short_stretches", []):
        kind = _kind_text(st)
        lines.append(
            f"{item}{st['hallway']:<10} {kind:<22} frames {st['start']}–{st['stop']}: shorter than {m:.0f} m, "
            "not judged"
        )
    return lines


def _novelty_report(rep: Path, name: str, tour, rows: list, res: dict, shots: list, monitor) -> None:
    from ..studies.reports import plots as rp

    pics = []
    try:
        truth = [(st["start"], st["stop"]) for st in res.get("truth", {}).get("novel_stretches", [])]
        rp.plot_novelty_timeline(
            rep / f"{name}_timeline.png",
            [r["distance"] for r in rows],
            res["region_threshold"],
            [(e["start"], e["end"] if e["end"] is not None else len(rows)) for e in res["events"]],
            truth,
            [r["frame"] for r in rows if r["objects"]],
        )
        pics.append(f"{name}_timeline.png")
    except Exception as exc:  # noqa: BLE001 - pictures are optional; say why they are missing
        print(f"note: timeline skipped ({exc})")
    if shots:
        rp.save_object_sheet(
            rep / f"{name}_objects.png",
            [f for _, _, f in shots],
            [o.bbox for _, o, _ in shots],
            monitor.model.config.features,
            [f"frame {i}, track {o.track_id}" for i, o, _ in shots],
        )
        pics.append(f"{name}_objects.png")
    lines = [
        f"{res['frames']} frames, {res['ms_per_frame']:.1f} ms/frame. Novel regions: "
        + (", ".join(f"{e['start']}–{e['end']} ({e['kind']})" for e in res["events"]) or "none")
        + f". Confirmed objects: {len(res['confirmed_objects'])}."
    ]
    tr = res.get("truth")
    if tr:
        lines.append("\n".join(_stretch_lines(tr, markdown=True)))
        if "object_precision" in tr:
            lines.append(
                f"Objects in trained places: precision {tr['object_precision']:.2f}, recall "
                f"{tr['object_recall'] if tr['object_recall'] is None else round(tr['object_recall'], 2)} of "
                f"{tr['objects_eligible']} placed objects "
                f"({tr['objects_in_untrained_places']} more confirmed in untrained places, not judged)."
            )
    lines += [f"![{p}]({p})" for p in pics]
    md = rep / "report.md"
    prev = md.read_text() if md.exists() else "# Novelty\n"
    write_text_atomic(md, prev + f"\n## {name}\n\n" + "\n\n".join(lines) + "\n")


def run(a) -> None:
    """``hdloc novelty`` with parsed arguments."""
    cmd_novelty(
        a.model,
        a.tours,
        a.train_tour,
        a.report,
        a.force,
        learn=not a.no_learn,
        lighting=not a.no_lighting,
        save_model=a.save_model,
        monitor_path=a.monitor,
        save_monitor=a.save_monitor,
        split=a.split,
        exact=a.exact,
    )
