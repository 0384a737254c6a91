"""Novel objects and novel regions judged against the simulated world's ground truth (issue:
novelty). Train on a sunny loop; then
- objects: a cloudy loop with placed objects — object-level precision and recall (objects that
  cover at least ``min_cells`` grid cells), and false alarms per 100 frames on the same loop
  without objects;
- regions: the extensions route of the default floor (X1, X2 untrained), seed_floor2 and
  other_building — recall of untrained stretches, false declarations on trained ones, latency.

Objects are scored two ways on the same frames: the seed's ``D_p`` (distance to the nearest
percept mean, eq. 5.6 threshold from the model) and ``PatchMemory`` (distance to the nearest
remembered training patch, eq. 5.6 on held-out training frames), each at its multiplier.

Run: ``python benchmarks/bench_novelty.py [--width 360 --height 240]``.
"""

from __future__ import annotations

import argparse
import copy
import time
from dataclasses import replace

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--width", type=int, default=360)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--multiplier", type=float, default=1.0, help="eq. 5.6 spread multiplier for D_p")
    p.add_argument("--memory-multiplier", type=float, default=3.0, help="eq. 5.6 spread multiplier for the patch memory")
    p.add_argument("--radius", type=float, default=0.5, help="PatchMemory radius")
    p.add_argument("--achromatic", type=float, default=0.0, help="FeatureConfig.achromatic_saturation of the model (0: the seed's binning)")
    a = p.parse_args()
    import hdloc
    from sim_worlds import ObjectPlacement, TourGenerator, TourSpec

    W, H = a.width, a.height
    g = TourGenerator(TourSpec(width=W, height=H, seed=1))
    train = [g.render(i, False)[0] for i in range(len(g))]
    n_p = len(train) * ((H - 15) // 10 + 1) * ((W - 15) // 10 + 1)
    feat = hdloc.FeatureConfig(achromatic_saturation=a.achromatic or None)
    model = hdloc.train_location_model(train, hdloc.LocationConfig(features=feat, percepts=hdloc.PerceptConfig(min_cluster_size=max(20, int(1000 * n_p / 2_002_200)))))
    print(f"model: {model}; novelty threshold {model.novelty_threshold_:.3f}, region threshold {model.region_threshold_:.3f}")
    objects = (ObjectPlacement("cone", 12, 0.4), ObjectPlacement("ball", 40, -0.5), ObjectPlacement("bin", 60.6, 12), ObjectPlacement("chair", 45, 29.5), ObjectPlacement("poster", 20, 31.2), ObjectPlacement("furniture", 0.3, 15))
    t = time.perf_counter()
    memory = hdloc.PatchMemory.fit([model.features(f) for f in train], radius=a.radius)
    print(f"{memory} built in {time.perf_counter() - t:.1f} s")
    t = time.perf_counter()
    folded = hdloc.PatchMemory.fit_frames(train, radius=a.radius)  # its own features: folded hues
    print(f"{folded} (own features, achromatic_saturation 0.15) built in {time.perf_counter() - t:.1f} s")
    detectors = {
        "D_p (seed)": hdloc.NovelObjectDetector(model, hdloc.NoveltyConfig(multiplier=a.multiplier)),
        "patch memory": hdloc.NovelObjectDetector(model, hdloc.NoveltyConfig(multiplier=a.memory_multiplier), memory=memory),
        "memory, folded": hdloc.NovelObjectDetector(model, hdloc.NoveltyConfig(multiplier=a.memory_multiplier), memory=folded),
        # steady over 2 m of travel: distant lights and hallway ends are not reported
        "folded, steady": hdloc.NovelObjectDetector(model, hdloc.NoveltyConfig(multiplier=a.memory_multiplier, steady_frames=max(2, round(2.0 * g.spec.frames_per_metre))), memory=folded),
    }
    counts = {k: [0, 0, 0, 0.0] for k in detectors}  # tp, fp, fn, seconds
    tracks = {k: {} for k in detectors}  # track id -> the object id (or -1) under it, per frame
    confirmed = {k: set() for k in detectors}
    eligible: set[int] = set()
    gen = TourGenerator(TourSpec(width=W, height=H, seed=2, day="cloudy", objects=objects))
    for i in range(len(gen)):
        frame, truth, masks = gen.render(i)
        og = masks["object_grid"]
        feats = model.features(frame)
        rec = model.recognize_features(feats)
        for name, det in detectors.items():
            big = [o for o in np.unique(og) if o >= 0 and (og == o).sum() >= det.min_cells]
            eligible.update(int(o) for o in big)
            t = time.perf_counter()
            found = det.step(det.score_frame(frame, rec) if det.memory is folded else det.scores(feats, rec))  # detect, track, confirm
            counts[name][3] += time.perf_counter() - t
            hit = set()
            for obj in found:
                ids = og[obj.cells[:, 0], obj.cells[:, 1]]
                ids = ids[ids >= 0]
                if obj.confirmed:
                    confirmed[name].add(obj.track_id)
                if ids.size and np.bincount(ids).argmax() in big and (ids.size / obj.n_cells) >= 0.3:
                    hit.add(int(np.bincount(ids).argmax()))
                    tracks[name].setdefault(obj.track_id, []).append(int(np.bincount(ids).argmax()))
                else:
                    counts[name][1] += 1
                    tracks[name].setdefault(obj.track_id, []).append(-1)
            counts[name][0] += len(hit)
            counts[name][2] += len(set(big) - hit)
    clean = TourGenerator(TourSpec(width=W, height=H, seed=3, day="cloudy", masks=False))
    false = {k: 0 for k in detectors}
    false_tracks = {k: set() for k in detectors}
    for det in detectors.values():
        det.reset()
    for i in range(len(clean)):
        frame = clean.render(i, False)[0]
        feats = model.features(frame)
        rec = model.recognize_features(feats)
        for name, det in detectors.items():
            found = det.step(det.score_frame(frame, rec) if det.memory is folded else det.scores(feats, rec))
            false[name] += len(found)
            false_tracks[name].update(o.track_id for o in found if o.confirmed)
    print(f"\nnovel objects (object-level, per frame; objects of at least {detectors['D_p (seed)'].min_cells} cells; {len(gen)} frames with objects, {len(clean)} unchanged frames; cloudy day, trained on a sunny one)")
    print(f"  {'score':<14} {'threshold':>9} {'precision':>9} {'recall':>7} {'tp':>4} {'fp':>5} {'fn':>4} {'false per 100 unchanged':>24} {'ms/frame (score + detect)':>26}")
    for name, det in detectors.items():
        tp, fp, fn, sec = counts[name]
        print(f"  {name:<14} {det.threshold:>9.3f} {tp / max(tp + fp, 1):>9.2f} {tp / max(tp + fn, 1):>7.2f} {tp:>4} {fp:>5} {fn:>4} {100 * false[name] / len(clean):>24.1f} {sec / len(gen) * 1000:>26.1f}")
    print(f"\nnovel objects (object-level, per confirmed track: seen in {detectors['D_p (seed)'].config.confirm_frames} consecutive frames; a track is true when most of its detections lie on one placed object; {len(eligible)} placed objects reach the size)")
    print(f"  {'score':<14} {'confirmed':>9} {'precision':>9} {'recall':>7} {'false tracks per 100 unchanged':>32}")
    for name in detectors:
        majority = {tid: max(set(v), key=v.count) for tid, v in tracks[name].items() if tid in confirmed[name]}
        true = {tid: o for tid, o in majority.items() if o >= 0}
        print(f"  {name:<14} {len(majority):>9} {len(true) / max(len(majority), 1):>9.2f} {len(set(true.values())) / max(len(eligible), 1):>7.2f} {100 * len(false_tracks[name]) / len(clean):>32.1f}")
    print("\nnovel regions (criterion b: 25 frames in a row, the strict reading, or 25 of the last 36; detected in one tour; then learned with add_regions and recognised in a further tour, seed 5)")
    print(f"  {'tour':<36} {'untrained ≥25 m':>14} {'declared':>9} {'false on trained':>17} {'latency (frames)':>17} {'learned: novel frames recognised as new':>40} {'trained frames taken for new':>29}")
    for name, spec in (("seed_floor3 extensions", TourSpec(width=W, height=H, route="extensions", seed=4)), ("seed_floor2", TourSpec(world="seed_floor2", width=W, height=H, seed=4)), ("other_building", TourSpec(world="other_building", width=W, height=H, seed=4))):
        gen = TourGenerator(spec)
        variants = {"25 in a row": hdloc.NovelRegionDetector.for_model(model, min_fraction=1.0), "25 of 36": hdloc.NovelRegionDetector.for_model(model)}
        thr = variants["25 of 36"].threshold
        novel_truth, over = [], {}
        for i in range(len(gen)):
            frame, truth, _ = gen.render(i, False)
            r = model.recognize(frame)
            for nr in variants.values():
                nr.step(r)
            if float(np.min(r.distances)) > thr:
                over[i] = frame  # a candidate frame of a novel region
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
        further = TourGenerator(replace(spec, seed=5))
        further_frames = [further.render(i, False) for i in range(len(further))]
        for vname, nr in variants.items():
            # an event belongs to the untrained stretch most of its frames lie in; it is false when
            # most of them are on trained stretches; latency runs from the stretch's start to the
            # frame the three criteria first held
            declared, lat = 0, []
            for s0, s1 in runs:
                ev = [e for e in nr.events if np.mean([s0 <= f < s1 for f in e.frames]) > 0.5]
                if ev:
                    declared += 1
                    lat.append(max(ev[0].declared - s0, 0))
            false_decl = sum(1 for e in nr.events if np.mean(novel_truth[e.frames]) <= 0.5)
            # learning (the seed's future work): each declared region's frames become new regions
            learned = copy.deepcopy(model)
            new = [k for e in nr.events for k in learned.add_regions([over[f] for f in e.frames if f in over])]
            hit = novel_n = stolen = trained_n = 0
            for frame, truth, _ in further_frames:
                is_new = learned.recognize(frame).region in new
                if spec.world != "seed_floor3" or truth["hallway"] not in {"H1", "H2", "H3", "H4", "H5", "H6"}:
                    novel_n += 1
                    hit += is_new
                else:
                    trained_n += 1
                    stolen += is_new
            label = f"{name} ({vname})"
            print(f"  {label:<36} {len(runs):>14} {declared:>9} {false_decl:>17} {np.mean(lat) if lat else float('nan'):>17.1f} {hit / max(novel_n, 1):>40.2f} {stolen / max(trained_n, 1) if trained_n else float('nan'):>29.2f}")

if __name__ == "__main__":
    main()
