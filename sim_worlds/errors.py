"""The errors sim_worlds raises on purpose: bad input the caller can fix (a spec, a file), as
opposed to bugs. Both are ``ValueError``s, so existing ``except ValueError`` code keeps working."""

from __future__ import annotations

__all__ = ["SimWorldsError", "SpecError", "TourFormatError"]


class SimWorldsError(ValueError):
    """Base class of the input errors sim_worlds raises."""


class SpecError(SimWorldsError):
    """A world, day, route, camera, object or tour setting that does not exist or is out of range."""


class TourFormatError(SimWorldsError):
    """A tour directory's ``meta.json`` or ``truth.csv`` (or an image of a folder) is corrupt,
    incomplete or of another format; the message names the file and the field."""
