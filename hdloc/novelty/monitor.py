"""One object that notices, frame by frame, what is new to a trained robot — novel objects,
novel regions — and learns it (the thesis's Chapter V and its future work, wired together).

The parts are public and usable alone (:class:`~hdloc.memory.PatchMemory`,
:class:`~hdloc.memory.FrameMemory`, :class:`~hdloc.memory.FrameTracker`,
:class:`~hdloc.novelty.NovelObjectDetector`, :class:`~hdloc.novelty.NovelRegionDetector`);
:class:`NoveltyMonitor` runs them in the order and with the sharing that
``benchmarks/bench_novelty.py`` measured best: the nearest-remembered-patch search runs once a
frame and feeds the object score, the tracker and the region score.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .._core.progress import progress as show_progress
from .._core.renamed import Renamed
from .._core.validation import check_frame, check_frame_size, check_is_fitted
from ..config import FeatureConfig
from ..config.novelty import MONITOR_CONFIG, MonitorConfig
from ..errors import InputError, InputTypeError, ModelFormatError, NotFittedError
from ..memory.frames import FrameMatch, FrameMemory, FrameTracker, bright_cells
from ..memory.patches import PatchMemory
from ..regions.splits import SplitCandidate, find_split_candidates
from .detectors import NovelObject, NovelObjectDetector, cells_mean
from .regions import NovelRegionDetector, NovelRegionEvent

__all__ = ["MONITOR_CONFIG", "MonitorConfig", "NoveltyMonitor", "NoveltyStep"]

#: the lighting memory's features: hue and saturation only, low saturation folded onto one hue
LIGHTING_FEATURES = FeatureConfig(val_bins=1, achromatic_saturation=0.15)
_FORMAT, _VERSION = "hdloc-novelty-monitor", 2  # 2: the settings as one MonitorConfig


@dataclass
class NoveltyStep:
    """What :meth:`NoveltyMonitor.step` found in one frame."""

    index: int  # the frame's number since the last reset
    objects: list[NovelObject]  # novel objects reported in this frame (tracked; ``.confirmed`` once they persist)
    place: FrameMatch  # where the robot is: the FrameTracker's remembered frame (``.label``: its region)
    match: FrameMatch  # the frame's own nearest remembered frame (``.distance`` is the novel-region score)
    region_event: str | None  # what the region detector said: "start", "split", "end" or None
    in_novel_region: bool  # a novel region is open after this frame
    learned_objects: list[NovelObject] = field(default_factory=list)  # confirmed here and learned
    learned_regions: list[int] = field(default_factory=list)  # regions added to the model here

    @property
    def region(self) -> int:
        """The recognised region: the region of the remembered frame the tracker is at."""
        return int(self.place.label)


class NoveltyMonitor:
    """Novel objects and novel regions on a stream of RGB frames, learned as they are found
    (objects by ``DEFAULT_CONFIG`` unless ``config`` is given; see :data:`MONITOR_CONFIG`).

    Each :meth:`step`:

    1. features of the frame as ``patches_`` reads them, and one nearest-remembered-patch search;
    2. where the robot is — :class:`~hdloc.memory.FrameTracker` over ``frames_`` (SeqSLAM-like) — and the
       frame's own nearest remembered frame;
    3. novel objects — :class:`~hdloc.novelty.NovelObjectDetector` on the search's distance grid, with the
       lighting test when a ``lighting_`` memory is given (a blob whose colour, brightness aside,
       was seen where the robot is, is a change of light);
    4. novel regions — :class:`~hdloc.novelty.NovelRegionDetector` on the nearest-frame distance
       (criteria (a), (b); (c) off, see :meth:`~hdloc.novelty.NovelRegionDetector.for_frame_memory`).

    With ``learn`` (default), a newly confirmed object's patches join ``patches_`` and its mean
    vector becomes a percept of the model, in the local model of the region the robot is in —
    when the robot is in a known place (the frame under the novel-region threshold, no novel
    region open: the thesis's "a region it recognises that simply has a novel object present");
    elsewhere the blob is most likely the new place's walls, left to the region's learning
    (``deferred_objects``). A change of light is never confirmed, so never learned.

    When a novel region ends (or at :meth:`finish`), its frames — from its first over-threshold
    frame to its end — are cut into regions and added to the model (``LocationModel.add_regions``)
    and remembered in ``frames_`` (and ``lighting_``) under those regions, so the next pass
    recognises them. A split candidate (a trained region whose frames stopped fitting) is learned
    the same way, as new regions. The RGB frames of an open region (and of the detector's window
    before it) are kept until it ends, at most ``max_buffer`` of them (or the window, when
    larger): a longer one is learned in pieces (once learned, the rest may look known and the
    region end).

    A trained region that should be two (the thesis's cloudy first tour hid two borders) shows on a
    further tour of the training route, not frame by frame: :meth:`find_splits` /
    :meth:`split_regions` after the tour.

    Build it with :meth:`fit` from the model's training frames.
    """

    _fitted_attribute = "patches_"  # None until fit: check_is_fitted reads it
    _not_fitted_hint = "has no memories: call fit(training frames) first"

    DEFAULT_CONFIG = MONITOR_CONFIG

    memory, places, lighting = Renamed("patches_"), Renamed("frames_"), Renamed("lighting_")
    objects, tracker, regions = Renamed("objects_"), Renamed("tracker_"), Renamed("regions_")

    def __init__(
        self,
        model,
        config: MonitorConfig | None = None,
        *,
        patches: PatchMemory | None = None,
        frames: FrameMemory | None = None,
        lighting: FrameMemory | None = None,
        **renamed,
    ) -> None:
        if renamed:
            old = {"memory": "patches", "places": "frames"}
            raise InputTypeError(
                "; ".join(
                    f"NoveltyMonitor({k}=) is now NoveltyMonitor({old[k]}=)" if k in old else f"unknown argument {k!r}"
                    for k in renamed
                )
            )
        if getattr(model, "frame_shape_", None) is None or getattr(model, "percepts_", None) is None:
            raise NotFittedError("NoveltyMonitor needs a trained LocationModel")
        if config is not None and not isinstance(config, MonitorConfig):
            raise InputTypeError(f"config must be a MonitorConfig; got {type(config).__name__}")
        self.model, self.config = model, config or MonitorConfig()
        self.patches_ = self.frames_ = self.lighting_ = None
        if (patches is None) != (frames is None):
            raise InputError("give both patches and frames (or neither, and call fit)")
        if patches is not None:
            self._assemble(patches, frames, lighting)

    @property
    def learn(self) -> bool:
        return self.config.learn

    @property
    def max_buffer(self) -> int:
        return self.config.max_buffer

    def _assemble(self, memory: PatchMemory, places: FrameMemory, lighting: FrameMemory | None) -> None:
        """Check the memories against the model and each other, and wire the detectors to them."""
        model, cfg = self.model, self.config
        if getattr(memory, "config", None) is None:
            raise InputError(
                "the patch memory must read frames with its own features: build it with PatchMemory.fit(frames)"
            )
        if places.patches is not memory:
            raise InputError(
                "frames must be a FrameMemory over the same patch memory (FrameMemory(patches).fit_features(...))"
            )
        want = model.config.features.grid_shape(*model.frame_shape_)
        if memory.config.grid_shape(*model.frame_shape_) != want:
            raise InputError(
                f"the memory's patch grid {memory.config.grid_shape(*model.frame_shape_)} differs from the model's "
                f"{want}: build it with the model's patch and hop"
            )
        if lighting is not None and len(lighting) != len(places):
            raise InputError(
                f"lighting and frames must remember the same frames in the same order; got {len(lighting)} and "
                f"{len(places)} frames"
            )
        self.patches_, self.frames_, self.lighting_ = memory, places, lighting
        self.objects_ = NovelObjectDetector(model, cfg.objects, memory=memory, lighting=lighting)
        self.tracker_ = FrameTracker(places, cfg.track_length)
        self.regions_ = NovelRegionDetector.for_frame_memory(
            places, cfg.region_multiplier, cfg.min_frames, min_fraction=cfg.min_fraction
        )
        self.reset()

    def fit(self, frames, progress: bool = False) -> NoveltyMonitor:
        """Build the memories from the frames the model was trained on, in tour order (without novel
        objects), and return self: a :meth:`PatchMemory.fit` memory (folded hues, eq. 5.6 on
        held-out frames), a :class:`FrameMemory` of the frames labelled with the model's regions
        (calibrated the same way), and with ``config.lighting`` a hue-saturation FrameMemory for the
        lighting test (``progress``: bars over each step — minutes at 720×480)."""
        frames = list(frames)
        if not frames:
            raise InputError("NoveltyMonitor.fit needs the model's training frames; got none")
        check_frame_size(frames[0].shape, self.model.frame_shape_, "frames[0]")
        labels = self.model.training_regions(len(frames))
        radius, index = self.config.radius, self.config.index
        places = FrameMemory(radius=radius, index=index).fit(frames, labels, progress, bright=False)
        memory = places.patches  # a PatchMemory(radius, index=index).fit(frames) memory
        light = (
            FrameMemory(config=LIGHTING_FEATURES, radius=radius, calibrate=False, index=index).fit(
                frames, labels, progress
            )
            if self.config.lighting
            else None
        )
        self._assemble(memory, places, light)
        return self

    def reset(self) -> None:
        """Start a new tour: the detectors' and tracker's state is cleared; what was learned stays."""
        self.n = 0
        self.objects_.reset()
        self.tracker_.reset()
        self.regions_.reset()
        self._pre: deque = deque(
            maxlen=self.regions_.window
        )  # (index, frame, memory features) of the last frames, no event open
        self._open: list = []  # the same of the open event, from its start
        self.learned_objects: list[NovelObject] = []
        self.deferred_objects: list[NovelObject] = []  # confirmed where the place itself looked new: not learned
        self.learned_regions: list[int] = []
        self.learned_frames: list[tuple[int, int]] = []  # (frame index, the learned region it went to)

    @property
    def events(self) -> list[NovelRegionEvent]:
        """The novel regions found since the last reset (``splits``: the split candidates)."""
        return self.regions_.events

    @property
    def splits(self) -> list[NovelRegionEvent]:
        return self.regions_.splits

    def step(self, frame: np.ndarray) -> NoveltyStep:
        """One RGB frame of the tour, in order."""
        check_is_fitted(self)
        check_frame_size(check_frame(frame).shape, self.model.frame_shape_)
        i = self.n
        self.n += 1
        feats = self.patches_.features(frame)
        # the one search: object score, tracker, region score; with an index, exact up to the object
        # threshold and the frame memory's novel distance for every patch the index puts beyond them,
        # so each cell is on the exact search's side of both (and a word the frame counts is its nearest)
        exact = max(self.objects_.threshold, self.frames_.novel_distance_)
        nn = self.patches_.nearest(feats, exact_above=exact if self.patches_.index is not None else None)
        place = self.tracker_.step_features(None, nn)
        match = self.tracker_.nearest()  # frames_.match of this frame, from the step's distances
        before = len(self.objects_.confirmed)
        objs = self.objects_.step(frame, near=place.frame, distances=nn[1])
        event = self.regions_.step(match)
        out = NoveltyStep(i, objs, place, match, event, self.regions_.active is not None)
        if self.learn:
            known_place = self.regions_.active is None and match.distance <= self.regions_.threshold
            for o in self.objects_.confirmed[before:]:
                if known_place:
                    self._learn_object(o, frame, feats, place)
                    out.learned_objects.append(o)
                else:  # in a place that may be new, its walls are "objects": the region learns them
                    self.deferred_objects.append(o)
            active = self.regions_.active
            if event == "end":  # its frames run to the one before this
                out.learned_regions = self._learn_region(self._open)
                self._open = []
            elif event == "start" and self._open:  # a split candidate gave way to a novel region
                out.learned_regions = self._learn_region([b for b in self._open if b[0] < active.start])
                self._open = [b for b in self._open if b[0] >= active.start]
            elif event in ("start", "split"):  # it began at its first over-threshold frame, in the window
                self._open = [b for b in self._pre if b[0] >= active.start]
                self._pre.clear()
            (self._open if self.regions_.active is not None else self._pre).append((i, frame, feats))
            if len(self._open) >= self.max_buffer:  # a long new place: learn it in pieces, memory bounded
                out.learned_regions = out.learned_regions + self._learn_region(self._open)
                self._open = []
        return out

    def finish(self) -> list[int]:
        """The tour ended: learn a novel region still open (its frames so far). Returns the
        regions added."""
        if self.regions_.active is not None:
            self.regions_.active.end = self.n
            self.regions_.active = None
        new, self._open = (self._learn_region(self._open) if self.learn else []), []
        return new

    # ------------------------------------------------------------------ regions that should be two
    def find_splits(self, frames, margin: int | None = None, progress: bool = False) -> list[SplitCandidate]:
        """The trained regions that a further tour of the training route — driven from its start
        to its end, on any day — says should be two (Costello (2011), Ch. V §IV.B's first case; the thesis's
        cloudy first
        tour hid two borders): the tour is lined up with the training tour by its nearest
        remembered frames (:meth:`FrameMemory.align`), cut into regions by its own
        perceptual-change curve, and each of its borders landing at least ``margin`` frames
        (default the model's ``min_length``) inside one trained region, on the route, is a cut
        that region lacks. Nothing is changed; :meth:`split_regions` applies them."""
        mf, pf = [], []
        for k, f in enumerate(show_progress(frames, progress, "split check")):
            check_frame_size(check_frame(f, f"frames[{k}]").shape, self.model.frame_shape_, f"frames[{k}]")
            mf.append(self.model.features(f))
            pf.append(self.patches_.features(f))
        if not mf:
            raise InputError("find_splits() got an empty tour")
        return find_split_candidates(self.model, self.frames_, mf, pf, margin)

    def split_regions(self, frames, margin: int | None = None, progress: bool = False) -> list[SplitCandidate]:
        """:meth:`find_splits`, then :meth:`apply_split` of each. Returns the candidates, each
        with ``regions`` filled in."""
        out = self.find_splits(frames, margin, progress)
        for c in out:
            self.apply_split(c)
        return out

    def apply_split(self, candidate: SplitCandidate) -> list[int]:
        """Split ``candidate.region`` at the tour's borders: each piece's local model from the
        tour's frames (``LocationModel.split_region``), the first piece in the region's place;
        the training frames of the later pieces relabelled in the frame memories and in the
        model's record of its training tour (``training_regions``). Returns the pieces' regions."""
        c = candidate
        if c.regions:
            raise InputError(f"this split of region {c.region} was applied already (regions {c.regions})")
        if not c.features:
            raise InputError("the candidate carries no frames to build its pieces from: get it from find_splits()")
        c.regions = self.model._split_features(c.region, c.features, [b - c.start for b in c.borders])
        edges = [c.training_start, *c.training_borders, c.training_end]
        for k in range(1, len(c.regions)):
            t0, t1, r = edges[k], edges[k + 1], c.regions[k]
            self.frames_.labels_[t0:t1] = r
            if self.lighting_ is not None:
                self.lighting_.labels_[t0:t1] = r
            self.model.record_training_split(t0, t1, r)
        c.features = []  # applied: the frames' features are no longer needed
        return c.regions

    # ------------------------------------------------------------------ learning
    def _learn_object(self, obj: NovelObject, frame: np.ndarray, feats, place: FrameMatch) -> None:
        """A confirmed object: its patches join the memory (no longer novel) and its mean vector
        (in the model's features) becomes a percept of the region the robot is in."""
        self.patches_.remember(feats, obj.cells)
        obj.mean_vector = cells_mean(self.model.features(frame), obj.cells)
        if obj.mean_vector is not None:
            region = int(place.label)
            self.model.add_percept(obj.mean_vector, [region] if 0 <= region < self.model.n_regions else None)
        self.learned_objects.append(obj)

    def _learn_region(self, todo: list) -> list[int]:
        """Add the frames of ``todo`` ((index, frame, memory features)) as regions of the model and remember them."""
        if not todo:
            return []
        frames = [f for _, f, _ in todo]
        new, assignment = self.model.add_regions(frames, return_assignment=True)
        self.frames_.remember([x for _, _, x in todo], assignment)  # the features the steps extracted
        if self.lighting_ is not None:
            lit = np.array(
                [bright_cells(f, self.lighting_.patches.config) for f in frames]
            )  # its lights, for the lighting test
            self.lighting_.remember([self.lighting_.patches.features(f) for f in frames], assignment, bright=lit)
        self.learned_regions.extend(new)
        self.learned_frames.extend(zip((k for k, _, _ in todo), (int(a) for a in assignment)))
        return new

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike) -> Path:
        """Write the monitor — its model, frame memories (the patch memory inside) and settings —
        as a directory (``model.npz``, ``places.npz``, ``lighting.npz``, ``monitor.json``; no
        pickle), what it learned included. Written beside ``path`` and renamed into place, so an
        interrupted save leaves an earlier one intact. The per-tour state is not saved."""
        path = Path(path)
        if path.exists() and not (path / "monitor.json").exists():
            raise FileExistsError(f"{path} exists and is not a saved NoveltyMonitor; choose another path")
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=".tmp-monitor-"))
        try:
            self.model.save(tmp / "model.npz")
            self.frames_.save(tmp / "places.npz")
            if self.lighting_ is not None:
                self.lighting_.save(tmp / "lighting.npz")
            meta = {
                "format": _FORMAT,
                "format_version": _VERSION,
                "config": self.config.to_dict(),
                "has_lighting": self.lighting_ is not None,
            }
            (tmp / "monitor.json").write_text(json.dumps(meta, indent=1))
            old = None
            if path.exists():
                old = path.with_name(f".old-{path.name}-{os.getpid()}")
                os.replace(path, old)
            os.replace(tmp, path)
            if old is not None:
                shutil.rmtree(old)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return path

    @classmethod
    def load(cls, path: str | os.PathLike, learn: bool | None = None) -> NoveltyMonitor:
        """A monitor written by :meth:`save`; ``learn`` (when given) replaces its saved setting."""
        from ..recognition.model import load_model

        path = Path(path)
        if not (path / "monitor.json").exists():
            raise FileNotFoundError(f"no saved NoveltyMonitor at {path} (no monitor.json)")
        try:
            meta = json.loads((path / "monitor.json").read_text())
        except (OSError, ValueError) as exc:
            raise ModelFormatError(f"{path / 'monitor.json'} is not readable JSON: {exc}") from exc
        if not isinstance(meta, dict) or meta.get("format") != _FORMAT:
            raise ModelFormatError(
                f"{path} is not a saved NoveltyMonitor (format "
                f"{meta.get('format') if isinstance(meta, dict) else None!r})"
            )
        if meta.get("format_version") != _VERSION:
            raise ModelFormatError(
                f"{path} is a NoveltyMonitor of format version {meta.get('format_version')}; this hdloc reads "
                f"version {_VERSION}"
            )
        try:
            config = MonitorConfig.from_dict(meta["config"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelFormatError(f"{path / 'monitor.json'} lacks or mangles a setting: {exc}") from exc
        if learn is not None:
            config = replace(config, learn=bool(learn))
        model = load_model(path / "model.npz")
        places = FrameMemory.load(path / "places.npz")
        lighting = FrameMemory.load(path / "lighting.npz") if meta.get("has_lighting") else None
        return cls(model, config, patches=places.patches, frames=places, lighting=lighting)

    def __repr__(self) -> str:
        if self.patches_ is None:
            return f"NoveltyMonitor({self.model!r}, not fitted)"
        lighting = "on" if self.lighting_ is not None else "off"
        return f"NoveltyMonitor({self.model!r}, {self.frames_!r}, lighting={lighting}, learn={self.learn})"
