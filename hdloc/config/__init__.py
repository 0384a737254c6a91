"""Configuration dataclasses: every tunable number with its default (the thesis's, where it has one) and unit."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .._core.validation import check_fraction, check_positive_int, describe
from ..errors import InputError, InputTypeError
from ._common import EXPOSURES, MERGE_RULES, WHITE_BALANCE, from_dict
from .memory import IndexConfig
from .novelty import MONITOR_CONFIG, MonitorConfig, NoveltyConfig
from .places import PlaceConfig

__all__ = [
    "FeatureConfig",
    "PerceptConfig",
    "RegionConfig",
    "RecognitionConfig",
    "LocationConfig",
    "PlaceConfig",
    "NoveltyConfig",
    "MonitorConfig",
    "MONITOR_CONFIG",
    "IndexConfig",
]


@dataclass(frozen=True)
class FeatureConfig:
    """How a frame becomes sparse HSV patch histograms (Costello (2011), Ch. III and VI §B).

    Parameters
    ----------
    patch_size : int, pixels
        Side of the square patch (thesis: 15).
    hop : int, pixels
        Step between patch origins, both directions; the first patch is at pixel (0, 0) (thesis: 10).
    hue_bins, sat_bins, val_bins : int
        Quantisation of H, S and V, each in [0, 1] (thesis: 100, 10, 10 → 10,000 bins).
        ``bin = h_bin * sat_bins * val_bins + s_bin * val_bins + v_bin`` and
        ``x_bin = min(floor(x * n), n - 1)``.
    texture : bool
        Append the 10,001st dimension, the mean absolute Laplacian of the patch's grey
        level (eq. 3.2). Off by default, as in the location system.
    texture_weight : float
        Scale of the texture dimension, in units of one patch pdf (before L2 normalisation).
    achromatic_saturation : float or None
        When set, pixels whose saturation is below this value share the hue bin 0 whatever their
        hue, so white and grey surfaces stop scattering over 100 hue bins (the thesis's proposed
        fix for false novelty on white walls). ``None`` (default) keeps the thesis's binning.
    white_balance : None, "grey_world" or "shades_of_grey"
        Colour constancy before binning (beyond the thesis, whose one camera needed none): scale
        R, G, B so that their means (grey world) or 6-norms are equal. ``None`` (default): the
        frame's own colours. ``LocationConfig.for_tour`` turns it on for the thesis's method.
    exposure : None, "mean" or "equalize"
        After white balance, ``"mean"`` scales the frame so that its mean value is 0.5;
        ``"equalize"`` equalises the value channel's histogram. ``None`` (default): as recorded.
    blur : float, pixels
        σ of a Gaussian blur before binning, so sensor noise and JPEG blocks stop scattering a
        uniform surface over many bins (0, the default: none).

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
    white_balance: str | None = None
    exposure: str | None = None
    blur: float = 0.0

    def __post_init__(self) -> None:
        owner = "FeatureConfig"
        if self.white_balance not in WHITE_BALANCE:
            raise InputError(f"{owner}.white_balance must be one of {WHITE_BALANCE}; got {self.white_balance!r}")
        if self.exposure not in EXPOSURES:
            raise InputError(f"{owner}.exposure must be one of {EXPOSURES}; got {self.exposure!r}")
        if isinstance(self.blur, bool) or not isinstance(self.blur, (int, float)) or not 0 <= self.blur <= 20:
            raise InputError(f"{owner}.blur must be a number of pixels in [0, 20]; got {describe(self.blur)}")
        check_positive_int(self.patch_size, "patch_size", owner)
        check_positive_int(self.hop, "hop", owner)
        for name in ("hue_bins", "sat_bins", "val_bins"):
            n = check_positive_int(getattr(self, name), name, owner)
            if n > 256:
                raise InputError(f"{owner}.{name} must be <= 256 (a uint8 channel has 256 levels); got {n}")
        if not isinstance(self.texture, bool):
            raise InputTypeError(f"{owner}.texture must be a bool; got {describe(self.texture)}")
        if not isinstance(self.texture_weight, (int, float)) or not self.texture_weight > 0:
            raise InputError(f"{owner}.texture_weight must be a number > 0; got {describe(self.texture_weight)}")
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
    def from_dict(cls, data: dict[str, Any]) -> FeatureConfig:
        return from_dict(cls, data)


