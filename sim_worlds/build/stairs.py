"""A stairwell in a storey's model (:class:`sim_worlds.plan.Stair`, a room of kind ``stairs``): the shaft's
walls from the lower floor up to the upper floor's ceiling, the landings and the steps between,
a handrail, a lamp over each landing, and two doors — this floor's, a leaf that slides open
(:meth:`.world.World.set_stairs`), and the other floor's, shut (the robot passes it in the other
floor's model). The shaft lies outside this storey's floor and ceiling planes, so its own slabs are
its floor and ceiling. Heights are this storey's: the lower floor's model has the shaft from 0 up,
the upper floor's from ``-storey_height``."""

from __future__ import annotations

import numpy as np

from ..plan.floorplan import Room, Stair, door_side
from ..plan.layout import Layout
from .geometry import quat_from_axes, wall_quat
from .lift import LEAF_HEIGHT, door_gap

RISER = 0.18  # m, a step's rise (the flight's step count is the storey height over it)


def shaft_base(plan, stair: Stair) -> float:
    """The height of the lower landing in this storey's model: 0 on the lower floor, minus a storey on the upper."""
    return 0.0 if plan.level == stair.levels[0] else -plan.storey_height


def build_stairs(b, layout: Layout, room: Room, lamp_mat: str) -> None:
    """Add the stairwell whose shaft is ``room`` to the builder ``b`` (a :class:`.builder.Builder`)."""
    import mujoco

    plan = b.plan
    stair = next(s for s in plan.stairs if s.name == room.name)
    z0 = shaft_base(plan, stair)
    box = mujoco.mjtGeom.mjGEOM_BOX
    slab = b.flat_material("stair_slab", (0.55, 0.55, 0.56, 1))

    def part(size, pos, quat=None, mat=slab):
        b.geom("stairs", room.name, box, size, pos, quat, mat, fixture="stairs")

    _flight(b, part, stair, z0)
    for k, zl in ((0, z0), (1, z0 + plan.storey_height)):  # a lamp over each landing
        p = stair.across(k)
        H = plan.ceiling_height
        b.geom("lamp", room.name, box, (0.3, 0.3, 0.02), (p[0], p[1], zl + H - 0.02), material=lamp_mat)
        b.light("lamp", (p[0], p[1], zl + H - 0.1), (0, 0, -1), (0.55, 0.55, 0.53), 80.0, 1.5, (1.0, 0.0, 0.06))
    _doors(b, part, layout, room, stair, z0)


def _flight(b, part, stair: Stair, z0: float) -> None:
    """The shaft's floor and ceiling slabs, the solid steps, the upper landing and the handrail."""

    S, H = b.plan.storey_height, b.plan.ceiling_height
    lo, u, length = stair.axis
    side = np.array([-u[1], u[0]])
    x0, y0, x1, y1 = stair.rect
    c = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    half = np.array([(x1 - x0) / 2, (y1 - y0) / 2])
    width = float(abs(half @ side)) * 2
    q = quat_from_axes((u[0], u[1], 0.0), (side[0], side[1], 0.0), (0.0, 0.0, 1.0))
    step_mat = b.flat_material("stair_step", (0.42, 0.42, 0.44, 1), specular=0.05)
    part((half[0], half[1], 0.03), (c[0], c[1], z0 - 0.03))  # the lower landing's floor
    part((half[0], half[1], 0.03), (c[0], c[1], z0 + S + H + 0.03))  # the shaft's ceiling
    run = length - 2 * stair.landing
    n = max(2, int(round(S / RISER)))
    g, r = run / n, S / n
    for i in range(n):  # solid steps, each from the lower landing up to its tread
        p = lo + u * (stair.landing + (i + 0.5) * g)
        h = (i + 1) * r
        part((g / 2, width / 2 - 0.01, h / 2), (p[0], p[1], z0 + h / 2), q, step_mat)
    p = lo + u * (length - stair.landing / 2)
    part((stair.landing / 2, width / 2 - 0.01, S / 2), (p[0], p[1], z0 + S / 2), q)  # the upper landing
    # a handrail along the wall opposite the doors, 0.9 m over the flight's pitch line
    door_side_sign = float(np.sign((np.array(stair.doors[0]) - c) @ side)) or 1.0
    wall = c - side * door_side_sign * (width / 2 - 0.06)
    mid = lo + u * (length / 2)
    mid = mid + side * float((wall - mid) @ side)
    d = np.array([u[0] * run, u[1] * run, S])
    d /= np.linalg.norm(d)
    yax = np.array([side[0], side[1], 0.0])
    rail = b.flat_material("stair_rail", (0.25, 0.27, 0.30, 1), specular=0.4, shininess=0.5)
    part((float(np.hypot(run, S)) / 2, 0.025, 0.025), (mid[0], mid[1], z0 + S / 2 + 0.9),
         quat_from_axes(d, yax, np.cross(d, yax)), rail)  # fmt: skip


def _doors(b, part, layout: Layout, room: Room, stair: Stair, z0: float) -> None:
    """This floor's door, a leaf that slides into the wall, under a lintel up to the shaft's top;
    the other floor's door, shut, proud of the shaft's wall at that floor's height."""

    S, H = b.plan.storey_height, b.plan.ceiling_height
    top = z0 + S + H
    mine = stair.levels.index(b.plan.level)
    door_mat = b.flat_material("stair_door", (0.55, 0.18, 0.12, 1), specular=0.2)
    out = np.array(door_side(stair.rect, room.door), float)
    t = np.array([-out[1], out[0]])
    thick, a, bb = door_gap(layout, room, out, t)
    gap = bb - a
    centre = np.array(room.door, float) + out * (thick / 2) + t * ((a + bb) / 2)
    q_out = wall_quat(tuple(out))
    part((gap / 2, (top - LEAF_HEIGHT) / 2, thick / 2), (centre[0], centre[1], (top + LEAF_HEIGHT) / 2), q_out)
    b.stair_doors.append((b.n, np.array([centre[0], centre[1], LEAF_HEIGHT / 2]), np.array([*(t * gap), 0.0])))
    part((gap / 2 + 0.01, LEAF_HEIGHT / 2, 0.02), (centre[0], centre[1], LEAF_HEIGHT / 2), q_out, door_mat)
    other = np.array(stair.doors[1 - mine], float)
    zo = z0 + (S if mine == 0 else 0.0)
    o_out = np.array(door_side(stair.rect, tuple(other)), float)
    leaf = other - o_out * 0.02
    part(
        (stair.door_width / 2, LEAF_HEIGHT / 2, 0.02),
        (leaf[0], leaf[1], zo + LEAF_HEIGHT / 2),
        wall_quat(tuple(-o_out)),
        door_mat,
    )
