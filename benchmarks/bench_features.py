"""Feature extraction and nearest-mean segmentation on a rendered 720x480 corridor frame.

Prints median ms/frame of the numba kernels beside their plain numpy references in the same
run (issue: foundation). Run: ``python benchmarks/bench_features.py``.
"""

from __future__ import annotations

import sys
import tracemalloc
from pathlib import Path

import numpy as np
from _common import median_ms, paired_ms

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def numpy_extract(frame: np.ndarray) -> tuple:
    """A straightforward numpy version: vectorised LUT binning, then per-patch np.unique."""
    import cv2

    hsv = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV_FULL).astype(np.int64)
    q = lambda c, n: np.minimum((c * n) // 255, n - 1)  # noqa: E731
    codes = q(hsv[..., 0], 100) * 100 + q(hsv[..., 1], 10) * 10 + q(hsv[..., 2], 10)
    rows, cols = (frame.shape[0] - 15) // 10 + 1, (frame.shape[1] - 15) // 10 + 1
    win = np.lib.stride_tricks.sliding_window_view(codes, (15, 15))[::10, ::10][:rows, :cols].reshape(rows * cols, 225)
    out = []
    for w in win:
        u, c = np.unique(w, return_counts=True)
        v = c / np.linalg.norm(c)
        out.append((u, v))
    return out


def main() -> None:
    import hdloc
    from hdloc._core.units import chord_distance
    from sim_worlds import TourGenerator, TourSpec

    g = TourGenerator(TourSpec(frames=40, width=720, height=480))
    frame = g.render(30, with_truth=False)[0]
    feats = hdloc.extract_features(frame)
    print(f"frame 720x480, grid {feats.grid_shape}, {feats.nnz / feats.n_patches:.1f} non-zeros per patch")
    rng = np.random.default_rng(0)
    dense = feats.to_dense()
    rows = []
    t_ext = median_ms(lambda: hdloc.extract_features(frame), 50)
    t_ext_np = median_ms(lambda: numpy_extract(frame), 3)
    rows.append(("feature extraction", t_ext, "numpy per-patch unique", t_ext_np, 4.0))
    for k, target in ((18, 0.6), (108, 1.5)):
        pick = rng.choice(feats.n_patches, k, replace=False)
        means = dense[pick] + 0.02 * rng.random((k, dense.shape[1])).astype(np.float32)
        means = (means / np.linalg.norm(means, axis=1, keepdims=True)).astype(np.float32)
        clf = hdloc.percepts.NearestMeanClassifier(means)
        import scipy.sparse as sp

        csr = sp.csr_matrix((feats.values, feats.indices, feats.indptr), shape=(feats.n_patches, feats.n_features))
        mt = np.ascontiguousarray(means.T)

        def scipy_segment():  # the same outputs as clf.segment: the label grid and the distance grid
            d = np.asarray(csr @ mt)
            lab = d.argmax(1)
            dist = chord_distance(d[np.arange(d.shape[0]), lab], np.float32)
            return lab.reshape(feats.grid_shape), dist.reshape(feats.grid_shape)

        def one_thread():
            keep = hdloc.set_threads(1)
            try:
                return clf.segment(feats)
            finally:
                hdloc.set_threads(keep)

        # interleaved call by call: the kernel and scipy share the machine's slow spells
        t_nm, t_nm1, t_sp = paired_ms([lambda: clf.segment(feats), one_thread, scipy_segment], 300)
        lab_sp, _ = scipy_segment()
        same = float((lab_sp == clf.segment(feats)[0]).mean())
        t_dense = median_ms(lambda: (dense @ means.T).argmax(1), 3)
        rows.append((f"nearest mean K={k}", t_nm, "scipy CSR @ means.T", t_sp, target))
        print(f"K={k}: scipy's float32 product gives the same label on {100 * same:.2f}% of patches")
        rows.append((f"nearest mean K={k}", t_nm, "dense numpy (BLAS)", t_dense, target))
        rows.append((f"  in 1 thread, K={k}", t_nm1, "scipy CSR @ means.T", t_sp, target))
    print(f"{'kernel':<22} {'ms/frame':>9} {'target':>7}   {'baseline':<24} {'ms/frame':>9} {'speed-up':>9}")
    for name, t, bname, bt, target in rows:
        print(f"{name:<22} {t:>9.3f} {target:>7.1f}   {bname:<24} {bt:>9.3f} {bt / t:>8.1f}x")
    tracemalloc.start()
    hdloc.extract_features(frame)
    _, peak = tracemalloc.get_traced_memory()
    print(f"peak Python-tracked memory of one extraction: {peak / 2**20:.1f} MiB")


if __name__ == "__main__":
    main()