@dataclass(frozen=True)
class PerceptConfig:
    """Learning the global percepts (Costello (2011), Ch. IV §III.C–F).

    Parameters
    ----------
    thin : bool
        Per-frame thinning before K-means (§III.C): keep vectors whose nearest other patch of the
        same frame is within ``mean(nearest distances) / thin_divisor``.
    thin_divisor : float
        The thesis's 20.
    thin_share : float or None
        When set, the divisor is not ``thin_divisor`` but the one that keeps this share of the
        tour's patches under the same rule (the thesis's 20 "repeatedly resulted in roughly a
        third of the feature vectors from each image being kept": the number was for that
        outcome). One divisor for the whole tour, so frames with more near twins keep more.
    thin_keep : float or None
        Beyond the thesis: keep this share of each frame's vectors, those with the nearest twins,
        instead of the divisor's rule (the thesis's frames kept about a third; the divisor keeps far
        fewer on smaller frames, whose patches have fewer near twins). None: the divisor.
    k : int
        K-means clusters (the thesis's 40).
    max_iter : int
        K-means stops when no assignment changes, or after this many iterations.
    min_cluster_size : int or float
        Clusters with fewer members are pruned (the thesis's 1,000 for a 600k–900k database); a
        float in (0, 1) is a fraction of the database, for small runs.
    merge_distance : float
        Unit means closer than this are merged (the thesis's 1.0), count-weighted, re-normalised.
    merge : {"neighbours", "components"}
        How (``hdloc.percepts.prune_and_merge``): ``"neighbours"`` (default), the thesis's text — a mean is
        averaged with the means within the distance *of it* (largest cluster first; a ball, never a
        chain); ``"components"``, the connected components of "closer than the distance" (chains of
        close means become one percept).
    merge_percepts : (low, high) or None
        When set, the merge distance is not ``merge_distance`` but the distance nearest to it that
        leaves between ``low`` and ``high`` percepts (the thesis's 1.0 "was experimentally found to
        provide 16-19 percepts ... roughly the same as the human user found":
        ``hdloc.percepts.calibrated_merge_distance``). ``merge_distance`` itself when it does.
    """

    thin: bool = True
    thin_divisor: float = 20.0
    thin_keep: float | None = None
    thin_share: float | None = None
    k: int = 40
    max_iter: int = 100
    min_cluster_size: int | float = 1000
    merge_distance: float = 1.0
    merge: str = "neighbours"
    merge_percepts: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        owner = "PerceptConfig"
        check_positive_int(self.k, "k", owner)
        check_positive_int(self.max_iter, "max_iter", owner)
        if not self.thin_divisor > 0:
            raise InputError(f"{owner}.thin_divisor must be > 0; got {self.thin_divisor}")
        if self.thin_keep is not None and not (isinstance(self.thin_keep, (int, float)) and 0 < self.thin_keep <= 1):
            raise InputError(f"{owner}.thin_keep must be None or a share in (0, 1]; got {self.thin_keep!r}")
        if self.thin_share is not None and not (isinstance(self.thin_share, (int, float)) and 0 < self.thin_share <= 1):
            raise InputError(f"{owner}.thin_share must be None or a share in (0, 1]; got {self.thin_share!r}")
        if self.merge_percepts is not None:
            mp = self.merge_percepts
            if not (
                isinstance(mp, (tuple, list))
                and len(mp) == 2
                and all(isinstance(v, int) and not isinstance(v, bool) for v in mp)
                and 1 <= mp[0] <= mp[1]
            ):
                raise InputError(
                    f"{owner}.merge_percepts must be None or (low, high) ints, 1 <= low <= high; got {mp!r}"
                )
            object.__setattr__(self, "merge_percepts", tuple(mp))
        if self.merge not in MERGE_RULES:
            raise InputError(f"{owner}.merge must be one of {MERGE_RULES}; got {self.merge!r}")
        m = self.min_cluster_size
        if isinstance(m, bool) or not isinstance(m, (int, float)) or m < 0 or (isinstance(m, float) and m >= 1):
            raise InputError(f"{owner}.min_cluster_size must be an int >= 0 or a fraction in (0, 1); got {m!r}")
        if not 0 <= self.merge_distance <= 2:
            raise InputError(f"{owner}.merge_distance must be in [0, 2] (unit vectors); got {self.merge_distance}")

    def min_members(self, n_vectors: int) -> int:
        m = self.min_cluster_size
        return int(np.ceil(m * n_vectors)) if isinstance(m, float) else int(m)


