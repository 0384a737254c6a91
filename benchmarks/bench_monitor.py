"""What the NoveltyMonitor costs, beside the recogniser it rides along with (same frames, same run).

Trains a model on one loop, builds a ``NoveltyMonitor`` from it (timed: the patch, frame and
hue-saturation memories), then streams a cloudy loop: ms/frame of ``monitor.step`` (with and
without the lighting test) against ``model.recognize`` and ``FrameMemory.match`` on the same
frames; frames/s; the exact nearest-patch search beside the plain accumulation it replaced (same
rows); what learning a novel region's frames into the frame memory costs (``FrameMemory.remember``,
beside remembering them frame by frame); the memory of the monitor, exact and indexed (their arrays), and peak RSS.

Also, with ``--real DIR [--real-query DIR2]``, a FrameMemory of 200 frames of real footage scaled to
``--real-width`` (480: Gardens Point at 480x270), exact and with an index (and with coarser words, radius
1.0): its build time, ms per matched frame and matches within 3 frames, and the exact search beside the plain one.

Run: ``python benchmarks/bench_monitor.py [--width 360 --height 240] [--frames 200] [--real DIR [--real-only]]``
(720x480: the thesis's frames; fitting the exact memories then takes several minutes: ``--indexed-only``
builds and streams the monitor's default alone, beside ``model.recognize``).
"""

from __future__ import annotations

import argparse
import copy
import resource
import time

import numpy as np


def _nbytes(obj, seen=None) -> int:
    """Bytes of the numpy arrays reachable from ``obj``'s attributes (no double counting)."""
    seen = set() if seen is None else seen
    while isinstance(obj, np.ndarray) and isinstance(obj.base, np.ndarray):
        obj = obj.base  # a view: the array whose memory it shares, counted once
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        return obj.nbytes
    if isinstance(obj, (list, tuple)):
        return sum(_nbytes(v, seen) for v in obj)
    if isinstance(obj, dict):
        return sum(_nbytes(v, seen) for v in obj.values())
    if hasattr(obj, "__dict__"):
        return sum(_nbytes(v, seen) for v in vars(obj).values())
    return 0


def _recall(exact, fast, frames) -> str:
    """How often the indexed monitor's nearest-patch search finds what the exact search of the same
    rows finds, and how far off it is when it does not."""
    import hdloc

    mem = fast.patches_
    same_rows = hdloc.memory.PatchMemory(mem.radius, mem.config)._set(
        mem.indptr_, mem.indices_, mem.values_, mem.n_features_, mem.frame_of_
    )
    thr = mem.threshold(fast.config.objects.multiplier)
    plain = [mem.nearest(mem.features(f)) for f in frames]
    got = [mem.nearest(mem.features(f), exact_above=thr) for f in frames]  # as the monitor searches
    ref = [same_rows.nearest(mem.features(f)) for f in frames]
    same = np.mean(np.concatenate([(g[0] == r[0]).ravel() for g, r in zip(got, ref)]))
    excess = np.concatenate([(g[1] - r[1]).ravel() for g, r in zip(got, ref)])
    side = lambda a: np.mean(np.concatenate([((g[1] > thr) != (r[1] > thr)).ravel() for g, r in zip(a, ref)]))  # noqa: E731
    rechecked = np.mean(np.concatenate([(p[1] > thr).ravel() for p in plain]))
    return (
        f"index: {len(mem)} rows ({len(exact.patches_)} exact), the exact nearest row for {same:.3f} of the patches; "
        f"distance excess mean {excess.mean():.4f}, 99th percentile {np.quantile(excess, 0.99):.3f}; "
        f"{side(got):.4f} of the cells on the other side of the novelty threshold ({side(plain):.4f} without the "
        f"exact search beyond it, which searched {rechecked:.3f} of the patches exactly)"
    )


def _search(mem, features, label: str) -> None:
    """The exact nearest-patch search (``PatchMemory.nearest``, one thread) beside the plain
    accumulation over every posting list it replaced (``nearest_neighbour``), same rows, same frames."""
    from hdloc import set_threads
    from hdloc._core.sparse import nearest_neighbour

    plain = lambda f: nearest_neighbour(f.indptr, f.indices, f.values, *mem._post[:3], len(mem))  # noqa: E731
    keep = set_threads(1)
    try:
        ms, out = {}, {}
        for name, fn in (("plain accumulation (baseline)", plain), ("PatchMemory.nearest", mem.nearest)):
            fn(features[0])
            t = time.perf_counter()
            out[name] = [fn(f) for f in features]
            ms[name] = (time.perf_counter() - t) / len(features) * 1000
    finally:
        set_threads(keep)
    base, (b, n) = next(iter(ms)), out.values()
    same = all(np.array_equal(x[0], y[0].ravel()) for x, y in zip(b, n))
    print(f"\nthe exact nearest-patch search, {label}: {len(mem)} rows, {len(features)} frames, one thread")
    for name, v in ms.items():
        print(f"  {name:<30} {v:>9.1f} ms/frame {ms[base] / v:>6.2f}x")
    print(f"  the same nearest rows: {same}")


