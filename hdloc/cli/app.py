"""The application on top of the library: the ``hdloc`` commands. Only this module reaches
``sim_worlds`` (to read and write tours, and draw maps), and only lazily."""

from __future__ import annotations

import csv
import json
import shutil
import time
from collections import Counter
from pathlib import Path
from typing import Sequence

import numpy as np

from ..config import LocationConfig
from ..evaluation import metrics as ev
from ..recognition.model import load_model, train_location_model
from .._core.errors import HdlocError

METRICS_VERSION = 1


def _sim():
    try:
        import sim_worlds
    except ImportError as exc:  # pragma: no cover - ships with hdloc
        raise HdlocError(f"this command needs the sim_worlds package (it ships with hdloc): {exc}") from exc
    return sim_worlds


def _fresh_dir(path: Path, force: bool) -> Path:
    if path.exists() and any(path.iterdir()):
        if not force:
            raise FileExistsError(f"{path} exists and is not empty; pass --force to overwrite it, or choose another directory")
        shutil.rmtree(path)
    path.mkdir(parents=True, exist_ok=True)
    return path


def open_tour(path: str | Path, need_truth: bool = False):
    tour = _sim().read_tour(path)
    if need_truth and not tour.has_truth:
        raise HdlocError(f"{path} has no ground truth (a plain image folder or video); evaluate needs a tour written by `hdloc tour` or `python -m sim_worlds tour`")
    if len(tour) == 0:
        raise HdlocError(f"{path} holds no frames")
    return tour


# ---------------------------------------------------------------------------- train
def cmd_train(tours: Sequence[str], out: str, force: bool, oracle: bool, seed: int, by: str = "hallway", split: bool = False) -> dict:
    """Train on the first tour, update with the others; with ``split``, each further tour first
    cuts the regions it shows should be two (:meth:`~hdloc.NoveltyMonitor.split_regions`)."""
    out_p = Path(out)
    if out_p.exists() and not force:
        raise FileExistsError(f"{out_p} exists; pass --force to overwrite it")
    if split and oracle:
        raise HdlocError("--split cuts discovered regions; the oracle's regions are the true ones: drop one of --split, --oracle-regions")
    first = open_tour(tours[0], need_truth=oracle)
    w, h = _size(first)
    cfg = LocationConfig.for_tour(len(first), w, h)
    regions, names = None, None
    if oracle:
        labels = first.column(by)
        names = sorted(set(labels))
        regions = [names.index(x) for x in labels]
    model = train_location_model(first.frames(), cfg, seed=seed, progress=True, regions=regions)
    monitor, splits = None, []
    if split and len(tours) > 1:
        from ..novelty.monitor import NoveltyMonitor

        print(f"remembering the {len(first)} frames of {tours[0]} to line the further tours up with them ...", flush=True)
        monitor = NoveltyMonitor.fit(model, first.frames(), lighting=False, progress=True)  # shares (and splits) the model
    for t in tours[1:]:
        tour = open_tour(t, need_truth=oracle)
        lab = [names.index(x) if x in names else -1 for x in tour.column(by)] if oracle else None
        if lab is not None and min(lab) < 0:
            raise HdlocError(f"{t} visits {by}s the first tour does not; oracle regions need the same {by}s")
        if monitor is not None:
            _check_size(tour, t, model)
            for c in monitor.split_regions(tour.frames(), progress=True):
                splits.append({"tour": str(t), "region": c.region, "regions": c.regions, "training_borders": list(c.training_borders)})
        model.update(tour.frames(), labels=lab, progress=True)
    model.info_["trained_on"] = [str(t) for t in tours]
    if names:
        model.info_["region_names"] = names
    model.save(out_p)
    return {"model": str(out_p), "regions": model.n_regions, "percepts": model.n_percepts, "splits": splits}


def _check_size(tour, name, model):
    """``tour``, when its frames are the size the model was trained on; else a clear error."""
    w, h = _size(tour)
    if (w, h) != (model.frame_shape[1], model.frame_shape[0]):
        raise HdlocError(f"{name} has {w}x{h} frames; the model was trained on {model.frame_shape[1]}x{model.frame_shape[0]}")
    return tour


def _size(tour) -> tuple[int, int]:
    if "width" in tour.meta:
        return int(tour.meta["width"]), int(tour.meta["height"])
    f = tour[0][0] if tour._files is not None else next(iter(tour))[0]
    return f.shape[1], f.shape[0]


# ---------------------------------------------------------------------------- recognise
def recognize_tour(model, tour, progress: bool = True) -> tuple[list, float]:
    from tqdm.auto import tqdm

    stream = model.stream()
    out = []
    t_total = 0.0
    for frame, truth in tqdm(tour, total=len(tour), desc="recognise", unit="frame", disable=not progress):
        t = time.perf_counter()
        r = stream.step(frame)
        t_total += time.perf_counter() - t
        novel = float(np.mean(r.patch_distances > model.novelty_threshold_)) if model.novelty_threshold_ is not None else float("nan")
        out.append((truth, r, novel))
    return out, t_total / max(len(out), 1) * 1000


