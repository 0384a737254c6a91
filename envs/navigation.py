"""What a navigation task needs of a floor's occupancy grid: the distance to a goal through free space
(a shaped reward, goals within reach) and the free distance ahead (a wall-ahead cue)."""

from __future__ import annotations

import heapq

import numpy as np

from sim_worlds.plan.layout import CELL, Layout

__all__ = ["distance_field", "distance_at", "target_cells", "free_ahead", "AHEAD_M", "PROGRESS_PER_M"]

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
