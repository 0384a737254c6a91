"""Buildings of several floors as one world: a route that changes floor rides a lift or climbs a
stairwell.

A building's storeys are compiled one model each (:meth:`sim_worlds.plan.Building.storeys`: MuJoCo draws
only the first reflective geom of a model as a mirror, so each storey keeps its own mirroring
floor), stacked :attr:`.plan.Building.storey_height` apart. A frame is rendered in the model of
the floor the camera is on, so nothing of another floor is ever drawn; inside a lift's car with
its doors shut only the car is (:meth:`sim_worlds.build.world.World.set_lift`). A stairwell is in both its floors'
models (at their heights), so the camera climbing it changes model half way up without a seam.

:func:`drive_building` turns a route of legs ``(level, points)`` into per-frame poses with the
floor, the camera's height on a flight and the doors' opening. Between legs, in front of a lift:
the robot turns to it, waits while its doors open, drives in, turns round, the doors shut, the car
rides (the floor changes half way), the doors open on the new floor and it drives out. In front of
a stairwell: the door opens, the robot drives onto the landing, turns up (or down) the flight, the
door shuts behind it, it climbs (the floor changes half way up), turns to the other floor's door,
which opens, and drives out.
"""

from __future__ import annotations

import numpy as np

from ..errors import SpecError
from ..plan.floorplan import Building, Lift, Stair, door_side
from .route import POSE_FIELDS, DriveConfig, Poses, drive

__all__ = ["drive_building", "DOOR_FRAMES", "DWELL_FRAMES", "RIDE_FRAMES"]

DOOR_FRAMES = 8  # frames for a lift's or stairwell's doors to open or to shut
DWELL_FRAMES = 3  # frames standing still with the doors open, before driving in
RIDE_FRAMES = 12  # frames inside the shut car per floor travelled (a lift rides about 1 m/s)


def _portal(building: Building, p: np.ndarray, level: int, nxt: int, k: int) -> Lift | Stair:
    """The lift or the stairwell (joining ``level`` and ``nxt``) whose doors on ``level`` are nearest ``p``."""
    doors = [(lf, np.array(lf.door, float)) for lf in building.lifts]
    doors += [
        (s, np.array(s.doors[s.levels.index(level)], float)) for s in building.stairs if {level, nxt} == set(s.levels)
    ]
    best = min(doors, key=lambda d: float(np.hypot(*(d[1] - p))), default=None)
    if best is None or np.hypot(*(best[1] - p)) > 3.0:
        raise SpecError(
            f"leg {k} of the route ends at ({p[0]:.2f}, {p[1]:.2f}), not in front of a lift or of a stairwell to floor "
            f"{nxt} of {building.name!r} (within 3 m of its doors); a leg on another floor follows only a lift ride "
            "or a flight of stairs"
        )
    return best[0]


