"""The storeys a process has built: each world (with its seed, objects, quality, fittings, floor and
people) is built once and shared by every tour and environment that renders it."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import SpecError
from ..plan.presets import world_building, world_floor

if TYPE_CHECKING:  # mujoco is imported only when a world is built
    from ..build.world import World

__all__ = ["get_world", "clear_world_cache"]

_WORLD_CACHE: dict = {}


def get_world(
    name: str,
    world_seed: int = 0,
    objects: tuple = (),
    quality: str = "fast",
    details: bool = False,
    level: int | None = None,
    people: int = 0,
) -> World:
    """Build each storey once per (world, seed, objects, quality, details, level, people) in a process;
    ``details``: with the building's fittings (:mod:`sim_worlds.plan.fittings`); ``level``: the floor
    of a building of several floors (as the building compiles it, with its lifts); ``people``: the
    walkers it has geoms for."""
    key = (name, world_seed, tuple(objects), quality, bool(details), level, int(people))
    if key not in _WORLD_CACHE:
        from dataclasses import replace

        from ..build.world import build_world

        if level is None:
            plan = world_floor(name)
        else:
            building = world_building(name)
            if building is None:
                raise SpecError(f"get_world: {name!r} is a world of one floor; it takes no level")
            storeys = {fp.level: fp for fp in building.storeys()}
            if level not in storeys:
                raise SpecError(f"get_world: {name!r} has floors {sorted(storeys)}; got level {level!r}")
            plan = storeys[level]
        if details != plan.details:
            plan = replace(plan, details=bool(details))
        _WORLD_CACHE[key] = build_world(plan, world_seed, objects, quality, people=int(people))
    return _WORLD_CACHE[key]


def clear_world_cache() -> int:
    """Forget the storeys :func:`get_world` built and the textures they were drawn with (a long-lived
    process rendering many buildings, such as a sweep's worker, would otherwise keep every one);
    returns how many storeys there were."""
    from ..build.textures import forget_textures

    n = len(_WORLD_CACHE)
    _WORLD_CACHE.clear()
    forget_textures()
    return n