def cmd_recognize(model_path: str, source: str, out: str | None, force: bool = False) -> Path | None:
    if out is not None and Path(out).exists() and not force:
        raise FileExistsError(f"{out} exists; pass --force to overwrite it")
    model = load_model(model_path)
    tour = open_tour(source)
    results, ms = recognize_tour(model, tour)
    rows = [{"frame": t["frame"], "region": r.region, "best_distance": float(r.distances.min()), "novel_fraction": n, "distances": " ".join(f"{d:.4f}" for d in r.distances)} for t, r, n in results]
    if out is None:
        for row in rows:
            print(row["frame"], row["region"], f"{row['best_distance']:.4f}", f"{row['novel_fraction']:.3f}")
        return None
    p = Path(out)
    tmp = p.with_name(p.name + ".tmp")
    if p.suffix == ".json":
        tmp.write_text(json.dumps({"model": model_path, "source": source, "ms_per_frame": ms, "frames": rows}, indent=1))
    else:
        with open(tmp, "w", newline="") as f:
            wr = csv.DictWriter(f, fieldnames=list(rows[0]))
            wr.writeheader()
            wr.writerows(rows)
    tmp.replace(p)
    return p


# ---------------------------------------------------------------------------- evaluate
def score(model, tour, mapping: dict, by: str) -> dict:
    results, ms = recognize_tour(model, tour)
    return _scored([t for t, _, _ in results], [r for _, r, _ in results], results, mapping, by, ms)


def _scored(truths, recs, results, mapping, by, ms) -> dict:
    truth = [t[by] for t in truths]
    pred = [mapping.get(r.region, "?") for r in recs]
    table = ev.accuracy_table(pred, truth)
    cm, classes = ev.confusion_matrix(pred, truth)
    return {"table": table, "confusion": cm.tolist(), "classes": classes, "ms_per_frame": ms, "predicted": pred, "truth": truth, "results": results}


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


def region_mapping(model, train_tour, by: str) -> dict:
    """Region → label by majority overlap on the first training tour."""
    if "region_names" in model.info_:
        return dict(enumerate(model.info_["region_names"]))
    return ev.map_regions(list(model.training_regions(len(train_tour))), train_tour.column(by))


def cmd_evaluate(model_path: str, tours: Sequence[str], train_tour: str | None, report: str | None, force: bool, by: str) -> dict:
    model = load_model(model_path)
    trained = train_tour or (model.info_.get("trained_on") or [None])[0]
    if trained is None:
        raise HdlocError("the model does not say which tour it was trained on; pass --train-tour to map its regions to hallways")
    mapping = region_mapping(model, open_tour(trained, need_truth=True), by)
    out = {}
    for t in tours:
        tour = _check_size(open_tour(t, need_truth=True), t, model)
        s = score(model, tour, mapping, by)
        out[str(t)] = {k: v for k, v in s.items() if k not in ("predicted", "truth", "results")}
        _print_table(f"{t}", s["table"], by)
    if report:
        rep = _fresh_dir(Path(report), force)
        _write_json(rep / "metrics.json", {"format": "hdloc-metrics", "format_version": METRICS_VERSION, "model": model_path, "by": by, "mapping": {str(k): v for k, v in mapping.items()}, "tours": out})
    return out


def _print_table(title: str, table: dict, by: str) -> None:
    print(f"\n{title}")
    print(f"{by:<16} {'frames':>7} {'% correct':>10}")
    for name, e in table["per_label"].items():
        print(f"{name:<16} {e['frames']:>7} {100 * e['accuracy']:>9.1f}%")
    print(f"{'overall':<16} {sum(e['frames'] for e in table['per_label'].values()):>7} {100 * table['overall']:>9.1f}%")
    print(f"{'macro average':<16} {'':>7} {100 * table['macro']:>9.1f}%")


def _write_json(path: Path, data) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=_json_default))
    tmp.replace(path)


def _json_default(o):
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


