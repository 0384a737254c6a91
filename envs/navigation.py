"""What a navigation task needs of a floor's occupancy grid: the distance to a goal through free space
(a shaped reward, goals within reach) and the free distance ahead (a wall-ahead cue)."""

from __future__ import annotations

import heapq

import numpy as np

from sim_worlds.drive.route import route_points
from sim_worlds.errors import SpecError
from sim_worlds.plan.layout import CELL, Layout

__all__ = [
    "distance_field",
    "distance_at",
    "target_cells",
    "free_ahead",
    "check_task",
    "start_pose",
    "floor_bounds",
    "route_hallways",
    "AHEAD_M",
    "PROGRESS_PER_M",
    "NAV_REWARDS",
]

#: CorridorNavEnv's rewards: +1 at the goal and -0.01 a step; "progress" adds the metres gained towards it
NAV_REWARDS = ("sparse", "progress")

#: the wall-ahead cue sees this far (metres)
AHEAD_M = 5.0
#: ``reward="progress"``: reward per metre gained towards the goal through free space (lost: the same, negative)
PROGRESS_PER_M = 0.1

_STEPS = [(di, dj, CELL * float(np.hypot(di, dj))) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]


def target_cells(layout: Layout, goal: str) -> np.ndarray:
    """The cells a robot on this floor heads for: the goal hallway's, or — when it is on another floor —
    the cars of this floor's lifts (empty when there is neither)."""
    if goal in layout.names[: len(layout.plan.hallways)]:
        return layout.owner == layout.names.index(goal)
    n = len(layout.plan.hallways)
    cars = [n + k for k, r in enumerate(layout.plan.rooms) if r.kind == "elevator"]
    return np.isin(layout.owner, cars)


def distance_field(layout: Layout, targets: np.ndarray) -> np.ndarray:
    """Metres from every cell to the nearest target cell through free cells (8-connected moves,
    diagonals √2 cells long; stairwells are not entered); ``inf`` where no target is reachable."""
    n = len(layout.plan.hallways)
    stairs = [n + k for k, r in enumerate(layout.plan.rooms) if r.kind == "stairs"]
    passable = layout.free & ~np.isin(layout.owner, stairs)
    dist = np.full(layout.owner.shape, np.inf)
    heap = [(0.0, int(i), int(j)) for i, j in zip(*np.nonzero(targets & passable))]
    for _, i, j in heap:
        dist[i, j] = 0.0
    heapq.heapify(heap)
    h, w = dist.shape
    while heap:
        d, i, j = heapq.heappop(heap)
        if d > dist[i, j]:
            continue
        for di, dj, c in _STEPS:
            a, b = i + di, j + dj
            if 0 <= a < h and 0 <= b < w and passable[a, b] and d + c < dist[a, b]:
                dist[a, b] = d + c
                heapq.heappush(heap, (d + c, a, b))
    return dist


def distance_at(layout: Layout, field: np.ndarray, x: float, y: float) -> float:
    """The field at the point's cell (``inf`` outside the grid)."""
    i, j = layout.cell_of(x, y)
    if 0 <= i < field.shape[0] and 0 <= j < field.shape[1]:
        return float(field[i, j])
    return float("inf")


def free_ahead(layout: Layout, x: float, y: float, yaw: float, max_m: float) -> float:
    """How far the robot could drive straight ahead before a wall, in metres (at most ``max_m``;
    marched in quarter cells)."""
    step = CELL / 4
    for k in range(1, int(max_m / step) + 1):
        d = k * step
        if not layout.is_free(x + np.cos(yaw) * d, y + np.sin(yaw) * d):
            return d - step
    return float(max_m)


def check_task(reward: str, goal_within: float | None, ahead: bool) -> tuple[str, float | None, bool]:
    """CorridorNavEnv's task settings, checked: the reward, the reach of the goals, the wall-ahead cue."""
    if reward not in NAV_REWARDS:
        raise SpecError(f"CorridorNavEnv: reward must be one of {NAV_REWARDS}; got {reward!r}")
    if goal_within is not None and (
        isinstance(goal_within, bool)
        or not isinstance(goal_within, (int, float))
        or not np.isfinite(goal_within)
        or goal_within <= 0
    ):
        raise SpecError(f"CorridorNavEnv: goal_within must be None or a finite number > 0; got {goal_within!r}")
    if not isinstance(ahead, bool):
        raise SpecError(f"CorridorNavEnv: ahead must be True or False; got {ahead!r}")
    return reward, goal_within, ahead


def start_pose(plan, layout: Layout, rng, pick_goal, distance, goal_within: float | None):
    """``(x, y, yaw, goal)``: a start on the loop's centre line, facing along it, outside the goal hallway
    (``pick_goal()`` draws it); with ``goal_within``, at most that far from it (``distance(x, y, goal)``),
    else the nearest of 200 tried. Without it, the draws are those CorridorNavEnv always made."""
    pts = route_points(plan, "loop")
    best = None
    for k in range(100 if goal_within is None else 200):
        seg = int(rng.integers(0, len(pts) - 1))
        a, b = pts[seg], pts[seg + 1]
        t = float(rng.uniform(0.1, 0.9))
        x, y = a + (b - a) * t
        yaw = float(np.arctan2(*(b - a)[::-1]) + (np.pi if rng.random() < 0.5 else 0.0))
        here = layout.place_at(float(x), float(y))[0]
        if goal_within is None or k == 0:
            g = pick_goal()
        if goal_within is None:
            if here != g:
                break
            continue
        d = distance(float(x), float(y), g) if here != g else np.inf
        if best is None or d < best[0]:
            best = (d, float(x), float(y), yaw)
        if d <= goal_within:
            break
    if best is not None:
        _, x, y, yaw = best
    return float(x), float(y), yaw, g


def floor_bounds(plans) -> tuple[tuple[float, float], tuple[float, float]]:
    """The lowest and highest (x, y) over the layouts of ``plans`` (every floor of a building)."""
    lays = [Layout(p) for p in plans]
    lo = (min(la.origin[0] for la in lays), min(la.origin[1] for la in lays))
    hi = (
        max(la.origin[0] + la.owner.shape[1] * CELL for la in lays),
        max(la.origin[1] + la.owner.shape[0] * CELL for la in lays),
    )
    return lo, hi


def route_hallways(plan) -> set[str]:
    """The hallways the loop route of ``plan`` crosses."""
    lay = Layout(plan)
    pts = route_points(plan, "loop") if "loop" in plan.routes else np.zeros((0, 2))
    names = set()
    for a, b in zip(pts[:-1], pts[1:]):
        for t in np.linspace(0, 1, 20):
            p = a + (b - a) * t
            names.add(lay.place_at(float(p[0]), float(p[1]))[0])
    names.discard("")
    return names
