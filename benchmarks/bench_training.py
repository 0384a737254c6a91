"""Training (thinning → K-means → merge), region discovery and recognition on a tour of the
default world, beside straightforward numpy/scipy versions run on a subset in the same run.

Run: ``python benchmarks/bench_training.py [--width 720 --height 480 --frames N] [--camera robot]``
(the camera of the tour: the main job's ``robot`` by default).
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np


def _percepts_and_baselines(frames, feats, cfg) -> None:
    """Percept learning, then thinning and one k-means iteration beside scipy's CSR products."""
    import scipy.sparse as sp

    import hdloc
    from hdloc.percepts.learning import kmeans_sparse, stack_features, thin_frame

    thin_frame(feats[0])  # JIT warm-up
    t = time.perf_counter()
    perc = hdloc.percepts.learn_percepts(feats, cfg.percepts, np.random.default_rng(0), threads=2)
    t_train = time.perf_counter() - t
    print(
        f"percepts: {perc.means.shape[0]} from {perc.n_database} of {perc.n_vectors} vectors, "
        f"{perc.kmeans_iterations} k-means iterations: {t_train:.1f} s"
    )
    # baselines on a subset: thinning with scipy X @ X.T, one k-means iteration with scipy CSR
    sub = feats[:: max(1, len(feats) // 10)][:10]
    t = time.perf_counter()
    for f in sub:
        thin_frame(f)
    t_thin = (time.perf_counter() - t) / len(sub)
    t = time.perf_counter()
    for f in sub:
        X = sp.csr_matrix((f.values, f.indices, f.indptr), shape=(f.n_patches, f.n_features))
        G = (X @ X.T).toarray()
        np.fill_diagonal(G, -1)
        G.max(1)
    t_thin_sp = (time.perf_counter() - t) / len(sub)
    print(
        f"thinning per frame: numba {t_thin * 1000:.1f} ms, scipy X@X.T {t_thin_sp * 1000:.1f} ms "
        f"({t_thin_sp / t_thin:.1f}x)"
    )
    ip, ix, vv = stack_features(feats)
    km1 = lambda: kmeans_sparse(ip, ix, vv, feats[0].n_features, 40, np.random.default_rng(0), max_iter=1)  # noqa: E731
    km1()
    t = time.perf_counter()
    km1()
    t_km = time.perf_counter() - t
    X = sp.csr_matrix((vv, ix, ip), shape=(ip.size - 1, feats[0].n_features))
    M = np.random.default_rng(0).random((40, X.shape[1]))
    t = time.perf_counter()
    d = np.asarray(X @ M.T)
    lab = ((M * M).sum(1)[None] - 2 * d).argmin(1)
    for k in range(40):
        sel = lab == k
        if sel.any():
            np.asarray(X[sel].mean(0))
    t_km_sp = time.perf_counter() - t
    print(
        f"one k-means iteration over {X.shape[0]} vectors: numba {t_km:.2f} s, scipy {t_km_sp:.2f} s "
        f"({t_km_sp / t_km:.1f}x)"
    )


def _recognition_baseline(model, frames, feats) -> None:
    """``model.recognize`` beside the same eq. 4.5 written with scipy CSR products per region."""
    import scipy.sparse as sp

    local = model.local_means_
    model.recognize(frames[0])
    t = time.perf_counter()
    for f in frames[::5]:
        model.recognize(f)
    t_rec = (time.perf_counter() - t) / len(frames[::5]) * 1000
    f0 = feats[0]
    X0 = sp.csr_matrix((f0.values, f0.indices, f0.indptr), shape=(f0.n_patches, f0.n_features))
    t = time.perf_counter()
    for _ in range(5):
        for j in range(model.n_regions):
            D = np.asarray(X0 @ local[j].T)
            lab = D.argmax(1)
            for i in np.unique(lab):
                y = np.asarray(X0[lab == i].sum(0)).ravel()
                np.linalg.norm(local[j, i] - y / np.linalg.norm(y))
    t_rec_sp = (time.perf_counter() - t) / 5 * 1000
    print(
        f"recognition (features + {model.n_regions} regions): {t_rec:.2f} ms/frame; scipy version {t_rec_sp:.1f} ms "
        f"({t_rec_sp / t_rec:.1f}x)"
    )


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--width", type=int, default=720)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--frames", type=int, default=None)
    p.add_argument("--camera", default="robot", help="the tour's camera model (sim_worlds.render.camera.CAMERAS)")
    a = p.parse_args()
    import hdloc
    from hdloc.regions.change import discover_regions
    from sim_worlds import TourGenerator, TourSpec

    t = time.perf_counter()
    g = TourGenerator(TourSpec(width=a.width, height=a.height, frames=a.frames, camera=a.camera))
    frames = [g.render(i, with_truth=False)[0] for i in range(len(g))]
    print(f"rendered {len(frames)} frames {a.width}x{a.height} ({a.camera} camera) in {time.perf_counter() - t:.1f} s")
    cfg = hdloc.LocationConfig.for_tour(len(frames), a.width, a.height)  # what `hdloc train` uses
    extractor = hdloc.features.FeatureExtractor(cfg.features)
    feats = [extractor.extract(f) for f in frames]
    _percepts_and_baselines(frames, feats, cfg)
    t = time.perf_counter()
    reg = discover_regions(feats, cfg.regions, threads=2)
    t_reg = time.perf_counter() - t
    print(f"region discovery: {reg.n_regions} regions in {t_reg:.1f} s; borders {reg.borders.tolist()}")
    t = time.perf_counter()
    model = hdloc.train_location_model(frames, cfg, seed=0)  # the whole of `hdloc train` on these frames
    print(f"training, all stages: {model} in {time.perf_counter() - t:.1f} s")
    _recognition_baseline(model, frames, feats)
    print(f"peak memory (max RSS): {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GiB")


if __name__ == "__main__":
    main()