# ---------------------------------------------------------------------------- novelty
def cmd_novelty(model_path: str | None, tours: Sequence[str], train_tour: str | None, report: str | None, force: bool, learn: bool = True, lighting: bool = True,
                save_model: str | None = None, monitor_path: str | None = None, save_monitor: str | None = None, split: bool = False) -> dict:
    """Novel objects and novel regions on each tour in turn, learned as they are found
    (:class:`~hdloc.NoveltyMonitor`, built from the model's training tour or loaded from
    ``monitor_path``); judged against ground truth when the tours carry it. With ``split``,
    after each tour the trained regions it shows should be two are split
    (:meth:`~hdloc.NoveltyMonitor.split_regions`; tours driving the training route)."""
    from tqdm.auto import tqdm

    from ..novelty.monitor import NoveltyMonitor

    for p in (save_model, save_monitor):
        if p is not None and Path(p).exists() and not force:
            raise FileExistsError(f"{p} exists; pass --force to overwrite it")
    if (model_path is None) == (monitor_path is None):
        raise HdlocError("give either --model (the monitor is built from its training tour) or --monitor (a saved one)")
    if split and not learn:
        raise HdlocError("--split changes the model; --no-learn promises not to: drop one of them")
    rep = _fresh_dir(Path(report), force) if report else None
    if monitor_path is not None:
        monitor = NoveltyMonitor.load(monitor_path)
        monitor.learn = learn
        model = monitor.model
        print(f"loaded {monitor}")
    else:
        model = load_model(model_path)
    trained = train_tour or (model.info_.get("trained_on") or [None])[0]
    if trained is None and monitor_path is None:
        raise HdlocError("the model does not say which tour it was trained on; pass --train-tour (the monitor remembers that tour's frames)")
    train = _check_size(open_tour(trained), trained, model) if trained is not None else None
    if monitor_path is None:
        t = time.perf_counter()
        print(f"remembering {len(train)} frames of {trained} ...", flush=True)
        monitor = NoveltyMonitor.fit(model, train.frames(), lighting=lighting, learn=learn, progress=True)
        print(f"{monitor} in {time.perf_counter() - t:.0f} s")
    # the regions the model had, by the training tour's hallways; learned ones by the hallway most of their frames came from
    names = region_mapping(model, train, "hallway") if train is not None and train.has_truth else {}
    names.update({int(k): v for k, v in model.info_.get("learned_hallways", {}).items()})  # a saved monitor's
    out: dict = {}
    for name in tours:
        tour = _check_size(open_tour(name), name, model)
        monitor.reset()
        rows, dets, shots, confirmed, t = [], [], [], {}, time.perf_counter()
        for frame, truth in tqdm(tour, total=len(tour), desc=f"novelty {Path(name).name}", unit="frame"):
            s = monitor.step(frame)
            rows.append({"frame": s.index, "region": s.region, "distance": s.match.distance, "over": s.match.distance > monitor.regions.threshold, "event": s.region_event,
                         "objects": [{"track": o.track_id, "bbox": list(o.bbox), "cells": o.n_cells, "confirmed": o.confirmed} for o in s.objects], "hallway": truth.get("hallway")})
            for o in s.objects:
                dets.append((s.index, o.track_id, o.cells, o.confirmed))
                if o.confirmed and o.track_id not in confirmed:
                    confirmed[o.track_id] = {"frame": s.index, "track": o.track_id, "bbox": list(o.bbox), "cells": o.n_cells}
                    if len(shots) < 24:  # a picture of each newly confirmed object (the first 24)
                        shots.append((s.index, o, frame.copy()))
        learned = monitor.finish()
        ms = (time.perf_counter() - t) / max(len(tour), 1) * 1000
        res = {
            "frames": len(tour), "ms_per_frame": ms, "region_threshold": monitor.regions.threshold, "object_threshold": monitor.objects.threshold,
            "events": [{"start": e.start, "declared": e.declared, "end": e.end, "kind": e.kind} for e in monitor.events + monitor.splits],
            "confirmed_objects": list(confirmed.values()),
            "learned_objects": len(monitor.learned_objects), "deferred_objects": len(monitor.deferred_objects),
            "learned_regions": list(monitor.learned_regions), "finished_regions": learned,
        }
        if tour.has_truth and train is not None and train.has_truth:
            res["truth"] = _novelty_truth(tour, train, rows, dets, monitor)
            learned_from = {}
            for k, r in monitor.learned_frames:
                learned_from.setdefault(r, []).append(rows[k]["hallway"])
            _name_regions(model, names, learned_from)
            res["recognition"] = ev.accuracy_table([names.get(r["region"], "?") for r in rows], [r["hallway"] for r in rows])
        if split:
            res["splits"] = _split_regions(monitor, tour, train, names)
        out[str(name)] = res
        _print_novelty(name, res)
        if rep is not None:
            _novelty_report(rep, Path(name).name, tour, rows, res, shots, monitor)
            _write_json(rep / f"{Path(name).name}.frames.json", rows)
    if save_model is not None:
        monitor.model.save(save_model)
        print(f"wrote the taught model to {save_model} ({monitor.model.n_regions} regions, {monitor.model.n_percepts} percepts)")
    if save_monitor is not None:
        monitor.save(save_monitor)
        print(f"wrote the monitor, with what it learned, to {save_monitor} (reuse it with --monitor)")
    if rep is not None:
        _write_json(rep / "novelty.json", {"format": "hdloc-novelty", "format_version": METRICS_VERSION, "model": model_path, "monitor": monitor_path, "train_tour": None if trained is None else str(trained), "learn": learn, "lighting": lighting, "tours": out})
        print(f"\nreport: {rep / 'report.md'}")
    return out


