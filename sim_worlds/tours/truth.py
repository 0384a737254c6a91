"""The truth rows of a tour: one row per frame (``truth.csv``) with its floor, place, pose, visible
novel objects and mirrored cells, and the camera's intrinsics. Reading and writing rows needs
neither MuJoCo nor OpenCV; the masks are in :mod:`sim_worlds.tours.masks`."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..build.world import World

__all__ = ["TRUTH_COLUMNS", "TRUTH_DEFAULTS", "PLACE_KINDS", "truth_row", "camera_intrinsics"]


#: the columns of ``truth.csv``, one row per frame (:func:`truth_row`)
TRUTH_COLUMNS = (
    "frame",
    "world",
    "floor",
    "hallway",
    "stretch",
    "x",
    "y",
    "yaw",
    "distance",
    "turning",
    "day",
    "objects",
    "reflection_cells",
    "place",
)

#: columns a tour written before them may lack, and the value they then read as
TRUTH_DEFAULTS = {"place": "hallway"}

#: what ``place`` says of a frame: in a hallway, a room, a lift's car, a stairwell, or in no free space
PLACE_KINDS = ("hallway", "room", "elevator", "stairs", "")


def truth_row(
    *,
    world: str,
    floor: int,
    hallway: str,
    stretch: str,
    x: float,
    y: float,
    yaw: float,
    day: str,
    frame: int | None = None,
    distance: float | None = None,
    turning: int | None = None,
    objects=(),
    masks: dict | None = None,
    place: str = "hallway",
) -> dict:
    """The ground truth of one frame, as every producer writes it (the tour generator, the
    environments' ``info``, ``RecordTour``): the :data:`TRUTH_COLUMNS` with their types, where
    ``frame``, ``distance`` (metres driven) and ``turning`` are left out when None (an agent's
    step has no frame number nor a scripted drive), and, from ``masks`` (:func:`frame_masks`), how
    many patch cells show a mirrored distant light; ``place`` is a :data:`PLACE_KINDS`."""
    row = {
        "frame": None if frame is None else int(frame),
        "world": str(world),
        "floor": int(floor),
        "hallway": str(hallway),
        "stretch": str(stretch),
        "x": float(x),
        "y": float(y),
        "yaw": float(yaw),
        "distance": None if distance is None else float(distance),
        "turning": None if turning is None else int(turning),
        "day": str(day),
        "objects": [int(o) for o in objects],
        "reflection_cells": int(masks["reflection_grid"].sum()) if masks else 0,
        "place": str(place),
    }
    return {k: v for k, v in row.items() if v is not None}


def camera_intrinsics(world: World, width: int, height: int) -> dict:
    fy = (height / 2) / np.tan(np.deg2rad(world.camera.fovy) / 2)
    return {
        "fx": float(fy),
        "fy": float(fy),
        "cx": width / 2,
        "cy": height / 2,
        "fovy": world.camera.fovy,
        "height_m": world.camera.height,
        "pitch_deg": world.camera.pitch,
    }
