"""Sparse HSV patch features (Costello (2011), Ch. III and VI §B)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from .._core.validation import check_frame, describe
from ..config import FeatureConfig
from ..errors import InputTypeError
from ._kernels import bin_codes, patch_histograms
from .colour import equalize_value, prepare_rgb

__all__ = ["PatchFeatures", "FeatureExtractor", "extract_features"]


@dataclass(frozen=True, eq=False)
class PatchFeatures:
    """One frame's patch vectors, CSR over the patches in row-major grid order.

    Attributes
    ----------
    indptr : ndarray of int64, shape (Q + 1,)
    indices : ndarray of int32, shape (nnz,)
        Bin of each non-zero; sorted within a patch.
    values : ndarray of float32, shape (nnz,)
        Each patch's values have unit L2 length.
    grid_shape : (rows, cols)
        Patch grid; ``rows * cols == Q``.
    frame_shape : (height, width)
    n_features : int
        Vector length (10,000, or 10,001 with texture).
    """

    indptr: np.ndarray
    indices: np.ndarray
    values: np.ndarray
    grid_shape: tuple[int, int]
    frame_shape: tuple[int, int]
    n_features: int

    def __post_init__(self) -> None:
        for a in (self.indptr, self.indices, self.values):
            a.flags.writeable = False

    @property
    def n_patches(self) -> int:
        return int(self.indptr.shape[0] - 1)

    @property
    def nnz(self) -> int:
        return int(self.indptr[-1])

    def patch(self, q: int) -> tuple[np.ndarray, np.ndarray]:
        """``(indices, values)`` of patch ``q``."""
        a, b = self.indptr[q], self.indptr[q + 1]
        return self.indices[a:b], self.values[a:b]

    def to_dense(self) -> np.ndarray:
        """Dense ``(Q, n_features)`` float32 matrix (for tests and small inputs)."""
        out = np.zeros((self.n_patches, self.n_features), np.float32)
        rows = np.repeat(np.arange(self.n_patches), np.diff(self.indptr))
        out[rows, self.indices] = self.values
        return out

    def subset(self, rows: np.ndarray) -> PatchFeatures:
        """The patches ``rows`` (in that order) as a flat ``(len(rows), 1)`` grid."""
        indptr, indices, values = csr_rows(self.indptr, self.indices, self.values, rows)
        return PatchFeatures(indptr, indices, values, (int(indptr.size - 1), 1), self.frame_shape, self.n_features)


def csr_rows(
    indptr: np.ndarray, indices: np.ndarray, values: np.ndarray, rows
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows ``rows`` (in that order) of a CSR matrix, as a new CSR ``(indptr, indices, values)``."""
    rows = np.asarray(rows, dtype=np.int64)
    lens = indptr[rows + 1] - indptr[rows]
    out = np.zeros(rows.size + 1, np.int64)
    np.cumsum(lens, out=out[1:])
    take = np.repeat(indptr[rows] - out[:-1], lens) + np.arange(out[-1])
    return out, indices[take], values[take]


def patch_sums(image: np.ndarray, config: FeatureConfig, grid_shape: tuple[int, int]) -> np.ndarray:
    """The sum of a single-channel image over every patch of the grid (an integral image)."""
    integral = cv2.integral(np.ascontiguousarray(image), sdepth=cv2.CV_64F)
    r0 = np.arange(grid_shape[0]) * config.hop
    c0 = np.arange(grid_shape[1]) * config.hop
    p = config.patch_size
    return (
        integral[np.ix_(r0 + p, c0 + p)]
        - integral[np.ix_(r0, c0 + p)]
        - integral[np.ix_(r0 + p, c0)]
        + integral[np.ix_(r0, c0)]
    )


