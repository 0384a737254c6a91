"""Novel objects and novel regions judged against the simulated world's ground truth (issue:
novelty). Train on a sunny loop; then
- objects: a cloudy loop with placed objects — object-level precision and recall (objects that
  cover at least ``min_cells`` grid cells), per frame and per confirmed track, and false alarms
  per 100 frames on the same loop without objects;
- regions: the extensions route of the default floor (X1, X2 untrained), thesis_floor2 and
  other_building — per untrained stretch of at least 25 m: declared or not, latency; false
  declarations on trained stretches; then each detector's events are learned and a further
  tour is recognised.

Objects are scored on the same frames by the thesis's ``D_p`` (distance to the nearest percept
mean, eq. 5.6 threshold from the model) and by ``PatchMemory`` (distance to the nearest
remembered training patch, eq. 5.6 on held-out training frames), with variants: folded hues,
steady blobs left out, the floor eroded once instead of twice, and the lighting test
(``NovelObjectDetector(lighting=)``: a blob whose colour, brightness aside, was seen where the
robot is — ``FrameTracker`` over a ``FrameMemory`` — or that lies where a light was, is a change
of light). Regions: (a) on ``min A_j`` (the thesis; 25 in a row or 25 of the last 36 frames) and on
the nearest remembered frame (``FrameMemory``). Both parts also run ``NoveltyMonitor`` — all of it
at once with its defaults, learning as it goes — as a user of the library would.

Run: ``python benchmarks/bench_novelty.py [--width 360 --height 240] [--only objects|regions]``.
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
    p.add_argument(
        "--memory-multiplier", type=float, default=3.0, help="eq. 5.6 spread multiplier for the patch memory"
    )
    p.add_argument("--radius", type=float, default=0.5, help="PatchMemory radius")
    p.add_argument(
        "--achromatic",
        type=float,
        default=0.0,
        help="FeatureConfig.achromatic_saturation of the model (0: the thesis's binning)",
    )
    p.add_argument("--only", choices=("all", "objects", "regions"), default="all")
    a = p.parse_args()
    import hdloc
    from sim_worlds import TourGenerator, TourSpec

    W, H = a.width, a.height
    g = TourGenerator(TourSpec(width=W, height=H, seed=1))
    train = [g.render(i, False)[0] for i in range(len(g))]
    feat = hdloc.FeatureConfig(achromatic_saturation=a.achromatic or None)
    cfg = replace(hdloc.LocationConfig.for_tour(len(train), W, H), features=feat)  # as `hdloc train`
    model = hdloc.train_location_model(train, cfg)
    print(
        f"model: {model}; novelty threshold {model.novelty_threshold_:.3f}, region threshold "
        f"{model.region_threshold_:.3f}"
    )
    if a.only in ("all", "objects"):
        objects(a, model, train, W, H)
        second_object_tour(model, train, W, H)
    if a.only in ("all", "regions"):
        regions(model, train, W, H)


def objects(a, model, train, W: int, H: int) -> None:
    """Novel objects: a cloudy loop with placed objects, and the same loop without them."""
    import hdloc
    from sim_worlds import ObjectPlacement, TourGenerator, TourSpec

    objects = (
        ObjectPlacement("cone", 12, 0.4),
        ObjectPlacement("ball", 40, -0.5),
        ObjectPlacement("bin", 60.6, 12),
        ObjectPlacement("chair", 45, 29.5),
        ObjectPlacement("poster", 20, 31.2),
        ObjectPlacement("furniture", 0.3, 15),
    )
    t = time.perf_counter()
    memory = hdloc.PatchMemory.fit([model.features(f) for f in train], radius=a.radius)
    print(f"{memory} built in {time.perf_counter() - t:.1f} s")
    t = time.perf_counter()
    folded = hdloc.PatchMemory.fit_frames(train, radius=a.radius)  # its own features: folded hues
    print(f"{folded} (own features, achromatic_saturation 0.15) built in {time.perf_counter() - t:.1f} s")
    t = time.perf_counter()
    places = hdloc.FrameMemory.fit(
        folded, [folded.features(f) for f in train], calibrate=False
    )  # where the robot is, for the lighting test
    lighting = hdloc.FrameMemory.fit_frames(
        train, hdloc.FeatureConfig(val_bins=1, achromatic_saturation=0.15), radius=a.radius, calibrate=False
    )
    print(f"{places} and a hue-saturation {lighting} built in {time.perf_counter() - t:.1f} s")
    steady = max(2, round(2.0 * TourSpec().frames_per_metre))
    detectors = {
        "D_p (seed)": hdloc.NovelObjectDetector(model, hdloc.NoveltyConfig(multiplier=a.multiplier)),
        "patch memory": hdloc.NovelObjectDetector(
            model, hdloc.NoveltyConfig(multiplier=a.memory_multiplier), memory=memory
        ),
        "memory, folded": hdloc.NovelObjectDetector(
            model, hdloc.NoveltyConfig(multiplier=a.memory_multiplier), memory=folded
        ),
        # steady over 2 m of travel: distant lights and hallway ends are not reported
        "folded, steady": hdloc.NovelObjectDetector(
            model, hdloc.NoveltyConfig(multiplier=a.memory_multiplier, steady_frames=steady), memory=folded
        ),
        # the floor eroded once, not twice: small objects on the floor survive it
        "folded, erode 1": hdloc.NovelObjectDetector(
            model, hdloc.NoveltyConfig(multiplier=a.memory_multiplier, erode_iterations=1), memory=folded
        ),
        # changes of light on known things (FrameTracker over `places` says where the robot is)
        "erode 1, light": hdloc.NovelObjectDetector(
            model,
            hdloc.NoveltyConfig(multiplier=a.memory_multiplier, erode_iterations=1),
            memory=folded,
            lighting=lighting,
        ),
        "erode 1, light 0.3": hdloc.NovelObjectDetector(
            model,
            hdloc.NoveltyConfig(multiplier=a.memory_multiplier, erode_iterations=1, lighting_fraction=0.3),
            memory=folded,
            lighting=lighting,
        ),
    }
    tracker = hdloc.FrameTracker(places)
    # everything at once, as a user gets it: NoveltyMonitor's defaults, learning confirmed objects
    # (its own memories, calibrated, and a copy of the model: it teaches them); its own search, charged to it
    t = time.perf_counter()
    monitor = hdloc.NoveltyMonitor.fit(copy.deepcopy(model), train)
    print(f"{monitor} built in {time.perf_counter() - t:.1f} s")
    detectors["NoveltyMonitor"] = monitor.objects

    def shared(frame):
        """The folded memory's nearest-patch search, once per frame: its distance grid is the
        folded rows' score, and the tracker reads the same search. Returns (search, seconds)."""
        t = time.perf_counter()
        nn = folded.nearest(folded.features(frame))
        return nn, time.perf_counter() - t

    def step(det, frame, feats, rec, near, nn):
        if det is monitor.objects:
            return monitor.step(frame).objects
        if det.lighting is not None:
            return det.step_frame(frame, rec, near=near, distances=nn[1])
        return det.step(nn[1] if det.memory is folded else det.scores(feats, rec))  # detect, track, confirm

    counts = {k: [0, 0, 0, 0.0] for k in detectors}  # tp, fp, fn, seconds
    tracks = {k: {} for k in detectors}  # track id -> the object id (or -1) under it, per frame
    confirmed = {k: set() for k in detectors}
    at_confirmation = {
        k: {} for k in detectors
    }  # track id -> the object id (or -1) under the detection that confirmed it
    eligible: set[int] = set()
    gen = TourGenerator(TourSpec(width=W, height=H, seed=2, day="cloudy", objects=objects))
    for i in range(len(gen)):
        frame, truth, masks = gen.render(i)
        og = masks["object_grid"]
        feats = model.features(frame)
        rec = model.recognize_features(feats)
        nn, t_nn = shared(frame)
        near = tracker.step(None, nn).frame
        for name, det in detectors.items():
            big = [o for o in np.unique(og) if o >= 0 and (og == o).sum() >= det.min_cells]
            eligible.update(int(o) for o in big)
            t = time.perf_counter()
            found = step(det, frame, feats, rec, near, nn)
            counts[name][3] += (
                time.perf_counter() - t + (t_nn if det.memory is folded else 0.0)
            )  # its share of the search (the monitor runs its own)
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
                if obj.confirmed:
                    at_confirmation[name].setdefault(obj.track_id, tracks[name][obj.track_id][-1])
            counts[name][0] += len(hit)
            counts[name][2] += len(set(big) - hit)
    clean = TourGenerator(TourSpec(width=W, height=H, seed=3, day="cloudy", masks=False))
    train_poses, poses = TourGenerator(TourSpec(width=W, height=H, seed=1)).poses, clean.poses
    located = {"FrameMemory.match": [], "FrameTracker": []}  # metres from the pose of the matched training frame
    false = dict.fromkeys(detectors, 0)
    false_tracks = {k: set() for k in detectors}
    for det in detectors.values():
        det.reset()
    tracker.reset()
    monitor.finish()
    learned = (
        len(monitor.learned_objects),
        len(monitor.deferred_objects),
        len(monitor.events),
        monitor.learned_regions,
    )
    monitor.reset()
    for i in range(len(clean)):
        frame = clean.render(i, False)[0]
        feats = model.features(frame)
        rec = model.recognize_features(feats)
        nn = shared(frame)[0]
        near = tracker.step(None, nn).frame
        for how, j in (("FrameMemory.match", places.match(None, nearest=nn).frame), ("FrameTracker", near)):
            turned = abs(np.angle(np.exp(1j * (train_poses.yaw[j] - poses.yaw[i])))) > np.pi / 4
            located[how].append(
                np.inf if turned else float(np.hypot(train_poses.x[j] - poses.x[i], train_poses.y[j] - poses.y[i]))
            )
        for name, det in detectors.items():
            found = step(det, frame, feats, rec, near, nn)
            false[name] += len(found)
            false_tracks[name].update(o.track_id for o in found if o.confirmed)
    print(
        f"\nnovel objects (object-level, per frame; objects of at least {detectors['D_p (seed)'].min_cells} cells; "
        f"{len(gen)} frames with objects, {len(clean)} unchanged frames; cloudy day, trained on a sunny one)"
    )
    print(
        f"  {'score':<18} {'threshold':>9} {'precision':>9} {'recall':>7} {'tp':>4} {'fp':>5} {'fn':>4} "
        f"{'false per 100 unchanged':>24} {'ms/frame (score + detect)':>26}"
    )
    for name, det in detectors.items():
        tp, fp, fn, sec = counts[name]
        print(
            f"  {name:<18} {det.threshold:>9.3f} {tp / max(tp + fp, 1):>9.2f} {tp / max(tp + fn, 1):>7.2f} {tp:>4} "
            f"{fp:>5} {fn:>4} {100 * false[name] / len(clean):>24.1f} {sec / len(gen) * 1000:>26.1f}"
        )
    print(
        "  NoveltyMonitor: its defaults (NoveltyMonitor.DEFAULT_CONFIG: multiplier 3, floor eroded once, lighting "
        f"fraction 0.3); on the object tour it learned {learned[0]} confirmed object(s) ({learned[1]} deferred: the "
        f"place itself looked new) and declared {learned[2]} novel region(s) (learned: {learned[3]}); on the "
        f"unchanged tour {len(monitor.events)} novel region(s)"
    )
    print(
        "\nwhere the robot is (for the lighting test), on the unchanged cloudy loop: matched training frame within 2 "
        "m / 5 m of the pose, facing the same way: "
        + ", ".join(f"{k} {np.mean(np.array(v) < 2):.2f} / {np.mean(np.array(v) < 5):.2f}" for k, v in located.items())
    )
    print(
        "\nnovel objects (object-level, per confirmed track: seen in "
        f"{detectors['D_p (seed)'].config.confirm_frames} consecutive frames; a track is true when most of its "
        f"detections lie on one placed object; {len(eligible)} placed objects reach the size)"
    )
    print(
        "  (at confirmation: judged by the detection that confirmed the track alone — what a learner learns; the "
        "monitor's"
    )
    print("   tracks end once their object is learned, so its majority counts the blob's first, looser frames)")
    print(
        f"  {'score':<18} {'confirmed':>9} {'precision':>9} {'recall':>7} {'false tracks per 100 unchanged':>32} "
        f"{'at confirmation: P':>19} {'R':>5}  missed"
    )
    for name in detectors:
        print(
            f"  {name:<18} "
            + _track_scores(
                tracks[name],
                confirmed[name],
                at_confirmation[name],
                eligible,
                len(false_tracks[name]),
                len(clean),
                objects,
            )
        )


