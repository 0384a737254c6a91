"""envs: Gymnasium environments over the sim_worlds corridor world, and wrappers that call hdloc.

Registered ids (found by ``gymnasium.make`` once the project is installed and ``envs`` imported;
the ``hdloc/`` prefix also imports it by itself):

- ``hdloc/CorridorTour-v0`` — the scripted drive, one tour per episode, truth in ``info``;
- ``hdloc/CorridorNav-v0`` — the agent drives to a goal hallway.

Variants are keyword arguments: ``gymnasium.make("hdloc/CorridorTour-v0", day="cloudy", width=64, height=64)``.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from .corridor import CorridorNavEnv, CorridorTourEnv
from .wrappers import LocationObservation, RecordTour

__all__ = ["CorridorTourEnv", "CorridorNavEnv", "LocationObservation", "RecordTour"]

for _id, _entry in (
    ("hdloc/CorridorTour-v0", "envs.corridor:CorridorTourEnv"),
    ("hdloc/CorridorNav-v0", "envs.corridor:CorridorNavEnv"),
):
    if _id not in registry:
        register(id=_id, entry_point=_entry)
