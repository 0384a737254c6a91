"""The people of a world: each a few geoms of its own, compiled in once and moved every frame
(:meth:`sim_worlds.build.world.World.set_people`); their parts are
:data:`sim_worlds.plan.people.PERSON_PARTS`."""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco

from ..plan.people import PERSON_PARTS

if TYPE_CHECKING:
    from .builder import Builder

__all__ = ["add_people"]

_TYPES = {"capsule": mujoco.mjtGeom.mjGEOM_CAPSULE, "sphere": mujoco.mjtGeom.mjGEOM_SPHERE}


def add_people(builder: Builder, n: int) -> None:
    """``n`` people's geoms (kind ``person``, owner ``person<k>``), standing at the plan's first
    hallway's start until a tour moves them; drawn in grey until it dresses them."""
    x, y = builder.plan.hallways[0].a
    for k in range(int(n)):
        for gtype, size, z, _ in PERSON_PARTS:
            builder.geom("person", f"person{k}", _TYPES[gtype], size, (x, y, z), rgba=(0.5, 0.5, 0.5, 1))
