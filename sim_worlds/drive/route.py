"""The scripted drive: a route (a polyline through the hallways) and a driver that turns it into
one camera pose per frame, with real turns at corners and small seeded wobble."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SpecError
from ..plan.floorplan import FloorPlan

__all__ = ["DriveConfig", "Poses", "drive", "FEET"]

FEET = 0.3048


@dataclass(frozen=True)
class DriveConfig:
    """How the robot drives.

    frames_per_metre : the thesis's tours ran at ~1 frame per foot (3.28 /m); its reflection
        videos at ~20 frames per foot (65.6 /m).
    turn_rate : degrees of in-place turn per frame at corners (scaled with frames_per_metre).
    heading_wobble, lateral_wobble, speed_jitter : standard deviations (degrees, metres, fraction).
    """

    frames_per_metre: float = 1.0 / FEET
    turn_rate: float = 12.0
    heading_wobble: float = 1.5
    lateral_wobble: float = 0.08
    speed_jitter: float = 0.05

    def __post_init__(self) -> None:
        if not self.frames_per_metre > 0:
            raise SpecError(f"DriveConfig.frames_per_metre must be > 0; got {self.frames_per_metre}")
        if not self.turn_rate > 0:
            raise SpecError(f"DriveConfig.turn_rate must be > 0; got {self.turn_rate}")


@dataclass(frozen=True)
class Poses:
    """Per-frame poses: ``x, y, yaw`` (rad), ``distance`` travelled (m), ``turning`` flag, and
    the nominal position on the route's centre line (``route_x, route_y``: no wobble), which
    decides the ground-truth hallway so labels change exactly where the route crosses."""

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    distance: np.ndarray
    turning: np.ndarray
    route_x: np.ndarray
    route_y: np.ndarray
    level: np.ndarray | None = None  # the floor of each frame, on a building's route (sim_worlds.drive.building)
    lift: np.ndarray | None = None  # how far the lift doors are open (0 shut, 1 open), on a building's route
    stairs: np.ndarray | None = None  # how far this floor's stairwell doors are open, on a building's route
    z: np.ndarray | None = None  # metres the camera is above its storey's floor (on a stairwell's flight)

    def __len__(self) -> int:
        return int(self.x.shape[0])

    def take(self, n: int) -> Poses:
        def cut(k):
            v = getattr(self, k)
            return None if v is None else v[:n]

        return Poses(*(cut(k) for k in POSE_FIELDS))


POSE_FIELDS = ("x", "y", "yaw", "distance", "turning", "route_x", "route_y", "level", "lift", "stairs", "z")


def _ar1(rng: np.random.Generator, n: int, std: float, rho: float) -> np.ndarray:
    out = np.zeros(n)
    if std <= 0 or n == 0:
        return out
    e = rng.normal(0, std * np.sqrt(1 - rho * rho), n)
    v = rng.normal(0, std)
    for i in range(n):
        v = rho * v + e[i]
        out[i] = v
    return out


def route_points(plan: FloorPlan, route: str | tuple) -> np.ndarray:
    if isinstance(route, str):
        if route not in plan.routes:
            raise SpecError(f"unknown route {route!r} on {plan.name!r}; choose one of {sorted(plan.routes)}")
        pts = plan.routes[route]
    else:
        pts = route
    arr = np.asarray(pts, float)
    if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 2:
        raise SpecError(f"a route needs at least two (x, y) points; got shape {arr.shape}")
    return arr


#: the robot keeps at least this far from a hallway's walls (metres): a lane and the wobble end there
WALL_CLEARANCE = 0.6


def drive(
    plan: FloorPlan,
    route: str | tuple,
    rng: np.random.Generator,
    config: DriveConfig | None = None,
    half_width: float = 1.25,
    lane: float = 0.0,
    reverse: bool = False,
) -> Poses:
    """Poses along ``route`` at a steady speed, turning in place at each corner; ``reverse``: the
    route the other way round; ``lane``: metres left of its centre line (negative: right), as a
    robot keeping to one side — at a corner it swings round the centre line's corner at that
    distance. The truth's nominal position (``route_x, route_y``) stays on the centre line, so a
    tour in a lane has the centre line's frames, hallways and stretches, frame for frame."""
    cfg = config or DriveConfig()
    pts = route_points(plan, route)
    if reverse:
        pts = pts[::-1]
    step = 1.0 / cfg.frames_per_metre
    rate = np.deg2rad(cfg.turn_rate) * min(1.0, 3.28 / cfg.frames_per_metre)
    xs, ys, yaws, dists, turns = [], [], [], [], []
    dist = 0.0
    heading = None
    for i in range(len(pts) - 1):
        a, b = pts[i], pts[i + 1]
        seg = b - a
        length = float(np.hypot(*seg))
        if length < 1e-9:
            continue
        new = float(np.arctan2(seg[1], seg[0]))
        if heading is not None:
            delta = (new - heading + np.pi) % (2 * np.pi) - np.pi
            n_turn = int(np.ceil(abs(delta) / rate))
            for k in range(1, n_turn + 1):
                xs.append(a[0])
                ys.append(a[1])
                yaws.append(heading + delta * k / n_turn)
                dists.append(dist)
                turns.append(True)
        heading = new
        s = 0.0 if i == 0 else step
        while s <= length + 1e-9:
            xs.append(a[0] + seg[0] / length * s)
            ys.append(a[1] + seg[1] / length * s)
            yaws.append(new)
            dists.append(dist + s)
            turns.append(False)
            s += step * (1.0 + rng.uniform(-cfg.speed_jitter, cfg.speed_jitter))
        dist += length
    return _wobbled(np.array(xs), np.array(ys), np.array(yaws), np.array(dists), np.array(turns, bool),
                    rng, cfg, half_width - WALL_CLEARANCE, lane)  # fmt: skip


def _wobbled(x, y, yaw, dists, turning, rng, cfg: DriveConfig, room: float, lane: float) -> Poses:
    """The centre line's poses with the drive's wobble — a sideways offset kept ``room`` from the walls
    and heading noise, none while turning in place — in ``lane`` (the truth stays on the centre line)."""
    n = len(x)
    lat = np.clip(_ar1(rng, n, cfg.lateral_wobble, 0.97), -room - lane, room - lane)
    lat[turning] = 0.0
    lat += lane
    rx, ry = x.copy(), y.copy()
    x = x - np.sin(yaw) * lat
    y = y + np.cos(yaw) * lat
    yaw = yaw + np.deg2rad(_ar1(rng, n, cfg.heading_wobble, 0.9)) * ~turning
    return Poses(x, y, (yaw + np.pi) % (2 * np.pi) - np.pi, dists, turning, rx, ry)
