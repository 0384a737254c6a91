"""Novelty judged against a tour's ground truth: untrained stretches declared (those that look like
no trained stretch apart from those that copy one), latency, false events, placed objects confirmed."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from . import metrics as ev

#: an untrained stretch shorter than this is not judged (too short for the thesis's region criteria)
MIN_STRETCH_M = 25.0


def novelty_truth(
    tour,
    train,
    rows: list,
    dets: list,
    monitor,
    untrained_m: float = 3.0,
    lookalike: Sequence | None = None,
    hard_objects: dict | None = None,
) -> dict:
    """Against the tour's ground truth: untrained stretches of at least 25 m (frames farther than
    ``untrained_m`` from every pose of the training tour, or in another world), one per hallway and
    kind — declared, latency, false events; placed objects (when the tour has masks) — a confirmed
    track is true when the detection that confirmed it (what the monitor learns) lies on a placed
    object (at least 30% of its cells): ``benchmarks/bench_novelty.py``'s "at confirmation".

    ``lookalike`` (per frame: the trained stretch the frame's stretch copies, or ``None``; from the
    world's materials, ``sim_worlds.plan.lookalikes.lookalike_of``) splits the untrained stretches into
    *distinguishable* ones (a target: every one declared) and *look-alikes* (perceptual aliasing:
    reported, no target). Without it every untrained stretch counts as distinguishable.

    ``hard_objects`` (object id → kind: objects a colour feature is not expected to see, such as a
    pale poster on a white wall) are left out of the recall and reported on their own, found or
    not; a track on one is a true track."""
    halls = [r["hallway"] for r in rows]
    fpm = float(tour.meta.get("frames_per_metre", 1.0))
    novel = _untrained(tour, train, len(rows), untrained_m)
    like = [None] * len(rows) if lookalike is None else list(lookalike)
    if len(like) != len(rows):
        raise InputError(f"lookalike must have one entry per frame ({len(rows)}); got {len(like)}")
    labels = [
        (h, "lookalike" if c is not None else "distinguishable") if n else None for h, n, c in zip(halls, novel, like)
    ]
    min_frames = int(round(MIN_STRETCH_M * fpm))
    stretches = ev.novel_stretches(labels, lambda h: h is not None, min_frames)
    short = [st for st in ev.novel_stretches(labels, lambda h: h is not None, 1) if st[2] - st[1] < min_frames]
    sc = ev.novel_region_scores(monitor.events, stretches, novel, len(halls))
    judged = [
        _run(st, like) | {"declared": p["declared"], "latency": p["latency"]}
        for st, p in zip(stretches, sc["stretches"])
    ]
    out = {
        "novel_stretches": judged,
        "declared": sc["declared"],
        "n_stretches": sc["n_stretches"],
        "false_events": sc["false_events"],
        "distinguishable": _kind(judged, "distinguishable"),
        "lookalike": _kind(judged, "lookalike"),
        "short_stretches": [_run(st, like) for st in short],
        "min_stretch_m": MIN_STRETCH_M,
    }
    objects = _object_truth(tour, dets, monitor, novel, hard_objects)
    return out if objects is None else out | objects


def _object_truth(tour, dets: list, monitor, novel: np.ndarray, hard_objects: dict | None) -> dict | None:
    """The placed objects' half of :func:`novelty_truth` (``None`` for a tour without masks)."""
    try:
        og = tour.masks()["object_grid"]
    except ValueError:  # a tour written without masks
        return None
    # confirmed track -> (the object id, or -1, under the detection that confirmed it; in an untrained place)
    judged: dict = {}
    for i, track, cells, conf in dets:
        if conf and track not in judged:
            ids = og[i][cells[:, 0], cells[:, 1]]
            ids = ids[ids >= 0]
            judged[track] = (int(np.bincount(ids).argmax()) if ids.size >= 0.3 * len(cells) else -1, bool(novel[i]))
    big = {int(v) for f in og for v in np.unique(f) if v >= 0 and (f == v).sum() >= monitor.objects_.min_cells}
    hard = {int(k): str(v) for k, v in (hard_objects or {}).items()}
    eligible = big - set(hard)
    majority = {t: o for t, (o, _) in judged.items()}
    # in an untrained place a "novel object" is mostly the place itself: judged apart
    known = {t: o for t, (o, untrained) in judged.items() if not untrained or o >= 0}
    true = {t: o for t, o in known.items() if o >= 0}
    return dict(
        objects_confirmed=len(majority),
        objects_in_untrained_places=len(majority) - len(known),
        objects_true=len(true),
        object_precision=len(true) / max(len(known), 1),
        object_recall=len(set(true.values()) & eligible) / len(eligible) if eligible else None,
        objects_eligible=len(eligible),
        hard_objects=[
            {"object": k, "kind": v, "found": k in true.values(), "large_enough": k in big}
            for k, v in sorted(hard.items())
        ],
        false_tracks_per_100_trained_frames=100 * (len(known) - len(true)) / max(int((~novel).sum()), 1),
    )


def _untrained(tour, train, n: int, untrained_m: float) -> np.ndarray:
    """Per frame: farther than ``untrained_m`` from every pose of the training tour in the same
    world, or in a world the training tour never drove. A building's frames are in the world of
    their floor (``meta["floor_worlds"]``): a floor 2 frame of ``thesis_building`` is untrained
    for a tour of ``thesis_floor3``; its floor 3 frames are judged by distance."""
    floors = tour.meta.get("floor_worlds") or train.meta.get("floor_worlds")
    if not floors and tour.meta.get("world") != train.meta.get("world"):
        return np.ones(n, bool)
    mine, theirs = np.array(frame_worlds(tour)[:n]), np.array(frame_worlds(train))
    seen = np.array([train.column("x"), train.column("y")], np.float64).T
    here = np.array([tour.column("x"), tour.column("y")], np.float64).T
    out = np.ones(n, bool)
    for name in set(mine.tolist()):
        rows, cols = np.flatnonzero(mine == name), np.flatnonzero(theirs == name)
        if len(cols):
            d = np.linalg.norm(here[rows, None, :] - seen[None, cols, :], axis=2)
            out[rows] = d.min(axis=1) > untrained_m
    return out


def frame_worlds(tour) -> list[str]:
    """Per frame: the world it is in: its tour's world, or for a building of several floors the
    one-floor world its floor is (``meta["floor_worlds"]``, by each frame's floor)."""
    meta = tour.meta
    world = str(meta.get("world"))
    by_floor = meta.get("floor_worlds")
    if not by_floor:
        return [world] * len(tour.column("x"))
    return [str(by_floor.get(str(f), f"{world}-floor{f}")) for f in tour.column("floor")]


def _run(st: tuple, like: list) -> dict:
    """A run of untrained frames ``((hallway, kind), start, stop)`` as the judge reports it."""
    (hallway, kind), start, stop = st
    return {"hallway": hallway, "kind": kind, "copies": _copies(like[start:stop]), "start": start, "stop": stop}


def _copies(like: list) -> list:
    """The trained stretches a run of frames copies, most frames first."""
    found = [c for c in like if c is not None]
    return sorted(set(found), key=lambda c: (-found.count(c), c))


def _kind(judged: list, kind: str) -> dict:
    """Declared, of how many, and the mean latency (frames) of the declared ones, for one kind of stretch."""
    mine = [j for j in judged if j["kind"] == kind]
    lat = [j["latency"] for j in mine if j["declared"]]
    return {
        "declared": sum(j["declared"] for j in mine),
        "n_stretches": len(mine),
        "mean_latency": float(np.mean(lat)) if lat else None,
    }