@lru_cache(maxsize=32)
def _luts(config: FeatureConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    levels = np.arange(256, dtype=np.float64) / 255.0

    def q(n: int) -> np.ndarray:
        return np.minimum(np.floor(levels * n), n - 1).astype(np.int32)

    lut_h = q(config.hue_bins) * (config.sat_bins * config.val_bins)
    lut_s = q(config.sat_bins) * config.val_bins
    lut_v = q(config.val_bins)
    achro = 0
    if config.achromatic_saturation is not None:
        # raw saturation levels s with s/255 < threshold are folded
        achro = int(np.ceil(config.achromatic_saturation * 255.0 - 1e-9))
    for a in (lut_h, lut_s, lut_v):
        a.flags.writeable = False
    return lut_h, lut_s, lut_v, achro


class FeatureExtractor:
    """Turns RGB ``uint8`` frames into :class:`PatchFeatures` with a fixed configuration.

    Parameters
    ----------
    config : FeatureConfig, optional
        Defaults to the thesis's 15×15 patches, hop 10, 100×10×10 HSV bins.
    """

    def __init__(self, config: FeatureConfig | None = None) -> None:
        if config is None:
            config = FeatureConfig()
        if not isinstance(config, FeatureConfig):
            raise InputTypeError(f"config must be a FeatureConfig or None; got {describe(config)}")
        self.config = config

    def bin_image(self, frame: np.ndarray) -> np.ndarray:
        """Per-pixel colour-bin code ``(H, W)`` int32 (the quantised HSV image)."""
        p = self.config.patch_size
        check_frame(frame, "frame", (p, p))
        cfg = self.config
        img = prepare_rgb(frame, cfg.white_balance, cfg.exposure, cfg.blur)
        hsv = cv2.cvtColor(img, cv2.COLOR_RGB2HSV_FULL)
        if cfg.exposure == "equalize":
            equalize_value(hsv)
        lut_h, lut_s, lut_v, achro = _luts(self.config)
        return bin_codes(hsv, lut_h, lut_s, lut_v, achro)

    def texture_values(self, frame: np.ndarray, grid_shape: tuple[int, int]) -> np.ndarray:
        """Per-patch mean |Laplacian| of the grey level in [0, 1] (eq. 3.2), times the weight."""
        cfg = self.config
        grey = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
        lap = np.abs(cv2.Laplacian(grey, cv2.CV_32F, ksize=1))
        s = patch_sums(lap, cfg, grid_shape)
        p = cfg.patch_size
        # mean |L| is at most 4 for a [0, 1] image with the 4-neighbour Laplacian
        return (s.ravel() / (p * p) / 4.0 * cfg.texture_weight).astype(np.float64)

    def __call__(self, frame: np.ndarray) -> PatchFeatures:
        return self.extract(frame)

    def extract(self, frame: np.ndarray) -> PatchFeatures:
        """Extract the patch features of one frame."""
        cfg = self.config
        codes = self.bin_image(frame)
        h, w = frame.shape[:2]
        rows, cols = cfg.grid_shape(h, w)
        n = rows * cols
        area = cfg.patch_size * cfg.patch_size
        cap = n * (area + (1 if cfg.texture else 0))
        indptr = np.empty(n + 1, np.int64)
        indices = np.empty(cap, np.int32)
        values = np.empty(cap, np.float32)
        tex = self.texture_values(frame, (rows, cols)) if cfg.texture else np.zeros(0, np.float64)
        nnz = patch_histograms(codes, cfg.patch_size, cfg.hop, rows, cols, cfg.n_bins, tex, indptr, indices, values)
        return PatchFeatures(indptr, indices[:nnz].copy(), values[:nnz].copy(), (rows, cols), (h, w), cfg.n_features)


def extract_features(frame: np.ndarray, config: FeatureConfig | None = None) -> PatchFeatures:
    """Sparse, L2-normalised HSV histograms of the 15×15 patches of an RGB ``uint8`` frame.

    Parameters
    ----------
    frame : ndarray of uint8, shape (H, W, 3)
        RGB, C-contiguous, at least one patch in size.
    config : FeatureConfig, optional

    Returns
    -------
    PatchFeatures
        720×480 frames give a 47×71 grid of 3337 patches.
    """
    return FeatureExtractor(config).extract(frame)
