"""A ladder of conditions that break recognisers: trained on the plain sunny centre-lane tour, tested on
each condition alone and on a few combinations, every method.

    python benchmarks/bench_conditions.py [--world thesis_floor3] [--frames N] [--width 360 --height 240]
        [--conditions plain lamps night lane lane-right reverse rig-low rig-tall night+lane-right reverse+rig-low
                      people clutter people+clutter crowd]
        [--methods places thesis seqslam orb histogram] [--out runs/bench_conditions] [--tours DIR]

Each condition is one cell of ``hdloc sweep --conditions`` (``hdloc.studies.sweep.run_cell``, run here
in one process): the training tour is the sunny day (seed 1) through the robot camera; the test tour
the sunny day (seed 2) under the condition (``hdloc.studies.sweep.CONDITIONS``: ``night`` — no daylight,
lamps off or flickering, the grey high-gain ``night`` camera; ``lamps`` — the same light through the
robot camera; ``lane``/``lane-right`` — 0.6 m off the centre line; ``reverse`` — the route the other
way round; ``rig-low``/``rig-tall`` — another robot's camera; ``people`` — 12 people walking the
hallways, ``crowd`` 40; ``clutter`` — carts, chairs, boxes and bins against the walls, placed anew by
the test tour's seed). Printed per method and condition: the accuracy per hallway overall, the worst
hallway's, and ms per test frame. Written to ``--out``: one JSON row per condition as it finishes (a
second call skips those), ``conditions.csv``, ``conditions.png`` (methods × conditions) and
``samples.png`` (one frame of each condition at the same place); ``--tours DIR``: the tour cache
(default ``OUT/tours``), so another run's tours serve again. ``--render-cost``: only what rendering
each condition's test tour costs beside the plain tour's. ``--gardens``: also each method on Gardens
Point's day_left -> day_right and day_right -> night_right at the same width, beside its ``lane`` and
``night`` rungs (how hard the world is against real footage).
``--frames N`` cuts both tours after N frames: the reversed tour then drives other hallways than the
training tour, so ``reverse`` is meaningful only on whole routes (the default).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
from pathlib import Path

import numpy as np

LADDER = (
    "plain",
    "lamps",
    "night",
    "lane",
    "lane-right",
    "reverse",
    "rig-low",
    "rig-tall",
    "night+lane-right",
    "reverse+rig-low",
    "people",
    "clutter",
    "people+clutter",
    "crowd",
)
METHODS = ("places", "thesis", "seqslam", "orb", "histogram")


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def run(a) -> list[dict]:
    """Every condition's row (run now, or read from an earlier call's file)."""
    from hdloc.studies.sweep import Cell, SweepConfig, run_cell

    config = SweepConfig(
        worlds=(a.world,),
        train_days=("sunny",),
        test_days=("sunny",),
        frames=a.frames,
        width=a.width,
        height=a.height,
        methods=tuple(a.methods),
        camera="robot",
        out=str(a.out),
        tours=None if a.tours is None else str(a.tours),
        conditions=tuple(a.conditions),
    )
    rows = []
    for cond in a.conditions:
        done = Path(a.out) / "rows" / f"{cond}__{config.settings_key}.json"
        if done.exists():
            rows.append(json.loads(done.read_text()))
            print(f"  {cond}: done before, read", flush=True)
        else:
            print(f"  {cond}: rendering its test tour (cached) and running {len(a.methods)} methods ...", flush=True)
            row = run_cell(config, Cell(a.world, "sunny", "sunny", 0, cond))
            done.parent.mkdir(parents=True, exist_ok=True)
            _write(done, json.dumps(row))
            rows.append(row)
        print(_line(rows[-1], a.methods), flush=True)
    return rows


def _line(r: dict, methods) -> str:
    cells = [
        f"{100 * r[f'{m}_accuracy']:5.1f} {100 * r[f'{m}_worst']:5.1f} {r[f'{m}_ms_per_frame']:6.1f}" for m in methods
    ]
    return f"{r['condition']:<18} " + "  ".join(cells)


def header(methods) -> str:
    top = f"{'':<18} " + "  ".join(f"{m:^18}" for m in methods)
    return top + "\n" + f"{'condition':<18} " + "  ".join(f"{'all':>5} {'worst':>5} {'ms':>6}" for _ in methods)


def write_csv(rows: list[dict], methods, out: Path) -> None:
    keys = ["condition"] + [f"{m}_{k}" for m in methods for k in ("accuracy", "worst", "ms_per_frame")]
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, keys, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    _write(out / "conditions.csv", buf.getvalue())


def pictures(rows: list[dict], a, out: Path) -> None:
    """``conditions.png``: accuracy per method and condition; ``samples.png``: the same place under each."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no pictures (pip install -e '.[scale]')")
        return
    from hdloc.studies.sweep import Cell, SweepConfig, cached_tour, tour_specs
    from hdloc.studies.tours import open_tour

    grid = np.array([[100 * r[f"{m}_accuracy"] for r in rows] for m in a.methods])
    fig, ax = plt.subplots(figsize=(1.1 * len(rows) + 2, 0.5 * len(a.methods) + 1.6))
    im = ax.imshow(grid, cmap="viridis", vmin=0, vmax=100, aspect="auto")
    for (i, j), v in np.ndenumerate(grid):
        ax.text(j, i, f"{v:.0f}", ha="center", va="center", color="white" if v < 60 else "black", fontsize=8)
    ax.set_xticks(range(len(rows)), [r["condition"] for r in rows], rotation=35, ha="right", fontsize=8)
    ax.set_yticks(range(len(a.methods)), a.methods, fontsize=8)
    ax.set_title(f"accuracy per hallway (%), trained on the plain sunny tour of {a.world}", fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.03)
    fig.tight_layout()
    fig.savefig(out / "conditions.png", dpi=110)
    plt.close(fig)
    config = SweepConfig(worlds=(a.world,), test_days=("sunny",), frames=a.frames, width=a.width, height=a.height)
    samples, place = [], None
    for r in rows:
        spec = tour_specs(config, Cell(a.world, "sunny", "sunny", 0, r["condition"]))[1]
        tour = open_tour(cached_tour(spec, a.tours or Path(a.out) / "tours"))
        xy = np.stack([np.asarray(tour.column("x"), float), np.asarray(tour.column("y"), float)], 1)
        turning = np.flatnonzero(np.asarray(tour.column("turning"), int))
        far = np.min(np.abs(np.arange(len(tour))[:, None] - turning[None]), 1, initial=10**6)  # frames from a corner
        d = np.where(far >= 5, 0.0, np.inf)  # driving along a hallway, not at a corner
        if place is None:  # a third of the way round the first condition's tour, mid-hallway; the others there
            place = xy[int(np.argmin(np.abs(np.arange(len(tour)) - len(tour) // 3) + np.where(far >= 15, 0.0, np.inf)))]
        samples.append((r["condition"], tour.frame(int(np.argmin(((xy - place) ** 2).sum(1) + d)))))
    fig, axes = plt.subplots(1, len(samples), figsize=(2.2 * len(samples), 1.9))
    for ax, (name, f) in zip(np.atleast_1d(axes), samples):
        ax.imshow(f)
        ax.set_title(name, fontsize=8)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / "samples.png", dpi=110)
    plt.close(fig)


def real_pairs(a, rows: list[dict]) -> None:
    """``--gardens``: how hard the world's rungs are beside real footage — the baselines and ``hdloc
    places`` on Gardens Point's day_left -> day_right (the other side of the path) and day_right ->
    night_right (night), resized to the ladder's width, recall@1 within ±3 frames, each beside the
    method's accuracy on the world's ``lane`` and ``night`` rungs (``rows``: this run's ladder) and the gap."""
    import warnings

    from _common import GARDENS_POINT, load_gardens_point

    from hdloc.comparison.baselines import GlobalHistogram, OrbBagOfWords, SeqSLAM
    from hdloc.recognition.places import PlaceRecognizer

    if not GARDENS_POINT.exists():
        print(f"\nGardens Point: {GARDENS_POINT} not found, skipped")
        return
    makers = {"places": None, "seqslam": SeqSLAM, "orb": OrbBagOfWords, "histogram": lambda: GlobalHistogram("frame")}
    seqs = {n: load_gardens_point(n, a.width) for n in ("day_left", "day_right", "night_right")}
    world = {r["condition"]: r for r in rows}
    pairs = (("lane", "day_left", "day_right"), ("night", "day_right", "night_right"))
    print(f"\nthe world's rungs beside Gardens Point at {a.width} px wide (world: accuracy per hallway; footage:")
    print("recall@1 within ±3 frames; gap = world - footage, in points):")
    print(f"  {'method':<10} " + "  ".join(f"{f'{c} / {r} -> {q}':<34}" for c, r, q in pairs))
    for m in [m for m in a.methods if m in makers]:
        cells = []
        for cond, ref, query in pairs:
            n = min(len(seqs[ref]), len(seqs[query]))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # night footage is grey: the recogniser says so
                if m == "places":
                    got = np.array([x.frame for x in PlaceRecognizer().fit(seqs[ref][:n]).match(seqs[query][:n])])
                else:
                    b = makers[m]().fit(seqs[ref][:n], list(range(n)))
                    got = np.array([b.predict(f) for f in seqs[query][:n]])
            real = 100 * np.mean(np.abs(got - np.arange(n)) <= 3)
            w = 100 * world[cond][f"{m}_accuracy"] if cond in world else float("nan")
            cells.append(f"{w:5.1f} vs {real:5.1f} (gap {w - real:+6.1f})")
        print(f"  {m:<10} " + "  ".join(f"{c:<34}" for c in cells), flush=True)


def render_cost(a) -> None:
    """ms a frame of rendering each condition's test tour (frame and ground truth, as a tour is written),
    beside the plain tour's: the tours take turns frame by frame over the same frame numbers
    (``_common.paired_ms``, medians)."""
    import dataclasses

    from _common import paired_ms

    from hdloc.studies.sweep import Cell, SweepConfig, tour_specs
    from sim_worlds import TourGenerator

    config = SweepConfig(worlds=(a.world,), test_days=("sunny",), frames=a.frames, width=a.width, height=a.height)
    conds = ["plain"] + [c for c in a.conditions if c != "plain"]
    gens = [
        TourGenerator(dataclasses.replace(tour_specs(config, Cell(a.world, "sunny", "sunny", 0, c))[1], masks=True))
        for c in conds
    ]
    n = min(len(g) for g in gens)
    frames = list(range(0, n, max(1, n // 100)))[:100]

    def renders(g):  # each call the next of ``frames`` (the warm-up call renders the first)
        order = iter([frames[0]] + frames)
        return lambda: g.render(next(order))

    ms = paired_ms([renders(g) for g in gens], len(frames))
    print(f"rendering, frame and truth, {a.width}x{a.height}, {len(frames)} frames of each tour (median):")
    for c, m in zip(conds, ms):
        print(f"  {c:<18} {m:6.1f} ms/frame  {m / ms[0]:5.2f}x plain")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--world", default="thesis_floor3")
    p.add_argument("--frames", type=int, default=None, help="frames per tour (default: the whole route)")
    p.add_argument("--width", type=int, default=360)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--conditions", nargs="+", default=list(LADDER))
    p.add_argument("--methods", nargs="+", default=list(METHODS))
    p.add_argument("--out", type=Path, default=Path("runs/bench_conditions"))
    p.add_argument("--tours", type=Path, default=None, help="the tour cache (default: OUT/tours), e.g. another run's")
    p.add_argument(
        "--render-cost", action="store_true", help="only the cost of rendering each condition beside the plain tour"
    )
    p.add_argument("--gardens", action="store_true", help="also the methods on Gardens Point beside the lane and night")
    a = p.parse_args()
    from hdloc.errors import HdlocError
    from hdloc.studies.sweep import parse_conditions

    try:
        parse_conditions(",".join(a.conditions))
    except HdlocError as e:
        sys.exit(f"error: {e}")
    if a.render_cost:
        render_cost(a)
        return
    a.out.mkdir(parents=True, exist_ok=True)
    print(f"{a.world} {a.width}x{a.height}: trained on the plain sunny tour, tested under each condition\n")
    print(header(a.methods), flush=True)
    rows = run(a)
    write_csv(rows, a.methods, a.out)
    pictures(rows, a, a.out)
    print(f"\nwrote {a.out}/conditions.csv, conditions.png, samples.png")
    if a.gardens:
        real_pairs(a, rows)


if __name__ == "__main__":
    main()
