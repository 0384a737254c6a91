"""Reflections of distant lights on tours that mirror the thesis's experiment (Tables 5-1 to 5-3):
hallway H3 driven towards its window, and both ways, at 20 frames per foot. Detections are
judged against the geometric ground truth of where the window is mirrored in the floor.

The world is ``thesis_floor3_polished`` (waxed tiles: the window's mirror image is near-white, as
in the thesis's photographs) and the features fold low-saturation pixels onto one hue
(``achromatic_saturation``), so white lights and their mirror images share a percept. Two
detectors run on the same label grids: the thesis's rule (every percept, frame-to-frame tracks)
and ``ReflectionDetector.for_model`` (light-like percepts only, tracks kept over 1 ft gaps).
A detection is true when on average at least 30% of its cells are mirror cells.

Run: ``python benchmarks/bench_reflections.py [--width 720 --height 480]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np


def judge(det, grids, truth):
    hits: dict[int, list[float]] = {}
    t = time.perf_counter()
    for lab, tg in zip(grids, truth):
        for tid, b in det.step(lab).items():
            hits.setdefault(tid, []).append(float(tg[b.cells[:, 0], b.cells[:, 1]].mean()))
    ms = (time.perf_counter() - t) / len(grids) * 1000
    true = [tid for tid, h in hits.items() if np.mean(h) >= 0.3]
    return hits, true, [tid for tid in hits if tid not in true], ms


def _route_row(model, world: str, route: str, W: int, H: int, fpm: float):
    """One route's figures: the thesis's rule and ``for_model`` judged on the truth, and the percept classes."""
    import hdloc
    from sim_worlds import FEET, TourGenerator, TourSpec

    gen = TourGenerator(TourSpec(world=world, route=route, width=W, height=H, frames_per_metre=fpm))
    grid = model.config.features.grid_shape(H, W)
    grids, truth = [], []
    t = time.perf_counter()
    for i in range(len(gen)):
        frame, _, masks = gen.render(i)
        grids.append(model.recognize(frame).labels)
        truth.append(masks["reflection_grid"])
    t_rec = (time.perf_counter() - t) / len(gen) * 1000
    thesis_det = hdloc.reflections.ReflectionDetector(model.n_percepts, grid, fpm)
    ours = hdloc.reflections.ReflectionDetector.for_model(model, fpm)
    thesis_res, our_res = judge(thesis_det, grids, truth), judge(ours, grids, truth)
    pc = hdloc.reflections.PerceptClassifier(model.n_percepts, grid, long_frames=int(3 * fpm))
    for lab in grids:
        pc.step(lab)
    classes = pc.classify_all(min_length=int(fpm * FEET))  # tracks seen over at least 1 ft
    counts = {c: list(classes.values()).count(c) for c in hdloc.reflections.PERCEPT_CLASSES}
    details = {
        tid: (ours.reflections[tid].label, ours.reflections[tid].span, ours.reflections[tid].drift)
        for tid in our_res[0]
    }
    return route, len(gen), sum(int(tg.any()) for tg in truth), thesis_res, our_res, t_rec, counts, details


def _print_tables(rows) -> None:
    print("\nTable 5-1 (ours): reflections detected (the thesis's rule | for_model)")
    print(
        f"{'route':<12} {'frames':>7} {'with mirror':>12} {'detected':>13} {'true':>9} {'false':>9} "
        f"{'detector ms/frame':>19} {'recognition ms/frame':>21}"
    )
    for route, n, tf, sr, orr, t_rec, _, _ in rows:
        print(
            f"{route:<12} {n:>7} {tf:>12} {len(sr[0]):>6} | {len(orr[0]):<4} {len(sr[1]):>3} | {len(orr[1]):<3} "
            f"{len(sr[2]):>3} | {len(orr[2]):<3} {sr[3]:>8.2f} | {orr[3]:<8.2f} {t_rec:>21.1f}"
        )
    print("\nTable 5-2 (ours, for_model): details of the reflections detected")
    print(
        f"{'route':<12} {'percept':>7} {'frames tracked':>15} {'up/down drift':>14} {'left/right drift':>17} "
        f"{'mirror cells':>13}"
    )
    for route, *_, orr, _, _, det_rows in rows:
        for tid, (lab, span, (dr, dc)) in det_rows.items():
            print(f"{route:<12} {lab:>7} {span:>15} {dr:>14.1f} {dc:>17.1f} {np.mean(orr[0][tid]):>13.2f}")
    print("\nTable 5-3 (ours): percept classifications")
    print(
        f"{'route':<12} {'tracked':>8} {'percept (1)':>12} {'probably (2)':>13} {'prob. light (3)':>16} "
        f"{'aberration (4)':>15}"
    )
    for route, *_, counts, _ in rows:
        tot = sum(counts.values())
        g1 = counts["1a"] + counts["1b"]
        g2 = counts["2a"] + counts["2b"]
        g3 = sum(counts[k] for k in ("3a", "3b", "3c", "3d", "3e"))
        print(f"{route:<12} {tot:>8} {g1:>12} {g2:>13} {g3:>16} {counts['4']:>15}")


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--width", type=int, default=360)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--world", default="thesis_floor3_polished")
    p.add_argument(
        "--achromatic", type=float, default=0.15, help="FeatureConfig.achromatic_saturation (0: the thesis's binning)"
    )
    a = p.parse_args()
    import hdloc
    from sim_worlds import FEET, TourGenerator, TourSpec

    W, H = a.width, a.height
    g = TourGenerator(TourSpec(world=a.world, width=W, height=H))
    train = [g.render(i, False)[0] for i in range(len(g))]
    cfg = hdloc.LocationConfig.for_tour(len(train), W, H)  # as `hdloc train`, the hues folded as asked
    cfg = dataclasses.replace(
        cfg, features=dataclasses.replace(cfg.features, achromatic_saturation=a.achromatic or None)
    )
    model = hdloc.train_location_model(train, cfg)
    fpm = 20 / FEET
    print(f"model: {model}; world {a.world}; light-like percepts {hdloc.reflections.bright_percepts(model).tolist()}")
    _print_tables([_route_row(model, a.world, route, W, H, fpm) for route in ("window", "window_both")])


if __name__ == "__main__":
    main()
