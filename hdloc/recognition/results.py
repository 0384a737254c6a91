"""What recognising one frame gives: the thesis's :class:`Recognition` (eq. 4.5's ``A_j`` and the
recognised region) and the place recogniser's :class:`PlaceMatch`, in a module of their own so that
the model, the place memory and the streaming recogniser share them."""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass

import numpy as np

__all__ = ["Recognition", "PlaceMatch"]


@dataclass(frozen=True)
class Recognition:
    """What ``recognize`` says of one frame.

    region : the recognised region, ``argmin_j A_j``.
    distances : ``A_j`` for every region (eq. 4.5).
    labels : percept label grid of the frame segmented with the recognised region's local means.
    patch_distances : ``D_p`` grid for the same segmentation (novelty works on it).
    n_present : percepts present in that segmentation.
    reflection_cells : grid of cells judged reflections of distant lights (streaming with
        reflections on), left out of ``distances``; None otherwise.
    place : the place recogniser's answer (:class:`~hdloc.PlaceMatch`; its ``label`` is a region)
        when the model has one (``fit_places``) and the frame came through :meth:`stream`.
    """

    region: int
    distances: np.ndarray
    labels: np.ndarray
    patch_distances: np.ndarray
    n_present: int
    reflection_cells: np.ndarray | None = None
    place: object | None = None


@dataclass(frozen=True)
class PlaceMatch:
    """A frame's answer: ``frame`` the remembered frame (index over all remembered tours),
    ``tour`` and ``tour_frame`` where that is, ``label`` its label, ``confidence`` the posterior
    mass of that label, ``frame_confidence`` the posterior mass within ``max_step`` frames of
    ``frame`` (``sequence="poses"``: within its reach; both the similarity's z-score without a
    filter), ``similarity`` to ``frame``,
    ``top`` the five most probable remembered frames, best first."""

    frame: int
    tour: int
    tour_frame: int
    label: Hashable
    confidence: float
    frame_confidence: float
    similarity: float
    top: tuple[int, ...]
