"""Novel objects and novel regions judged against the simulated world's ground truth (issue:
novelty). Train on a sunny loop; then
- objects: a cloudy loop with placed objects — object-level precision and recall (objects that
  cover at least ``min_cells`` grid cells), and false alarms per 100 frames on the same loop
  without objects;
- regions: the extensions route of the default floor (X1, X2 untrained), seed_floor2 and
  other_building — recall of untrained stretches, false declarations on trained ones, latency.

Run: ``python benchmarks/bench_novelty.py [--width 360 --height 240]``.
"""

from __future__ import annotations

import argparse

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--width", type=int, default=360)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--multiplier", type=float, default=1.0, help="eq. 5.6 spread multiplier")
    a = p.parse_args()
    import hdloc
    from sim_worlds import ObjectPlacement, TourGenerator, TourSpec

    W, H = a.width, a.height
    g = TourGenerator(TourSpec(width=W, height=H, seed=1))
    train = [g.render(i, False)[0] for i in range(len(g))]
    n_p = len(train) * ((H - 15) // 10 + 1) * ((W - 15) // 10 + 1)
    model = hdloc.train_location_model(train, hdloc.LocationConfig(percepts=hdloc.PerceptConfig(min_cluster_size=max(20, int(1000 * n_p / 2_002_200)))))
    print(f"model: {model}; novelty threshold {model.novelty_threshold_:.3f}, region threshold {model.region_threshold_:.3f}")
    objects = (ObjectPlacement("cone", 12, 0.4), ObjectPlacement("ball", 40, -0.5), ObjectPlacement("bin", 60.6, 12), ObjectPlacement("chair", 45, 29.5), ObjectPlacement("poster", 20, 31.2), ObjectPlacement("furniture", 0.3, 15))
    det = hdloc.NovelObjectDetector(model, hdloc.NoveltyConfig(multiplier=a.multiplier))
    min_cells = det.min_cells
    tp = fn = fp = 0
    gen = TourGenerator(TourSpec(width=W, height=H, seed=2, day="cloudy", objects=objects))
    for i in range(len(gen)):
        frame, truth, masks = gen.render(i)
        og = masks["object_grid"]
        big = [o for o in np.unique(og) if o >= 0 and (og == o).sum() >= min_cells]
        found = det.detect(model.recognize(frame).patch_distances)
        hit = set()
        for obj in found:
            ids = og[obj.cells[:, 0], obj.cells[:, 1]]
            ids = ids[ids >= 0]
            if ids.size and np.bincount(ids).argmax() in big and (ids.size / obj.n_cells) >= 0.3:
                hit.add(int(np.bincount(ids).argmax()))
            else:
                fp += 1
        tp += len(hit)
        fn += len(set(big) - hit)
    clean = TourGenerator(TourSpec(width=W, height=H, seed=3, day="cloudy"))
    false = sum(len(det.detect(model.recognize(clean.render(i, False)[0]).patch_distances)) for i in range(len(clean)))
    print(f"\nnovel objects (object-level, per frame; threshold {det.threshold:.3f} = eq. 5.6 with multiplier {a.multiplier})")
    print(f"  precision {tp / max(tp + fp, 1):.2f}, recall {tp / max(tp + fn, 1):.2f} (tp {tp}, fp {fp}, fn {fn}); false objects per 100 unchanged frames: {100 * false / len(clean):.1f}")
    print("\nnovel regions")
    print(f"  {'tour':<30} {'untrained stretches':>20} {'declared':>9} {'false on trained':>17} {'latency (frames)':>17}")
    for name, spec in (("seed_floor3 extensions", TourSpec(width=W, height=H, route="extensions", seed=4)), ("seed_floor2", TourSpec(world="seed_floor2", width=W, height=H, seed=4)), ("other_building", TourSpec(world="other_building", width=W, height=H, seed=4))):
        gen = TourGenerator(spec)
        nr = hdloc.NovelRegionDetector.for_model(model)
        novel_truth = []
        for i in range(len(gen)):
            frame, truth, _ = gen.render(i, False)
            nr.step(model.recognize(frame))
            novel_truth.append(spec.world != "seed_floor3" or truth["hallway"] not in {"H1", "H2", "H3", "H4", "H5", "H6"})
        novel_truth = np.array(novel_truth)
        # untrained stretches: runs of novel frames at least 25 m long
        runs, start = [], None
        for i, v in enumerate(np.append(novel_truth, False)):
            if v and start is None:
                start = i
            if not v and start is not None:
                if (i - start) / spec.frames_per_metre >= 25:
                    runs.append((start, i))
                start = None
        declared, lat = 0, []
        for s0, s1 in runs:
            ev = [e for e in nr.events if s0 <= e.start < s1]
            if ev:
                declared += 1
                lat.append(ev[0].frames[min(len(ev[0].frames), nr.min_frames) - 1] - s0)  # when it was declared
        false_decl = sum(1 for e in nr.events if not novel_truth[e.start])
        print(f"  {name:<30} {len(runs):>20} {declared:>9} {false_decl:>17} {np.mean(lat) if lat else float('nan'):>17.1f}")


if __name__ == "__main__":
    main()
