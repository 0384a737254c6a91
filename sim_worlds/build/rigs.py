"""The cameras other robots carry (``TourSpec.rig``)."""

from __future__ import annotations

from ..errors import SpecError
from .builder import CameraSpec

__all__ = ["RIGS", "get_rig"]

#: other robots' cameras (``TourSpec.rig``): ``low`` a small robot's, lower and wider; ``tall`` a
#: service robot's at about eye level, looking further down
RIGS = {
    "default": CameraSpec(),
    "low": CameraSpec(height=0.4, pitch=-2.0, fovy=55.0),
    "tall": CameraSpec(height=1.3, pitch=-12.0, fovy=42.0),
}


def get_rig(name: str) -> CameraSpec:
    """The camera of the rig ``name`` (:data:`RIGS`)."""
    if name not in RIGS:
        raise SpecError(f"unknown rig {name!r}; choose one of {sorted(RIGS)}")
    return RIGS[name]
