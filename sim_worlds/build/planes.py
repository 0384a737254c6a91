"""The floor and the ceiling of a storey, and their smaller copies: :meth:`World.cull` draws the
copy that covers what the camera can see instead of the whole plane. MuJoCo draws a plane's every
1 m cell, lit per vertex, four times a frame with the floor mirror, so a building's whole floor
was most of a frame's cost.

A copy is the whole plane shrunk by whole metres ``e`` on each side, so its 1 m cells lie where the
whole plane's do as long as it moves by whole metres. MuJoCo anchors a plane's texture at its corner
(``-x``, ``+y`` in the plane's frame), so the copy's texture lines up when its move ``d`` along an
axis satisfies ``d = -e`` (``x``) or ``d = ±e`` (``y``, by the plane's orientation) modulo the
texture's repeat; with whole metres that is every :func:`plane_step` metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: half sizes (metres) of the floor's and the ceiling's copies, each way
VIEW_HALF_SIZES = (6, 9, 15, 24, 36)
PLANE_CELL = 1.0  # metres: MuJoCo draws a plane of size[2] = 0.5 in 1 m cells


@dataclass(frozen=True)
class PlaneView:
    """A smaller copy of a :class:`WholePlane`: its geom, half sizes, and the offsets from the
    whole plane's centre at which its cells and texture line up (then every ``plane_step``)."""

    geom: int
    hx: float
    hy: float
    dx: float
    dy: float


@dataclass
class WholePlane:
    """The floor or the ceiling of a storey: one plane over the whole floor plan, drawn in 1 m
    cells (its size's third number is half a cell), and its smaller copies, smallest first."""

    geom: int
    rect: tuple[float, float, float, float]  # centre x, y and half sizes
    z: float
    quat: tuple | None
    material: str
    metres: float  # the texture repeats every so many metres
    views: list[PlaneView] = field(default_factory=list)


def plane_step(metres: float, cell: float = PLANE_CELL, longest: float = 24.0) -> float | None:
    """The shortest move of a plane that keeps its texture (repeating every ``metres``) and its
    cells where they were: the least common multiple of the two, or None if over ``longest``."""
    for k in range(1, int(longest / metres) + 1):
        d = k * metres / cell
        if abs(d - round(d)) < 1e-6:
            return k * metres
    return None


def add_copies(builder, kind: str, p: WholePlane) -> None:
    """Add ``p``'s copies to ``builder``: shrunk each way by whole metres to about each of
    :data:`VIEW_HALF_SIZES`, or not at all (but not both ways)."""
    import mujoco

    cx, cy, sx, sy = p.rect
    if plane_step(p.metres) is None:
        return
    flip = -1.0 if p.quat is not None else 1.0  # the ceiling faces down: its +y is world -y
    shrink_x = sorted({0} | {round(sx - t) for t in VIEW_HALF_SIZES if sx - t >= 1})
    shrink_y = sorted({0} | {round(sy - t) for t in VIEW_HALF_SIZES if sy - t >= 1})
    for ex in shrink_x:
        for ey in shrink_y:
            if ex == ey == 0:
                continue  # the whole plane itself
            p.views.append(PlaneView(builder.n, sx - ex, sy - ey, -float(ex), flip * ey))
            size = (sx - ex, sy - ey, 0.5)
            builder.geom(
                kind, "building", mujoco.mjtGeom.mjGEOM_PLANE, size, (cx, cy, p.z), p.quat, p.material, tag="_view"
            )
    p.views.sort(key=lambda v: v.hx * v.hy)


def cover(p: WholePlane, box: np.ndarray, shafts: list, geom_pos: np.ndarray) -> int:
    """The smallest copy of ``p`` that covers ``box`` (x0, y0, x1, y1) clear of the ``shafts``
    rectangles, moved there in ``geom_pos``; else the whole plane. Returns its geom."""
    cx, cy, _, _ = p.rect
    step = plane_step(p.metres)
    for v in p.views:
        # the centre nearest -x (-y) whose far edge still reaches box's
        ox, oy = cx + v.dx, cy + v.dy
        px = ox + step * np.ceil((box[2] - v.hx - ox) / step - 1e-9)
        py = oy + step * np.ceil((box[3] - v.hy - oy) / step - 1e-9)
        if px - v.hx > box[0] or py - v.hy > box[1]:
            continue
        rect = (px - v.hx, py - v.hy, px + v.hx, py + v.hy)
        if any(_overlap(rect, s) for s in shafts):
            continue
        geom_pos[v.geom, :2] = (px, py)
        return v.geom
    return p.geom


def _overlap(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]
