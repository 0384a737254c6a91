"""The place recogniser's settings (beyond the thesis; ``docs/recognition.md``)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .._core.validation import check_fraction, check_positive_int, describe
from ..errors import InputError, InputTypeError
from ._common import WHITE_BALANCE, from_dict

__all__ = ["PlaceConfig", "SEQUENCE_FILTERS"]

SEQUENCE_FILTERS = ("hmm", "poses", "none")
GREY_DESCRIPTORS = ("gradients", "thumbnail")


@dataclass(frozen=True)
class PlaceConfig:
    """Recognising places by remembered frames in the thesis's 10,000-bin HSV space (beyond the
    thesis; ``docs/recognition.md``): a frame becomes one colour histogram per image cell, a new
    frame is compared with every remembered frame, and a causal filter over the remembered tours
    follows the robot along them.

    Parameters
    ----------
    cells : (rows, cols)
        Image cells, each with its own histogram (3 x 4).
    hue_bins, sat_bins, val_bins : int
        The colour bins (the thesis's 100 x 10 x 10).
    width : int or None, pixels
        Frames wider than this are resized to it first (area averaging) so the cost and the
        histograms' noise do not depend on the camera (360). ``None`` keeps every pixel.
    white_balance : None, "grey_world" or "shades_of_grey"
        Per-frame colour constancy before binning: scale R, G, B so that their means (grey world)
        or their 6-norms (shades of grey) are equal ("grey_world").
    equalize_value : bool
        Equalise the value channel's histogram before binning, so auto exposure, dusk and
        sunlight shift no bins (on).
    soft : bool
        Soft binning: each pixel shares its weight between the two nearest bins of each channel
        (8 bins), so JPEG and noise moving a colour across a bin edge change little (off).
    power : float
        Cell histograms are raised to this power before L2 normalisation (0.5: the Hellinger
        kernel, so large uniform walls do not drown the rest).
    achromatic : "auto", bool
        Grey footage (night cameras) carries no hue or saturation: ``True`` matches frames by their
        grey structure instead (``grey``); ``"auto"`` does so (with a warning) when the remembered
        or the new frames are grey (mean saturation below ``grey_saturation``).
    grey : "gradients" or "thumbnail"
        The grey structure: per-cell histograms of gradient orientation (6 x 8 cells, 8 bins;
        :func:`~hdloc.features.gradients.gradient_histograms`: an edge may move within its cell),
        or SeqSLAM's patch-normalised thumbnail (32 x 24 pixels; brightness and contrast drop out,
        but every edge must stay on its pixel).
    grey_saturation : float
        Mean saturation under which a frame counts as grey.
    mirror : bool
        Also match each frame's mirror image (its cells' columns swapped; a cell's colour histogram
        does not change): a robot driving a remembered hallway the other way sees its walls on the
        other sides (off; colour frames only).
    shift : int
        Also compare each colour frame with its cells moved up to ``shift`` columns either way (the
        best similarity, each moved one scaled to the columns it shares): a view from a lane over, or
        from the other side of a path, shows the scene moved sideways (0: off; each column of shift
        adds two sparse matchings).
    grey_shift : int
        The same for grey frames, in columns of the gradient cells (1: cheap, the grey descriptor
        is small and dense).
    sequence : "hmm", "poses" or "none"
        The causal filter over remembered frames: "hmm", an HMM forward pass whose transitions
        follow the order in which each tour was driven (a robot driving a remembered route);
        "poses", one whose transitions follow where the remembered frames were taken (``poses``
        given to ``fit``/``update``): from a frame to any frame taken within ``reach`` metres and
        ``turn`` degrees of it, each as likely (a robot that turns on the spot and drives any way:
        Markov localisation over the remembered poses; a frame without a pose links to its own
        tour's frames within ``max_step`` either way); or "none", single frames.
    sharpness : float
        Emission ``exp(sharpness * z)`` with ``z`` the frame's similarity to a remembered frame
        in standard deviations above its mean over all remembered frames (0.35: gentle, so the
        sequence decides over many frames rather than one frame over the sequence).
    steps : tuple of float
        Per frame, the probabilities that the robot advances 0, 1, 2, ... remembered frames along
        a tour (summing to 1; ``stay`` is the first, ``max_step`` the last index). The default,
        (0.15, 0.7, 0.15), expects the robot at about the remembered tour's speed (one frame per
        frame on average, 0 to 2 at a time); set it for a robot that drives faster or slower.
    jump : float
        Probability per frame of a jump to any remembered frame (relocalisation; 1e-8: a lost
        filter re-finds the route within some tens of frames of a clear match).
    reach, turn : float, metres and degrees
        ``sequence="poses"``: how far and how much turned from a remembered frame's pose the
        robot may be one frame later (1.5 m, 45°: a 1 m step or a 30° turn, with slack for the
        drive's wobble).
    """

    cells: tuple[int, int] = (3, 4)
    hue_bins: int = 100
    sat_bins: int = 10
    val_bins: int = 10
    width: int | None = 360
    white_balance: str | None = "grey_world"
    equalize_value: bool = True
    soft: bool = False
    power: float = 0.5
    achromatic: Any = "auto"
    grey_saturation: float = 0.02
    grey: str = "gradients"
    mirror: bool = False
    shift: int = 0
    grey_shift: int = 1
    sequence: str = "hmm"
    sharpness: float = 0.35
    steps: tuple[float, ...] = (0.15, 0.7, 0.15)
    jump: float = 1e-8
    reach: float = 1.5
    turn: float = 45.0

    def __post_init__(self) -> None:
        owner = "PlaceConfig"
        if not (isinstance(self.cells, (tuple, list)) and len(self.cells) == 2):
            raise InputError(f"{owner}.cells must be (rows, cols); got {self.cells!r}")
        object.__setattr__(self, "cells", tuple(check_positive_int(c, "cells", owner) for c in self.cells))
        for name in ("hue_bins", "sat_bins", "val_bins"):
            if check_positive_int(getattr(self, name), name, owner) > 256:
                raise InputError(f"{owner}.{name} must be <= 256; got {getattr(self, name)}")
        if self.width is not None:
            check_positive_int(self.width, "width", owner, minimum=16)
        if self.white_balance not in WHITE_BALANCE:
            raise InputError(f"{owner}.white_balance must be one of {WHITE_BALANCE}; got {self.white_balance!r}")
        for name in ("equalize_value", "soft", "mirror"):
            if not isinstance(getattr(self, name), bool):
                raise InputTypeError(f"{owner}.{name} must be a bool; got {describe(getattr(self, name))}")
        if self.achromatic not in ("auto", True, False):
            raise InputError(f"{owner}.achromatic must be 'auto', True or False; got {self.achromatic!r}")
        if self.grey not in GREY_DESCRIPTORS:
            raise InputError(f"{owner}.grey must be one of {GREY_DESCRIPTORS}; got {self.grey!r}")
        for name, cols in (("shift", self.cells[1]), ("grey_shift", 8)):  # 8: the gradient cells' columns
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or not 0 <= v < cols:
                raise InputError(f"{owner}.{name} must be an int in [0, {cols}) (cell columns); got {describe(v)}")
        if self.sequence not in SEQUENCE_FILTERS:
            raise InputError(f"{owner}.sequence must be one of {SEQUENCE_FILTERS}; got {self.sequence!r}")
        for name in ("power", "sharpness", "reach"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                raise InputError(f"{owner}.{name} must be a number > 0; got {describe(v)}")
        steps = tuple(float(x) for x in self.steps) if isinstance(self.steps, (tuple, list)) else ()
        if len(steps) < 2 or min(steps) < 0 or not np.isfinite(steps).all() or abs(sum(steps) - 1) > 1e-6:
            raise InputError(
                f"{owner}.steps must be >= 2 probabilities (advance 0, 1, ... frames) summing to 1; got {self.steps!r}"
            )
        object.__setattr__(self, "steps", steps)
        if not isinstance(self.turn, (int, float)) or not np.isfinite(self.turn) or not 0 <= self.turn <= 180:
            raise InputError(f"{owner}.turn must be a number of degrees in [0, 180]; got {describe(self.turn)}")
        check_fraction(self.jump, "jump", owner)
        check_fraction(self.grey_saturation, "grey_saturation", owner)

    @property
    def n_bins(self) -> int:
        return self.hue_bins * self.sat_bins * self.val_bins

    @property
    def stay(self) -> float:
        """Probability of staying on the same remembered frame."""
        return self.steps[0]

    @property
    def max_step(self) -> int:
        """The most remembered frames the robot may advance in one frame."""
        return len(self.steps) - 1

    @property
    def n_features(self) -> int:
        """Length of a frame's descriptor: one histogram per cell."""
        return self.cells[0] * self.cells[1] * self.n_bins

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["cells"] = list(self.cells)
        d["steps"] = list(self.steps)
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PlaceConfig:
        data = dict(data)
        for k in ("cells", "steps"):
            if k in data:
                data[k] = tuple(data[k])
        return from_dict(cls, data)
