"""Streaming recognition with the thesis's model: one frame at a time, with temporal state
(smoothing, tracked reflections, the place memory)."""

from __future__ import annotations

import dataclasses
from collections import Counter, deque
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputTypeError
from .results import Recognition

if TYPE_CHECKING:
    from .model import LocationModel

__all__ = ["StreamingRecognizer"]


class StreamingRecognizer:
    """Takes one frame at a time (a camera or an environment) and keeps temporal state.

    ``step(frame)`` returns the frame's :class:`Recognition`, with ``region`` replaced by the
    majority of the last ``RecognitionConfig.smoothing`` frames when smoothing is on;
    ``step(frame, motion)`` also tells the place memory's filter how the robot moved since the last
    frame (odometry: forward metres, left turn in radians; see :meth:`PlaceStream.step`).
    ``reset()`` forgets the past. The fitted model is read only: each recognizer keeps its own
    state (its place filter among it), so several streams may share one model.
    """

    def __init__(self, model: LocationModel, reflections=False, frames_per_metre: float = 1 / 0.3048) -> None:
        self.model = model
        self.window = model.config.recognition.smoothing
        self._recent: deque[int] = deque(maxlen=max(self.window, 1))
        self.n_frames = 0
        self._places = None
        self.reflections = None
        if reflections is not False and reflections is not None:
            from ..reflections.blobs import ReflectionDetector

            if isinstance(reflections, ReflectionDetector):
                self.reflections = reflections  # configured by the caller
            elif reflections is True:
                self.reflections = ReflectionDetector.for_model(model, frames_per_metre)
            else:
                raise InputTypeError(
                    f"reflections must be a bool or a ReflectionDetector; got {type(reflections).__name__}"
                )

    def reset(self) -> None:
        self._recent.clear()
        self.n_frames = 0
        if self.reflections is not None:
            self.reflections.reset()
        self._places = None  # this stream's own place filter, made from the model's place memory on first use

    def step(self, frame: np.ndarray, motion: tuple[float, float] | None = None) -> Recognition:
        feats = self.model.features(frame)
        res = self.model.recognize_features(feats)
        if self.reflections is not None:
            mask = np.zeros(res.labels.shape, bool)
            for blob in self.reflections.step(res.labels).values():
                mask[blob.cells[:, 0], blob.cells[:, 1]] = True
            if mask.any():  # a reflection is no evidence of place: leave it out of A_j
                res = self.model.recognize_features(feats, exclude=mask)
            res = Recognition(res.region, res.distances, res.labels, res.patch_distances, res.n_present, mask)
        self.n_frames += 1
        if self.window > 1:
            self._recent.append(res.region)
            counts = Counter(self._recent)
            top = max(counts.values())
            region = res.region if counts[res.region] == top else min(r for r, c in counts.items() if c == top)
            if region != res.region:
                res = Recognition(
                    region, res.distances, res.labels, res.patch_distances, res.n_present, res.reflection_cells
                )
        places = self.model.places_
        if places is not None:
            if self._places is None or self._places.places is not places:
                self._places = places.stream()
            res = dataclasses.replace(res, place=self._places.step(frame, motion))
        return res
