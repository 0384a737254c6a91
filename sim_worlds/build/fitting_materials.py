"""The fittings' materials (:mod:`sim_worlds.plan.fittings` places the fittings; :mod:`.builder` adds their
geoms) and where a poster on a fitted wall must hang."""

from __future__ import annotations

import numpy as np

from ..plan.fittings import Part
from .textures import (
    board_texture,
    cabinet_texture,
    locker_texture,
    plate_texture,
    sign_texture,
    vent_texture,
    wood_texture,
)


def add_materials(b, info: dict) -> None:
    """Every material the fittings of ``info`` (:func:`sim_worlds.plan.fittings.plan_details`) use, on
    the builder ``b``."""
    rng = b.details_rng
    flat = {
        "door_frame": ((0.45, 0.46, 0.48, 1), 0.4),
        "metal": ((0.78, 0.78, 0.74, 1), 0.6),
        "switch": ((0.92, 0.91, 0.86, 1), 0.2),
        "guard": ((0.80, 0.80, 0.78, 1), 0.4),
        "board_frame": ((0.72, 0.72, 0.74, 1), 0.5),
        "metal_dark": ((0.18, 0.18, 0.20, 1), 0.3),
        "steel": ((0.70, 0.72, 0.74, 1), 0.7),
    }
    for key in info["finishes"]:
        tone = int(key[4:])
        b.fitted_material(f"door_{key}", wood_texture(rng, tone, panel=tone % 2 == 1))
    for number in info["numbers"]:
        b.fitted_material(f"plate{number}", plate_texture(number))
    for k in range(info["boards"]):
        b.fitted_material(f"board{k}", board_texture(rng), specular=0.05)
    for c in info["locker_colours"]:
        b.fitted_material(f"locker{c}", locker_texture(rng, c), specular=0.4)
    b.fitted_material("cabinet", cabinet_texture(rng), specular=0.5, shininess=0.6)
    b.fitted_material("exit_sign", sign_texture(), specular=0.1)
    b.fitted_material("vent", vent_texture(), specular=0.1)
    b.fitted_material("bench_wood", wood_texture(rng, 1, h=64, w=256), specular=0.3)
    for key, (rgba, spec) in flat.items():
        b.flat_material(key, rgba, specular=spec)


def proud(parts: list[Part], c: np.ndarray, normal) -> float:
    """How far the fittings under a poster at ``c`` on the wall facing ``normal`` stand out."""
    depth = 0.0
    n = np.array(normal, float)
    t = np.array([-n[1], n[0]])
    for p in parts:
        if p.normal is None or abs(p.normal[0] - n[0]) + abs(p.normal[1] - n[1]) > 1e-6:
            continue
        rel = np.array(p.pos[:2]) - c
        front = float(rel @ n) + p.half[2]
        if abs(float(rel @ t)) < p.half[0] + 0.4 and abs(p.pos[2] - 1.5) < p.half[1] + 0.5 and -0.05 < front < 0.6:
            depth = max(depth, front)
    return depth
