"""A lift in a storey's model (:class:`sim_worlds.plan.Lift`, a room of kind ``elevator``): the car's floor,
ceiling, lamp, handrail and panel; two sliding door leaves in the wall's gap with their lintel and
jambs; the call button and the floor number beside and over the doors on the hallway side.
:meth:`sim_worlds.build.world.World.set_lift` slides the leaves per frame."""

from __future__ import annotations

import numpy as np

from ..plan.floorplan import Room, door_side
from ..plan.layout import CELL, Layout
from .geometry import wall_quat
from .textures import plate_texture

LEAF_HEIGHT = 2.1  # m
CAR_CEILING = 2.4  # m, the car's own ceiling under the storey's


def door_gap(layout: Layout, room: Room, out: np.ndarray, t: np.ndarray) -> tuple[float, float, float]:
    """The wall's thickness at the door, and the gap's extent along the wall (from, to, metres
    from the door along ``t``), read from the layout's cells (they decide where the opening is)."""
    door = np.array(room.door, float)
    n_halls = len(layout.plan.hallways)
    thick = 0.0
    while thick < 2.0 and not 0 <= layout.owner_at(*(door + out * (thick + CELL / 2))) < n_halls:
        thick += CELL
    mid = door + out * (thick / 2)
    ends = []
    for sgn in (-1, 1):
        s = 0.0
        while s < 3.0 and layout.is_free(*(mid + t * sgn * (s + CELL / 2))):
            s += CELL
        ends.append(sgn * s)
    # the true end lies within half a cell of each estimate, and cells end on a grid: snap to it
    axis = 0 if abs(t[0]) > 0.5 else 1
    o = layout.origin[axis]
    lo, hi = ((o + round((mid[axis] + t[axis] * e - o) / CELL) * CELL - mid[axis]) * t[axis] for e in ends)
    return thick, lo, hi


def build_lift(b, layout: Layout, room: Room, lamp_mat: str, level: int) -> None:
    """Add the lift whose car is ``room`` to the builder ``b`` (a :class:`.builder.Builder`)."""
    import mujoco

    box = mujoco.mjtGeom.mjGEOM_BOX
    out = np.array(door_side(room.rect, room.door), float)
    t = np.array([-out[1], out[0]])
    x0, y0, x1, y1 = room.rect
    c = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    half = np.array([(x1 - x0) / 2, (y1 - y0) / 2])
    depth = float(abs(half @ out))  # half the car's depth, door to back wall
    width = float(abs(half @ t))
    H = b.plan.ceiling_height
    steel = b.flat_material("lift_steel", (0.70, 0.71, 0.72, 1), specular=0.5, shininess=0.6)
    dark = b.flat_material("lift_floor", (0.16, 0.16, 0.17, 1), specular=0.05)
    ceil = b.flat_material("lift_ceiling", (0.88, 0.88, 0.86, 1))
    name = room.name

    def part(size, pos, quat=None, mat=steel, kind="lift"):
        b.geom(kind, name, box, size, pos, quat, mat, fixture="lift")

    part((half[0], half[1], 0.005), (c[0], c[1], 0.005), mat=dark)
    part((half[0], half[1], 0.02), (c[0], c[1], CAR_CEILING + 0.02), mat=ceil)
    lamp = (0.5, 0.3) if abs(t[0]) > 0.5 else (0.3, 0.5)
    b.geom("lamp", name, box, (lamp[0], lamp[1], 0.01), (c[0], c[1], CAR_CEILING - 0.01), material=lamp_mat)
    b.light("lamp", (c[0], c[1], CAR_CEILING - 0.05), (0, 0, -1), (0.6, 0.6, 0.58), 85.0, 1.0, (1.0, 0.0, 0.1))
    rail = c - out * (depth - 0.05)
    q_in = wall_quat(tuple(-out))
    part((width - 0.2, 0.02, 0.025), (rail[0], rail[1], 0.92), wall_quat(tuple(out)))
    door = np.array(room.door, float)
    thick, lo, hi = door_gap(layout, room, out, t)
    gap = hi - lo
    centre = door + out * (thick / 2) + t * ((lo + hi) / 2)
    pan = door - out * 0.012 + t * (hi + 0.25)
    part((0.08, 0.2, 0.01), (pan[0], pan[1], 1.2), q_in, b.flat_material("lift_panel", (0.2, 0.2, 0.22, 1)))
    # the lintel over the gap and the jambs on the hallway side
    q_out = wall_quat(tuple(out))
    part((gap / 2, (H - LEAF_HEIGHT) / 2, thick / 2), (centre[0], centre[1], (H + LEAF_HEIGHT) / 2), q_out)
    face = door + out * (thick + 0.01)
    for side in (lo - 0.04, hi + 0.04):
        j = face + t * side
        part((0.05, LEAF_HEIGHT / 2 + 0.05, 0.012), (j[0], j[1], LEAF_HEIGHT / 2), q_out)
    btn = face + t * (hi + 0.3)
    part((0.05, 0.08, 0.012), (btn[0], btn[1], 1.1), q_out, b.flat_material("lift_button", (0.85, 0.82, 0.6, 1)))
    sign = b.fitted_material(f"lift_floor{level}", plate_texture(level), specular=0.1)
    over = face + t * ((lo + hi) / 2)
    part((0.15, 0.11, 0.012), (over[0], over[1], LEAF_HEIGHT + 0.3), q_out, sign)
    # the leaves, closed, in the middle of the wall; they slide along the wall into it
    for sgn in (-1.0, 1.0):
        p = centre + t * (sgn * gap / 4)
        b.lift_doors.append((b.n, np.array([p[0], p[1], LEAF_HEIGHT / 2]), np.array([*(t * sgn * gap / 2), 0.0])))
        part((gap / 4 + 0.01, LEAF_HEIGHT / 2, 0.02), (p[0], p[1], LEAF_HEIGHT / 2), q_out)
