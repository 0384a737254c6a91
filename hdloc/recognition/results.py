"""What recognising one frame gives: the thesis's :class:`Recognition` (eq. 4.5's ``A_j`` and the
recognised region), in a module of its own so that the model and the streaming recogniser share it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Recognition"]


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