def _novelty_truth(tour, train, rows: list, dets: list, monitor, untrained_m: float = 3.0) -> dict:
    """Against the tour's ground truth: untrained stretches of at least 25 m (frames farther than
    ``untrained_m`` from every pose of the training tour, or in another world), one per hallway —
    declared, latency, false events; placed objects (when the tour has masks) — a confirmed
    track is true when the detection that confirmed it (what the monitor learns) lies on a placed
    object (at least 30% of its cells): ``benchmarks/bench_novelty.py``'s "at confirmation"."""
    halls = [r["hallway"] for r in rows]
    fpm = float(tour.meta.get("frames_per_metre", 1.0))
    if tour.meta.get("world") != train.meta.get("world"):
        novel = np.ones(len(rows), bool)
    else:
        seen = np.array([train.column("x"), train.column("y")], np.float64).T
        here = np.array([tour.column("x"), tour.column("y")], np.float64).T
        gap = np.min(np.linalg.norm(here[:, None, :] - seen[None, :, :], axis=2), axis=1)
        novel = gap > untrained_m
    labels = [h if n else None for h, n in zip(halls, novel)]
    stretches = ev.novel_stretches(labels, lambda h: h is not None, int(round(25 * fpm)))
    sc = ev.novel_region_scores(monitor.events, stretches, novel, len(halls))
    out = {"novel_stretches": [{"hallway": st[0], "start": st[1], "stop": st[2], "declared": p["declared"], "latency": p["latency"]} for st, p in zip(stretches, sc["stretches"])],
           "declared": sc["declared"], "n_stretches": sc["n_stretches"], "false_events": sc["false_events"]}
    try:
        og = tour.masks()["object_grid"]
    except ValueError:  # a tour written without masks
        return out
    judged: dict = {}  # confirmed track -> (the object id, or -1, under the detection that confirmed it; in an untrained place)
    for i, track, cells, conf in dets:
        if conf and track not in judged:
            ids = og[i][cells[:, 0], cells[:, 1]]
            ids = ids[ids >= 0]
            judged[track] = (int(np.bincount(ids).argmax()) if ids.size >= 0.3 * len(cells) else -1, bool(novel[i]))
    eligible = {int(v) for f in og for v in np.unique(f) if v >= 0 and (f == v).sum() >= monitor.objects.min_cells}
    majority = {t: o for t, (o, _) in judged.items()}
    # in an untrained place a "novel object" is mostly the place itself: judged apart
    known = {t: o for t, (o, untrained) in judged.items() if not untrained or o >= 0}
    true = {t: o for t, o in known.items() if o >= 0}
    out.update(objects_confirmed=len(majority), objects_in_untrained_places=len(majority) - len(known), objects_true=len(true),
               object_precision=len(true) / max(len(known), 1), object_recall=len(set(true.values()) & eligible) / len(eligible) if eligible else None,
               objects_eligible=len(eligible), false_tracks_per_100_trained_frames=100 * (len(known) - len(true)) / max(int((~novel).sum()), 1))
    return out


def _name_regions(model, names: dict, hallways: dict) -> None:
    """Name each new region by the hallway most of its frames (``hallways[region]``) lie in, and
    keep the names in the model's info (so a saved monitor keeps them)."""
    new = {r: max(set(v), key=v.count) for r, v in hallways.items()}
    names.update(new)
    model.info_["learned_hallways"] = model.info_.get("learned_hallways", {}) | {str(r): n for r, n in new.items()}


def _split_regions(monitor, tour, train, names: dict) -> list[dict]:
    """Split the regions ``tour`` shows should be two; a piece is named by its training frames' hallway."""
    cands = monitor.split_regions(tour.frames(), progress=True)
    hall = train.column("hallway") if train is not None and train.has_truth else None
    out = []
    for c in cands:
        edges = [c.training_start, *c.training_borders, c.training_end]
        if hall is not None:
            _name_regions(monitor.model, names, {r: list(hall[edges[k] : edges[k + 1]]) for k, r in enumerate(c.regions[1:], 1)})
        out.append({"region": c.region, "regions": c.regions, "tour_borders": list(c.borders), "training_borders": list(c.training_borders), "training_frames": [c.training_start, c.training_end]})
    return out


