"""Reflections of distant lights on tours that mirror the seed's experiment (Tables 5-1 to 5-3):
hallway H3 driven towards its window, and both ways, at 20 frames per foot. Detections are
judged against the geometric ground truth of where the window is mirrored in the floor.

Run: ``python benchmarks/bench_reflections.py [--width 360 --height 240]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--width", type=int, default=360)
    p.add_argument("--height", type=int, default=240)
    a = p.parse_args()
    import hdloc
    from sim_worlds import FEET, TourGenerator, TourSpec

    W, H = a.width, a.height
    g = TourGenerator(TourSpec(width=W, height=H))
    train = [g.render(i, False)[0] for i in range(len(g))]
    n_p = len(train) * ((H - 15) // 10 + 1) * ((W - 15) // 10 + 1)
    model = hdloc.train_location_model(train, hdloc.LocationConfig(percepts=hdloc.PerceptConfig(min_cluster_size=max(20, int(1000 * n_p / 2_002_200)))))
    print(f"model: {model}")
    fpm = 20 / FEET
    rows = []
    for route in ("window", "window_both"):
        gen = TourGenerator(TourSpec(route=route, width=W, height=H, frames_per_metre=fpm))
        grid = model.config.features.grid_shape(H, W)
        det = hdloc.ReflectionDetector(model.n_percepts, grid, fpm)
        pc = hdloc.PerceptClassifier(model.n_percepts, grid, long_frames=int(3 * fpm))
        t = time.perf_counter()
        truth_frames = 0
        track_hits: dict[int, list[float]] = {}
        labels_of: dict[int, int] = {}
        for i in range(len(gen)):
            frame, truth, masks = gen.render(i)
            r = model.recognize(frame)
            refl = det.step(r.labels)
            pc.step(r.labels)
            tg = masks["reflection_grid"]
            truth_frames += int(tg.any())
            for tid, b in refl.items():
                track_hits.setdefault(tid, []).append(float(tg[b.cells[:, 0], b.cells[:, 1]].mean()))
                labels_of[tid] = b.label
        dt = time.perf_counter() - t
        true_tracks = [tid for tid, h in track_hits.items() if np.mean(h) >= 0.3]
        false_tracks = [tid for tid, h in track_hits.items() if np.mean(h) < 0.3]
        classes = pc.classify_all(min_length=int(fpm * FEET))  # tracks seen over at least 1 ft
        counts = {c: list(classes.values()).count(c) for c in hdloc.PERCEPT_CLASSES}
        rows.append((route, len(gen), truth_frames, len(track_hits), len(true_tracks), len(false_tracks), dt / len(gen) * 1000, counts, {tid: (labels_of[tid], det.reflections[tid].length, det.reflections[tid].drift) for tid in track_hits}))
    print("\nTable 5-1 (ours): reflections detected")
    print(f"{'route':<12} {'frames':>7} {'with mirror':>12} {'detected':>9} {'true':>5} {'false':>6} {'ms/frame':>9}")
    for route, n, tf, nd, nt, nf, ms, _, _ in rows:
        print(f"{route:<12} {n:>7} {tf:>12} {nd:>9} {nt:>5} {nf:>6} {ms:>9.1f}")
    print("\nTable 5-2 (ours): details of the reflections detected")
    print(f"{'route':<12} {'percept':>7} {'frames tracked':>15} {'up/down drift':>14} {'left/right drift':>17}")
    for route, *_, det_rows in rows:
        for tid, (lab, length, (dr, dc)) in det_rows.items():
            print(f"{route:<12} {lab:>7} {length:>15} {dr:>14.1f} {dc:>17.1f}")
    print("\nTable 5-3 (ours): percept classifications")
    print(f"{'route':<12} {'tracked':>8} {'percept (1)':>12} {'probably (2)':>13} {'prob. light (3)':>16} {'aberration (4)':>15}")
    for route, *_, counts, _ in rows:
        tot = sum(counts.values())
        g1 = counts["1a"] + counts["1b"]
        g2 = counts["2a"] + counts["2b"]
        g3 = sum(counts[k] for k in ("3a", "3b", "3c", "3d", "3e"))
        print(f"{route:<12} {tot:>8} {g1:>12} {g2:>13} {g3:>16} {counts['4']:>15}")


if __name__ == "__main__":
    main()
