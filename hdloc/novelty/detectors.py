"""Novel and moved objects (Costello (2011), Ch. V §II.D and §IV.A); novel regions are in :mod:`.regions`.

Streaming detectors with an explicit ``reset``; they work on what the recogniser gives per
frame (the patch distance grid ``D_p``, the label grid, the area distances ``A_j``).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .._core.renamed import Renamed
from .._core.units import THESIS_GRID, THESIS_PATCHES, scale_to_grid
from ..config.novelty import NoveltyConfig
from ..errors import InputError, InputTypeError, NotFittedError

__all__ = [
    "NoveltyConfig",
    "NovelObject",
    "NovelObjectDetector",
    "MovedObjectDetector",
]


@dataclass
class NovelObject:
    """A connected group of novel cells in one frame."""

    cells: np.ndarray  # (n, 2) row, col
    bbox: tuple[int, int, int, int]  # row0, col0, row1, col1 (inclusive)
    centroid: tuple[float, float]
    mean_vector: np.ndarray | None = None  # unit mean of the patch vectors (when features are given)
    track_id: int = -1
    confirmed: bool = False

    @property
    def n_cells(self) -> int:
        return int(self.cells.shape[0])


def _check_lighting_grid(have: tuple[int, int], model) -> None:
    """The lighting memory's patch grid ``have`` must be the model's (its patch and hop)."""
    want = model.config.features.grid_shape(*model.frame_shape_)
    if tuple(have) != tuple(want):
        raise InputError(
            f"the lighting memory's patch grid {have} differs from the model's {want}: build it with the "
            "model's patch and hop"
        )


def novel_cell_mask(distances: np.ndarray, threshold: float, erode_iterations: int = 2) -> np.ndarray:
    """``D_p > T``, with the bottom half of the grid eroded (3×3, 8-connected) ``erode_iterations`` times."""
    mask = (np.asarray(distances) > threshold).astype(np.uint8)
    if erode_iterations > 0:
        half = mask.shape[0] // 2
        bottom = cv2.erode(
            mask[half:], np.ones((3, 3), np.uint8), iterations=erode_iterations, borderType=cv2.BORDER_REPLICATE
        )
        mask[half:] = bottom
    return mask.astype(bool)


def components(mask: np.ndarray, min_cells: int) -> list[np.ndarray]:
    """8-connected components of at least ``min_cells`` cells, largest first, as (n, 2) cell arrays."""
    n, lab = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    out = []
    for k in range(1, n):
        cells = np.argwhere(lab == k)
        if len(cells) >= min_cells:
            out.append(cells)
    out.sort(key=len, reverse=True)
    return out


def cells_mean(features, cells: np.ndarray) -> np.ndarray | None:
    """The unit mean of the patch vectors at ``cells`` ((n, 2) grid cells) — a novel object's
    vector, to learn as a percept; None when they sum to zero."""
    idx = cells[:, 0] * features.grid_shape[1] + cells[:, 1]
    d = features.subset(idx).to_dense().sum(0)
    n = np.linalg.norm(d)
    return (d / n).astype(np.float32) if n > 0 else None


class NovelObjectDetector:
    """Finds novel objects frame by frame, tracks them, and confirms those that persist.

    Parameters
    ----------
    model : LocationModel
        Calibrated (``model.calibrate`` runs at training): gives the eq. 5.6 threshold.
    config : NoveltyConfig
    memory : PatchMemory, optional
        Score patches by their distance to the nearest remembered training patch instead of the
        thesis's ``D_p`` (distance to the nearest percept mean); the threshold is then the
        memory's eq. 5.6 calibration, with the same multiplier. Use :meth:`scores` (RGB frames) or
        :meth:`scores_features` to get the grid to pass to :meth:`detect` / :meth:`step_distances`.
    lighting : FrameMemory, optional
        Beyond the thesis: the training frames in hue and saturation only, e.g.
        ``FrameMemory(config=FeatureConfig(val_bins=1, achromatic_saturation=0.15)).fit(frames)``.
        :meth:`known_cells` marks the cells whose colour, brightness aside, was seen near the
        nearest remembered frame; :meth:`step_distances` leaves out blobs made mostly of them (see
        :class:`NoveltyConfig`). :meth:`step` does all of it from an RGB frame.
    """

    score_frame, step_frame = Renamed("scores", " (of an RGB frame)"), Renamed("step", " (it takes RGB frames)")

    def __init__(self, model, config: NoveltyConfig | None = None, memory=None, lighting=None) -> None:
        self.model = model
        self.config = config or NoveltyConfig()
        self.memory = memory
        if lighting is not None and getattr(lighting.patches, "config", None) is None:
            raise InputError(
                "the lighting memory must read frames with its own features: build it with FrameMemory.fit(frames)"
            )
        if lighting is not None:  # checked here too: step consults it only on frames with an object
            _check_lighting_grid(lighting.patches.config.grid_shape(*model.frame_shape_), model)
        self.lighting = lighting
        if memory is not None:
            self.threshold = memory.threshold(self.config.multiplier)
        else:
            if getattr(model, "novelty_threshold_", None) is None:
                raise NotFittedError(
                    "the model has no novelty threshold; call model.calibrate(features) on frames without novel objects"
                )
            base, spread = model.info_.novelty_median, model.info_.novelty_spread
            self.threshold = (
                float(model.novelty_threshold_)
                if base is None or spread is None
                else float(base + self.config.multiplier * spread)
            )
        rows, cols = model.config.features.grid_shape(*model.frame_shape_)
        self.min_cells = max(3, scale_to_grid(self.config.min_cells, rows * cols, THESIS_PATCHES))
        self.reset()

    def scores(self, frame: np.ndarray, recognition=None) -> np.ndarray:
        """The novelty grid of an RGB frame: through the memory's own features when it has them
        (``PatchMemory.fit``), else through the model's (see :meth:`scores`)."""
        if self.memory is not None and getattr(self.memory, "config", None) is not None:
            grid = self.memory.distances(frame)
            want = self.model.config.features.grid_shape(*self.model.frame_shape_)
            if grid.shape != want:
                raise InputError(
                    f"the memory's patch grid {grid.shape} differs from the model's {want}: build it with the "
                    "model's patch and hop"
                )
            return grid
        return self.scores_features(self.model.features(frame), recognition)

    def scores_features(self, features, recognition=None) -> np.ndarray:
        """The novelty grid of a frame's features: the memory's nearest-patch distances, or the
        recogniser's ``D_p`` (from ``recognition`` when given, to save recomputing it)."""
        if self.memory is not None:
            if getattr(self.memory, "config", None) is not None:
                raise InputError("this memory reads frames with its own features (PatchMemory.fit): use scores(frame)")
            return self.memory.distances_features(features)
        if recognition is not None:
            return recognition.patch_distances
        return self.model.recognize_features(features).patch_distances

    def known_cells(self, frame: np.ndarray, near: int | None = None) -> np.ndarray:
        """Cells whose hue and saturation the ``lighting`` memory saw near where the robot is
        (the remembered frames within ``lighting_span`` of ``near``), or, in the top half of the
        grid, where a light was in the frames next to it (``FrameMemory.bright_``, a cell's
        margin; a window or a skylight under another sky is the same window): bool grid. ``near`` is the
        nearest training frame — best from a :class:`~hdloc.memory.FrameMemory` of full colour built on
        the same frames in the same order (``places.match(...).frame``): hue and saturation
        alone place the robot poorly. By default (and when ``near`` is not one of the lighting
        memory's frames — one remembered later by the other memory) its own nearest frame."""
        if self.lighting is None:
            raise InputError("this detector has no lighting memory (NovelObjectDetector(..., lighting=FrameMemory))")
        f = self.lighting.patches.features(frame)
        _check_lighting_grid(f.grid_shape, self.model)
        if near is None or not 0 <= int(near) < len(self.lighting):  # e.g. a frame remembered since, by `places` only
            near = self.lighting.match_features(f).frame
        known = self.lighting.local_known(f, int(near), self.config.lighting_span)  # within novel_distance_
        if self.lighting.bright_ is not None:  # where a lamp, skylight or window was: another sky
            lo, hi = max(0, int(near) - 2), min(len(self.lighting), int(near) + 3)
            lit = self.lighting.bright_[lo:hi].any(0).astype(np.uint8)
            # above the horizon only: below it a bright patch is a light's mirror image on the floor
            # (ReflectionDetector), and objects stand there
            lit[lit.shape[0] // 2 :] = 0
            known |= cv2.dilate(lit, np.ones((3, 3), np.uint8)).astype(bool)
        return known

    def step(
        self,
        frame: np.ndarray,
        recognition=None,
        features=None,
        near: int | None = None,
        distances: np.ndarray | None = None,
    ) -> list[NovelObject]:
        """:meth:`step_distances` on an RGB frame: :meth:`scores` (or ``distances``, the grid when
        already computed — e.g. by the ``memory.nearest`` that also fed a FrameTracker), then
        :meth:`known_cells` (about ``near``) when the detector has a lighting memory and the frame
        has an object to judge — the test weighs only the cells of the objects found, so a frame
        without one skips its search (most of a frame's cost on an unchanged drive) and gets the
        same answer. ``features`` (the model's) give the objects' mean vectors."""
        if np.ndim(frame) == 2:
            raise InputTypeError("NovelObjectDetector.step takes an RGB frame; a distance grid goes to step_distances")
        distances = self.scores(frame, recognition) if distances is None else distances
        objs = self.detect(distances, features)
        known = self.known_cells(frame, near) if self.lighting is not None and objs else None
        return self._track(objs, distances, known)

    def reset(self) -> None:
        self._tracks: dict[int, dict] = {}
        self._next_id = 0
        self.confirmed: list[NovelObject] = []
        self.lighting_changes: list[NovelObject] = []  # the last step's blobs judged changes of light

    def detect(self, distances: np.ndarray, features=None) -> list[NovelObject]:
        """The novel objects of one frame's distance grid (no tracking)."""
        mask = novel_cell_mask(distances, self.threshold, self.config.erode_iterations)
        comps = components(mask, self.min_cells)
        if self.config.mode == "largest":
            comps = comps[:1]
        out = []
        for cells in comps:
            r0, c0 = cells.min(0)
            r1, c1 = cells.max(0)
            mean = cells_mean(features, cells) if features is not None else None
            out.append(NovelObject(cells, (int(r0), int(c0), int(r1), int(c1)), tuple(cells.mean(0).tolist()), mean))
        return out

    def step_distances(
        self, distances: np.ndarray, features=None, known: np.ndarray | None = None
    ) -> list[NovelObject]:
        """Detect and track: each object gets a ``track_id``; ``confirmed`` once it has been seen
        in ``confirm_frames`` consecutive frames (newly confirmed ones are added to ``self.confirmed``).
        With ``steady_frames`` set, steady tracks (see :class:`NoveltyConfig`) are left out; with
        ``known`` (a bool grid, :meth:`known_cells`), so are changes of light (``self.lighting_changes``)."""
        if known is not None and np.shape(known) != np.shape(distances):
            raise InputError(f"known must have the grid's shape {np.shape(distances)}; got {np.shape(known)}")
        return self._track(self.detect(distances, features), distances, known)

    def _track(self, objs: list[NovelObject], distances: np.ndarray, known: np.ndarray | None) -> list[NovelObject]:
        """:meth:`step_distances` of the objects ``detect`` found in ``distances`` (``known``: their cells only)."""
        cfg = self.config
        self.lighting_changes = []
        rows = distances.shape[0]
        new_tracks = {}
        used = set()
        out = []
        for o in objs:
            best = self._nearest_track(o, used)
            if best is None:
                best = self._next_id
                self._next_id += 1
                age, done, hist, lit, seen = 0, False, [], 0, 0
            else:
                t = self._tracks[best]
                age, done, hist, lit, seen = t["age"], t["confirmed"], t["history"], t["lit"], t["seen"]
            used.add(best)
            hist = (hist + [(o.centroid, o.n_cells)])[-max(cfg.steady_frames, 1) :]
            steady = self._steady(hist, rows)
            o.track_id = best
            seen += 1
            lit_now = known is not None and float(np.mean(known[o.cells[:, 0], o.cells[:, 1]])) >= cfg.lighting_fraction
            lit += lit_now
            lighting = known is not None and not steady and 2 * lit >= seen  # a change of light in most of its frames
            if lighting:
                self.lighting_changes.append(o)
            hidden = steady or lighting  # tracked, never reported nor confirmed
            if not hidden:
                age += 1
            # judged first; and never confirmed on a detection that is itself a change of light (what confirms a
            # track is what a learner learns: a window under another sky, seen while the robot was misplaced, is
            # told as one only once the robot is placed again)
            o.confirmed = age >= cfg.confirm_frames and not hidden and not lit_now and len(hist) >= cfg.steady_frames
            if o.confirmed and not done:
                self.confirmed.append(o)
            new_tracks[best] = {
                "centroid": o.centroid,
                "age": age,
                "confirmed": done or o.confirmed,
                "history": hist,
                "lit": lit,
                "seen": seen,
            }
            if not hidden:
                out.append(o)
        self._tracks = new_tracks
        return out

    def _nearest_track(self, o: NovelObject, used: set) -> int | None:
        """The track, not yet taken this frame, whose last centroid lies nearest ``o``'s, within ``max_jump`` cells."""
        best, best_d = None, self.config.max_jump
        for tid, t in self._tracks.items():
            if tid in used:
                continue
            d = float(np.hypot(o.centroid[0] - t["centroid"][0], o.centroid[1] - t["centroid"][1]))
            if d <= best_d:
                best, best_d = tid, d
        return best

    def _steady(self, hist: list, rows: int) -> bool:
        """A track that neither moved (``steady_cells`` on the thesis's 47 rows) nor changed size by half
        over its last ``steady_frames`` frames: a stain on the lens, not an object the robot drives past."""
        cfg = self.config
        if not cfg.steady_frames or len(hist) < cfg.steady_frames:
            return False
        c = np.array([h[0] for h in hist])
        n = np.array([h[1] for h in hist])
        return bool(np.abs(c - c[0]).max() <= cfg.steady_cells * rows / THESIS_GRID[0] and n.max() < 1.5 * n.min())


class MovedObjectDetector:
    """Moved objects for a stationary camera (Costello (2011), Ch. V §II.D and §IV.A): a table of the labels
    seen at each cell
    over the first ``n_reference`` frames; later, ≥ ``min_cells`` 8-connected cells whose label
    the table never saw there are a moved object."""

    step_frame = Renamed("step", " (it takes RGB frames)")

    def __init__(self, n_labels: int, n_reference: int = 10, min_cells: int = 7) -> None:
        if n_labels < 1 or n_reference < 1 or min_cells < 1:
            raise InputError(
                f"n_labels, n_reference and min_cells must be >= 1; got {n_labels}, {n_reference}, {min_cells}"
            )
        self.n_labels, self.n_reference, self.min_cells = int(n_labels), int(n_reference), int(min_cells)
        self.model = None
        self.reset()

    @classmethod
    def for_model(cls, model, n_reference: int = 10, min_cells: int = 7) -> MovedObjectDetector:
        """Labels by the model's global percepts (eq. 4.1/4.2), so :meth:`step` takes RGB
        frames: the same percept everywhere in the frame, unlike a recognised region's local
        means, which change with the region recognised."""
        if getattr(model, "percepts_", None) is None:
            raise NotFittedError("MovedObjectDetector.for_model needs a trained LocationModel")
        det = cls(model.n_percepts, n_reference, min_cells)
        det.model = model
        return det

    def step(self, frame: np.ndarray) -> list[np.ndarray]:
        """:meth:`step_labels` on an RGB frame's global-percept labels (a detector from :meth:`for_model`)."""
        if np.ndim(frame) == 2:
            raise InputTypeError("MovedObjectDetector.step takes an RGB frame; a label grid goes to step_labels")
        if self.model is None:
            raise InputError("step needs a detector built with MovedObjectDetector.for_model(model)")
        f = self.model.features(frame)
        return self.step_labels(self.model._global.dots(f)[0].reshape(f.grid_shape))

    def reset(self) -> None:
        self.table: np.ndarray | None = None
        self.seen = 0

    @property
    def ready(self) -> bool:
        return self.seen >= self.n_reference

    def step_labels(self, labels: np.ndarray) -> list[np.ndarray]:
        labels = np.asarray(labels)
        if labels.min() < 0 or labels.max() >= self.n_labels:
            raise InputError(f"labels must lie in [0, {self.n_labels}); got [{labels.min()}, {labels.max()}]")
        if self.table is None:
            self.table = np.zeros((*labels.shape, self.n_labels), bool)
        elif self.table.shape[:2] != labels.shape:
            raise InputError(f"label grid {labels.shape} differs from the reference {self.table.shape[:2]}")
        rr, cc = np.indices(labels.shape)
        if not self.ready:
            self.table[rr, cc, labels] = True
            self.seen += 1
            return []
        unseen = ~self.table[rr, cc, labels]
        return components(unseen, self.min_cells)
