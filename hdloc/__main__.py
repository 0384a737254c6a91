"""``hdloc`` command line: a thin layer over the library.

``hdloc experiment`` (the main job so far): on the built-in default world it renders a
training tour and a held-out tour on another day, trains a location model on the first,
recognises every frame of the second and prints per-hallway accuracy. Regions are mapped to
hallways by majority overlap on the training tour.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter, defaultdict


def _render(world: str, day: str, seed: int, width: int, height: int, frames: int | None):
    try:
        from sim_worlds import TourGenerator, TourSpec
    except ImportError as exc:  # pragma: no cover - sim_worlds ships with hdloc
        raise SystemExit(f"hdloc experiment needs the sim_worlds package: {exc}")
    from tqdm.auto import tqdm

    g = TourGenerator(TourSpec(world=world, day=day, seed=seed, width=width, height=height, frames=frames))
    out, truth = [], []
    for i in tqdm(range(len(g)), desc=f"render {day} tour", unit="frame"):
        f, t, _ = g.render(i, with_truth=False)
        out.append(f)
        truth.append(t)
    g.close()
    return out, truth


def experiment(a: argparse.Namespace) -> int:
    import numpy as np

    from . import LocationConfig, PerceptConfig, train_location_model

    w, h = (360, 240) if a.quick else (a.width, a.height)
    t0 = time.perf_counter()
    train, train_truth = _render(a.world, a.train_day, 1, w, h, a.frames)
    test, test_truth = _render(a.world, a.test_day, 2, w, h, a.frames)
    t_render = time.perf_counter() - t0
    n_patches = ((h - 15) // 10 + 1) * ((w - 15) // 10 + 1) * len(train)
    # the seed's 1,000-member pruning suits 600 frames at 720x480; scale it for other sizes
    min_size = 1000 if n_patches >= 1_500_000 else max(50, int(1000 * n_patches / 2_002_200))
    cfg = LocationConfig(percepts=PerceptConfig(min_cluster_size=min_size))
    t0 = time.perf_counter()
    model = train_location_model(train, cfg, seed=a.seed, progress=True)
    t_train = time.perf_counter() - t0
    key = "stretch" if a.by == "stretch" else "hallway"
    maj = {}
    for j in range(model.n_regions):
        hs = [t[key] for t, r in zip(train_truth, model.frame_region_) if r == j]
        maj[j] = Counter(hs).most_common(1)[0][0]
    t0 = time.perf_counter()
    pred = [maj[model.recognize(f).region] for f in test]
    ms = (time.perf_counter() - t0) / len(test) * 1000
    per = defaultdict(lambda: [0, 0])
    for p, t in zip(pred, test_truth):
        per[t[key]][0] += p == t[key]
        per[t[key]][1] += 1
    print(f"\n{model}; borders at frames {model.borders.tolist()}")
    print("regions -> " + ", ".join(f"{j}:{v}" for j, v in maj.items()))
    print(f"\ntrained on a {a.train_day} tour, tested on a {a.test_day} tour of {a.world} ({w}x{h}, {len(test)} frames)")
    print(f"{key:<14} {'frames':>7} {'% correct':>10}")
    for name in sorted(per):
        c, n = per[name]
        print(f"{name:<14} {n:>7} {100 * c / n:>9.1f}%")
    overall = sum(c for c, _ in per.values()) / sum(n for _, n in per.values())
    macro = float(np.mean([c / n for c, n in per.values()]))
    print(f"{'overall':<14} {len(test):>7} {100 * overall:>9.1f}%")
    print(f"{'macro average':<14} {'':>7} {100 * macro:>9.1f}%")
    print(f"\ntimes: render {t_render:.1f} s, train {t_train:.1f} s, recognise {ms:.2f} ms/frame")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="hdloc", description="Appearance-based indoor location recognition (Costello, 2011).")
    sub = p.add_subparsers(dest="cmd", required=True)
    e = sub.add_parser("experiment", help="train on one day's tour of the default world, recognise another day's")
    e.add_argument("--world", default="seed_floor3")
    e.add_argument("--train-day", default="sunny")
    e.add_argument("--test-day", default="cloudy")
    e.add_argument("--width", type=int, default=720)
    e.add_argument("--height", type=int, default=480)
    e.add_argument("--frames", type=int, default=None, help="frames per tour (default: the whole loop, ~615)")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--by", choices=("hallway", "stretch"), default="hallway")
    e.add_argument("--quick", action="store_true", help="360x240 frames (about 2 minutes)")
    a = p.parse_args(argv)
    try:
        return experiment(a)
    except (ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
