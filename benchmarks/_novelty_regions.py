"""The novel-region half of ``bench_novelty.py``: detectors on tours with untrained stretches, judged per
stretch, their events learned, and a further tour recognised."""

from __future__ import annotations

import copy
import time
from dataclasses import replace

import numpy as np


def _kinds(spec, stretches_of_frames, trained_labels) -> list:
    """Per frame: the trained stretch its stretch copies by the plan's materials (a look-alike), or
    None (distinguishable) — ``sim_worlds.plan.lookalikes.lookalike_of``, as ``hdloc novelty`` judges."""
    from sim_worlds.plan.lookalikes import lookalike_of

    return lookalike_of(spec.world, stretches_of_frames, "thesis_floor3", trained_labels)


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
    mon = hdloc.NoveltyMonitor(copy.deepcopy(model), hdloc.MonitorConfig(lighting=False), patches=mem, frames=places)
    for f in frames:
        mon.step(f)
    mon.finish()
    events, splits, source = list(mon.events), list(mon.splits), _sources(mon.learned_frames, halls)
    mon.reset()
    by_f = [mon.step(f).region for f in later]
    return events, splits, source, [mon.model.recognize(f).region for f in later], by_f


def _regions_header(variants) -> None:
    print(
        "novel regions: criteria (a)-(c) (Costello (2011), Ch. V §IV.B); (a) on min A_j (the thesis; (c) on) or on "
        "the nearest remembered frame (FrameMemory; (c) off);"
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
    print(f"  {'tour':<15} {'stretch':<8} {'m':>4} {'looks':<13}" + "".join(f" | {v:^36}" for v in variants))
    print(
        f"  {'':<15} {'':<8} {'':>4} {'':<13}"
        + "".join(f" | {'declared':>8} {'latency':>7} {'by A_j':>9} {'by frame':>9}" for _ in variants)
    )


def _detect_and_learn(vname, make, model, fm, tour: dict):
    """One detector over a tour, its events learned (every frame of each: ``add_regions`` and
    ``FrameMemory.remember``), then the further tour recognised by A_j and by nearest frame.
    Returns (events, splits, new region -> its source stretch, regions by A_j, by frame)."""
    frames, halls, later = tour["frames"], tour["halls"], tour["later"]
    if make is None:  # the monitor: detects, learns as it goes, and recognises the further tour itself
        return _monitor_passes(model, fm.patches, fm, frames, halls, [f for f, _, _ in later])
    det = make()
    for r, m in zip(tour["recs"], tour["matches"]):
        det.step(m if "frame" in vname else r)
    learned, mem = copy.deepcopy(model), copy.deepcopy(fm)
    source = {}  # new region -> the stretch label most of its frames came from
    for e in det.events:
        idx = list(range(e.start, len(frames) if e.end is None else e.end))
        new, asg = learned.add_regions([frames[i] for i in idx], return_assignment=True)
        mem.remember([tour["feats"][i] for i in idx], asg)
        source.update(_sources(list(zip(idx, asg)), halls))
    by_a = [learned.recognize(f).region for f, _, _ in later]
    by_f = [mem.match_features(x).label for x in tour["later_feats"]]
    return det.events, det.splits, source, by_a, by_f


def _render_region_tour(spec, model, fm, ms: dict) -> dict:
    """A tour's frames, hallways, recognitions and frame matches (timed into ``ms``), and the further tour."""
    from sim_worlds import TourGenerator

    gen = TourGenerator(spec)
    frames, halls, stretches = [], [], []
    for i in range(len(gen)):
        f, truth, _ = gen.render(i, False)
        frames.append(f)
        halls.append(truth["hallway"])
        stretches.append(truth["stretch"])
    t = time.perf_counter()
    recs = [model.recognize(f) for f in frames]
    ms["recognize (A_j)"][0] += time.perf_counter() - t
    t = time.perf_counter()
    feats = [fm.patches.features(f) for f in frames]
    matches = [fm.match_features(f) for f in feats]
    ms["FrameMemory.match"][0] += time.perf_counter() - t
    for k in ms:
        ms[k][1] += len(frames)
    further = TourGenerator(replace(spec, seed=5))
    later = [further.render(i, False) for i in range(len(further))]
    return dict(
        plan=gen.world.plan,
        frames=frames,
        halls=halls,
        stretches=stretches,
        recs=recs,
        feats=feats,
        matches=matches,
        later=later,
        later_feats=[fm.patches.features(f) for f, _, _ in later],
    )


def _region_rows(sc, stretches, kinds, result, later, tot) -> list[str]:
    """One detector's cells of the table, per stretch, with its totals accumulated into ``tot``
    (``kinds``: per stretch, "distinguishable" or "look-alike")."""
    events, splits, source, by_a, by_f = result
    tot[0] += sc["n_stretches"]
    tot[1] += sc["declared"]
    tot[2] += sc["false_events"]
    tot[6] += len(splits)
    cells = []
    for st, p, kind in zip(stretches, sc["stretches"], kinds):
        k = tot[7].setdefault(kind, [0, 0, []])
        k[0] += 1
        k[1] += p["declared"]
        if p["declared"]:
            k[2].append(p["latency"])
        lab = st[0]
        own = [i for i, (_, tr, _) in enumerate(later) if tr["hallway"] == lab]
        got_a = np.mean([source.get(by_a[i]) == lab for i in own]) if own and p["declared"] else float("nan")
        got_f = np.mean([source.get(by_f[i]) == lab for i in own]) if own and p["declared"] else float("nan")
        if p["declared"]:
            tot[3].append(p["latency"])
            tot[4].append(got_a)
            tot[5].append(got_f)
        cells.append(
            f" | {'yes' if p['declared'] else 'no':>8} {p['latency'] if p['declared'] else '-':>7} "
            f"{got_a:>9.2f} {got_f:>9.2f}"
        )
    return cells


def _regions_totals(totals: dict, ms: dict) -> None:
    print(
        f"  {'all':<42}"
        + "".join(
            f" | {f'{t[1]}/{t[0]}':>8} {np.mean(t[3]) if t[3] else float('nan'):>7.1f} "
            f"{np.nanmean(t[4]) if t[4] else float('nan'):>9.2f} {np.nanmean(t[5]) if t[5] else float('nan'):>9.2f}"
            for t in totals.values()
        )
    )
    print("  false events (covering mostly trained frames): " + ", ".join(f"{v} {t[2]}" for v, t in totals.items()))
    for kind, what in (
        ("distinguishable", "the target: all declared, 0 false events, mean latency <= 30 frames"),
        ("look-alike", "the same wall, floor and ceiling colours as a trained stretch: perceptual aliasing, no target"),
    ):
        cells = []
        for v, t in totals.items():
            n, d, lat = t[7].get(kind, [0, 0, []])
            cells.append(f"{v} {d}/{n}" + (f" (latency {np.mean(lat):.1f})" if lat else ""))
        print(f"  {kind} stretches declared ({what}): " + ", ".join(cells))
    print(
        "  split candidates ((a) and (b) held, one region dominated; none of these tours has a region that should be "
        "two): " + ", ".join(f"{v} {t[6]}" for v, t in totals.items())
    )
    print(
        "  ms/frame: "
        + ", ".join(f"{k} {1000 * v[0] / max(v[1], 1):.1f}" for k, v in ms.items())
        + " (FrameMemory.match includes its feature extraction)"
    )


def regions(model, train, W: int, H: int, index=None) -> None:
    """Novel regions: three detectors on three tours, judged per untrained stretch; then each
    detector's events are learned (``add_regions``, and ``FrameMemory.remember`` with the new
    regions as labels) and a further tour (seed 5) is recognised. ``index``: the patch memory
    (and so the frame memory and the NoveltyMonitor over it) searches this inverted file."""
    import hdloc
    import hdloc.evaluation.metrics as ev
    from sim_worlds import TourSpec

    TRAINED = {"H1", "H2", "H3", "H4", "H5", "H6"}
    from sim_worlds import world_floor

    # the stretches of the trained hallways (the training loop drives them all)
    TRAINED_STRETCHES = {
        st.label for h in world_floor("thesis_floor3").hallways if h.name in TRAINED for st in h.stretches
    }
    t = time.perf_counter()
    patches = hdloc.memory.PatchMemory(index=index).fit(train)
    fm = hdloc.memory.FrameMemory(patches).fit_features([patches.features(f) for f in train], model.frame_region_)
    print(
        f"\n{fm} built in {time.perf_counter() - t:.1f} s (patch memory, folded hues, and held-out calibration)"
        + ("" if index is None else f"; with an index, {index}")
    )
    variants = {
        "min A_j, 25 in a row": lambda: hdloc.novelty.NovelRegionDetector.for_model(model, min_fraction=1.0),
        "min A_j, 25 of 36": lambda: hdloc.novelty.NovelRegionDetector.for_model(model),
        "nearest frame, 25 of 36": lambda: hdloc.novelty.NovelRegionDetector.for_frame_memory(fm),
        "NoveltyMonitor": None,  # nearest frame, learning on the way; recognises by its FrameTracker
    }
    _regions_header(variants)
    # per variant: stretches, declared, false events, latencies, learned by A_j, by frame, split candidates
    # ... and per kind of stretch (distinguishable, look-alike): [stretches, declared, latencies]
    totals = {v: [0, 0, 0, [], [], [], 0, {}] for v in variants}
    ms = {"recognize (A_j)": [0.0, 0], "FrameMemory.match": [0.0, 0]}
    for tname, spec in (
        ("extensions", TourSpec(width=W, height=H, route="extensions", seed=4)),
        ("thesis_floor2", TourSpec(world="thesis_floor2", width=W, height=H, seed=4)),
        ("other_building", TourSpec(world="other_building", width=W, height=H, seed=4)),
    ):
        tour = _render_region_tour(spec, model, fm, ms)
        trained = TRAINED if spec.world == "thesis_floor3" else set()
        halls = tour["halls"]
        novel = np.array([h not in trained for h in halls])
        stretches = ev.novel_stretches(halls, lambda h: h not in trained, int(round(25 * spec.frames_per_metre)))
        like = _kinds(spec, tour["stretches"], TRAINED_STRETCHES)
        copies = []
        for st in stretches:
            c = [x for x in like[st[1] : st[2]] if x is not None]
            copies.append(max(set(c), key=c.count) if len(c) > (st[2] - st[1]) / 2 else None)
        kinds = ["look-alike" if c else "distinguishable" for c in copies]
        rows = {st: [] for st in stretches}
        for vname, make in variants.items():
            result = _detect_and_learn(vname, make, model, fm, tour)
            sc = ev.novel_region_scores(result[0], stretches, novel, len(tour["frames"]))
            for st, cell in zip(stretches, _region_rows(sc, stretches, kinds, result, tour["later"], totals[vname])):
                rows[st].append(cell)
        for st, c in zip(stretches, copies):
            print(
                f"  {tname:<15} {st[0]:<8} {(st[2] - st[1]) / spec.frames_per_metre:>4.0f} "
                f"{'like ' + c if c else 'distinct':<13}" + "".join(rows[st])
            )
    _regions_totals(totals, ms)
