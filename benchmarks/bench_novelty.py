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

Run: ``python benchmarks/bench_novelty.py [--width 360 --height 240] [--only objects|regions] [--lean]
[--exact]`` (the NoveltyMonitor searches its memories by its default, an inverted file exact where it
decides, and so, for regions, do the patch and frame memories the detectors share, ``IndexConfig()``;
``--exact``: all of them exactly everywhere).
"""

from __future__ import annotations

import argparse
import copy
import time
from dataclasses import replace

import numpy as np
from _novelty_regions import regions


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
    p.add_argument(
        "--exact",
        action="store_true",
        help="the NoveltyMonitor's memories searched exactly everywhere (MonitorConfig(index=None)), not by its "
        "default inverted file; regions: the patch and frame memories too",
    )
    p.add_argument(
        "--lean",
        action="store_true",
        help="objects: only the thesis's D_p and the NoveltyMonitor (the variants between them cost most at 720x480)",
    )
    a = p.parse_args()
    import hdloc
    from sim_worlds import TourGenerator, TourSpec

    W, H = a.width, a.height
    g = TourGenerator(TourSpec(width=W, height=H, seed=1))
    train = [g.render(i, False)[0] for i in range(len(g))]
    cfg = hdloc.LocationConfig.for_tour(len(train), W, H)  # as `hdloc train`, the hues folded when asked
    cfg = replace(cfg, features=replace(cfg.features, achromatic_saturation=a.achromatic or None))
    model = hdloc.train_location_model(train, cfg)
    print(
        f"model: {model}; novelty threshold {model.novelty_threshold_:.3f}, region threshold "
        f"{model.region_threshold_:.3f}"
    )
    if a.only in ("all", "objects"):
        objects(a, model, train, W, H)
        second_object_tour(model, train, W, H, _monitor_config(a))
    if a.only in ("all", "regions"):
        regions(model, train, W, H, _monitor_config(a).index)


_PLACED = (
    ("cone", 12, 0.4),
    ("ball", 40, -0.5),
    ("bin", 60.6, 12),
    ("chair", 45, 29.5),
    ("poster", 20, 31.2),
    ("furniture", 0.3, 15),
    ("pale_poster", 52, 28.8),
)  # kind, x, y on the default world

#: object kinds reported on their own line, not judged: a pale poster on a white wall is mostly the
#: wall's own white, a known hard case for colour features (expected to be missed)
_HARD = ("pale_poster",)


def _object_detectors(a, model, train):
    """Every object detector the table compares, and the memories they share (each build timed)."""
    import hdloc
    from sim_worlds import TourSpec

    t = time.perf_counter()
    memory = None if a.lean else hdloc.memory.PatchMemory(a.radius).fit_features([model.features(f) for f in train])
    print(f"{memory} built in {time.perf_counter() - t:.1f} s")
    t = time.perf_counter()
    folded = hdloc.memory.PatchMemory(a.radius).fit(train)  # its own features: folded hues
    print(f"{folded} (own features, achromatic_saturation 0.15) built in {time.perf_counter() - t:.1f} s")
    t = time.perf_counter()
    places = hdloc.memory.FrameMemory(folded, calibrate=False).fit_features(
        [folded.features(f) for f in train]
    )  # where the robot is
    lighting = hdloc.memory.FrameMemory(
        config=hdloc.FeatureConfig(val_bins=1, achromatic_saturation=0.15), radius=a.radius, calibrate=False
    ).fit(train)
    print(f"{places} and a hue-saturation {lighting} built in {time.perf_counter() - t:.1f} s")
    steady = max(2, round(2.0 * TourSpec().frames_per_metre))
    m = a.memory_multiplier
    cfg = hdloc.NoveltyConfig
    detectors = {
        "D_p (thesis)": hdloc.novelty.NovelObjectDetector(model, cfg(multiplier=a.multiplier)),
        "patch memory": hdloc.novelty.NovelObjectDetector(model, cfg(multiplier=m), memory=memory),
        "memory, folded": hdloc.novelty.NovelObjectDetector(model, cfg(multiplier=m), memory=folded),
        # steady over 2 m of travel: distant lights and hallway ends are not reported
        "folded, steady": hdloc.novelty.NovelObjectDetector(
            model, cfg(multiplier=m, steady_frames=steady), memory=folded
        ),
        # the floor eroded once, not twice: small objects on the floor survive it
        "folded, erode 1": hdloc.novelty.NovelObjectDetector(
            model, cfg(multiplier=m, erode_iterations=1), memory=folded
        ),
        # changes of light on known things (FrameTracker over `places` says where the robot is)
        "erode 1, light": hdloc.novelty.NovelObjectDetector(
            model, cfg(multiplier=m, erode_iterations=1), memory=folded, lighting=lighting
        ),
        "erode 1, light 0.3": hdloc.novelty.NovelObjectDetector(
            model, cfg(multiplier=m, erode_iterations=1, lighting_fraction=0.3), memory=folded, lighting=lighting
        ),
    }
    if a.lean:
        detectors = {k: detectors[k] for k in ("D_p (thesis)",)}
    # everything at once, as a user gets it: NoveltyMonitor's defaults, learning confirmed objects
    # (its own memories, calibrated, and a copy of the model: it teaches them); its own search, charged to it
    t = time.perf_counter()
    monitor = hdloc.NoveltyMonitor(copy.deepcopy(model), _monitor_config(a)).fit(train)
    print(f"{monitor} built in {time.perf_counter() - t:.1f} s{' (exact search)' if a.exact else ' (with an index)'}")
    detectors["NoveltyMonitor"] = monitor.objects_
    return detectors, folded, places, monitor


class _ObjectRun:
    """The detectors on one frame after another: the folded memory's nearest-patch search runs once a frame
    (its distance grid is the folded rows' score; the tracker reads the same search)."""

    def __init__(self, model, detectors, folded, places, monitor) -> None:
        import hdloc

        self.model, self.detectors, self.folded, self.monitor = model, detectors, folded, monitor
        self.places, self.tracker = places, hdloc.memory.FrameTracker(places)

    def frame(self, frame):
        """(per detector: its objects and seconds, the search, the tracker's frame)."""
        feats = self.model.features(frame)
        rec = self.model.recognize_features(feats)
        t = time.perf_counter()
        nn = self.folded.nearest(self.folded.features(frame))
        t_nn = time.perf_counter() - t
        near = self.tracker.step_features(None, nn).frame
        out = {}
        for name, det in self.detectors.items():
            t = time.perf_counter()
            if det is self.monitor.objects_:
                found = self.monitor.step(frame).objects
            elif det.lighting is not None:
                found = det.step(frame, rec, near=near, distances=nn[1])
            else:  # detect, track, confirm
                found = det.step_distances(nn[1] if det.memory is self.folded else det.scores_features(feats, rec))
            out[name] = (found, time.perf_counter() - t + (t_nn if det.memory is self.folded else 0.0))
        return out, nn, near

    def reset(self) -> None:
        for det in self.detectors.values():
            det.reset()
        self.tracker.reset()


def _score_object_tour(run: _ObjectRun, gen, hard: set) -> dict:
    """The tour with placed objects: per-frame hits and misses (the objects ``hard`` are neither
    counted missed nor, when found, false), and each track's objects."""
    names = list(run.detectors)
    sc = {
        "counts": {k: [0, 0, 0, 0.0] for k in names},  # tp, fp, fn, seconds
        "tracks": {k: {} for k in names},  # track id -> the object id (or -1) under it, per frame
        "confirmed": {k: set() for k in names},
        "at_confirmation": {k: {} for k in names},  # track id -> the object id (or -1) under its confirming blob
        "eligible": set(),
    }
    for i in range(len(gen)):
        frame, truth, masks = gen.render(i)
        og = masks["object_grid"]
        found_by, _, _ = run.frame(frame)
        for name, (found, sec) in found_by.items():
            big = [o for o in np.unique(og) if o >= 0 and (og == o).sum() >= run.detectors[name].min_cells]
            sc["eligible"].update(int(o) for o in big)
            counts, tracks = sc["counts"][name], sc["tracks"][name]
            counts[3] += sec  # with its share of the search (the monitor runs its own)
            hit = set()
            for obj in found:
                ids = og[obj.cells[:, 0], obj.cells[:, 1]]
                ids = ids[ids >= 0]
                if obj.confirmed:
                    sc["confirmed"][name].add(obj.track_id)
                if ids.size and np.bincount(ids).argmax() in big and (ids.size / obj.n_cells) >= 0.3:
                    if int(np.bincount(ids).argmax()) not in hard:
                        hit.add(int(np.bincount(ids).argmax()))
                    tracks.setdefault(obj.track_id, []).append(int(np.bincount(ids).argmax()))
                else:
                    counts[1] += 1
                    tracks.setdefault(obj.track_id, []).append(-1)
                if obj.confirmed:
                    sc["at_confirmation"][name].setdefault(obj.track_id, tracks[obj.track_id][-1])
            counts[0] += len(hit)
            counts[2] += len(set(big) - hit - hard)
    return sc


def _score_unchanged_tour(run: _ObjectRun, clean, train_poses) -> dict:
    """The same loop without objects: every report is false; and how well the robot is placed."""
    names = list(run.detectors)
    sc = {"false": dict.fromkeys(names, 0), "false_tracks": {k: set() for k in names}}
    sc["located"] = {"FrameMemory.match": [], "FrameTracker": []}  # metres from the matched training frame's pose
    poses = clean.poses
    for i in range(len(clean)):
        frame = clean.render(i, False)[0]
        found_by, nn, near = run.frame(frame)
        for how, j in (
            ("FrameMemory.match", run.places.match_features(None, nearest=nn).frame),
            ("FrameTracker", near),
        ):
            turned = abs(np.angle(np.exp(1j * (train_poses.yaw[j] - poses.yaw[i])))) > np.pi / 4
            sc["located"][how].append(
                np.inf if turned else float(np.hypot(train_poses.x[j] - poses.x[i], train_poses.y[j] - poses.y[i]))
            )
        for name, (found, _) in found_by.items():
            sc["false"][name] += len(found)
            sc["false_tracks"][name].update(o.track_id for o in found if o.confirmed)
    return sc


def objects(a, model, train, W: int, H: int) -> None:
    """Novel objects: a cloudy loop with placed objects, and the same loop without them."""
    from sim_worlds import ObjectPlacement, TourGenerator, TourSpec

    placed = tuple(ObjectPlacement(*p) for p in _PLACED)
    detectors, folded, places, monitor = _object_detectors(a, model, train)
    run = _ObjectRun(model, detectors, folded, places, monitor)
    gen = TourGenerator(TourSpec(width=W, height=H, seed=2, day="cloudy", objects=placed))
    on = _score_object_tour(run, gen, {k for k, o in enumerate(placed) if o.kind in _HARD})
    run.reset()
    monitor.finish()
    learned = (len(monitor.learned_objects), len(monitor.deferred_objects), len(monitor.events))
    learned += (monitor.learned_regions,)
    monitor.reset()
    clean = TourGenerator(TourSpec(width=W, height=H, seed=3, day="cloudy", masks=False))
    off = _score_unchanged_tour(run, clean, TourGenerator(TourSpec(width=W, height=H, seed=1)).poses)
    _print_objects(detectors, on, off, learned, len(gen), len(clean), len(monitor.events), placed)


def _print_objects(detectors, on, off, learned, n_gen, n_clean, n_events, placed) -> None:
    first = detectors["D_p (thesis)"]
    print(
        f"\nnovel objects (object-level, per frame; objects of at least {first.min_cells} cells; "
        f"{n_gen} frames with objects, {n_clean} unchanged frames; cloudy day, trained on a sunny one)"
    )
    print(
        f"  {'score':<18} {'threshold':>9} {'precision':>9} {'recall':>7} {'tp':>4} {'fp':>5} {'fn':>4} "
        f"{'false per 100 unchanged':>24} {'ms/frame (score + detect)':>26}"
    )
    for name, det in detectors.items():
        tp, fp, fn, sec = on["counts"][name]
        print(
            f"  {name:<18} {det.threshold:>9.3f} {tp / max(tp + fp, 1):>9.2f} {tp / max(tp + fn, 1):>7.2f} {tp:>4} "
            f"{fp:>5} {fn:>4} {100 * off['false'][name] / n_clean:>24.1f} {sec / n_gen * 1000:>26.1f}"
        )
    print(
        "  NoveltyMonitor: its defaults (NoveltyMonitor.DEFAULT_CONFIG: multiplier 3, floor eroded once, lighting "
        f"fraction 0.3); on the object tour it learned {learned[0]} confirmed object(s) ({learned[1]} deferred: the "
        f"place itself looked new) and declared {learned[2]} novel region(s) (learned: {learned[3]}); on the "
        f"unchanged tour {n_events} novel region(s)"
    )
    print(
        "\nwhere the robot is (for the lighting test), on the unchanged cloudy loop: matched training frame within 2 "
        "m / 5 m of the pose, facing the same way: "
        + ", ".join(
            f"{k} {np.mean(np.array(v) < 2):.2f} / {np.mean(np.array(v) < 5):.2f}" for k, v in off["located"].items()
        )
    )
    print(
        "\nnovel objects (object-level, per confirmed track: seen in "
        f"{first.config.confirm_frames} consecutive frames; a track is true when most of its "
        f"detections lie on one placed object; {len(on['eligible'])} placed objects reach the size; recall over "
        f"those a colour feature can see, not {', '.join(_HARD)})"
    )
    print(
        "  (at confirmation: judged by the detection that confirmed the track alone — what a learner learns; the "
        "monitor's"
    )
    print("   tracks end once their object is learned, so its majority counts the blob's first, looser frames)")
    print(
        f"  {'score':<18} {'confirmed':>9} {'precision':>9} {'recall':>7} {'false tracks per 100 unchanged':>32} "
        f"{'at confirmation: P':>19} {'R':>5}  {'missed':<12} hard case (not judged)"
    )
    for name in detectors:
        scores = _track_scores(
            on["tracks"][name],
            on["confirmed"][name],
            on["at_confirmation"][name],
            on["eligible"],
            len(off["false_tracks"][name]),
            n_clean,
            placed,
        )
        print(f"  {name:<18} " + scores)


def _track_scores(
    tracks: dict, confirmed: set, first: dict, eligible: set, n_false: int, n_unchanged: int, objects
) -> str:
    """One row of the per-track table: a confirmed track is true when most of its detections (or,
    at confirmation, the detection that confirmed it) lie on one placed object (its id; -1: none).
    Recall counts the objects a colour feature can see (not the kinds in ``_HARD``: their own
    column says whether they were found; a track on one is a true track)."""
    hard = {k for k, o in enumerate(objects) if o.kind in _HARD}
    visible = eligible - hard
    majority = {t: max(set(v), key=v.count) for t, v in tracks.items() if t in confirmed}
    true = {t: o for t, o in majority.items() if o >= 0}
    p_at, r_at = (
        sum(o >= 0 for o in first.values()) / max(len(first), 1),
        len({o for o in first.values() if o >= 0} & visible) / max(len(visible), 1),
    )
    missed = ", ".join(objects[o].kind for o in sorted(visible - set(true.values()))) or "-"
    found_hard = ", ".join(
        f"{objects[o].kind} {'found' if o in true.values() else 'missed' if o in eligible else 'too small'}"
        for o in sorted(hard)
    )
    return (
        f"{len(majority):>9} {len(true) / max(len(majority), 1):>9.2f} "
        f"{len(set(true.values()) & visible) / max(len(visible), 1):>7.2f} "
        f"{100 * n_false / n_unchanged:>32.1f} {p_at:>19.2f} {r_at:>5.2f}  {missed:<12} {found_hard}"
    )


def _monitor_config(a):
    """The NoveltyMonitor's settings: its defaults, or the exact search everywhere under ``--exact``."""
    import hdloc

    return hdloc.MonitorConfig(index=None) if a.exact else hdloc.MonitorConfig()


def second_object_tour(model, train, W: int, H: int, config=None) -> None:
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
        ObjectPlacement("pale_poster", 35, 31.2),
    )
    gen = TourGenerator(TourSpec(width=W, height=H, seed=6, day="overcast", objects=objects))
    tour = [gen.render(i) for i in range(len(gen))]
    clean = TourGenerator(TourSpec(width=W, height=H, seed=6, day="overcast", masks=False))
    unchanged = [clean.render(i, False)[0] for i in range(len(clean))]
    base = hdloc.NoveltyMonitor(copy.deepcopy(model), config).fit(train)
    print(
        "\nnovel objects on a second tour (overcast, seed 6, every object moved), per confirmed track as above; "
        "NoveltyMonitor learning as it goes"
    )
    print(
        f"  {'objects':<44} {'confirmed':>9} {'precision':>9} {'recall':>7} {'false tracks per 100 unchanged':>32} "
        f"{'at confirmation: P':>19} {'R':>5}  {'missed':<12} hard case (not judged)"
    )
    for name, cfg in (
        ("thesis's erosion (twice), lighting at half", hdloc.NoveltyConfig(multiplier=3.0)),
        ("NoveltyMonitor.DEFAULT_CONFIG", hdloc.NoveltyMonitor.DEFAULT_CONFIG),
    ):
        b = copy.deepcopy(base)
        mon = hdloc.NoveltyMonitor(
            b.model,
            replace(b.config, objects=cfg),
            patches=b.patches_,
            frames=b.frames_,
            lighting=b.lighting_,
        )
        tracks: dict = {}
        first: dict = {}
        confirmed, eligible = set(), set()
        for frame, _, masks in tour:
            og = masks["object_grid"]
            eligible.update(int(o) for o in np.unique(og) if o >= 0 and (og == o).sum() >= mon.objects_.min_cells)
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


if __name__ == "__main__":
    main()
