"""Percept blobs on the label grid, their tracking, reflections of distant lights, and the
behaviour classes of percept blobs (Costello (2011), Ch. V §III; the thesis's Ch. V §III, Tables 5-1 to 5-3).

Every row/column figure of the thesis is for the 47×71 grid of a 720×480 frame; it is scaled
with the grid (``scale_rows`` / ``scale_cols``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .._core.units import FEET, THESIS_GRID, scale_to_grid
from ..errors import InputError

__all__ = [
    "Blob",
    "bright_percepts",
    "extract_blobs",
    "BlobTracker",
    "Track",
    "ReflectionDetector",
    "PerceptClassifier",
    "PERCEPT_CLASSES",
]

THESIS_ROWS, THESIS_COLS = THESIS_GRID  # the thesis's 47×71 grid, which its pixel-cell parameters are given on

PERCEPT_CLASSES = {
    "1a": "normal percept",
    "1b": "long normal percept",
    "2a": "late starting percept",
    "2b": "long late starting percept",
    "3a": "very late starting percept",
    "3b": "very late, long lasting percept",
    "3c": "far away starting and ending",
    "3d": "starts normal, vanishes suddenly",
    "3e": "starts late, vanishes suddenly",
    "4": "aberration of light (moves as no static thing can)",
}


_scale = scale_to_grid  # a length in cells of the thesis's grid, on this one


@dataclass
class Blob:
    label: int
    cells: np.ndarray  # (n, 2) row, col
    centroid: tuple[float, float]
    width: int
    height: int

    @property
    def n_cells(self) -> int:
        return int(len(self.cells))


def extract_blobs(
    labels: np.ndarray,
    n_labels: int,
    filter_size: int = 15,
    p1: float = 0.2,
    p2: float = 0.5,
    window: np.ndarray | None = None,
    only=None,
) -> list[Blob]:
    """Hunter's percept blobs: per label a binary image, an ``n×n`` averaging filter; a label has
    blobs only when some group fills at least ``p1`` of the filter; the filtered image is
    thresholded at ``p2`` of its maximum and cut into 8-connected components.

    ``window`` (bool, grid-shaped) limits the search (cells outside count as absent); ``only``
    (label ids) limits it to those labels — each label is filtered on its own, so this gives
    exactly those labels' blobs of a full search, without filtering the others.
    **Decision:** the thesis gives no values for P1 and P2; P1 defaults to 0.2 (a 15×15 filter
    needs a group of 45 cells), P2 to 0.5.
    """
    labels = np.asarray(labels)
    out = []
    for lab in range(int(n_labels)) if only is None else (int(v) for v in only):
        b = (labels == lab).astype(np.float32)
        if window is not None:
            b *= window
        if not b.any():
            continue
        f = cv2.blur(b, (filter_size, filter_size), borderType=cv2.BORDER_CONSTANT)
        m = float(f.max())
        if m < p1:
            continue
        binary = ((f > p2 * m) & (b > 0)).astype(np.uint8)
        n, comp, stats, cents = cv2.connectedComponentsWithStats(binary, connectivity=8)
        for k in range(1, n):
            cells = np.argwhere(comp == k)
            out.append(
                Blob(
                    lab,
                    cells,
                    (float(cells[:, 0].mean()), float(cells[:, 1].mean())),
                    int(stats[k, cv2.CC_STAT_WIDTH]),
                    int(stats[k, cv2.CC_STAT_HEIGHT]),
                )
            )
    return out


@dataclass
class Track:
    track_id: int
    label: int
    start_frame: int
    centroids: list = field(default_factory=list)
    last_frame: int = -1
    events: list = field(default_factory=list)  # ("split" | "merge", frame)
    ended: bool = False
    cells: np.ndarray | None = None

    @property
    def length(self) -> int:
        """Frames the blob was seen in."""
        return len(self.centroids)

    @property
    def span(self) -> int:
        """Frames from its first sighting to its last (gaps included)."""
        return self.last_frame - self.start_frame + 1

    @property
    def start(self) -> tuple[float, float]:
        return self.centroids[0]

    @property
    def drift(self) -> tuple[float, float]:
        """Largest |row| and |col| offset of the centroid from where it started."""
        c = np.array(self.centroids)
        d = np.abs(c - c[0])
        return float(d[:, 0].max()), float(d[:, 1].max())


class BlobTracker:
    """Tracks blobs of each label from frame to frame: a blob continues a track when the centroid
    moved at most ``max_jump`` cells, or when one contains the other's centroid, or when they share
    at least ``overlap`` of the prior blob's cells; one prior matched twice is a split, two priors
    matching one current blob a merge. Track ids are stable and increasing.

    ``max_gap`` (beyond the thesis, 0 = its frame-to-frame tracking): a track whose blob is missing
    for at most this many frames is kept and may be continued — a small blob near the threshold
    of the P1/P2 rule flickers in and out, and would otherwise restart its track each time."""

    def __init__(self, max_jump: float = 3.0, overlap: float = 0.2, max_gap: int = 0) -> None:
        if max_gap < 0:
            raise InputError(f"max_gap must be >= 0; got {max_gap}")
        self.max_jump, self.overlap, self.max_gap = float(max_jump), float(overlap), int(max_gap)
        self.reset()

    def reset(self) -> None:
        self.frame = -1
        self.active: dict[int, Track] = {}
        self.finished: list[Track] = []
        self._next = 0

    def _match(self, t: Track, b: Blob) -> bool:
        if t.label != b.label:
            return False
        pc, bc = t.centroids[-1], b.centroid
        if np.hypot(pc[0] - bc[0], pc[1] - bc[1]) <= self.max_jump:
            return True
        cset = {tuple(c) for c in b.cells}
        if (int(round(pc[0])), int(round(pc[1]))) in cset:
            return True
        pset = {tuple(c) for c in t.cells}
        if (int(round(bc[0])), int(round(bc[1]))) in pset:
            return True
        shared = len(pset & cset)
        return shared >= self.overlap * len(pset)

    def step(self, blobs: list[Blob]) -> dict[int, Blob]:
        """Advance one frame; returns ``{track_id: blob}`` for this frame's blobs.

        Matching is global and greedy by centroid distance: the closest matching (track, blob)
        pair is joined first, so a track is continued by its nearest blob, not by whichever
        blob of its label was found first."""
        self.frame += 1
        prior = list(self.active.values())
        pairs = []  # (distance, blob index, track id) of every match
        for i, b in enumerate(blobs):
            for t in prior:
                if self._match(t, b):
                    pc = t.centroids[-1]
                    pairs.append((float(np.hypot(pc[0] - b.centroid[0], pc[1] - b.centroid[1])), i, t.track_id))
        n_matches_blob: dict[int, int] = {}
        for _, i, _ in pairs:
            n_matches_blob[i] = n_matches_blob.get(i, 0) + 1
        pairs.sort()
        blob_track: dict[int, int] = {}
        taken: set[int] = set()
        for _, i, tid in pairs:
            if i not in blob_track and tid not in taken:
                blob_track[i] = tid
                taken.add(tid)
        out: dict[int, Blob] = {}
        new_active: dict[int, Track] = {}
        for i, b in enumerate(blobs):
            if i in blob_track:
                tid = blob_track[i]
                t = self.active[tid]
                if n_matches_blob[i] > 1:
                    t.events.append(("merge", self.frame))
            else:
                tid = self._next
                self._next += 1
                t = Track(tid, b.label, self.frame)
                if n_matches_blob.get(i):  # a piece split off a prior track
                    t.events.append(("split", self.frame))
            t.centroids.append(b.centroid)
            t.cells = b.cells
            t.last_frame = self.frame
            new_active[tid] = t
            out[tid] = b
        for tid, t in self.active.items():
            if tid not in new_active:
                if self.frame - t.last_frame <= self.max_gap:
                    new_active[tid] = t  # missing for a few frames: kept
                else:
                    t.ended = True
                    self.finished.append(t)
        self.active = new_active
        return out

    def close(self) -> list[Track]:
        """End every active track; returns all tracks."""
        for t in self.active.values():
            self.finished.append(t)
        self.active = {}
        return sorted(self.finished, key=lambda t: t.track_id)


class ReflectionDetector:
    """Reflections of distant light sources (type 3): blobs found with a 15×15 filter in the
    window below the top 15 rows and inside the 20 outer columns (on 47×71, scaled), whose
    centroid stays within ±``max_drift`` cells of where it started for longer than
    ``persistence_m`` metres of travel (the thesis's 20 ft = 400 frames at 20 frames per foot).

    Beyond the thesis (both off when left at their defaults of ``None`` / 0):
    ``light_labels`` limits the search to these percepts — a reflection of a light is bright, and
    the steady dark blobs near the vanishing point (the distant end of a long hallway) are the
    false reflections of the plain rule; :meth:`for_model` picks the model's bright percepts.
    ``max_gap`` lets a track survive a few frames without its blob (:class:`BlobTracker`); the
    persistence is then counted over the track's span.
    """

    def __init__(
        self,
        n_labels: int,
        grid_shape: tuple[int, int],
        frames_per_metre: float,
        persistence_m: float = 20 * FEET,
        max_drift: float = 10,
        filter_size: int = 15,
        p1: float = 0.2,
        p2: float = 0.5,
        light_labels=None,
        max_gap: int = 0,
    ) -> None:
        if frames_per_metre <= 0:
            raise InputError(f"frames_per_metre must be positive; got {frames_per_metre}")
        rows, cols = grid_shape
        self.light_labels = None if light_labels is None else np.unique(np.asarray(light_labels, np.int64))
        self.n_labels, self.grid_shape = int(n_labels), (int(rows), int(cols))
        self.persistence = max(1, int(round(persistence_m * frames_per_metre)))
        self.max_drift_r = max(1, _scale(max_drift, rows, THESIS_ROWS))
        self.max_drift_c = max(1, _scale(max_drift, cols, THESIS_COLS))
        self.filter_size = max(1, _scale(filter_size, rows, THESIS_ROWS))
        self.p1, self.p2 = p1, p2
        w = np.zeros(grid_shape, np.float32)
        w[_scale(15, rows, THESIS_ROWS) :, _scale(20, cols, THESIS_COLS) : cols - _scale(20, cols, THESIS_COLS)] = 1
        self.window = w
        self.tracker = BlobTracker(max_jump=max(self.max_drift_r, self.max_drift_c), max_gap=max_gap)
        self.reset()

    @classmethod
    def for_model(
        cls, model, frames_per_metre: float, min_value: float = 0.8, max_gap: int | None = None, **kw
    ) -> ReflectionDetector:
        """A detector on ``model``'s label grid, searching only its light-like percepts
        (:func:`bright_percepts`) and keeping tracks over gaps of up to 1 m of travel
        (``max_gap``; a small mirror image flickers across the P1/P2 rule, more so on small
        grids: at 360×240 it needed 1 m, at 720×480 1 ft was enough)."""
        grid = model.config.features.grid_shape(*model.frame_shape_)
        if max_gap is None:
            max_gap = max(1, int(round(frames_per_metre)))
        return cls(
            model.n_percepts,
            grid,
            frames_per_metre,
            light_labels=bright_percepts(model, min_value),
            max_gap=max_gap,
            **kw,
        )

    def reset(self) -> None:
        self.tracker.reset()
        self.reflections: dict[int, Track] = {}

    def _steady(self, t: Track) -> bool:
        dr, dc = t.drift
        return dr <= self.max_drift_r and dc <= self.max_drift_c

    def step(self, labels: np.ndarray) -> dict[int, Blob]:
        """Advance one frame; returns ``{track_id: blob}`` of the blobs currently judged reflections."""
        if labels.shape != self.grid_shape:
            raise InputError(f"label grid {labels.shape} differs from the detector's {self.grid_shape}")
        blobs = extract_blobs(labels, self.n_labels, self.filter_size, self.p1, self.p2, self.window, self.light_labels)
        cur = self.tracker.step(blobs)
        out = {}
        for tid, b in cur.items():
            t = self.tracker.active[tid]
            if self._steady(t) and t.span > self.persistence:
                self.reflections[tid] = t
            if tid in self.reflections and self._steady(t):
                out[tid] = b
        return out


def bright_percepts(model, min_value: float = 0.8) -> np.ndarray:
    """The percepts of ``model`` that look like lights: the mean value V of their histogram
    (weighted by mass, bin centres) is at least ``min_value``. A reflection of a distant light
    carries the light's colour, so these are the percepts a type-3 reflection can be made of;
    the floor, the walls and the dark end of a long hallway are not."""
    cfg = model.config.features
    means = np.maximum(np.asarray(model.percepts_)[:, : cfg.n_bins].astype(np.float64), 0)
    v = (np.arange(cfg.n_bins) % cfg.val_bins + 0.5) / cfg.val_bins
    mean_v = (means @ v) / np.maximum(means.sum(1), 1e-12)
    return np.flatnonzero(mean_v >= min_value)


class PerceptClassifier:
    """The thesis's ten behaviour classes of percept blobs (Costello (2011), Ch. V §III): 5×5 filter, the top 20 rows
    ignored, centroids move at most 3 cells between frames, start-row thresholds 28 and 33 (all
    scaled with the grid). ``long_frames``: a track longer than this is "long"; ``move`` cells of
    net motion tell down (as a static thing below the horizon moves) from up."""

    def __init__(
        self,
        n_labels: int,
        grid_shape: tuple[int, int],
        long_frames: int = 60,
        move: float = 2.0,
        filter_size: int = 5,
        p1: float = 0.2,
        p2: float = 0.5,
    ) -> None:
        rows, cols = grid_shape
        self.n_labels, self.grid_shape = int(n_labels), (int(rows), int(cols))
        self.top = _scale(20, rows, THESIS_ROWS)
        self.r28, self.r33 = _scale(28, rows, THESIS_ROWS), _scale(33, rows, THESIS_ROWS)
        self.long_frames, self.move = int(long_frames), float(move)
        self.filter_size = max(1, _scale(filter_size, rows, THESIS_ROWS))
        self.p1, self.p2 = p1, p2
        w = np.zeros(grid_shape, np.float32)
        w[self.top :] = 1
        self.window = w
        self.tracker = BlobTracker(max_jump=max(1.0, 3.0 * rows / THESIS_ROWS))
        self.bottom = rows - 1 - max(1, _scale(3, rows, THESIS_ROWS))

    def reset(self) -> None:
        self.tracker.reset()

    def step(self, labels: np.ndarray) -> dict[int, Blob]:
        return self.tracker.step(extract_blobs(labels, self.n_labels, self.filter_size, self.p1, self.p2, self.window))

    def classify(self, t: Track) -> str:
        c = np.array(t.centroids)
        start_r, end_r = float(c[0, 0]), float(c[-1, 0])
        net = end_r - start_r
        long = t.length > self.long_frames
        reached_bottom = (t.cells is not None and t.cells[:, 0].max() >= self.bottom) or end_r >= self.bottom
        if start_r > self.r28 and net < -self.move:
            return "4"
        if start_r <= self.r28 and end_r <= self.r28:
            return "3c"
        vanished = t.ended and not reached_bottom
        if start_r <= self.r28:
            if vanished:
                return "3d"
            return "1b" if long else "1a"
        if start_r <= self.r33:
            if vanished:
                return "3e"
            return "2b" if long else "2a"
        return "3b" if long else "3a"

    def classify_all(self, min_length: int = 1) -> dict[int, str]:
        """Close every track and classify those seen in at least ``min_length`` frames."""
        return {t.track_id: self.classify(t) for t in self.tracker.close() if t.length >= min_length}
