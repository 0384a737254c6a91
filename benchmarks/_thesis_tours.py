"""The tours of ``bench_thesis.py``: the main job's four training days and its held-out day, rendered
once through the ideal camera and kept as ``.npz`` files (frames, poses, hallways, stretches, and the
renderer's material of every patch of every third frame of the first training tour). A camera model is
applied afterwards, exactly as a tour applies it (``sim_worlds.render.camera.Camera(model, seed).apply``), so
every camera effect is measured on the same rendered pictures."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from bench_percepts import material_names

#: every ``MATERIAL_EVERY``-th frame of the first training tour carries its material grid
MATERIAL_EVERY = 3


@dataclass
class CachedTour:
    name: str
    seed: int
    frames: np.ndarray  # (N, H, W, 3) uint8, ideal camera
    x: np.ndarray
    y: np.ndarray
    hallway: list
    stretch: list
    materials: np.ndarray | None  # (N // MATERIAL_EVERY, rows, cols) int32 or None
    material_names: list | None


def _render(world: str, day: str, seed: int, size, frames: int | None, materials: bool):
    from sim_worlds import TourGenerator, TourSpec
    from sim_worlds.tours.masks import material_grid

    g = TourGenerator(TourSpec(world=world, day=day, seed=seed, width=size[0], height=size[1], frames=frames))
    out, grids, rows = [], [], []
    for i in range(len(g)):
        frame, truth, _ = g.render(i, with_truth=False)
        out.append(frame)
        rows.append(truth)
        if materials and i % MATERIAL_EVERY == 0:
            grids.append(material_grid(g.world, g.renderer.segmentation()))
    names = material_names(world) if materials else None
    return np.stack(out), rows, (np.stack(grids).astype(np.int32) if grids else None), names


def load_tours(world: str, size, days, cache: Path, frames: int | None = None) -> list[CachedTour]:
    """The tours of ``days`` (``(day, seed)`` pairs), rendered or read from ``cache``."""
    cache.mkdir(parents=True, exist_ok=True)
    tours = []
    for k, (day, seed) in enumerate(days):
        path = cache / f"{world}_{size[0]}x{size[1]}_{frames or 'all'}_{day}_{seed}.npz"
        if not path.exists():
            print(f"  rendering {day} (seed {seed}) at {size[0]}x{size[1]} ...", flush=True)
            f, rows, grids, names = _render(world, day, seed, size, frames, materials=k == 0)
            tmp = path.with_name(path.name + f".{os.getpid()}.tmp.npz")
            np.savez(
                tmp,
                frames=f,
                x=np.array([r["x"] for r in rows]),
                y=np.array([r["y"] for r in rows]),
                hallway=np.array([r["hallway"] for r in rows]),
                stretch=np.array([r["stretch"] for r in rows]),
                materials=grids if grids is not None else np.zeros((0, 0, 0), np.int32),
                material_names=np.array(names if names else [], dtype=str),
            )
            os.replace(tmp, path)
        with np.load(path, allow_pickle=False) as d:
            grids = d["materials"]
            tours.append(
                CachedTour(
                    f"{day}_{seed}",
                    seed,
                    d["frames"],
                    d["x"],
                    d["y"],
                    d["hallway"].tolist(),
                    d["stretch"].tolist(),
                    grids if grids.size else None,
                    d["material_names"].tolist() or None,
                )
            )
    return tours
