"""Floor plans and what is placed on them, numpy only: the plan's dataclasses (``floorplan``), the
named worlds (``presets``), days, objects, the occupancy layout, where the fittings go, the
look-alike stretches, the truth grid's constants and the line-of-sight kernels."""

from .floorplan import (
    CONCRETE,
    STEEL,
    Building,
    FloorPlan,
    Hallway,
    Lift,
    Room,
    Stair,
    Stretch,
    TileStyle,
    WallStyle,
    door_side,
)

__all__ = [
    "Building",
    "FloorPlan",
    "Hallway",
    "Lift",
    "Room",
    "Stair",
    "Stretch",
    "TileStyle",
    "WallStyle",
    "door_side",
    "CONCRETE",
    "STEEL",
]
