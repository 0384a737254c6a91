"""A frame's coarse grey structure, whatever the light: the patch-normalised thumbnail of SeqSLAM
(Milford & Wyeth, 2012), used by the place recogniser on grey frames and by the SeqSLAM-style baseline."""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["patch_normalised_thumbnail"]


def patch_normalised_thumbnail(frame: np.ndarray, size: tuple[int, int] = (32, 24), patch: int = 8) -> np.ndarray:
    """The frame's luminance resized to ``size`` (width, height; area averaging), each ``patch`` ×
    ``patch`` block shifted to mean 0 and scaled to standard deviation 1 (float32, flat): brightness
    and contrast, the night's and the exposure's, drop out, the layout of edges stays."""
    g = cv2.resize(cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY), size, interpolation=cv2.INTER_AREA).astype(np.float32)
    out = np.empty_like(g)
    for y in range(0, g.shape[0], patch):
        for x in range(0, g.shape[1], patch):
            b = g[y : y + patch, x : x + patch]
            out[y : y + patch, x : x + patch] = (b - b.mean()) / (b.std() + 1e-3)
    return out.ravel()