def _stream(model, monitor, plain, frames, indexed=None) -> None:
    """Each stage's ms/frame on one loop, beside ``model.recognize`` (``monitor`` None: the indexed one only)."""
    from hdloc import set_threads

    rows = {"model.recognize (baseline)": lambda f: model.recognize(f)}
    if monitor is not None:
        single = copy.deepcopy(monitor)

        def one_thread(f):  # the nearest-patch search in the calling thread only
            keep = set_threads(1)
            try:
                single.step(f)
            finally:
                set_threads(keep)

        rows |= {
            "FrameMemory.match (exact)": lambda f: monitor.frames_.match(f),
            "NoveltyMonitor.step, exact search": monitor.step,
            "  without the lighting test": plain.step,
            "  search in 1 thread, not the default": one_thread,
        }
    if indexed is not None:
        rows["NoveltyMonitor.step, its default (an index)"] = indexed.step
    for fn in rows.values():
        fn(frames[0])  # warm-up (numba, caches)
    spent = dict.fromkeys(rows, 0.0)
    for b in range(0, len(frames), 10):  # blocks of 10 frames through every row in turn: the machine's
        for name, fn in rows.items():  # slow spells fall on all alike (each row sees its frames in order)
            t = time.perf_counter()
            for f in frames[b : b + 10]:
                fn(f)
            spent[name] += time.perf_counter() - t
    ms = {name: v / len(frames) * 1000 for name, v in spent.items()}
    base = ms["model.recognize (baseline)"]
    print(f"\n{len(frames)} frames of a cloudy loop, one after another, in blocks of 10 through every row in turn")
    print(f"  {'':<30} {'ms/frame':>9} {'frames/s':>9} {'x recognize':>12}")
    for name, v in ms.items():
        print(f"  {name:<30} {v:>9.1f} {1000 / v:>9.1f} {v / base:>12.1f}")


def _learning(monitor, W: int, H: int, n_frames: int) -> None:
    """Remembering a new building's frames at once, beside frame by frame."""
    from sim_worlds import TourGenerator, TourSpec

    # learning a novel region: its frames join the frame memory (and their new patches the patch memory)
    other = TourGenerator(TourSpec(world="other_building", width=W, height=H, seed=4, masks=False))
    novel = [monitor.frames_.patches.features(other.render(i, False)[0]) for i in range(min(n_frames, len(other)))]
    one, batch = copy.deepcopy(monitor.frames_), copy.deepcopy(monitor.frames_)
    t = time.perf_counter()
    for f in novel:  # the former way: patch memory frame by frame (its postings rebuilt twice a frame), then describe
        one.patches.remember(f)
    one.remember(novel, 0, patches=False)
    t_one = time.perf_counter() - t
    t = time.perf_counter()
    batch.remember(novel, 0)
    t_batch = time.perf_counter() - t
    same = np.array_equal(one.descriptors_, batch.descriptors_) and np.array_equal(
        one.patches.indices_, batch.patches.indices_
    )
    print(
        f"\nlearning {len(novel)} frames of a new building into the frame memory "
        f"({len(batch.patches) - len(monitor.frames_.patches)} new words; identical results: {same})"
    )
    print(f"  {'frame by frame (baseline)':<30} {1000 * t_one / len(novel):>9.1f} ms/frame")
    print(
        f"  {'FrameMemory.remember':<30} {1000 * t_batch / len(novel):>9.1f} ms/frame  ({t_one / t_batch:.1f}x faster)"
    )


def _real(path: str, n: int, query: str | None, width: int) -> None:
    """A FrameMemory of the first ``n`` frames of real footage scaled to ``width`` (0: as they are),
    exact and with an index (with the default radius of 0.5 and with coarser words, radius 1.0): the
    time to build it and to match every other frame of ``query``
    (another traversal; default the same footage), and how often the match lies within 3 frames
    of the query's own number (the footage's frames are numbered place by place, as Gardens Point's)."""
    import hdloc
    from hdloc.evaluation.realism import resize_to_width
    from sim_worlds import read_tour

    scale = (lambda f: resize_to_width(f, width)) if width else (lambda f: f)  # noqa: E731
    tour = read_tour(path)
    frames = [scale(tour.frame(i)) for i in range(min(n, len(tour)))]
    other = read_tour(query) if query else tour
    numbers = np.arange(0, len(other), 2)
    held = [scale(other.frame(int(i))) for i in numbers]
    h, w = frames[0].shape[:2]
    print(f"\nreal footage {path}: {len(frames)} frames {w}x{h}; matched: {len(held)} frames of {query or path}")
    print(f"  {'FrameMemory':<34} {'built s':>8} {'match ms/frame':>15} {'words':>7}  same nearest frame  within 3")
    ref = exact = None
    rows = (
        ("exact (baseline)", None, 0.5),
        ("index, IndexConfig()", hdloc.memory.IndexConfig(), 0.5),
        ("index, probe=2", hdloc.memory.IndexConfig(probe=2), 0.5),
        ("index, coarser words: radius=1.0", hdloc.memory.IndexConfig(), 1.0),
    )
    for name, index, radius in rows:
        t = time.perf_counter()
        fm = hdloc.memory.FrameMemory(radius=radius, index=index).fit(frames)
        t_build = time.perf_counter() - t
        queries = [fm.patches.features(f) for f in held]
        fm.match_features(queries[0])
        t = time.perf_counter()
        got = [fm.match_features(q).frame for q in queries]
        t_match = (time.perf_counter() - t) / len(queries) * 1000
        ref = got if ref is None else ref
        same = np.mean(np.array(got) == np.array(ref))
        near = np.mean(np.abs(np.array(got) - numbers) <= 3)
        print(f"  {name:<34} {t_build:>8.1f} {t_match:>15.1f} {len(fm.patches):>7}  {same:>18.3f}  {near:>8.3f}")
        exact = fm if index is None else exact
    _search(exact.patches, [exact.patches.features(f) for f in held[::5]], f"the frames of {query or path}")


