"""Configuration dataclasses: every tunable number of SPEC.md with its seed default and unit."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

from ._validation import check_fraction, check_positive_int, describe

__all__ = ["FeatureConfig"]


def _from_dict(cls: type, data: dict[str, Any]) -> Any:
    names = {f.name for f in fields(cls)}
    unknown = set(data) - names
    if unknown:
        raise ValueError(f"{cls.__name__} got unknown keys {sorted(unknown)}; expected some of {sorted(names)}")
    return cls(**data)


@dataclass(frozen=True)
class FeatureConfig:
    """How a frame becomes sparse HSV patch histograms (SPEC §1).

    Parameters
    ----------
    patch_size : int, pixels
        Side of the square patch (seed: 15).
    hop : int, pixels
        Step between patch origins, both directions; the first patch is at pixel (0, 0) (seed: 10).
    hue_bins, sat_bins, val_bins : int
        Quantisation of H, S and V, each in [0, 1] (seed: 100, 10, 10 → 10,000 bins).
        ``bin = h_bin * sat_bins * val_bins + s_bin * val_bins + v_bin`` and
        ``x_bin = min(floor(x * n), n - 1)``.
    texture : bool
        Append the 10,001st dimension, the mean absolute Laplacian of the patch's grey
        level (eq. 3.2). Off by default, as in the location system.
    texture_weight : float
        Scale of the texture dimension, in units of one patch pdf (before L2 normalisation).
    achromatic_saturation : float or None
        When set, pixels whose saturation is below this value share the hue bin 0 whatever their
        hue, so white and grey surfaces stop scattering over 100 hue bins (the seed's proposed
        fix for false novelty on white walls). ``None`` (default) keeps the seed's binning.

    Notes
    -----
    HSV definition: OpenCV's ``COLOR_RGB2HSV_FULL`` on the uint8 frame, each channel read as
    ``c / 255`` in [0, 1]; hue 255 (just below 360°) falls in the last hue bin. uint8 and
    float HSV disagree on about 10% of pixels at bin edges, so one definition is used for
    training and test alike.
    """

    patch_size: int = 15
    hop: int = 10
    hue_bins: int = 100
    sat_bins: int = 10
    val_bins: int = 10
    texture: bool = False
    texture_weight: float = 1.0
    achromatic_saturation: float | None = None

    def __post_init__(self) -> None:
        owner = "FeatureConfig"
        check_positive_int(self.patch_size, "patch_size", owner)
        check_positive_int(self.hop, "hop", owner)
        for name in ("hue_bins", "sat_bins", "val_bins"):
            n = check_positive_int(getattr(self, name), name, owner)
            if n > 256:
                raise ValueError(f"{owner}.{name} must be <= 256 (a uint8 channel has 256 levels); got {n}")
        if not isinstance(self.texture, bool):
            raise TypeError(f"{owner}.texture must be a bool; got {describe(self.texture)}")
        if not isinstance(self.texture_weight, (int, float)) or not self.texture_weight > 0:
            raise ValueError(f"{owner}.texture_weight must be a number > 0; got {describe(self.texture_weight)}")
        if self.achromatic_saturation is not None:
            check_fraction(self.achromatic_saturation, "achromatic_saturation", owner, open_low=True)

    @property
    def n_bins(self) -> int:
        """Number of colour bins (10,000 by default)."""
        return self.hue_bins * self.sat_bins * self.val_bins

    @property
    def n_features(self) -> int:
        """Length of a feature vector: the colour bins, plus one for texture."""
        return self.n_bins + (1 if self.texture else 0)

    def grid_shape(self, height: int, width: int) -> tuple[int, int]:
        """Patch grid ``((H - patch)//hop + 1, (W - patch)//hop + 1)``; 480×720 → (47, 71)."""
        return ((height - self.patch_size) // self.hop + 1, (width - self.patch_size) // self.hop + 1)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "FeatureConfig":
        return _from_dict(cls, data)