@dataclass(frozen=True)
class RegionConfig:
    """Finding the local regions (Costello (2011), Ch. IV §III.H).

    Parameters
    ----------
    lags : tuple of int, frames
        ``r_n`` averages ρ(n, n − lag) over these (eq. 4.4: 10, 15, 20, 25).
    smooth : int, frames
        Width of the moving-average filter on ``r_n``.
    method : {"prominence", "seed"}
        ``prominence`` (default, needs no user): peaks of the smoothed curve whose prominence is
        at least ``prominence`` times the curve's robust range (95th − 5th percentile), greedily
        by prominence, at least ``min_region_frames`` apart and from the ends. ``seed``: the
        thesis's rule, ``rise`` frames of consecutive rise before and ``fall`` of fall after.
    border_shift : int, frames
        Added to each peak: ``r_n`` is high from a change to ``min(lags)`` frames after it, so
        the smoothed peak lags the change by about half of that.
    frames_per_metre : float or None
        When set, ``min_region_m`` (metres) overrides ``min_region_frames``.
    """

    lags: tuple[int, ...] = (10, 15, 20, 25)
    smooth: int = 5
    method: str = "prominence"
    prominence: float = 0.25
    min_region_frames: int = 20
    min_region_m: float | None = None
    frames_per_metre: float | None = None
    rise: int = 10
    fall: int = 10
    border_shift: int = -5

    def __post_init__(self) -> None:
        owner = "RegionConfig"
        if not self.lags or any((not isinstance(v, int)) or v < 1 for v in self.lags):
            raise InputError(f"{owner}.lags must be positive ints; got {self.lags!r}")
        check_positive_int(self.smooth, "smooth", owner)
        check_positive_int(self.min_region_frames, "min_region_frames", owner)
        if self.method not in ("prominence", "seed"):
            raise InputError(f"{owner}.method must be 'prominence' or 'seed'; got {self.method!r}")
        if not self.prominence > 0:
            raise InputError(f"{owner}.prominence must be > 0; got {self.prominence}")

    @property
    def min_length(self) -> int:
        if self.min_region_m is not None and self.frames_per_metre:
            return max(1, int(round(self.min_region_m * self.frames_per_metre)))
        return self.min_region_frames


REGION_SCORES = ("area", "likelihood")
#: how ``LocationModel.update`` averages a tour's local means with the current ones
UPDATE_AVERAGES = ("tours", "halves")
PERCEPT_SETTINGS = ("thesis", "literal", "components", "scaled")
#: the thesis's 1,000-member pruning as a share of its thinned database (600,000-900,000 vectors)
THESIS_PRUNE_SHARE = 1 / 750
#: the percepts the thesis's merge distance "was experimentally found to provide"
THESIS_PERCEPTS = (16, 19)
#: the share of each frame's patch vectors the thesis's thinning kept ("roughly a third")
THESIS_THIN_SHARE = 1 / 3
#: the colour constancy of the thesis's method (``percepts="thesis"``): grey-world white balance
#: and a Gaussian blur of 1 pixel before binning (``docs/thesis_method.md`` measures each part)
THESIS_FRONT_END = {"white_balance": "grey_world", "blur": 1.0}


@dataclass(frozen=True)
class RecognitionConfig:
    """Recognising the region of a frame (Costello (2011), Ch. IV §III.I–J).

    normalize_by_present : divide ``A_j`` by the number of percepts present (off: the thesis's sum).
    smoothing : frames of majority vote over the recognised regions in the streaming recogniser
        (0: off, the thesis's frame-by-frame answer).
    score : how the region is chosen. ``"area"`` (the thesis): the least ``A_j`` (eq. 4.5), which
        favours regions with broad models (more local means fit any frame better). ``"likelihood"``
        (beyond the thesis): the least mixture cost, each patch's distance to its nearest local mean
        of region j minus the log frequency of that percept in region j's training frames, so a
        percept a region rarely showed costs more there (``Recognition.areas`` stays ``A_j``).
    temperature : the likelihood's distance scale in units of the frame's own mean distance to its
        nearest local mean (larger: frequencies weigh more); 0.5 was best of 0.1–4 on the default
        world's twelve ordered pairs of days (``docs/recognition.md``).
    update_average : how a later tour's local means join the current ones (Costello (2011), Ch. IV
        §III.J: "average the new set ... with the current set"). ``"tours"``: every tour weighs the
        same; ``"halves"``: the new set and the current one half each (the latest tour weighs most).
    """

    normalize_by_present: bool = False
    smoothing: int = 0
    score: str = "area"
    temperature: float = 0.5
    update_average: str = "tours"

    def __post_init__(self) -> None:
        if not isinstance(self.smoothing, int) or self.smoothing < 0:
            raise InputError(f"RecognitionConfig.smoothing must be an int >= 0; got {self.smoothing!r}")
        if self.score not in REGION_SCORES:
            raise InputError(f"RecognitionConfig.score must be one of {REGION_SCORES}; got {self.score!r}")
        if self.update_average not in UPDATE_AVERAGES:
            raise InputError(
                f"RecognitionConfig.update_average must be one of {UPDATE_AVERAGES}; got {self.update_average!r}"
            )
        if not (isinstance(self.temperature, (int, float)) and self.temperature > 0 and np.isfinite(self.temperature)):
            raise InputError(f"RecognitionConfig.temperature must be a finite number > 0; got {self.temperature!r}")


