"""envs: Gymnasium environments over the sim_worlds corridor world, and wrappers that call hdloc.

Registered ids (found by ``gymnasium.make`` once the project is installed and ``envs`` imported;
the ``hdloc/`` prefix also imports it by itself):

- ``hdloc/CorridorTour-v0`` — the scripted drive, one tour per episode, truth in ``info``;
- ``hdloc/CorridorNav-v0`` — the agent drives to a goal hallway.

Variants are keyword arguments: ``gymnasium.make("hdloc/CorridorTour-v0", day="cloudy", width=64, height=64)``.

An environment that observes where it is, in three lines::

    env = gymnasium.make("hdloc/CorridorNav-v0", width=64, height=48, quality="rl")
    model = envs.fit_location_model(env)  # the scripted tour at the env's size, trained once, then cached
    env = envs.LocationObservation(env, model)
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from .corridor import CorridorNavEnv, CorridorTourEnv
from .models import fit_location_model, model_cache_dir
from .wrappers import LocationObservation, RecordTour

__all__ = [
    "CorridorTourEnv",
    "CorridorNavEnv",
    "LocationObservation",
    "RecordTour",
    "fit_location_model",
    "model_cache_dir",
]

for _id, _entry in (
    ("hdloc/CorridorTour-v0", "envs.corridor:CorridorTourEnv"),
    ("hdloc/CorridorNav-v0", "envs.corridor:CorridorNavEnv"),
):
    if _id not in registry:
        register(id=_id, entry_point=_entry)
