"""Floor plans as data: hallways, stretches, rooms, lights, windows; floors make a building.

Coordinates are metres, x east, y north, z up; the floor of every storey is at z = 0 of its
own compiled model (one model per storey, so each has exactly one mirroring floor).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import SpecError

__all__ = [
    "WallStyle",
    "TileStyle",
    "Stretch",
    "Hallway",
    "Room",
    "Lift",
    "Stair",
    "FloorPlan",
    "Building",
    "ROOM_KINDS",
]

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class WallStyle:
    """How a wall looks: a base colour and a pattern.

    pattern : "paint" (noisy paint), "panels" (panels with seams), "stripe" (paint with a
    horizontal band of ``accent``), "brick", "glass" (bright, bluish, for outdoor-like stretches).
    """

    name: str
    base: RGB
    pattern: str = "paint"
    accent: RGB = (0.2, 0.2, 0.2)
    panel_width: float = 1.2


@dataclass(frozen=True)
class TileStyle:
    """The floor: square tiles with grout, and every ``stripe_every`` tiles a dark stripe."""

    name: str
    base: RGB = (0.86, 0.74, 0.36)
    stripe: RGB = (0.08, 0.08, 0.08)
    tile_size: float = 0.3
    stripe_every: int = 8
    reflectance: float = 0.25


@dataclass(frozen=True)
class Stretch:
    """A piece ``[start, end)`` metres along a hallway with its own look and label."""

    label: str
    start: float
    end: float
    wall: WallStyle
    skylight: bool = False
    lamps: bool = True


@dataclass(frozen=True)
class Hallway:
    """A straight corridor along the centre-line segment ``a → b`` (axis-aligned)."""

    name: str
    a: tuple[float, float]
    b: tuple[float, float]
    width: float
    stretches: tuple[Stretch, ...]
    window_at: str | None = None  # "a" or "b": a window in the end wall
    lamp_spacing: float = 5.0

    @property
    def length(self) -> float:
        return abs(self.b[0] - self.a[0]) + abs(self.b[1] - self.a[1])

    def stretch_at(self, s: float) -> Stretch:
        for st in self.stretches:
            if st.start <= s < st.end:
                return st
        return self.stretches[-1] if s >= self.stretches[-1].start else self.stretches[0]


@dataclass(frozen=True)
class Room:
    """A rectangular room ``(x0, y0, x1, y1)`` opening onto ``hallway`` through a door at ``door``."""

    name: str
    rect: tuple[float, float, float, float]
    hallway: str
    door: tuple[float, float]
    door_width: float
    wall: WallStyle
    kind: str = "room"  # one of ROOM_KINDS: a lift's car ("elevator"), a stairwell's shaft ("stairs")


#: what a room is: an ordinary room, or the car of a lift (:class:`Lift`)
ROOM_KINDS = ("room", "elevator", "stairs")

STEEL = WallStyle("lift_steel", (0.62, 0.63, 0.64), "panels", (0.45, 0.46, 0.47), 0.45)
CONCRETE = WallStyle("stair_concrete", (0.74, 0.73, 0.70), "paint")


@dataclass(frozen=True)
class Lift:
    """An elevator serving every floor of a building at the same place: a car ``rect``
    ``(x0, y0, x1, y1)`` behind sliding doors ``door_width`` wide centred at ``door`` (a point on
    a side of ``rect``), opening onto the hallway ``hallways[k]`` of the building's floor ``k``."""

    name: str
    rect: tuple[float, float, float, float]
    door: tuple[float, float]
    hallways: tuple[str, ...]
    door_width: float = 1.1

    def car(self, floor_index: int) -> Room:
        """The car as a room of floor ``floor_index`` (its kind ``elevator``)."""
        return Room(self.name, self.rect, self.hallways[floor_index], self.door, self.door_width, STEEL, "elevator")

    @property
    def centre(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.rect
        return ((x0 + x1) / 2, (y0 + y1) / 2)

    @property
    def outward(self) -> tuple[float, float]:
        """The unit vector from the car out through its doors."""
        return door_side(self.rect, self.door)


@dataclass(frozen=True)
class Stair:
    """A straight flight of stairs between the floors ``levels = (lower, upper)`` of a building,
    in a shaft ``rect`` ``(x0, y0, x1, y1)`` that runs along its longer side: a landing of
    ``landing`` metres at each end, the flight between. The lower floor's door (``doors[0]``, a
    point on a long side, ``door_width`` wide) opens onto the lower landing from ``hallways[0]``;
    the upper floor's (``doors[1]``) onto the upper landing from ``hallways[1]``."""

    name: str
    rect: tuple[float, float, float, float]
    levels: tuple[int, int]
    doors: tuple[tuple[float, float], tuple[float, float]]
    hallways: tuple[str, str]
    door_width: float = 1.0
    landing: float = 1.5

    def shaft(self, level: int) -> Room:
        """The shaft as a room of floor ``level`` (its kind ``stairs``; its door that floor's)."""
        k = self.levels.index(level)
        return Room(self.name, self.rect, self.hallways[k], self.doors[k], self.door_width, CONCRETE, "stairs")

    @property
    def axis(self) -> tuple[np.ndarray, np.ndarray, float]:
        """The flight's centre line: its lower end, the unit vector up the flight, and the shaft's length."""
        x0, y0, x1, y1 = self.rect
        along_x = (x1 - x0) >= (y1 - y0)
        lo_door = np.array(self.doors[0], float)
        if along_x:
            ends = [np.array([x0, (y0 + y1) / 2]), np.array([x1, (y0 + y1) / 2])]
        else:
            ends = [np.array([(x0 + x1) / 2, y0]), np.array([(x0 + x1) / 2, y1])]
        lo = min(ends, key=lambda e: float(np.hypot(*(e - lo_door))))
        hi = ends[1] if lo is ends[0] else ends[0]
        length = float(np.hypot(*(hi - lo)))
        return lo, (hi - lo) / length, length

    def across(self, k: int) -> np.ndarray:
        """The point on the flight's centre line level with door ``k`` (where the robot stands on a landing)."""
        lo, u, _ = self.axis
        return lo + u * float((np.array(self.doors[k], float) - lo) @ u)


def door_side(rect: tuple[float, float, float, float], door: tuple[float, float]) -> tuple[float, float]:
    """The outward unit normal of the side of ``rect`` that ``door`` lies on."""
    x0, y0, x1, y1 = rect
    dx, dy = door
    for d, n in ((abs(dy - y0), (0.0, -1.0)), (abs(dy - y1), (0.0, 1.0)), (abs(dx - x0), (-1.0, 0.0))):
        if d < 1e-6:
            return n
    if abs(dx - x1) < 1e-6:
        return (1.0, 0.0)
    raise SpecError(f"the door {door} is not on a side of {rect}")


@dataclass(frozen=True)
class FloorPlan:
    """One storey: its hallways, rooms, floor tiles, ceiling, and named routes (lists of points)."""

    name: str
    level: int
    hallways: tuple[Hallway, ...]
    tiles: TileStyle
    rooms: tuple[Room, ...] = ()
    ceiling_height: float = 3.0
    ceiling_rgb: RGB = (0.85, 0.85, 0.82)
    routes: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    outdoor: tuple[str, ...] = ()  # stretches with no ceiling (open, outdoor-like)
    fixtures: tuple[tuple[str, float, float], ...] = ()  # permanent furniture: (object kind, x, y)
    details: bool = False  # doors, signs, boards, cabinets, vents and finer textures (sim_worlds.plan.fittings)
    stairs: tuple[Stair, ...] = ()  # stairwells reaching this floor (a building's storeys: Building.storeys)
    storey_height: float = 4.0  # metres from this floor to the next (for its stairwells)

    def hallway(self, name: str) -> Hallway:
        for h in self.hallways:
            if h.name == name:
                return h
        raise KeyError(f"floor {self.name!r} has no hallway {name!r}; it has {[h.name for h in self.hallways]}")


@dataclass(frozen=True)
class Building:
    """Floors stacked ``storey_height`` metres apart (floor ``k`` at z = k × storey_height),
    joined by ``lifts`` and ``stairs``, with ``routes`` that may change floor: each a tuple of legs
    ``(level, points)``; between legs on different levels the robot rides a lift or climbs a
    stairwell, whichever's doors the leg ends in front of (the next leg begins in front of its
    doors on the new floor)."""

    name: str
    floors: tuple[FloorPlan, ...]
    storey_height: float = 4.0
    lifts: tuple[Lift, ...] = ()
    stairs: tuple[Stair, ...] = ()
    routes: dict[str, tuple[tuple[int, tuple[tuple[float, float], ...]], ...]] = field(default_factory=dict)
    floor_worlds: tuple[str, ...] = ()  # the one-floor world (sim_worlds.list_worlds) each floor is, if any

    def floor(self, level: int) -> FloorPlan:
        for fp in self.floors:
            if fp.level == level:
                return fp
        raise KeyError(f"building {self.name!r} has no floor {level}; it has {[f.level for f in self.floors]}")

    def storeys(self) -> tuple[FloorPlan, ...]:
        """The floors as one building compiles them: each with the cars of its lifts and the shafts
        of the stairwells that reach it as rooms."""
        from dataclasses import replace

        out = []
        for k, fp in enumerate(self.floors):
            stairs = tuple(s for s in self.stairs if fp.level in s.levels)
            rooms = fp.rooms + tuple(lift.car(k) for lift in self.lifts) + tuple(s.shaft(fp.level) for s in stairs)
            out.append(replace(fp, rooms=rooms, stairs=stairs, storey_height=self.storey_height))
        return tuple(out)