def _print_novelty(name: str, res: dict) -> None:
    if "recognition" in res:
        _print_table(f"{name}: recognised by the nearest remembered frames (a learned region counts as the hallway it was learned from)", res["recognition"], "hallway")
    print(f"\n{name}: {res['frames']} frames, {res['ms_per_frame']:.1f} ms/frame (reading the frames included)")
    for e in res["events"]:
        print(f"  novel region ({e['kind']}): frames {e['start']}–{'end' if e['end'] is None else e['end']}, declared at {e['declared']}")
    print(f"  confirmed objects: {len(res['confirmed_objects'])} (learned {res['learned_objects']}, deferred {res['deferred_objects']}); regions learned: {res['learned_regions']}")
    for sp in res.get("splits", []):
        print(f"  split region {sp['region']} (training frames {sp['training_frames'][0]}–{sp['training_frames'][1]}) at training frame(s) {sp['training_borders']} "
              f"(this tour's border(s) {sp['tour_borders']}): now regions {sp['regions']}")
    if "splits" in res and not res["splits"]:
        print("  no region to split")
    tr = res.get("truth")
    if tr:
        print(f"  untrained stretches >= 25 m declared: {tr['declared']}/{tr['n_stretches']}; false events: {tr['false_events']}")
        for st in tr["novel_stretches"]:
            print(f"    {st['hallway']:<10} frames {st['start']}–{st['stop']}: {'declared, latency ' + str(st['latency']) if st['declared'] else 'not declared'}")
        if "object_precision" in tr:
            rec = "n/a" if tr["object_recall"] is None else f"{tr['object_recall']:.2f}"
            print(f"  objects: {tr['objects_confirmed']} confirmed ({tr['objects_in_untrained_places']} in untrained places, not judged); in trained places precision {tr['object_precision']:.2f}, "
                  f"recall {rec} of {tr['objects_eligible']} placed, {tr['false_tracks_per_100_trained_frames']:.1f} false per 100 trained frames")


def _novelty_report(rep: Path, name: str, tour, rows: list, res: dict, shots: list, monitor) -> None:
    from ..evaluation import report as rp

    pics = []
    try:
        truth = [(st["start"], st["stop"]) for st in res.get("truth", {}).get("novel_stretches", [])]
        rp.plot_novelty_timeline(rep / f"{name}_timeline.png", [r["distance"] for r in rows], res["region_threshold"], [(e["start"], e["end"] if e["end"] is not None else len(rows)) for e in res["events"]], truth, [r["frame"] for r in rows if r["objects"]])
        pics.append(f"{name}_timeline.png")
    except Exception as exc:  # noqa: BLE001 - pictures are optional; say why they are missing
        print(f"note: timeline skipped ({exc})")
    if shots:
        rp.save_object_sheet(rep / f"{name}_objects.png", [f for _, _, f in shots], [o.bbox for _, o, _ in shots], monitor.model.config.features, [f"frame {i}, track {o.track_id}" for i, o, _ in shots])
        pics.append(f"{name}_objects.png")
    lines = [f"{res['frames']} frames, {res['ms_per_frame']:.1f} ms/frame. Novel regions: " + (", ".join(f"{e['start']}–{e['end']} ({e['kind']})" for e in res["events"]) or "none") + f". Confirmed objects: {len(res['confirmed_objects'])}."]
    tr = res.get("truth")
    if tr:
        lines.append(f"Untrained stretches of at least 25 m declared: {tr['declared']} of {tr['n_stretches']}; false events: {tr['false_events']}.")
        if "object_precision" in tr:
            lines.append(f"Objects in trained places: precision {tr['object_precision']:.2f}, recall {tr['object_recall'] if tr['object_recall'] is None else round(tr['object_recall'], 2)} of {tr['objects_eligible']} placed objects "
                         f"({tr['objects_in_untrained_places']} more confirmed in untrained places, not judged).")
    lines += [f"![{p}]({p})" for p in pics]
    md = rep / "report.md"
    prev = md.read_text() if md.exists() else "# Novelty\n"
    tmp = md.with_suffix(".tmp")
    tmp.write_text(prev + f"\n## {name}\n\n" + "\n\n".join(lines) + "\n")
    tmp.replace(md)


# ---------------------------------------------------------------------------- experiment
TRAIN_DAYS = (("sunny", 1), ("overcast", 2), ("evening", 3), ("sunny", 4))
TEST_DAY = ("cloudy", 9)


def _write_one(job):
    spec, out = job
    import sim_worlds

    return sim_worlds.write_tour(spec, out, progress=False)


def render_tours(jobs: list, workers: int = 2) -> list[Path]:
    """Write several tours, in ``workers`` processes (spawned: a forked process cannot render
    after its parent has), with a progress bar over the tours."""
    from tqdm.auto import tqdm

    if workers <= 1:
        return [_sim().write_tour(spec, out, progress=True) for spec, out in jobs]
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        return list(tqdm(pool.map(_write_one, jobs), total=len(jobs), desc="render tours", unit="tour"))


