"""What a location model knows about how it was made: one typed record, saved in the model's
header (``LocationModel.info_``), instead of free-form keys."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any

from ..errors import InputError

__all__ = ["ModelInfo"]


@dataclass
class ModelInfo:
    """How a :class:`~hdloc.LocationModel` was trained and calibrated.

    seed, segmenter, n_frames, n_vectors, n_database, kmeans_iterations : training (the first
        tour's frames, its patch vectors before and after thinning, K-means iterations).
    merge_distance : the distance its K-means means were merged at (``PerceptConfig.merge_percepts``
        may choose another than ``merge_distance``); ``None`` for models saved before it was kept.
    n_tours : tours the model has seen (1 + updates).
    novelty_threshold, novelty_median, novelty_spread, region_threshold : eq. 5.6 calibration
        (``LocationModel.calibrate``); ``None`` before it.
    training_splits : ``[start, end, region]`` pieces of the first tour given to a split region.
    trained_on : the tours it was trained on (``hdloc train``), first one first.
    region_names : a name per region when the regions are the true hallways (``--oracle-regions``).
    learned_hallways : region (as a string) → the hallway a learned novel region came from.
    extra : keys written by another hdloc, kept as they were.
    """

    seed: int = 0
    segmenter: str = "NearestMean"
    n_frames: int = 0
    n_vectors: int = 0
    n_database: int = 0
    kmeans_iterations: int = 0
    merge_distance: float | None = None
    n_tours: int = 1
    novelty_threshold: float | None = None
    novelty_median: float | None = None
    novelty_spread: float | None = None
    region_threshold: float | None = None
    training_splits: list[list[int]] = field(default_factory=list)
    trained_on: list[str] = field(default_factory=list)
    region_names: list[str] | None = None
    learned_hallways: dict[str, str] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        extra = d.pop("extra")
        return {**extra, **d}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ModelInfo:
        """From a saved header's ``info``; raises ``ValueError`` naming a field of the wrong type."""
        if not isinstance(data, dict):
            raise InputError(f"info must be a JSON object; got {type(data).__name__}")
        known = {f.name for f in fields(cls)} - {"extra"}
        out = cls(**{k: v for k, v in data.items() if k in known})
        out.extra = {k: v for k, v in data.items() if k not in known}
        out.check()
        return out

    def check(self) -> None:
        def number(v) -> bool:
            return isinstance(v, (int, float)) and not isinstance(v, bool)

        for name in ("seed", "n_frames", "n_vectors", "n_database", "kmeans_iterations", "n_tours"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise InputError(f"info field {name!r} must be an int >= 0; got {v!r}")
        for name in ("novelty_threshold", "novelty_median", "novelty_spread", "region_threshold", "merge_distance"):
            v = getattr(self, name)
            if v is not None and not number(v):
                raise InputError(f"info field {name!r} must be a number or null; got {v!r}")
        if not isinstance(self.training_splits, list) or not all(
            isinstance(s, list) and len(s) == 3 and all(isinstance(x, int) for x in s) for s in self.training_splits
        ):
            raise InputError(
                f"info field 'training_splits' must be a list of [start, end, region]; got {self.training_splits!r}"
            )
        if not isinstance(self.trained_on, list) or not all(isinstance(t, str) for t in self.trained_on):
            raise InputError(f"info field 'trained_on' must be a list of paths; got {self.trained_on!r}")
        if self.region_names is not None and not isinstance(self.region_names, list):
            raise InputError(f"info field 'region_names' must be a list or null; got {self.region_names!r}")
        if not isinstance(self.learned_hallways, dict):
            raise InputError(f"info field 'learned_hallways' must be an object; got {self.learned_hallways!r}")
