"""Recognition ablation: each change to the place recogniser alone and all together, beside the
thesis's exact method, on (a) every ordered pair of days of the default world, (b) procedural
buildings, (c) the Gardens Point traversals, (d) the training tour re-encoded as JPEG.

    python benchmarks/bench_recognition.py [--tours DIR] [--size 360x240] [--buildings 11 23]

Tours are rendered once into ``--tours`` (default ``runs/bench_tours``) and reused. Per case:
overall and macro accuracy (per hallway), the worst hallway, ms/frame (features included);
Gardens Point: recall@1 (±3 frames); JPEG: the fraction of frames whose answer changes and
whether the monitor-free novelty test (a frame further than every training frame) fires.
Place recognisers are labelled by the training tour's hallways (the baselines' supervision);
the thesis's method by its discovered regions, mapped to hallways by majority overlap.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

import cv2
import numpy as np

import hdloc
from hdloc.comparison.baselines import SeqSLAM
from hdloc.config import PlaceConfig
from hdloc.evaluation import metrics as ev
from hdloc.recognition.places import PlaceRecognizer

PLAIN = PlaceConfig(white_balance=None, equalize_value=False, power=1.0, sequence="none")
VARIANTS = {
    "cells, plain": PLAIN,
    "+ white balance": dataclasses.replace(PLAIN, white_balance="grey_world"),
    "+ equalised value": dataclasses.replace(PLAIN, equalize_value=True),
    "+ sqrt (Hellinger)": dataclasses.replace(PLAIN, power=0.5),
    "+ soft bins": dataclasses.replace(PLAIN, soft=True),
    "+ HMM filter": dataclasses.replace(PLAIN, sequence="hmm"),
    "all (default)": PlaceConfig(),
    "all + soft bins": PlaceConfig(soft=True),
    "all, single frames": PlaceConfig(sequence="none"),
    "all + mirror": PlaceConfig(mirror=True),
    "mirror, single frames": PlaceConfig(mirror=True, sequence="none"),
    "all + shift 1": PlaceConfig(shift=1),
    "shift 1, single frames": PlaceConfig(shift=1, sequence="none"),
    "all, grey thumbnails": PlaceConfig(grey="thumbnail"),
    "thumbnails, single": PlaceConfig(grey="thumbnail", sequence="none"),
}
DAYS = (("sunny", 1), ("overcast", 2), ("evening", 3), ("cloudy", 9))


def render(world: str, day: str, seed: int, size, root: Path):
    from sim_worlds import TourSpec, read_tour, write_tour

    out = root / f"{world}_{day}_{seed}_{size[0]}x{size[1]}"
    if not (out / "meta.json").exists():
        write_tour(TourSpec(world=world, day=day, seed=seed, width=size[0], height=size[1], masks=False), out)
    t = read_tour(out)
    return list(t.frames()), t.column("hallway")


def score_places(cfg, train, test) -> dict:
    (tf, th), (qf, qh) = train, test
    names = sorted(set(th))
    rec = PlaceRecognizer(cfg).fit(tf, [names.index(h) for h in th])
    t = time.perf_counter()
    pred = [names[m.label] for m in rec.match(qf)]
    ms = (time.perf_counter() - t) / len(qf) * 1000
    return ev.accuracy_table(pred, qh) | {"ms": ms}


def score_thesis(train, test, size) -> dict:
    (tf, th), (qf, qh) = train, test
    model = hdloc.train_location_model(tf, hdloc.LocationConfig.for_tour(len(tf), *size), seed=0)
    mapping = ev.map_regions(list(model.training_regions(len(tf))), th)
    stream = model.stream()
    t = time.perf_counter()
    pred = [mapping.get(stream.step(f).region, "?") for f in qf]
    ms = (time.perf_counter() - t) / len(qf) * 1000
    return ev.accuracy_table(pred, qh) | {"ms": ms}


def row(name: str, r: dict) -> str:
    worst = min(r["per_label"].items(), key=lambda kv: kv[1]["accuracy"])
    return (
        f"  {name:<22} {100 * r['overall']:>7.1f}% {100 * r['macro']:>7.1f}% "
        f"{worst[0]:>5} {100 * worst[1]['accuracy']:>5.1f}% {r['ms']:>8.2f}"
    )


def world_pairs(tours: dict, size, with_thesis: bool) -> dict:
    """(a)/(b): every ordered pair of days; a table per variant, averaged over the pairs."""
    pairs = [(a, b) for a in tours for b in tours if a != b]
    sums: dict = {}
    for a, b in pairs:
        print(f"\n{a} -> {b}:   overall   macro  worst hallway  ms/frame")
        res = {"thesis A_j": score_thesis(tours[a], tours[b], size)} if with_thesis else {}
        res |= {name: score_places(cfg, tours[a], tours[b]) for name, cfg in VARIANTS.items()}
        for name, r in res.items():
            print(row(name, r))
            sums.setdefault(name, []).append(r["overall"])
    print(
        f"\nmean over the {len(pairs)} ordered pairs: "
        + ", ".join(f"{k} {100 * np.mean(v):.1f}%" for k, v in sums.items())
    )
    print("worst pair: " + ", ".join(f"{k} {100 * np.min(v):.1f}%" for k, v in sums.items()))
    return sums


def gardens_point(width: int = 480) -> None:
    """(c): recall@1 within ±3 frames, the reference's frame i being the query's frame i."""
    from _common import GARDENS_POINT, load_gardens_point

    if not GARDENS_POINT.exists():
        print(f"\n(c) Gardens Point: {GARDENS_POINT} not found, skipped")
        return

    seqs = {n: load_gardens_point(n, width) for n in ("day_left", "day_right", "night_right")}
    for ref, query in (("day_left", "day_right"), ("day_right", "night_right"), ("day_left", "night_right")):
        n = min(len(seqs[ref]), len(seqs[query]))
        print(f"\n(c) Gardens Point {ref} -> {query} ({n} frames, {width} px wide): recall@1 (±3)   ms/frame")
        for name, cfg in VARIANTS.items():
            rec = PlaceRecognizer(cfg).fit(seqs[ref][:n])
            t = time.perf_counter()
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                got = np.array([m.frame for m in rec.match(seqs[query][:n])])
            ms = (time.perf_counter() - t) / n * 1000
            print(f"  {name:<22} {np.mean(np.abs(got - np.arange(n)) <= 3):>8.3f} {ms:>16.2f}")
        seq = SeqSLAM().fit(seqs[ref][:n], list(range(n)))  # the best baseline, on the same frames
        t = time.perf_counter()
        got = np.array([seq.predict(f) for f in seqs[query][:n]])
        ms = (time.perf_counter() - t) / n * 1000
        print(f"  {'SeqSLAM-style':<22} {np.mean(np.abs(got - np.arange(n)) <= 3):>8.3f} {ms:>16.2f}")


def jpeg_copy(frame: np.ndarray, quality: int) -> np.ndarray:
    """An RGB frame through JPEG at ``quality`` (OpenCV's encoder, 4:2:0 chroma) and back."""
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])
    return cv2.cvtColor(cv2.imdecode(buf, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def jpeg(train, size) -> None:
    """(d): the training tour re-encoded as JPEG: frames whose answer changes."""
    frames, halls = train
    names = sorted(set(halls))
    model = hdloc.train_location_model(frames, hdloc.LocationConfig.for_tour(len(frames), *size), seed=0)
    for q in (95, 75):
        enc = [jpeg_copy(f, q) for f in frames]
        base = [r.region for r in (model.recognize(f) for f in frames)]
        changed = np.mean([model.recognize(e).region != b for e, b in zip(enc, base)])
        print(f"\n(d) JPEG q{q} of the training tour: frames whose answer changes")
        print(f"  {'thesis A_j':<22} {100 * changed:>6.1f}%")
        for name, cfg in VARIANTS.items():
            rec = PlaceRecognizer(cfg).fit(frames, [names.index(h) for h in halls])
            a = [m.label for m in rec.match(frames)]
            b = [m.label for m in rec.match(enc)]
            sims = [rec.similarities(rec.describe(e)).max() for e in enc[::10]]
            changed = 100 * np.mean(np.array(a) != np.array(b))
            print(f"  {name:<22} {changed:>6.1f}%   (min similarity to the tour {min(sims):.3f})")


def stream_ms(step, frames) -> float:
    """Median ms of ``step(frame)`` over a stream of frames, in order (the filters keep state)."""
    ts = []
    for f in frames:
        t = time.perf_counter()
        step(f)
        ts.append(time.perf_counter() - t)
    return 1000 * float(np.median(ts[1:]))


def speed(root: Path) -> None:
    """Speed at the thesis's 720x480: remembering a tour, streaming (features included), beside
    the thesis's training and recognition on the same frames, with peak memory."""
    import tracemalloc

    train = render("thesis_floor3", "sunny", 1, (720, 480), root)[0]
    test = render("thesis_floor3", "cloudy", 9, (720, 480), root)[0][:200]
    print(f"\n(e) speed at 720x480 ({len(train)} training frames, {len(test)} streamed)")
    tracemalloc.start()
    t = time.perf_counter()
    rec = PlaceRecognizer().fit(train)
    fit_s = time.perf_counter() - t
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    step_ms = stream_ms(rec.step, test)
    shifted = PlaceRecognizer(PlaceConfig(shift=1)).fit(train)  # the option for views from a lane over
    shift_ms = stream_ms(shifted.step, test)
    t = time.perf_counter()
    model = hdloc.train_location_model(train, hdloc.LocationConfig.for_tour(len(train), 720, 480), seed=0)
    train_s = time.perf_counter() - t
    thesis_ms = stream_ms(model.stream().step, test)
    print(f"  {'':<34} {'ms/frame':>9} {'frames/s':>9}")
    print(f"  {'PlaceRecognizer.step':<34} {step_ms:>9.2f} {1000 / step_ms:>9.1f}")
    print(f"  {'PlaceRecognizer(shift=1).step':<34} {shift_ms:>9.2f} {1000 / shift_ms:>9.1f}")
    print(f"  {'thesis model.stream().step':<34} {thesis_ms:>9.2f} {1000 / thesis_ms:>9.1f}   (baseline)")
    print(f"  remembering {len(train)} frames: {fit_s:.1f} s (peak {peak:.0f} MiB traced)")
    print(f"  the thesis's training on them: {train_s:.1f} s (baseline)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tours", default="runs/bench_tours")
    p.add_argument("--size", default="360x240")
    p.add_argument("--buildings", type=int, nargs="*", default=[11, 23])
    p.add_argument("--no-thesis", action="store_true", help="skip the thesis's method (its training is the slow part)")
    p.add_argument("--only", choices=("world", "buildings", "gardens", "jpeg", "speed"), nargs="*", default=None)
    a = p.parse_args()
    size = tuple(int(v) for v in a.size.split("x"))
    root = Path(a.tours)
    root.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("MUJOCO_GL", "egl")
    t0 = time.perf_counter()
    parts = set(a.only or ("world", "buildings", "gardens", "jpeg", "speed"))
    if "world" in parts:
        print(f"(a) the default world, {size[0]}x{size[1]}, every ordered pair of days")
        tours = {f"{d}{s}": render("thesis_floor3", d, s, size, root) for d, s in DAYS}
        world_pairs(tours, size, not a.no_thesis)
    for b in a.buildings if "buildings" in parts else ():
        print(f"\n(b) procedural building {b}: sunny <-> cloudy")
        pair = {f"{d}{s}": render(f"procedural-{b}", d, s, size, root) for d, s in DAYS[::3]}
        world_pairs(pair, size, not a.no_thesis)
    if "gardens" in parts:
        gardens_point()
    if "jpeg" in parts:
        jpeg(render("thesis_floor3", "sunny", 1, size, root), size)
    if "speed" in parts:
        speed(root)
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
