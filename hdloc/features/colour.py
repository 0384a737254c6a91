"""Colour constancy before binning: what a real camera does to a frame's colours, undone as far as one
frame allows (beyond Costello (2011), whose one camera and fixed settings needed none).

A robot camera's auto white balance drifts, its auto exposure rescales every frame, its sensor adds
noise and its encoder moves colours across bin edges; each of these moves a material's patches to other
bins of the 10,000-bin HSV space, so percepts learnt on one frame stop describing the next
(``docs/thesis_method.md`` measures each effect alone).

- **white balance** (``"grey_world"``): scale R, G and B so that their means over the frame are equal;
- **exposure** (``"mean"``): then scale all three so that the frame's mean value (max of R, G, B)
  is ``EXPOSURE_TARGET``; ``"equalize"``: equalise the value channel's histogram instead;
- **blur** (σ in pixels): a Gaussian blur before binning, so sensor noise and JPEG blocks no longer
  scatter a uniform surface over many bins.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["white_balance_gains", "prepare_rgb", "EXPOSURE_TARGET", "WHITE_BALANCES", "EXPOSURES"]

WHITE_BALANCES = (None, "grey_world", "shades_of_grey")
EXPOSURES = (None, "mean", "equalize")
#: the mean value (in [0, 1]) that ``exposure="mean"`` brings every frame to
EXPOSURE_TARGET = 0.5


def white_balance_gains(img: np.ndarray, method: str) -> np.ndarray:
    """Per-channel gains (R, G, B) that make the channels' means (grey world) or 6-norms (shades of
    grey) equal, keeping their average."""
    if method == "grey_world":
        norm = np.array(cv2.mean(img)[:3])
    else:  # shades of grey: the channels' 6-norms
        norm = (img.reshape(-1, 3).astype(np.float32) ** 6).mean(0) ** (1 / 6)
    return norm.mean() / np.maximum(norm, 1.0)


def _apply_gains(img: np.ndarray, gains: np.ndarray) -> np.ndarray:
    lut = np.clip(np.round(np.arange(256)[:, None] * gains[None, :]), 0, 255).astype(np.uint8)
    return cv2.LUT(np.ascontiguousarray(img), lut.reshape(256, 1, 3))


def prepare_rgb(
    frame: np.ndarray, white_balance: str | None = None, exposure: str | None = None, blur: float = 0.0
) -> np.ndarray:
    """The RGB ``uint8`` frame after blur, white balance and exposure (``"mean"``); each step off when
    its argument is ``None`` or 0. ``exposure="equalize"`` works on the value channel, so it is left to
    :func:`equalize_value` after the HSV conversion."""
    img = frame
    if blur > 0:
        img = cv2.GaussianBlur(np.ascontiguousarray(img), (0, 0), sigmaX=float(blur), borderType=cv2.BORDER_REFLECT)
    gains = np.ones(3)
    if white_balance is not None:
        gains = white_balance_gains(img, white_balance)
    if exposure == "mean":
        v = float(cv2.mean(np.max(img, axis=2))[0]) / 255.0  # the frame's mean value before the gains
        # the gains keep the mean channel level, so the value moves by about the same factor
        if v > 1e-3:
            gains = gains * (EXPOSURE_TARGET / v)
    if np.any(gains != 1.0):
        img = _apply_gains(img, gains)
    return img


def equalize_value(hsv: np.ndarray) -> np.ndarray:
    """Equalise the value channel of a uint8 HSV image in place; returns it."""
    hsv[..., 2] = cv2.equalizeHist(np.ascontiguousarray(hsv[..., 2]))
    return hsv