def _track_scores(
    tracks: dict, confirmed: set, first: dict, eligible: set, n_false: int, n_unchanged: int, objects
) -> str:
    """One row of the per-track table: a confirmed track is true when most of its detections (or,
    at confirmation, the detection that confirmed it) lie on one placed object (its id; -1: none)."""
    majority = {t: max(set(v), key=v.count) for t, v in tracks.items() if t in confirmed}
    true = {t: o for t, o in majority.items() if o >= 0}
    p_at, r_at = (
        sum(o >= 0 for o in first.values()) / max(len(first), 1),
        len({o for o in first.values() if o >= 0}) / max(len(eligible), 1),
    )
    missed = ", ".join(objects[o].kind for o in sorted(eligible - set(true.values()))) or "-"
    return (
        f"{len(majority):>9} {len(true) / max(len(majority), 1):>9.2f} "
        f"{len(set(true.values())) / max(len(eligible), 1):>7.2f} "
        f"{100 * n_false / n_unchanged:>32.1f} {p_at:>19.2f} {r_at:>5.2f}  {missed}"
    )


def second_object_tour(model, train, W: int, H: int) -> None:
    """The monitor's object settings were chosen on the tour above; here they are checked on
    another — an overcast day, every object moved — against the thesis's floor erosion (twice) and
    the lighting test at half, both learning as they go; then the same loop without objects."""
    import hdloc
    from sim_worlds import ObjectPlacement, TourGenerator, TourSpec

    objects = (
        ObjectPlacement("cone", 48, -0.4),
        ObjectPlacement("ball", 60.5, 20),
        ObjectPlacement("bin", 25, 0.6),
        ObjectPlacement("chair", 10, 30.4),
        ObjectPlacement("poster", 40, 31.2),
        ObjectPlacement("furniture", 0.4, 8),
    )
    gen = TourGenerator(TourSpec(width=W, height=H, seed=6, day="overcast", objects=objects))
    tour = [gen.render(i) for i in range(len(gen))]
    clean = TourGenerator(TourSpec(width=W, height=H, seed=6, day="overcast", masks=False))
    unchanged = [clean.render(i, False)[0] for i in range(len(clean))]
    base = hdloc.NoveltyMonitor.fit(copy.deepcopy(model), train)
    print(
        "\nnovel objects on a second tour (overcast, seed 6, every object moved), per confirmed track as above; "
        "NoveltyMonitor learning as it goes"
    )
    print(
        f"  {'objects':<44} {'confirmed':>9} {'precision':>9} {'recall':>7} {'false tracks per 100 unchanged':>32} "
        f"{'at confirmation: P':>19} {'R':>5}  missed"
    )
    for name, cfg in (
        ("thesis's erosion (twice), lighting at half", hdloc.NoveltyConfig(multiplier=3.0)),
        ("NoveltyMonitor.DEFAULT_CONFIG", hdloc.NoveltyMonitor.DEFAULT_CONFIG),
    ):
        mon = copy.deepcopy(base)
        mon.objects.config = cfg
        tracks: dict = {}
        first: dict = {}
        confirmed, eligible = set(), set()
        for frame, _, masks in tour:
            og = masks["object_grid"]
            eligible.update(int(o) for o in np.unique(og) if o >= 0 and (og == o).sum() >= mon.objects.min_cells)
            for o in mon.step(frame).objects:
                ids = og[o.cells[:, 0], o.cells[:, 1]]
                ids = ids[ids >= 0]
                tracks.setdefault(o.track_id, []).append(
                    int(np.bincount(ids).argmax()) if ids.size >= 0.3 * o.n_cells else -1
                )
                if o.confirmed:
                    confirmed.add(o.track_id)
                    first.setdefault(o.track_id, tracks[o.track_id][-1])
        mon.finish()
        mon.reset()
        false = {o.track_id for f in unchanged for o in mon.step(f).objects if o.confirmed}
        print(f"  {name:<44} {_track_scores(tracks, confirmed, first, eligible, len(false), len(unchanged), objects)}")