class _Track:
    """Per-frame poses as they are appended."""

    def __init__(self) -> None:
        self.cols: dict[str, list] = {k: [] for k in POSE_FIELDS}
        self.dist = 0.0

    def add(self, x, y, yaw, turning, level, lift=0.0, stairs=0.0, z=0.0, rx=None, ry=None, distance=None) -> None:
        c = self.cols
        row = dict(x=x, y=y, yaw=yaw, turning=turning, level=level, lift=lift, stairs=stairs, z=z)
        for k, v in row.items():
            c[k].append(v)
        c["route_x"].append(x if rx is None else rx)
        c["route_y"].append(y if ry is None else ry)
        c["distance"].append(self.dist if distance is None else distance)

    def turn(self, x, y, h0, h1, rate, level, **doors) -> float:
        delta = (h1 - h0 + np.pi) % (2 * np.pi) - np.pi
        n = int(np.ceil(abs(delta) / rate))
        for k in range(1, n + 1):
            self.add(x, y, h0 + delta * k / n, True, level, **doors)
        return h1

    def line(self, a, b, step, heading, level, z=None, **doors) -> None:
        """Frames every ``step`` metres from ``a`` to ``b``; ``z(p, s)``: the camera's height there."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        length = float(np.hypot(*(b - a)))
        for s in np.arange(step, length + 1e-9, step):
            self.dist += step
            p = a + (b - a) * (s / length)
            lv, zz = (level, 0.0) if z is None else z(p)
            self.add(p[0], p[1], heading, False, lv, z=zz, **doors)

    def doors(self, x, y, yaw, level, key, opening: bool, n=DOOR_FRAMES) -> None:
        for f in range(1, n + 1):
            v = f / n if opening else 1.0 - f / n
            self.add(x, y, yaw, False, level, **{key: v})

    def poses(self) -> Poses:
        c = self.cols
        arr = {k: np.array(v, float) for k, v in c.items()}
        arr["yaw"] = (arr["yaw"] + np.pi) % (2 * np.pi) - np.pi
        arr["turning"] = np.array(c["turning"], bool)
        arr["level"] = np.array(c["level"], np.int16)
        return Poses(**arr)


def _ride(tr: _Track, lift: Lift, lobby, nxt_lobby, heading, level, nxt, levels, step, rate) -> float:
    out, car = np.array(lift.outward), np.array(lift.centre)
    into = float(np.arctan2(-out[1], -out[0]))
    heading = tr.turn(lobby[0], lobby[1], heading, into, rate, level)
    tr.doors(lobby[0], lobby[1], into, level, "lift", True)
    for _ in range(DWELL_FRAMES):
        tr.add(lobby[0], lobby[1], into, False, level, lift=1.0)
    tr.line(lobby, car, step, into, level, lift=1.0)
    heading = tr.turn(car[0], car[1], into, float(np.arctan2(out[1], out[0])), rate, level, lift=1.0)
    tr.doors(car[0], car[1], heading, level, "lift", False)
    n_ride = RIDE_FRAMES * max(1, abs(levels.index(nxt) - levels.index(level)))
    for f in range(n_ride):
        tr.add(car[0], car[1], heading, False, level if f < n_ride // 2 else nxt)
    tr.doors(car[0], car[1], heading, nxt, "lift", True)
    tr.line(car, nxt_lobby, step, heading, nxt, lift=1.0)
    return heading


def _climb(tr: _Track, stair: Stair, lobby, nxt_lobby, heading, level, nxt, S, step, rate) -> float:
    a, b = stair.levels.index(level), stair.levels.index(nxt)
    out_a = np.array(door_side(stair.rect, stair.doors[a]))
    out_b = np.array(door_side(stair.rect, stair.doors[b]))
    land_a, land_b = stair.across(a), stair.across(b)
    lo, u, length = stair.axis
    run = length - 2 * stair.landing
    lower, upper = stair.levels

    def rise(p):  # (model, camera height in it) at p on the flight: the lower floor's up to half way
        h = float(np.clip(((p - lo) @ u - stair.landing) / run, 0.0, 1.0)) * S
        return (lower, h) if h < S / 2 else (upper, h - S)

    into = float(np.arctan2(-out_a[1], -out_a[0]))
    heading = tr.turn(lobby[0], lobby[1], heading, into, rate, level)
    tr.doors(lobby[0], lobby[1], into, level, "stairs", True)
    tr.line(lobby, land_a, step, into, level, stairs=1.0)
    d = land_b - land_a
    up = float(np.arctan2(d[1], d[0]))
    heading = tr.turn(land_a[0], land_a[1], into, up, rate, level, stairs=1.0)
    tr.doors(land_a[0], land_a[1], up, level, "stairs", False)
    tr.line(land_a, land_b, step, up, level, z=rise)
    face = float(np.arctan2(out_b[1], out_b[0]))
    heading = tr.turn(land_b[0], land_b[1], up, face, rate, nxt)
    tr.doors(land_b[0], land_b[1], face, nxt, "stairs", True)
    tr.line(land_b, nxt_lobby, step, face, nxt, stairs=1.0)
    return heading


def drive_building(
    building: Building, route: str, rng: np.random.Generator, config: DriveConfig | None = None, lane: float = 0.0
) -> Poses:
    """Poses along the building route ``route`` (legs on floors joined by lift rides and flights of
    stairs), with the floor, the camera's height over it and the doors' opening of every frame."""
    if route not in building.routes:
        raise SpecError(f"unknown route {route!r} on {building.name!r}; choose one of {sorted(building.routes)}")
    legs = building.routes[route]
    cfg = config or DriveConfig()
    step = 1.0 / cfg.frames_per_metre
    rate = np.deg2rad(cfg.turn_rate) * min(1.0, 3.28 / cfg.frames_per_metre)
    levels = [fp.level for fp in building.floors]
    tr = _Track()
    heading, came_by = 0.0, None
    for k, (level, pts) in enumerate(legs):
        if level not in levels:
            raise SpecError(f"leg {k} of {route!r} is on floor {level}; {building.name!r} has floors {levels}")
        pts = np.asarray(pts, float)
        if k > 0:  # out of the car or the stairwell, onto this floor: turn to the leg's heading
            first = pts[min(1, len(pts) - 1)] - pts[0]
            if np.hypot(*first) > 1e-9:
                tr.turn(pts[0][0], pts[0][1], heading, float(np.arctan2(first[1], first[0])), rate, level,
                        **{came_by: 1.0})  # fmt: skip
        p = drive(building.floor(level), tuple(map(tuple, pts)), rng, cfg, lane=lane)
        shutting = np.clip(1.0 - np.arange(len(p)) / DOOR_FRAMES, 0.0, 1.0)  # the doors behind the robot
        for i in range(len(p)):
            doors = {came_by: float(shutting[i])} if came_by else {}
            at = dict(rx=p.route_x[i], ry=p.route_y[i], distance=tr.dist + float(p.distance[i]))
            tr.add(p.x[i], p.y[i], p.yaw[i], bool(p.turning[i]), level, **at, **doors)
        tr.dist += float(p.distance[-1]) if len(p) else 0.0
        heading = float(p.yaw[-1]) if len(p) else heading
        if k == len(legs) - 1:
            break
        nxt, lobby, nxt_lobby = legs[k + 1][0], pts[-1], np.asarray(legs[k + 1][1][0], float)
        portal = _portal(building, lobby, level, nxt, k)
        if isinstance(portal, Lift):
            heading, came_by = _ride(tr, portal, lobby, nxt_lobby, heading, level, nxt, levels, step, rate), "lift"
        else:
            if abs(levels.index(nxt) - levels.index(level)) != 1:
                raise SpecError(f"leg {k + 1} of {route!r}: a flight of stairs joins two floors next to each other")
            S = building.storey_height
            heading = _climb(tr, portal, lobby, nxt_lobby, heading, level, nxt, S, step, rate)
            came_by = "stairs"
    return tr.poses()
