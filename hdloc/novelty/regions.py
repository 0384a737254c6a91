"""Novel regions (Costello (2011), Ch. V §IV.B): a stretch of frames the robot does not recognise.

A streaming detector with an explicit ``reset``; it works on a per-frame score — the thesis's
``min_j A_j`` from the recogniser, or the distance to the nearest remembered frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, InputTypeError, NotFittedError

__all__ = ["NovelRegionDetector", "NovelRegionEvent"]


def _dominant(regions: list[int]) -> tuple[int, float]:
    """The most frequent region (labels may be -1) and the share of the frames it takes (criterion c)."""
    r = np.asarray(regions)
    counts = np.bincount(r - r.min())
    return int(counts.argmax() + r.min()), float(counts.max() / r.size)


@dataclass
class NovelRegionEvent:
    start: int  # the first over-threshold frame of the stretch that declared it
    end: int | None = None
    frames: list[int] = field(default_factory=list)  # its over-threshold frames
    regions: list[int] = field(default_factory=list)  # the region recognised at each of them
    declared: int = -1  # the frame at which all three criteria first held
    kind: str = "novel"  # "novel", or "split": (a) and (b) held but one region dominated (c)
    region: int = -1  # for a split: the dominant region, the one that should be two


class NovelRegionDetector:
    """A streaming novel-region detector (Costello (2011), Ch. V §IV.B): a novel region is declared
    when (a) ``min_j A_j``
    exceeds ``threshold`` (the model's eq. 5.6 calibration by default) for (b) at least
    ``min_frames`` frames, and (c) among those frames the most frequent recognised region accounts
    for less than ``max_dominance`` (``max_dominance >= 1``: (c) is not applied). ``step`` returns
    ``"start"``, ``"end"`` or ``None``; ``events`` lists the novel regions found.

    (b) counts the over-threshold frames among the last ``ceil(min_frames / min_fraction)``
    frames: the thesis says "at least 25 frames exceed it", not 25 in a row, and on a new hallway
    made of known colours ``min A_j`` dips under the threshold every few frames, so a run of 25
    in a row comes late or never (measured: `benchmarks/bench_novelty.py`). A declared region
    ends when fewer than ``min_fraction / 2`` of that window's frames are over the threshold.
    ``min_fraction=1`` is the strict reading: 25 consecutive frames, and the first frame under
    the threshold ends it.

    When (a) and (b) hold but one region dominates, the thesis's first case: a trained region
    that should be two (the frames are known but do not fit their region's model). ``step``
    then returns ``"split"``; the event (``kind="split"``, ``region`` the dominant one) goes to
    ``splits`` — pass its frames to ``LocationModel.split_region(event.region, frames)`` — and
    ends like a novel region (``"end"``), or gives way to one (``"start"``) as soon as (c) holds
    over the window.

    Beyond the thesis, (a) may compare another per-frame score: :meth:`for_frame_memory` takes the
    threshold of a :class:`~hdloc.memory.FrameMemory`, and :meth:`step` then takes its
    :class:`~hdloc.memory.FrameMatch` (the distance for (a), the nearest frame's label for (c)), or a
    :class:`~hdloc.Recognition` with ``score=`` the frame's distance.
    """

    def __init__(
        self, threshold: float, min_frames: int = 25, max_dominance: float = 0.7, min_fraction: float = 0.7
    ) -> None:
        if not np.isfinite(threshold):
            raise InputError("NovelRegionDetector needs a finite threshold")
        if not 0 < min_fraction <= 1 or min_frames < 1:
            raise InputError(f"min_fraction must be in (0, 1] and min_frames >= 1; got {min_fraction}, {min_frames}")
        self.threshold, self.min_frames, self.max_dominance = float(threshold), int(min_frames), float(max_dominance)
        self.min_fraction = float(min_fraction)
        self.window = int(np.ceil(self.min_frames / self.min_fraction - 1e-9))
        self.reset()

    @classmethod
    def for_model(
        cls,
        model,
        min_frames: int = 25,
        max_dominance: float = 0.7,
        frames_per_metre: float | None = None,
        min_metres: float | None = None,
        min_fraction: float = 0.7,
    ) -> NovelRegionDetector:
        if getattr(model, "region_threshold_", None) is None:
            raise NotFittedError("the model has no region threshold; call model.calibrate(features)")
        if min_metres is not None and frames_per_metre:
            min_frames = max(1, int(round(min_metres * frames_per_metre)))
        return cls(model.region_threshold_, min_frames, max_dominance, min_fraction)

    @classmethod
    def for_frame_memory(
        cls,
        memory,
        multiplier: float = 2.0,
        min_frames: int = 25,
        max_dominance: float = 1.0,
        frames_per_metre: float | None = None,
        min_metres: float | None = None,
        min_fraction: float = 0.7,
    ) -> NovelRegionDetector:
        """Criterion (a) on a :class:`~hdloc.memory.FrameMemory`'s nearest-frame distance, over
        ``memory.threshold(multiplier)``; pass its :class:`~hdloc.memory.FrameMatch` to :meth:`step`.

        Criterion (c) is off by default here (``max_dominance=1``): asked about a place it has
        never seen, a recogniser answers one region consistently (the first 50–90 frames of the
        other building go to one region, by ``A_j`` and by nearest frame alike), so (c) delays
        exactly the novel places the frame distance is surest of, and that distance does not
        climb on trained stretches the way ``min A_j`` does (``benchmarks/bench_novelty.py``)."""
        if min_metres is not None and frames_per_metre:
            min_frames = max(1, int(round(min_metres * frames_per_metre)))
        return cls(memory.threshold(multiplier), min_frames, max_dominance, min_fraction)

    def reset(self) -> None:
        self.n = 0
        self._recent: list[tuple[int, bool, int]] = []  # (frame, over, region) of the last `window` frames
        self.active: NovelRegionEvent | None = None
        self.events: list[NovelRegionEvent] = []
        self.splits: list[NovelRegionEvent] = []  # (a) and (b) held, (c) did not: see the class

    def step(self, recognition, score: float | None = None) -> str | None:
        """One frame: a :class:`~hdloc.Recognition` (``min A_j``, or ``score`` when given, for (a);
        its region for (c)) or a :class:`~hdloc.memory.FrameMatch` (its distance; its label)."""
        i = self.n
        if hasattr(recognition, "distances"):
            value, region = (
                (float(np.min(recognition.distances)) if score is None else float(score)),
                int(recognition.region),
            )
        elif hasattr(recognition, "distance") and hasattr(recognition, "label"):
            value, region = (float(recognition.distance) if score is None else float(score)), int(recognition.label)
        else:
            raise InputTypeError(f"step() takes a Recognition or a FrameMatch; got {type(recognition).__name__}")
        if not np.isfinite(value):
            raise InputError(f"the frame's novelty score is not finite: {value}")
        self.n += 1
        over = value > self.threshold
        self._recent.append((i, over, region))
        if len(self._recent) > self.window:
            self._recent.pop(0)
        n_over = sum(o for _, o, _ in self._recent)
        if self.active is not None:
            if over:
                self.active.frames.append(i)
                self.active.regions.append(region)
            if (self.min_fraction >= 1 and not over) or (
                self.min_fraction < 1 and n_over < 0.5 * self.min_fraction * len(self._recent)
            ):
                self.active.end = i
                self.active = None
                self._recent = [] if self.min_fraction >= 1 else self._recent
                return "end"
            if self.active.kind == "split" and n_over >= self.min_frames:
                regs = [r for _, o, r in self._recent if o]
                if _dominant(regs)[1] < self.max_dominance:  # (c) holds now: novel after all
                    self.active.end = i
                    frames = [f for f, o, _ in self._recent if o]
                    self.active = NovelRegionEvent(frames[0], None, frames, regs, declared=i)
                    self.events.append(self.active)
                    return "start"
            return None
        if self.min_fraction >= 1 and not over:
            self._recent = []  # the strict reading: the run restarts
            return None
        if n_over >= self.min_frames:
            frames = [f for f, o, _ in self._recent if o]
            regs = [r for _, o, r in self._recent if o]
            top, share = _dominant(regs)
            if self.max_dominance >= 1 or share < self.max_dominance:
                self.active = NovelRegionEvent(frames[0], None, frames, regs, declared=i)
                self.events.append(self.active)
                return "start"
            self.active = NovelRegionEvent(frames[0], None, frames, regs, declared=i, kind="split", region=top)
            self.splits.append(self.active)
            return "split"
        return None