def _palette(plan, hallway: str, trained: set[str]) -> str:
    """'trained walls' when every wall style of an untrained hallway also lines a trained one
    (appearance cannot tell them apart), else 'new walls'."""
    from sim_worlds import world_floor

    seen = {s.wall.name for h in world_floor("thesis_floor3").hallways if h.name in trained for s in h.stretches}
    mine = {s.wall.name for h in plan.hallways if h.name == hallway for s in h.stretches}
    return "trained walls" if mine <= seen else "new walls"


def _sources(assigned, halls) -> dict:
    """New region -> the stretch label most of its frames came from (``assigned``: (frame, region) pairs)."""
    out: dict = {}
    for r in {q for _, q in assigned}:
        labs = [halls[i] for i, q in assigned if q == r]
        out[r] = max(set(labs), key=labs.count)
    return out


def _monitor_passes(model, patches, fm, frames, halls, later):
    """A NoveltyMonitor (no lighting memory; its own copies) drives the tour, learning as it goes,
    then the further tour: its events, splits, the learned regions' sources, and the further
    tour's regions by A_j (the taught model) and by its tracker."""
    import hdloc

    mem, places = copy.deepcopy((patches, fm))
    mon = hdloc.NoveltyMonitor(copy.deepcopy(model), mem, places, None)
    for f in frames:
        mon.step(f)
    mon.finish()
    events, splits, source = list(mon.events), list(mon.splits), _sources(mon.learned_frames, halls)
    mon.reset()
    by_f = [mon.step(f).region for f in later]
    return events, splits, source, [mon.model.recognize(f).region for f in later], by_f


