"""The state record of a trained :class:`~hdloc.LocationModel`: what training or a saved file gives
it, so that neither needs the model class (no import loop between the model, its training and its
file format)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .info import ModelInfo

__all__ = ["FORMAT_VERSION", "ModelState"]

FORMAT_VERSION = 1  # of the saved model file


@dataclass(frozen=True)
class ModelState:
    """The fitted arrays of a location model (see :class:`~hdloc.LocationModel`'s attributes).

    percepts : (M, n_features) global percept means; percept_counts : (M,) their members.
    local_means : (J, M, n_features) each region's local means; local_counts : (J, M).
    borders : (J − 1,) where regions 1.. start in the first training tour.
    curve, smoothed_curve : that tour's perceptual-change curve.
    tours : (J,) training tours behind each region. frame_shape : (height, width).
    info : the training's record. frame_region : the region of each training frame, when known.
    """

    percepts: np.ndarray
    percept_counts: np.ndarray
    local_means: np.ndarray
    local_counts: np.ndarray
    borders: np.ndarray
    curve: np.ndarray
    smoothed_curve: np.ndarray
    tours: np.ndarray
    frame_shape: tuple
    info: ModelInfo
    frame_region: np.ndarray | None = None