def _setting(percepts: str, thin: bool, k: int, min_size: int, n_patches: int) -> dict[str, Any]:
    """The parts of a :class:`LocationConfig` that ``for_tour``'s ``percepts`` setting sets."""
    if percepts == "thesis":
        share = THESIS_PRUNE_SHARE if thin else max(20, int(1000 * n_patches / 2_002_200))
        return {
            "features": FeatureConfig(**THESIS_FRONT_END),
            "regions": RegionConfig(border_shift=0),
            "recognition": RecognitionConfig(normalize_by_present=True),
            "percepts": PerceptConfig(
                thin=thin,
                thin_share=THESIS_THIN_SHARE,
                k=k,
                min_cluster_size=share,
                merge="neighbours",
                merge_percepts=THESIS_PERCEPTS,
            ),
        }
    if percepts == "scaled":
        keep = PerceptConfig(thin=thin, thin_keep=1 / 3, k=k, min_cluster_size=THESIS_PRUNE_SHARE, merge="components")
        return {"percepts": keep}
    merge = "neighbours" if percepts == "literal" else "components"
    return {"percepts": PerceptConfig(thin=thin, k=k, min_cluster_size=min_size, merge=merge)}


@dataclass(frozen=True)
class LocationConfig:
    """All of a location model's settings."""

    features: FeatureConfig = FeatureConfig()
    percepts: PerceptConfig = PerceptConfig()
    regions: RegionConfig = RegionConfig()
    recognition: RecognitionConfig = RecognitionConfig()

    @classmethod
    def for_tour(cls, n_frames: int, width: int, height: int, percepts: str = "thesis") -> LocationConfig:
        """Settings for a training tour of ``n_frames`` frames of ``width`` × ``height`` (what
        ``hdloc train`` and the main job use). Every setting thins only frames of at least 300
        patches (thinning keeps patches with a near twin in their frame) and uses fewer clusters
        for a tiny database.

        ``percepts="thesis"`` (default): the thesis's rules with their calibrated constants set to
        the outcomes the thesis states for them, on the frames at hand — the thinning divisor that
        keeps a third of the tour's patch vectors (its 20 "repeatedly resulted in roughly a third
        ... being kept"), pruning at the thesis's share of the thinned database (1,000 of about
        750,000), means merged by averaging with the means within a distance of them, 1.0 unless
        another distance is needed for the 16-19 percepts it "was experimentally found to provide" — after
        colour constancy (grey-world white balance, a 1-pixel blur: ``FeatureConfig``), which a
        real camera needs and the thesis's one camera did not; and eq. 4.5's sum over all M
        percepts read with an absent percept contributing the frame's mean over the present ones
        (``RecognitionConfig(normalize_by_present=True)``: the same answer as the mean over the
        percepts present), so a region is not favoured for splitting the frame into more labels; and
        a border at the peak of the perceptual-change curve itself ("that peak image is the
        cutoff": ``RegionConfig(border_shift=0)``).

        ``percepts="literal"``: the thesis's constants as printed, on the frames as recorded —
        divisor 20, the 1,000-member pruning scaled by the tour's patches *before* thinning
        (about 2 M in the thesis's tour), the same merge rule, no colour constancy.
        ``percepts="components"``: as literal, but merging the connected components of "closer
        than 1.0" (an earlier reading of the merge). ``percepts="scaled"``: as components, but
        thinning keeps the third of each frame with the nearest twins and pruning is at the
        thesis's share of the thinned database."""
        if min(n_frames, width, height) < 1:
            raise InputError(f"n_frames, width and height must be >= 1; got {n_frames}, {width}, {height}")
        if percepts not in PERCEPT_SETTINGS:
            raise InputError(f"percepts must be one of {PERCEPT_SETTINGS}; got {percepts!r}")
        f = FeatureConfig()
        rows, cols = f.grid_shape(height, width)
        per_frame = max(rows, 0) * max(cols, 0)
        n_patches = per_frame * n_frames
        min_size = 1000 if n_patches >= 1_500_000 else max(20, int(1000 * n_patches / 2_002_200))
        thin = per_frame >= 300
        k = 40 if thin or n_patches >= 4000 else max(2, n_patches // 100)
        return cls(**_setting(percepts, thin, k, min_size, n_patches))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["regions"]["lags"] = list(self.regions.lags)
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> LocationConfig:
        r = dict(data.get("regions", {}))
        if "lags" in r:
            r["lags"] = tuple(r["lags"])
        return cls(
            FeatureConfig.from_dict(data.get("features", {})),
            from_dict(PerceptConfig, data.get("percepts", {})),
            from_dict(RegionConfig, r),
            from_dict(RecognitionConfig, data.get("recognition", {})),
        )