def regions(model, train, W: int, H: int) -> None:
    """Novel regions: three detectors on three tours, judged per untrained stretch; then each
    detector's events are learned (``add_regions``, and ``FrameMemory.remember`` with the new
    regions as labels) and a further tour (seed 5) is recognised."""
    import hdloc
    import hdloc.evaluation.metrics as ev
    from sim_worlds import TourGenerator, TourSpec

    TRAINED = {"H1", "H2", "H3", "H4", "H5", "H6"}
    t = time.perf_counter()
    patches = hdloc.PatchMemory.fit_frames(train)
    fm = hdloc.FrameMemory.fit(patches, [patches.features(f) for f in train], model.frame_region_)
    print(f"\n{fm} built in {time.perf_counter() - t:.1f} s (patch memory, folded hues, and held-out calibration)")
    variants = {
        "min A_j, 25 in a row": lambda: hdloc.NovelRegionDetector.for_model(model, min_fraction=1.0),
        "min A_j, 25 of 36": lambda: hdloc.NovelRegionDetector.for_model(model),
        "nearest frame, 25 of 36": lambda: hdloc.NovelRegionDetector.for_frame_memory(fm),
        "NoveltyMonitor": None,  # nearest frame, learning on the way; recognises by its FrameTracker
    }
    print(
        "novel regions: criteria (a)-(c) (Costello (2011), Ch. V §IV.B); (a) on min A_j (the thesis; (c) on) or on "
        "the nearest remembered "
        "frame (FrameMemory; (c) off);"
    )
    print(
        "  per untrained stretch of at least 25 m: declared (events cover half of it), latency (frames from its "
        "start to the first covered frame);"
    )
    print(
        "  learned: each detector's events (all their frames) added as regions; a further tour (seed 5) recognised "
        "by A_j and by nearest frame"
    )
    print(
        "  (NoveltyMonitor: by its FrameTracker, still learning on the further tour; it learns confirmed objects in "
        "known places too):"
    )
    print("  the fraction of the stretch's frames recognised as a new region learned from it")
    head = f"  {'tour':<15} {'stretch':<8} {'m':>4} {'walls':<13}" + "".join(f" | {v:^36}" for v in variants)
    print(head)
    print(
        f"  {'':<15} {'':<8} {'':>4} {'':<13}"
        + "".join(f" | {'declared':>8} {'latency':>7} {'by A_j':>9} {'by frame':>9}" for _ in variants)
    )
    totals = {
        v: [0, 0, 0, [], [], [], 0] for v in variants
    }  # stretches, declared, false events, latencies, learned by A_j, by frame, split candidates
    ms = {"recognize (A_j)": [0.0, 0], "FrameMemory.match": [0.0, 0]}
    for tname, spec in (
        ("extensions", TourSpec(width=W, height=H, route="extensions", seed=4)),
        ("thesis_floor2", TourSpec(world="thesis_floor2", width=W, height=H, seed=4)),
        ("other_building", TourSpec(world="other_building", width=W, height=H, seed=4)),
    ):
        gen = TourGenerator(spec)
        trained = TRAINED if spec.world == "thesis_floor3" else set()
        frames, halls = [], []
        for i in range(len(gen)):
            f, truth, _ = gen.render(i, False)
            frames.append(f)
            halls.append(truth["hallway"])
        t = time.perf_counter()
        recs = [model.recognize(f) for f in frames]
        ms["recognize (A_j)"][0] += time.perf_counter() - t
        t = time.perf_counter()
        feats = [patches.features(f) for f in frames]
        matches = [fm.match(f) for f in feats]
        ms["FrameMemory.match"][0] += time.perf_counter() - t
        for k in ms:
            ms[k][1] += len(frames)
        novel = np.array([h not in trained for h in halls])
        stretches = ev.novel_stretches(halls, lambda h: h not in trained, int(round(25 * spec.frames_per_metre)))
        further = TourGenerator(replace(spec, seed=5))
        later = [further.render(i, False) for i in range(len(further))]
        later_feats = [patches.features(f) for f, _, _ in later]
        rows = {st: [] for st in stretches}
        for vname, make in variants.items():
            if make is None:  # the monitor: detects, learns as it goes, and recognises the further tour itself
                events, splits, source, by_a, by_f = _monitor_passes(
                    model, patches, fm, frames, halls, [f for f, _, _ in later]
                )
            else:
                det = make()
                for r, m in zip(recs, matches):
                    det.step(m if "frame" in vname else r)
                events, splits = det.events, det.splits
                # learning: every frame of every event
                learned, mem = copy.deepcopy(model), copy.deepcopy(fm)
                source = {}  # new region -> the stretch label most of its frames came from
                for e in events:
                    idx = list(range(e.start, len(frames) if e.end is None else e.end))
                    new, asg = learned.add_regions([frames[i] for i in idx], return_assignment=True)
                    mem.remember([feats[i] for i in idx], asg)
                    source.update(_sources(list(zip(idx, asg)), halls))
                by_a = [learned.recognize(f).region for f, _, _ in later]
                by_f = [mem.match(x).label for x in later_feats]
            sc = ev.novel_region_scores(events, stretches, novel, len(frames))
            tot = totals[vname]
            tot[0] += sc["n_stretches"]
            tot[1] += sc["declared"]
            tot[2] += sc["false_events"]
            tot[6] += len(splits)
            for st, p in zip(stretches, sc["stretches"]):
                lab = st[0]
                own = [i for i, (_, tr, _) in enumerate(later) if tr["hallway"] == lab]
                got_a = np.mean([source.get(by_a[i]) == lab for i in own]) if own and p["declared"] else float("nan")
                got_f = np.mean([source.get(by_f[i]) == lab for i in own]) if own and p["declared"] else float("nan")
                if p["declared"]:
                    tot[3].append(p["latency"])
                    tot[4].append(got_a)
                    tot[5].append(got_f)
                rows[st].append(
                    f" | {'yes' if p['declared'] else 'no':>8} {p['latency'] if p['declared'] else '-':>7} "
                    f"{got_a:>9.2f} {got_f:>9.2f}"
                )
        plan = gen.world.plan
        for st in stretches:
            print(
                f"  {tname:<15} {st[0]:<8} {(st[2] - st[1]) / spec.frames_per_metre:>4.0f} "
                f"{_palette(plan, st[0], TRAINED):<13}" + "".join(rows[st])
            )
    print(
        f"  {'all':<42}"
        + "".join(
            f" | {f'{t[1]}/{t[0]}':>8} {np.mean(t[3]) if t[3] else float('nan'):>7.1f} "
            f"{np.nanmean(t[4]) if t[4] else float('nan'):>9.2f} {np.nanmean(t[5]) if t[5] else float('nan'):>9.2f}"
            for t in totals.values()
        )
    )
    print("  false events (covering mostly trained frames): " + ", ".join(f"{v} {t[2]}" for v, t in totals.items()))
    print(
        "  split candidates ((a) and (b) held, one region dominated; none of these tours has a region that should be "
        "two): " + ", ".join(f"{v} {t[6]}" for v, t in totals.items())
    )
    print(
        "  ms/frame: "
        + ", ".join(f"{k} {1000 * v[0] / max(v[1], 1):.1f}" for k, v in ms.items())
        + " (FrameMemory.match includes its feature extraction)"
    )


if __name__ == "__main__":
    main()
