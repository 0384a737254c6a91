"""The thesis's Tables 6-1 and 6-2 re-measured: training-phase times of the MST system and the
K-means system, and ms/frame of exact NN, the a-NN tree, the MLE tree and nearest mean on the
same model and frames, with their agreement with exact NN.

Run: ``python benchmarks/bench_earlier.py [--width 720 --height 480 --frames 120]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def _parse() -> argparse.Namespace:
    p = argparse.ArgumentParser()
    p.add_argument("--width", type=int, default=720)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--frames", type=int, default=120)
    p.add_argument("--mst-vectors", type=int, default=4000)
    p.add_argument("--min-leaf", type=int, default=50)
    p.add_argument("--checks", type=int, default=200, help="training vectors compared by the best-bin-first tree")
    return p.parse_args()


def _database(a):
    """A tour's features, a test frame of another day, the K-means percepts (timed) and the labelled
    database of thinned vectors the earlier methods search."""
    import hdloc
    from hdloc.percepts.learning import stack_features
    from sim_worlds import TourGenerator, TourSpec

    g = TourGenerator(TourSpec(width=a.width, height=a.height, frames=a.frames))
    feats = [hdloc.extract_features(g.render(i, False)[0]) for i in range(len(g))]
    test = hdloc.extract_features(
        TourGenerator(TourSpec(width=a.width, height=a.height, frames=60, day="cloudy", seed=5)).render(50, False)[0]
    )
    # the K-means system: thinning -> K-means -> prune/merge
    t = time.perf_counter()
    perc = hdloc.percepts.learn_percepts(feats, hdloc.PerceptConfig(min_cluster_size=0.002), np.random.default_rng(0))
    t_km = time.perf_counter() - t
    nm = hdloc.percepts.NearestMeanClassifier(perc.means)
    # the labelled database: the thinned vectors, labelled by their nearest percept
    kept = [hdloc.percepts.thin_frame(f)[0] for f in feats]
    ip, ix, vv = stack_features(feats, kept)
    db = hdloc.PatchFeatures(ip, ix, vv, (ip.size - 1, 1), (0, 0), feats[0].n_features)
    data = hdloc.comparison.LabelledVectors(ip, ix, vv, nm.dots(db)[0].astype(np.int64), db.n_features)
    print(
        f"{len(feats)} frames {a.width}x{a.height}; database {len(data)} thinned vectors, {perc.means.shape[0]} "
        "percepts"
    )
    return feats, test, nm, data, t_km


def _training_table(a, feats, test, data, t_km):
    """Table 6-1: the K-means system against the MST system (Hunter's thinning, MST, the a-NN tree)."""
    import hdloc

    sub = data.subset(np.random.default_rng(0).choice(len(data), size=min(a.mst_vectors, len(data)), replace=False))
    t = time.perf_counter()
    hdloc.comparison.hunter_thinning(feats[:10])
    t_hunter = (time.perf_counter() - t) * len(feats) / 10
    t = time.perf_counter()
    clusters, cuts, _ = hdloc.comparison.mst_clusters(sub)
    t_mst_sub = time.perf_counter() - t
    t_mst = t_mst_sub * (len(data) / len(sub)) ** 2  # extrapolated as O(N^2)
    t = time.perf_counter()
    trees = {
        "checks": hdloc.comparison.SearchTree.validated(
            data, test, agreement=0.98, tries=20, min_leaf=a.min_leaf, checks=a.checks
        )
    }
    t_tree = time.perf_counter() - t
    trees["thesis"] = hdloc.comparison.SearchTree.validated(data, test, agreement=0.98, tries=20, min_leaf=a.min_leaf)
    print("\nTable 6-1 (ours): training phase")
    print(f"  K-means system (thinning, K-means, merge): {t_km:.1f} s")
    print(
        f"  MST system: Hunter's thinning {t_hunter:.1f} s (from 10 frames) + MST {t_mst:.0f} s (extrapolated from "
        f"{len(sub)} vectors in {t_mst_sub:.1f} s; {cuts} automatic cuts, {clusters.max() + 1} clusters) + a-NN tree "
        f"{t_tree:.1f} s ({trees['checks'][2]} tries)"
    )
    print(f"  ratio MST system / K-means system: {(t_hunter + t_mst + t_tree) / t_km:.0f}x")
    return trees


def _timed(fn, reps=5):
    fn()
    t0 = time.perf_counter()
    for _ in range(reps):
        out = fn()
    return (time.perf_counter() - t0) / reps * 1000, out


def _query_table(a, test, nm, data, trees) -> None:
    """Table 6-2: ms per frame of each search, and its agreement with the exact nearest neighbour."""
    import hdloc

    (tree, agreement, tries), (thesis_tree, thesis_agreement, thesis_tries) = trees["checks"], trees["thesis"]
    exact = hdloc.comparison.ExactNearestNeighbour(data)
    rows = np.random.default_rng(1).choice(test.n_patches, size=min(300, test.n_patches), replace=False)
    part = test.subset(np.sort(rows))
    t = time.perf_counter()
    ex_idx, _ = exact.nearest(part)
    t_ex = (time.perf_counter() - t) * test.n_patches / part.n_patches
    ex_lab = data.labels[ex_idx]
    mle = hdloc.comparison.SearchTree(
        data, min_leaf=a.min_leaf, seed=thesis_tries - 1, mle=True
    )  # the thesis's, by majority
    t_tree_q, tree_lab = _timed(lambda: tree.classify(part))
    t_thesis_q, thesis_lab = _timed(lambda: thesis_tree.classify(part))
    t_mle_q, mle_lab = _timed(lambda: mle.classify(part))
    t_nm, _ = _timed(lambda: nm.dots(test)[0], 50)
    scale = test.n_patches / part.n_patches
    nm_part = nm.dots(part)[0]
    print("\nTable 6-2 (ours): ms per frame, and agreement with exact NN")
    print(f"  {'method':<22} {'ms/frame':>12} {'agreement':>10} {'thesis ms/frame':>15}")
    print(
        f"  {'exact NN':<22} {t_ex * 1000:>12.1f} {1.0:>10.3f} {'> 7,200,000':>15}   (on {part.n_patches} patches, "
        "extrapolated)"
    )
    print(
        f"  {'a-NN tree (thesis)':<22} {t_thesis_q * scale:>12.1f} {np.mean(thesis_lab == ex_lab):>10.3f} "
        f"{'~12,000':>15}   (best of {thesis_tries}: agreement on the whole frame {thesis_agreement:.3f})"
    )
    print(
        f"  {f'a-NN tree, {a.checks} checks':<22} {t_tree_q * scale:>12.1f} {np.mean(tree_lab == ex_lab):>10.3f} "
        f"{'':>15}   (tree {tries} of 20: agreement on the whole frame {agreement:.3f})"
    )
    print(f"  {'MLE tree':<22} {t_mle_q * scale:>12.1f} {np.mean(mle_lab == ex_lab):>10.3f} {'~5,000':>15}")
    print(f"  {'nearest mean':<22} {t_nm:>12.2f} {np.mean(nm_part == ex_lab):>10.3f} {'50-100':>15}")
    print(
        f"  ratios to nearest mean: exact NN {t_ex * 1000 / t_nm:.0f}x, "
        f"a-NN (thesis) {t_thesis_q * scale / t_nm:.0f}x, a-NN {a.checks} checks {t_tree_q * scale / t_nm:.0f}x, "
        f"MLE {t_mle_q * scale / t_nm:.0f}x"
    )


def main() -> None:
    a = _parse()
    feats, test, nm, data, t_km = _database(a)
    trees = _training_table(a, feats, test, data, t_km)
    _query_table(a, test, nm, data, trees)


if __name__ == "__main__":
    main()
