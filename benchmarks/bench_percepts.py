"""Do the percepts carry the building? Percept ↔ material purity under the thesis's thinning and
pruning and under settings scaled to the tour, on rendered tours with their material ground truth.

    python benchmarks/bench_percepts.py [--size 360x240] [--every 3] [--worlds thesis_floor3 procedural-11]

Every ``--every``-th frame of a tour is rendered with its segmentation; each patch gets the
majority material of its pixels (``sim_worlds.tours.masks.material_grid``) and its nearest percept.
Printed per setting: percepts kept, the share of vectors thinning kept, *purity* (the share of
patches whose percept's majority material is their own), *coverage* (of the materials behind at
least 1 % of the patches, the share that is the majority material of some percept) and the
learning time. Settings (``hdloc.LocationConfig.for_tour(..., percepts=...)``): ``"thesis"``
(today's default: the thesis's 1,000-member pruning scaled by the database before thinning) and
``"scaled"`` (thinning keeps the third of each frame the thesis's frames kept, pruning at the
thesis's share of the thinned database).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import hdloc
from hdloc.percepts.learning import thin_frame

SETTINGS = ("thesis", "scaled")


def material_names(world: str, details: bool = True) -> list[str]:
    """The names of the materials ``material_grid`` indexes, of the world a tour renders (with its
    fittings, as ``TourSpec`` draws it by default)."""
    import mujoco

    from sim_worlds import get_world

    m = get_world(world, details=details).model
    return [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_MATERIAL, i) or f"material {i}" for i in range(m.nmat)]


def render(world: str, size, every: int):
    from sim_worlds import TourGenerator, TourSpec
    from sim_worlds.tours.masks import material_grid

    g = TourGenerator(TourSpec(world=world, width=size[0], height=size[1], masks=False))
    frames, grids = [], []
    for i in range(0, len(g), every):
        frames.append(g.render(i, with_truth=False)[0])
        grids.append(material_grid(g.world, g.renderer.segmentation()))
    return frames, grids, len(g)


def purity(percepts: np.ndarray, feats, grids, names=None) -> tuple[float, float]:
    clf = hdloc.percepts.NearestMeanClassifier(percepts)
    labs = np.concatenate([clf.dots(f)[0] for f in feats])
    mats = np.concatenate([g.ravel() for g in grids])
    ok = mats >= 0
    labs, mats = labs[ok], mats[ok]
    table = np.zeros((percepts.shape[0], mats.max() + 1), np.int64)
    np.add.at(table, (labs, mats), 1)
    pure = table.max(axis=1).sum() / max(labs.size, 1)
    share = table.sum(axis=0) / max(labs.size, 1)
    common = np.flatnonzero(share >= 0.01)
    owned = set(table.argmax(axis=1)[table.sum(axis=1) > 0])
    coverage = np.mean([m in owned for m in common]) if common.size else 0.0
    if names is not None:
        for m in common:
            if m not in owned:  # which percept its patches go to, and whose that percept is
                k = int(table[:, m].argmax())
                part = table[k, m] / table[:, m].sum()
                print(
                    f"      not covered: {names[m]} ({100 * share[m]:.1f}% of patches): {part:.0%} of it in "
                    f"percept {k}, whose majority is {names[int(table[k].argmax())]}"
                )
    return float(pure), float(coverage)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--size", default="360x240")
    p.add_argument("--every", type=int, default=3)
    p.add_argument("--worlds", nargs="+", default=["thesis_floor3", "procedural-11"])
    p.add_argument("--explain", action="store_true", help="name the materials no percept covers")
    a = p.parse_args()
    size = tuple(int(v) for v in a.size.split("x"))
    for world in a.worlds:
        t = time.perf_counter()
        frames, grids, n_tour = render(world, size, a.every)
        feats = [hdloc.extract_features(f) for f in frames]
        n_mat = len(np.unique(np.concatenate([g.ravel() for g in grids])))
        print(
            f"\n{world} {size[0]}x{size[1]}: {len(frames)} of {n_tour} frames, {n_mat} materials seen, "
            f"rendered in {time.perf_counter() - t:.0f} s"
        )
        print(f"  {'percepts':<10} {'kept':>8} {'thinned':>8} {'purity':>8} {'coverage':>9} {'learn s':>8}")
        thin_frame(feats[0])  # JIT warm-up
        names = material_names(world)
        for setting in SETTINGS:
            cfg = hdloc.LocationConfig.for_tour(len(frames), *size, percepts=setting)
            t = time.perf_counter()
            perc = hdloc.percepts.learn_percepts(feats, cfg.percepts, np.random.default_rng(0))
            dt = time.perf_counter() - t
            pure, cover = purity(perc.means, feats, grids, names if a.explain else None)
            print(
                f"  {setting:<10} {perc.means.shape[0]:>8} {perc.n_database / perc.n_vectors:>8.1%} "
                f"{pure:>8.1%} {cover:>9.1%} {dt:>8.1f}"
            )


if __name__ == "__main__":
    main()
