"""sim_worlds: a MuJoCo-rendered multi-floor corridor world with exact ground truth.

Knows nothing of recognition. Build a storey with :func:`build_world`, drive it with
:class:`TourGenerator`, write tours with :func:`write_tour` and read them (or your own
image folders and videos) with :func:`read_tour`.
"""

from __future__ import annotations

import importlib.abc
import sys

from .drive.route import FEET, DriveConfig, Poses, drive
from .errors import SimWorldsError, SpecError, TourFormatError
from .plan.days import DAYS, Day, get_day, list_days
from .plan.floorplan import Building, FloorPlan, Hallway, Lift, Room, Stretch, TileStyle, WallStyle
from .plan.objects import OBJECT_KINDS, ObjectPlacement
from .plan.presets import list_worlds, other_building, procedural_building, thesis_building, world_building, world_floor
from .render import FrameRenderer, RenderBackendError, ensure_backend
from .tours.generator import (
    FORMAT_VERSION,
    TRUTH_COLUMNS,
    Tour,
    TourGenerator,
    TourSpec,
    TourWriter,
    TruncatedVideoWarning,
    read_tour,
    write_tour,
)
from .tours.worlds import clear_world_cache, get_world

#: the flat modules of earlier releases and where their contents live now; importing an old name
#: fails with a message naming the new one (for one release)
MOVED = {
    "presets": "plan.presets",
    "days": "plan.days",
    "objects": "plan.objects",
    "layout": "plan.layout",
    "details": "plan.fittings",
    "world": "build.world",
    "textures": "build.textures",
    "camera": "render.camera",
    "route": "drive.route",
    "building": "drive.building",
    "mapview": "drive.mapview",
    "tour": "tours.generator",
    "tourfiles": "tours.files",
    "truth": "tours.truth (rows), sim_worlds.tours.masks (masks and grids), sim_worlds.plan.lookalikes",
}


class _MovedModules(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        head, _, tail = fullname.partition(".")
        if head == __name__ and tail in MOVED:
            raise ModuleNotFoundError(f"{fullname} moved to sim_worlds.{MOVED[tail]}", name=fullname)
        return None


if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
    sys.meta_path.insert(0, _MovedModules())

_LAZY = {"CameraSpec", "World", "build_world"}  # sim_worlds.build.world imports mujoco: only when a world is built


def __getattr__(name: str):
    if name in _LAZY:
        from .build import world

        return getattr(world, name)
    raise AttributeError(f"module 'sim_worlds' has no attribute {name!r}")


__all__ = [
    "SimWorldsError",
    "SpecError",
    "Building",
    "FloorPlan",
    "Hallway",
    "Room",
    "Lift",
    "Stretch",
    "TileStyle",
    "WallStyle",
    "Day",
    "DAYS",
    "get_day",
    "list_days",
    "list_worlds",
    "world_floor",
    "world_building",
    "thesis_building",
    "other_building",
    "procedural_building",
    "ObjectPlacement",
    "OBJECT_KINDS",
    "World",
    "build_world",
    "CameraSpec",
    "clear_world_cache",
    "get_world",
    "DriveConfig",
    "Poses",
    "drive",
    "FEET",
    "FrameRenderer",
    "RenderBackendError",
    "ensure_backend",
    "TourSpec",
    "TourGenerator",
    "TourWriter",
    "TourFormatError",
    "TruncatedVideoWarning",
    "Tour",
    "write_tour",
    "read_tour",
    "FORMAT_VERSION",
    "TRUTH_COLUMNS",
]