def cmd_experiment(out: str, quick: bool, force: bool, world: str, width: int, height: int, frames: int | None, by: str, seed: int, baselines: bool = True, workers: int = 2) -> dict:
    sim = _sim()
    if quick:
        width, height = 360, 240
    root = _fresh_dir(Path(out), force)
    t_start = time.perf_counter()
    timings: dict = {}
    tours = []
    t = time.perf_counter()
    jobs = []
    for k, (day, s) in enumerate(TRAIN_DAYS + (TEST_DAY,)):
        name = f"{'test' if k == len(TRAIN_DAYS) else f'train{k + 1}'}_{day}"
        jobs.append((sim.TourSpec(world=world, day=day, seed=s, width=width, height=height, frames=frames, masks=False), root / "tours" / name))
    tours = render_tours(jobs, workers)
    timings["render_tours_s"] = time.perf_counter() - t
    train_paths, test_path = tours[:-1], tours[-1]
    train0 = open_tour(train_paths[0], need_truth=True)
    test = open_tour(test_path, need_truth=True)
    cfg = LocationConfig.for_tour(len(train0), width, height)
    from ..features.extract import FeatureExtractor
    from ..comparison.baselines import GlobalHistogram, OrbBagOfWords, SeqSLAM

    base = [GlobalHistogram("mean"), GlobalHistogram("frame"), OrbBagOfWords(), SeqSLAM()] if baselines else []
    # one pass over the test tour: hdloc features and every baseline's descriptors
    t = time.perf_counter()
    ext = FeatureExtractor(cfg.features)
    test_feats, test_truth, test_desc, t_ext = [], [], [[] for _ in base], 0.0
    for frame, tr in test:
        t0 = time.perf_counter()
        test_feats.append(ext.extract(frame))
        t_ext += time.perf_counter() - t0
        test_truth.append(tr)
        for k, b in enumerate(base):
            test_desc[k].append(b.describe(frame))
    extract_ms = t_ext / len(test) * 1000
    timings["test_pass_s"] = time.perf_counter() - t
    columns: dict = {}
    t = time.perf_counter()
    model = train_location_model(train0.frames(), cfg, seed=seed, progress=True)
    timings["train_s"] = time.perf_counter() - t
    mapping = region_mapping(model, train0, by)
    model.save(root / "model_1tour.npz")
    import dataclasses

    from ..config import RecognitionConfig

    def normalised(m):
        """The variant the seed lacks: A_j divided by the number of percepts present."""
        m.config = dataclasses.replace(m.config, recognition=RecognitionConfig(normalize_by_present=True))
        try:
            return score_features(m, test_feats, test_truth, mapping, by, extract_ms)
        finally:
            m.config = dataclasses.replace(m.config, recognition=RecognitionConfig())

    scores = {1: score_features(model, test_feats, test_truth, mapping, by, extract_ms)}
    norm_scores = {1: normalised(model)}
    t = time.perf_counter()
    for p in train_paths[1:3]:
        model.update(open_tour(p).frames(), progress=True)
    timings["update_2_tours_s"] = time.perf_counter() - t
    scores[3] = score_features(model, test_feats, test_truth, mapping, by, extract_ms)
    norm_scores[3] = normalised(model)
    model.update(open_tour(train_paths[3]).frames(), progress=True)
    scores[4] = score_features(model, test_feats, test_truth, mapping, by, extract_ms)
    norm_scores[4] = normalised(model)
    model.save(root / "model_4tours.npz")
    for n, sc in scores.items():
        columns[f"hdloc, {n} tour{'s' if n > 1 else ''}"] = sc
    for n, sc in norm_scores.items():
        columns[f"hdloc normalised A_j, {n} tour{'s' if n > 1 else ''}"] = sc
    # the other variant: temporal smoothing
    columns["hdloc smoothed over 9 frames, 4 tours"] = score_features(model, test_feats, test_truth, mapping, by, extract_ms, smoothing=9)
    # oracle regions: the true hallways as regions, to separate discovery from recognition
    t = time.perf_counter()
    labels0 = train0.column(by)
    names = sorted(set(labels0))
    oracle = train_location_model(train0.frames(), cfg, seed=seed, progress=True, regions=[names.index(x) for x in labels0])
    for p in train_paths[1:]:
        tp = open_tour(p)
        oracle.update(tp.frames(), labels=[names.index(x) if x in names else 0 for x in tp.column(by)], progress=True)
    columns["hdloc, oracle regions, 4 tours"] = score_features(oracle, test_feats, test_truth, dict(enumerate(names)), by, extract_ms)
    timings["oracle_s"] = time.perf_counter() - t
    # baselines on the same splits (their training frames carry true labels: more supervision than hdloc)
    if base:
        t = time.perf_counter()
        train_labels, train_desc = [], [[] for _ in base]
        for p in train_paths:
            for frame, tr in open_tour(p):
                train_labels.append(tr[by])
                for k, b in enumerate(base):
                    train_desc[k].append(b.describe(frame))
        timings["baselines_describe_s"] = time.perf_counter() - t
        for k, b in enumerate(base):
            t = time.perf_counter()
            b.fit_described(train_desc[k], train_labels)
            fit_s = time.perf_counter() - t
            t = time.perf_counter()
            pred = [b.predict_described(d) for d in test_desc[k]]
            ms = (time.perf_counter() - t) / len(test) * 1000
            truth = [tr[by] for tr in test_truth]
            cm, classes = ev.confusion_matrix(pred, truth)
            columns[b.name] = {"table": ev.accuracy_table(pred, truth), "ms_per_frame": ms, "fit_s": fit_s, "confusion": cm.tolist(), "classes": classes, "predicted": pred, "truth": truth}
        # describing a frame is part of each baseline's per-frame cost
        t = time.perf_counter()
        for frame, _ in (test[i] for i in range(0, len(test), 10)):
            for k, b in enumerate(base):
                t0 = time.perf_counter()
                b.describe(frame)
                columns[b.name].setdefault("_describe", []).append(time.perf_counter() - t0)
        for b in base:
            columns[b.name]["ms_per_frame"] += float(np.mean(columns[b.name].pop("_describe"))) * 1000
    # borders and purity on the first training tour
    true_h = ev.true_transitions(train0.column("hallway"))
    true_s = ev.true_transitions(train0.column("stretch"))
    tol = 10
    borders = {"hallway": ev.border_scores(model.borders, _collapse(true_h, 5), tol), "stretch": ev.border_scores(model.borders, _collapse(true_s, 5), tol)}
    purity = ev.region_purity(list(model.frame_region_), labels0)  # the model was trained here: it has frame_region_
    timings["total_s"] = time.perf_counter() - t_start
    metrics = {
        "format": "hdloc-metrics", "format_version": METRICS_VERSION, "world": world, "resolution": [width, height], "by": by,
        "train_tours": [f"{d} (seed {s})" for d, s in TRAIN_DAYS], "test_tour": f"{TEST_DAY[0]} (seed {TEST_DAY[1]})",
        "n_frames": {"train": [len(open_tour(p)) for p in train_paths], "test": len(test)},
        "model": {"percepts": model.n_percepts, "regions": model.n_regions, "borders": model.borders.tolist(), "mapping": {str(k): v for k, v in mapping.items()}},
        "columns": {k: {"overall": v["table"]["overall"], "macro": v["table"]["macro"], "per_label": v["table"]["per_label"], "ms_per_frame": v["ms_per_frame"], "confusion": v["confusion"], "classes": v["classes"]} for k, v in columns.items()},
        "borders": borders, "border_tolerance_frames": tol, "purity": purity, "timings": timings,
        "notes": "Regions map to labels by majority overlap on the first training tour. Tours are split by day, never by frame. Baselines label their training frames with the true labels.",
    }
    _write_json(root / "metrics.json", metrics)
    _experiment_report(root, metrics, columns, model, train0, test, true_h, true_s, world, by)
    _print_experiment(metrics)
    print(f"\nreport: {root / 'report.md'}")
    return metrics