def _indexed_only(model, train, frames, t_train: float) -> None:
    """The monitor's default alone: built, and streamed beside ``model.recognize``."""
    import hdloc

    t = time.perf_counter()
    indexed = hdloc.NoveltyMonitor(copy.deepcopy(model)).fit(train)
    t_fit = time.perf_counter() - t
    h, w = model.frame_shape_
    print(f"{w}x{h}, {len(train)} training frames: model trained in {t_train:.1f} s; {indexed} built in "
          f"{t_fit:.1f} s ({t_fit / t_train:.1f}x the training)")  # fmt: skip
    _stream(model, None, None, frames, indexed)
    print(f"\npeak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GiB")


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--width", type=int, default=360)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--frames", type=int, default=200, help="frames of the test loop to stream")
    p.add_argument("--learn-frames", type=int, default=150, help="frames of a new building to learn (timed)")
    p.add_argument("--real", default=None, help="a tour or image folder of real footage: FrameMemory on its frames")
    p.add_argument("--real-frames", type=int, default=200)
    p.add_argument("--real-width", type=int, default=480, help="scale the footage to this width (0: as it is)")
    p.add_argument("--real-query", default=None, help="another traversal of the same place to match (default: --real)")
    p.add_argument("--real-only", action="store_true", help="only the FrameMemory on --real (no rendered world)")
    p.add_argument("--indexed-only", action="store_true", help="only the monitor's default beside model.recognize")
    a = p.parse_args()
    if a.real_only:
        if a.real is None:
            p.error("--real-only needs --real DIR")
        _real(a.real, a.real_frames, a.real_query, a.real_width)
        print(f"\npeak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GiB")
        return
    import hdloc
    from sim_worlds import TourGenerator, TourSpec

    W, H = a.width, a.height
    g = TourGenerator(TourSpec(width=W, height=H, seed=1))
    train = [g.render(i, False)[0] for i in range(len(g))]
    t = time.perf_counter()
    model = hdloc.train_location_model(train, hdloc.LocationConfig.for_tour(len(train), W, H))  # as `hdloc train`
    t_train = time.perf_counter() - t
    test = TourGenerator(TourSpec(width=W, height=H, seed=3, day="cloudy", masks=False))
    frames = [test.render(i, False)[0] for i in range(min(a.frames, len(test)))]
    if a.indexed_only:
        return _indexed_only(model, train, frames, t_train)
    t = time.perf_counter()
    monitor = hdloc.NoveltyMonitor(copy.deepcopy(model), hdloc.MonitorConfig(index=None)).fit(train)  # exact
    t_fit = time.perf_counter() - t
    mem, pl = copy.deepcopy((monitor.patches_, monitor.frames_))
    plain = hdloc.NoveltyMonitor(
        copy.deepcopy(model), hdloc.MonitorConfig(lighting=False, index=None), patches=mem, frames=pl
    )
    print(
        f"{W}x{H}, {len(train)} training frames: model trained in {t_train:.1f} s; {monitor} built in {t_fit:.1f} s "
        f"({t_fit / t_train:.1f}x the training)"
    )
    t = time.perf_counter()
    indexed = hdloc.NoveltyMonitor(copy.deepcopy(model), hdloc.MonitorConfig(index=hdloc.memory.IndexConfig())).fit(
        train
    )
    print(f"with an index (IndexConfig()): {indexed} built in {time.perf_counter() - t:.1f} s ({t_fit:.1f} s exact)")
    print("  " + _recall(monitor, indexed, frames[::10]))
    _search(monitor.patches_, [monitor.patches_.features(f) for f in frames[::5]], "the cloudy loop")
    _stream(model, monitor, plain, frames, indexed)
    _learning(monitor, W, H, a.learn_frames)
    if a.real is not None:
        _real(a.real, a.real_frames, a.real_query, a.real_width)
    exact_mib, indexed_mib, model_mib = (_nbytes(x) / 2**20 for x in (monitor, indexed, monitor.model))
    print(
        f"\nmonitor arrays: {exact_mib:.0f} MiB exact, {indexed_mib:.0f} MiB with the index "
        f"(model {model_mib:.0f} MiB); "
        f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GiB"
    )


if __name__ == "__main__":
    main()
