"""Novel objects placeable by name and position, each with a ground-truth id."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import SpecError

__all__ = ["ObjectPlacement", "OBJECT_KINDS", "POSTERS", "HARD_FOR_COLOUR"]

#: kind -> list of (geom type, size, offset (x, y, z), rgba); sizes are MuJoCo half-sizes
OBJECT_KINDS: dict[
    str, list[tuple[str, tuple[float, ...], tuple[float, float, float], tuple[float, float, float, float]]]
] = {
    "cone": [
        ("box", (0.22, 0.22, 0.02), (0, 0, 0.02), (0.95, 0.40, 0.05, 1)),
        ("cylinder", (0.12, 0.30, 0), (0, 0, 0.32), (1.0, 0.42, 0.02, 1)),
        ("cylinder", (0.10, 0.05, 0), (0, 0, 0.42), (0.95, 0.95, 0.95, 1)),
    ],
    "ball": [("sphere", (0.30, 0, 0), (0, 0, 0.30), (0.15, 0.75, 0.20, 1))],
    "bin": [
        ("box", (0.28, 0.28, 0.45), (0, 0, 0.45), (0.10, 0.30, 0.80, 1)),
        ("box", (0.30, 0.30, 0.03), (0, 0, 0.93), (0.05, 0.15, 0.45, 1)),
    ],
    "chair": [
        ("box", (0.25, 0.25, 0.03), (0, 0, 0.45), (0.70, 0.10, 0.10, 1)),
        ("box", (0.25, 0.03, 0.25), (0, 0.23, 0.72), (0.70, 0.10, 0.10, 1)),
        ("cylinder", (0.02, 0.21, 0), (0.2, 0.2, 0.21), (0.2, 0.2, 0.2, 1)),
        ("cylinder", (0.02, 0.21, 0), (-0.2, 0.2, 0.21), (0.2, 0.2, 0.2, 1)),
        ("cylinder", (0.02, 0.21, 0), (0.2, -0.2, 0.21), (0.2, 0.2, 0.2, 1)),
        ("cylinder", (0.02, 0.21, 0), (-0.2, -0.2, 0.21), (0.2, 0.2, 0.2, 1)),
    ],
    "furniture": [  # a table, e.g. moved from a room into the hallway
        ("box", (0.60, 0.35, 0.03), (0, 0, 0.74), (0.55, 0.35, 0.18, 1)),
        ("box", (0.03, 0.03, 0.36), (0.55, 0.30, 0.36), (0.3, 0.3, 0.3, 1)),
        ("box", (0.03, 0.03, 0.36), (-0.55, 0.30, 0.36), (0.3, 0.3, 0.3, 1)),
        ("box", (0.03, 0.03, 0.36), (0.55, -0.30, 0.36), (0.3, 0.3, 0.3, 1)),
        ("box", (0.03, 0.03, 0.36), (-0.55, -0.30, 0.36), (0.3, 0.3, 0.3, 1)),
    ],
    # clutter (sim_worlds.plan.people): things that stand about and move between tours; at most 0.3 m deep
    "cart": [  # a trolley: a basket on a frame, a handle, wheels
        ("box", (0.42, 0.25, 0.18), (0, 0, 0.62), (0.25, 0.35, 0.55, 1)),
        ("box", (0.40, 0.23, 0.02), (0, 0, 0.18), (0.45, 0.45, 0.48, 1)),
        ("cylinder", (0.015, 0.22, 0), (-0.44, 0, 0.80), (0.1, 0.1, 0.1, 1)),
        ("cylinder", (0.05, 0.03, 0), (0.35, 0.18, 0.05), (0.05, 0.05, 0.05, 1)),
        ("cylinder", (0.05, 0.03, 0), (-0.35, -0.18, 0.05), (0.05, 0.05, 0.05, 1)),
    ],
    "box": [  # a cardboard box, taped
        ("box", (0.30, 0.24, 0.22), (0, 0, 0.22), (0.62, 0.45, 0.26, 1)),
        ("box", (0.30, 0.04, 0.005), (0, 0, 0.445), (0.80, 0.72, 0.50, 1)),
    ],
    # a poster is flat against the nearest wall: its box is 0.8 x 1.0 m, 1.5 m above the floor; "poster"
    # is bold, saturated blocks covering most of it, "pale_poster" a few small blocks on white (a
    # known hard case for colour features: most of its cells are the white of a white wall)
    "poster": [("box", (0.40, 0.50, 0.01), (0, 0, 1.5), (1, 1, 1, 1))],
    "pale_poster": [("box", (0.40, 0.50, 0.01), (0, 0, 1.5), (1, 1, 1, 1))],
}

#: the kinds drawn flat on the nearest wall
POSTERS = ("poster", "pale_poster")

#: kinds a colour feature is not expected to see (judges report them apart, found or not)
HARD_FOR_COLOUR = ("pale_poster",)


@dataclass(frozen=True)
class ObjectPlacement:
    """A novel object: ``kind`` (see :data:`OBJECT_KINDS`) at ``(x, y)`` metres, turned by ``yaw`` radians.

    Ids are assigned in placement order (0, 1, ...) unless ``object_id`` is given.
    Posters (:data:`POSTERS`) snap to the nearest wall within 1.5 m.
    """

    kind: str
    x: float
    y: float
    yaw: float = 0.0
    object_id: int | None = None

    def __post_init__(self) -> None:
        if self.kind not in OBJECT_KINDS:
            raise SpecError(f"unknown object kind {self.kind!r}; choose one of {sorted(OBJECT_KINDS)}")