def _collapse(ts: list[int], gap: int) -> list[int]:
    """Merge transitions closer than ``gap`` frames (a label flickering at a corner) into the first."""
    out: list[int] = []
    for t in ts:
        if not out or t - out[-1] > gap:
            out.append(t)
    return out


def _print_experiment(m: dict) -> None:
    cols = list(m["columns"])
    hdl = [c for c in cols if c.startswith("hdloc, ") and "oracle" not in c]
    labels = list(m["columns"][hdl[0]]["per_label"])
    print(f"\nTable 4-3 ({m['world']}, {m['resolution'][0]}x{m['resolution'][1]}; trained on {', '.join(m['train_tours'])}; tested on {m['test_tour']})")
    head = f"{m['by']:<14}" + "".join(f"{c.replace('hdloc, ', ''):>12}" for c in hdl)
    print(head)
    for lab in labels:
        print(f"{lab:<14}" + "".join(f"{100 * m['columns'][c]['per_label'].get(lab, {'accuracy': 0})['accuracy']:>11.1f}%" for c in hdl))
    print(f"{'overall':<14}" + "".join(f"{100 * m['columns'][c]['overall']:>11.1f}%" for c in hdl))
    print(f"{'macro':<14}" + "".join(f"{100 * m['columns'][c]['macro']:>11.1f}%" for c in hdl))
    print(f"\n{'method':<44} {'overall':>8} {'macro':>8} {'ms/frame':>9}")
    for c in cols:
        v = m["columns"][c]
        print(f"{c:<44} {100 * v['overall']:>7.1f}% {100 * v['macro']:>7.1f}% {v['ms_per_frame']:>9.2f}")
    b = m["borders"]["hallway"]
    print(f"\nborders vs hallway changes (±{m['border_tolerance_frames']} frames): precision {b['precision']:.2f}, recall {b['recall']:.2f} ({b['matched']}/{b['true']}); detected {b['detected']}")


