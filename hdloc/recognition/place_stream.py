"""One stream over a fitted place recogniser: its own filter state, the recogniser read only."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .places import PlaceMatch, PlaceRecognizer

__all__ = ["PlaceStream"]


class PlaceStream:
    """One stream over a fitted :class:`PlaceRecognizer`: its own sequence filter, the recognizer read only.

    Made by :meth:`PlaceRecognizer.stream`; two streams over one recognizer (two environments
    sharing a model) never see each other's frames.
    """

    def __init__(self, places: PlaceRecognizer) -> None:
        self.places = places
        self._alpha: np.ndarray | None = None

    def reset(self) -> None:
        """Start again: the filter forgets where the robot was."""
        self._alpha = None

    def step(self, frame: np.ndarray, motion: tuple[float, float] | None = None) -> PlaceMatch:
        """The answer for the next frame of this stream; ``motion``: how the robot moved since the last
        frame, ``(forward metres, left turn in radians)`` — odometry, which ``sequence="poses"``
        follows (the remembered frames near where each would be after that motion; with probability
        ``stay``, a step that did not happen)."""
        match, self._alpha = self.places.filter_step(self.places.describe(frame), self._alpha, motion)
        return match
