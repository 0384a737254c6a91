"""The novelty settings: novel objects (Costello (2011), Ch. V) and the monitor that runs every
detector on a stream (beyond the thesis)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from ..errors import InputError, InputTypeError
from .memory import IndexConfig

__all__ = ["NoveltyConfig", "MONITOR_CONFIG", "MonitorConfig"]


@dataclass(frozen=True)
class NoveltyConfig:
    """Novel-object detection (Costello (2011), Ch. V §II.D and §IV.A).

    multiplier : scales the eq. 5.6 spread term (``T = median + multiplier · median(std)``).
    min_cells : smallest component, in cells of the thesis's 47×71 grid (50); scaled by grid area
        for other grids. ``mode="largest"`` keeps only the largest component (Wang's variant).
    erode_iterations : 3×3 erosions of the bottom half of the grid (the floor) before components.
    confirm_frames : a tracked blob is confirmed after this many consecutive frames.
    max_jump : cells a tracked blob's centroid may move between frames.
    steady_frames : beyond the thesis, 0 = off. A track whose centroid stayed within ``steady_cells``
        (cells of the 47×71 grid, scaled) and whose size varied less than 1.5× over its last
        ``steady_frames`` frames is *steady* — a distant light or the far end of a hallway, which
        the robot's motion does not move; a real object near enough to cover ``min_cells`` moves
        and grows as the robot drives. Steady blobs are tracked but neither returned by ``step``
        nor confirmed (measured: ``benchmarks/bench_novelty.py``).
    lighting_fraction, lighting_span : with a ``lighting`` memory (see
        :class:`NovelObjectDetector`), a blob at least ``lighting_fraction`` of whose cells match,
        in hue and saturation, a patch the robot saw within ``lighting_span`` remembered frames of
        where it is, is a change of light on something known (the thesis's sunlit blue wall); a
        track that was one in at least half of its frames is neither reported nor confirmed, so
        never learned, and no track is confirmed on a detection that is one.
    """

    multiplier: float = 1.0
    min_cells: int = 50
    mode: str = "all"
    erode_iterations: int = 2
    confirm_frames: int = 5
    max_jump: float = 8.0
    steady_frames: int = 0
    steady_cells: float = 3.0
    lighting_fraction: float = 0.5
    lighting_span: int = 20

    def __post_init__(self) -> None:
        if self.mode not in ("all", "largest"):
            raise InputError(f"NoveltyConfig.mode must be 'all' or 'largest'; got {self.mode!r}")
        if self.min_cells < 1 or self.confirm_frames < 1:
            raise InputError("NoveltyConfig.min_cells and confirm_frames must be >= 1")
        if self.steady_frames < 0 or self.steady_frames == 1 or self.steady_cells < 0:
            raise InputError("NoveltyConfig.steady_frames must be 0 (off) or >= 2, steady_cells >= 0")
        if not 0 < self.lighting_fraction <= 1 or self.lighting_span < 0:
            raise InputError("NoveltyConfig.lighting_fraction must be in (0, 1] and lighting_span >= 0")


#: the monitor's object settings: eq. 5.6 at 3 spreads of the patch memory's held-out distances;
#: beyond the thesis, the floor eroded once (not twice: small objects on the floor survive) and a
#: blob judged a change of light when 30% of its cells are (not half). Chosen on
#: ``benchmarks/bench_novelty.py``'s object tour and checked on a second (overcast day, every object
#: moved), learning as it goes: per confirmed track precision 0.75 → 1.00, recall 0.83 → 1.00 at
#: 360x240 against the thesis's erosion and half (both miss the pale poster, a few colour blocks on
#: white on a white wall: the known hard case for colour features).
MONITOR_CONFIG = NoveltyConfig(multiplier=3.0, erode_iterations=1, lighting_fraction=0.3)


@dataclass(frozen=True)
class MonitorConfig:
    """The settings of a :class:`NoveltyMonitor`.

    objects : the novel-object settings (:class:`~hdloc.NoveltyConfig`; default :data:`MONITOR_CONFIG`).
    region_multiplier, min_frames, min_fraction : the novel-region detector on the nearest-frame
        distance (:meth:`~hdloc.novelty.NovelRegionDetector.for_frame_memory`): threshold
        ``median + region_multiplier · std`` of the frame memory's held-out scores, the thesis's 25
        frames, of which ``min_fraction`` of a window must be over it.
    learn : learn what is found (objects into the memory and the model, regions into the model).
    track_length : frames the :class:`~hdloc.memory.FrameTracker` matches as one stretch.
    max_buffer : RGB frames of an open novel region kept before it is learned in pieces.
    lighting : build the hue-saturation memory of the lighting test in :meth:`NoveltyMonitor.fit`.
    radius : the patch memories' leader radius.
    index : the nearest-patch search of the memories: an :class:`~hdloc.memory.IndexConfig` inverted
        file (the default), searched exactly for every patch the index puts beyond the object threshold,
        so every cell lies on the exact search's side of it; or None, the exact search everywhere
        (several times slower; ``benchmarks/bench_monitor.py`` gives both).
    """

    objects: NoveltyConfig = MONITOR_CONFIG
    region_multiplier: float = 2.0
    min_frames: int = 25
    min_fraction: float = 0.7
    learn: bool = True
    track_length: int = 10
    max_buffer: int = 500
    lighting: bool = True
    radius: float = 0.5
    index: IndexConfig | None = IndexConfig()

    def __post_init__(self) -> None:
        if not isinstance(self.objects, NoveltyConfig):
            raise InputTypeError(f"MonitorConfig.objects must be a NoveltyConfig; got {type(self.objects).__name__}")
        if self.max_buffer < 1:
            raise InputError(f"MonitorConfig.max_buffer must be >= 1; got {self.max_buffer}")
        if self.track_length < 1 or self.min_frames < 1:
            raise InputError("MonitorConfig.track_length and min_frames must be >= 1")
        if self.index is not None and not isinstance(self.index, IndexConfig):
            raise InputTypeError(f"MonitorConfig.index must be an IndexConfig or None; got {type(self.index).__name__}")
        if not 0 < self.min_fraction <= 1 or not 0 < self.radius < 2:
            raise InputError("MonitorConfig.min_fraction must lie in (0, 1] and radius in (0, 2)")

    def to_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["objects"] = asdict(self.objects)
        out["index"] = None if self.index is None else asdict(self.index)
        return out

    @classmethod
    def from_dict(cls, d: dict) -> MonitorConfig:
        d = dict(d)
        index = d.pop("index", None)
        index = None if index is None else IndexConfig(**index)
        return cls(objects=NoveltyConfig(**d.pop("objects")), index=index, **d)