def _experiment_report(root: Path, m: dict, columns: dict, model, train0, test, true_h, true_s, world: str, by: str) -> None:
    from ..evaluation import report as rp

    pics = []
    try:
        rp.plot_change_curve(root / "change_curve.png", model.curve_, model.smoothed_curve_, model.borders, _collapse(true_h, 5), [t for t in _collapse(true_s, 5) if t not in true_h])
        best = max((c for c in columns if c.startswith("hdloc")), key=lambda c: columns[c]["table"]["overall"])
        cm = np.array(columns[best]["confusion"])
        rp.plot_confusion(root / "confusion.png", cm, columns[best]["classes"], f"{best}: {100 * columns[best]['table']['overall']:.1f}% overall")
        pics += ["change_curve.png", "confusion.png"]
    except Exception as exc:  # noqa: BLE001 - pictures are optional; say why they are missing
        print(f"note: plots skipped ({exc})")
    # the floor plan coloured by the recognised region of every test frame (Fig. 5-8)
    _sim()  # a clear error when sim_worlds is missing
    from sim_worlds.mapview import draw_map
    from sim_worlds.presets import world_floor

    import cv2

    res = columns["hdloc, 4 tours"]
    xy = np.array([[t["x"], t["y"]] for t, _, _ in res["results"]])
    regs = np.array([r.region for _, r, _ in res["results"]])
    palette = (np.array([colorsys_hsv(i / max(model.n_regions, 1)) for i in range(model.n_regions)]) * 255).astype(np.uint8)
    img = draw_map(world_floor(world), route=None, points=(xy, palette[regs]))
    ok = np.array([p == t for p, t in zip(res["predicted"], res["truth"])])
    img2 = draw_map(world_floor(world), route=None, points=(xy, np.where(ok[:, None], [40, 200, 40], [220, 40, 40])))
    cv2.imwrite(str(root / "map_regions.png"), cv2.cvtColor(np.vstack([img, img2]), cv2.COLOR_RGB2BGR))
    pics.append("map_regions.png")
    # sample frames beside their segmentations (Fig. 4-9)
    idx = np.linspace(0, len(test) - 1, 4).astype(int)
    cols = rp.percept_colours(model.percepts_)
    frames = [test[i][0] for i in idx]
    grids = [res["results"][i][1].labels for i in idx]
    caps = [f"frame {i}: {res['truth'][i]} -> {res['predicted'][i]}" for i in idx]
    rp.save_segmentation_samples(root / "segmentations.png", frames, grids, cols, caps)
    pics.append("segmentations.png")
    # the Markdown summary
    hdl = [c for c in m["columns"] if c.startswith("hdloc, ") and "oracle" not in c]
    labels = list(m["columns"][hdl[0]]["per_label"])
    t1 = "| " + by + " | " + " | ".join(c.replace("hdloc, ", "") for c in hdl) + " |\n|---|" + "---:|" * len(hdl) + "\n"
    for lab in labels:
        t1 += f"| {lab} | " + " | ".join(f"{100 * m['columns'][c]['per_label'].get(lab, {'accuracy': 0})['accuracy']:.1f}%" for c in hdl) + " |\n"
    t1 += "| **overall** | " + " | ".join(f"{100 * m['columns'][c]['overall']:.1f}%" for c in hdl) + " |\n"
    t1 += "| **macro average** | " + " | ".join(f"{100 * m['columns'][c]['macro']:.1f}%" for c in hdl) + " |\n"
    t2 = "| method | overall | macro | ms/frame |\n|---|---:|---:|---:|\n" + "".join(f"| {c} | {100 * v['overall']:.1f}% | {100 * v['macro']:.1f}% | {v['ms_per_frame']:.2f} |\n" for c, v in m["columns"].items())
    best_base = max((c for c in m["columns"] if not c.startswith("hdloc")), key=lambda c: m["columns"][c]["overall"], default=None)
    hd = m["columns"]["hdloc, 4 tours"]["overall"]
    verdict = ""
    if best_base is not None:
        bo = m["columns"][best_base]["overall"]
        verdict = f"The best baseline, **{best_base}**, scores {100 * bo:.1f}% against hdloc's {100 * hd:.1f}% with 4 tours: " + ("**the baseline beats hdloc here.**" if bo > hd else "hdloc is ahead.")
    b = m["borders"]
    t3 = "| against | detected | true | matched | precision | recall |\n|---|---:|---:|---:|---:|---:|\n" + "".join(f"| {k} changes | {v['detected']} | {v['true']} | {v['matched']} | {v['precision']:.2f} | {v['recall']:.2f} |\n" for k, v in b.items())
    sections = [
        ("", f"# hdloc experiment: {world}\n\nTrained on {', '.join(m['train_tours'])}; tested on {m['test_tour']}; frames {m['resolution'][0]}x{m['resolution'][1]}. "
             f"{m['model']['percepts']} percepts, {m['model']['regions']} regions (borders at frames {m['model']['borders']}). {m['notes']}"),
        ("Recognition per " + by + " (the seed's Table 4-3)", t1),
        ("Methods side by side", t2 + "\n" + verdict + "\n\nThe oracle column uses the true hallways as regions, separating discovery errors from recognition errors."),
        (f"Region borders on the first training tour (±{m['border_tolerance_frames']} frames)", t3 + "\n![perceptual change](change_curve.png)"),
        ("Pictures", "\n".join(f"![{p}]({p})" for p in pics)),
        ("Timings", "\n".join(f"- {k}: {v:.1f}" for k, v in m["timings"].items())),
    ]
    rp.write_markdown(root / "report.md", sections)


def colorsys_hsv(h: float) -> tuple[float, float, float]:
    import colorsys

    return colorsys.hsv_to_rgb(h, 0.8, 0.95)
