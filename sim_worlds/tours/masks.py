"""Exact ground truth per frame beyond its row: visible novel objects with pixel and patch-grid
masks, the fixture and material of every patch, and where distant light sources (windows,
skylights) are mirrored in the floor.

Segmentation rendering does not draw reflections, so the mirror mask is derived
geometrically: each window or skylight panel is mirrored in the floor plane, projected into
the camera, kept where the floor itself is visible and the panel is in line of sight.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

from ..plan.grid import GEOM_KINDS, GRID_HOP, GRID_PATCH

if TYPE_CHECKING:
    from ..build.world import World

__all__ = [
    "reflection_mask",
    "object_id_image",
    "grid_mask",
    "object_grid",
    "frame_masks",
    "grid_frame_masks",
    "GRID_SAMPLE",
    "label_grid",
    "material_grid",
    "fixture_grid",
    "person_grid",
    "person_pixels",
    "GRID_PATCH",
    "GRID_HOP",
]


def _camera_axes(world: World, yaw: float):
    pitch = np.deg2rad(world.camera.pitch)
    fwd = np.array([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), np.sin(pitch)])
    right = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
    up = np.cross(right, fwd)
    return fwd, right, up


def reflection_mask(world: World, x: float, y: float, yaw: float, seg: np.ndarray, sample: int = 1) -> np.ndarray:
    """Boolean ``(H, W)`` mask of floor pixels showing a mirrored window or skylight. ``sample``:
    ``seg`` is a segmentation ``sample`` times smaller than the frame, each of its pixels the
    middle pixel of a ``sample``-wide block; the mirrored panels are drawn at the frame's size and
    read at those pixels, as a full-size mask would be."""
    hs, ws = seg.shape
    if not getattr(world, "mirror", True):
        return np.zeros((hs, ws), bool)
    h, w = hs * sample, ws * sample
    f = (h / 2) / np.tan(np.deg2rad(world.camera.fovy) / 2)
    c = np.array([x, y, world.camera.height])
    fwd, right, up = _camera_axes(world, yaw)
    out = None  # drawn at the frame's size only when a panel is mirrored in view
    for p in world.panels:
        if p.kind not in ("window", "skylight"):
            continue
        mirrored = p.corners * np.array([1, 1, -1])
        rel = mirrored - c
        depth = rel @ fwd
        if np.any(depth < 0.2):
            continue
        centre = p.corners.mean(axis=0)
        if np.hypot(centre[0] - x, centre[1] - y) > 40 or not world.layout.line_of_sight(
            (x, y), (centre[0], centre[1])
        ):
            continue
        u = w / 2 + f * (rel @ right) / depth
        v = h / 2 - f * (rel @ up) / depth
        poly = np.round(np.stack([u, v], 1) * 4).astype(np.int32)
        if out is None:
            out = np.zeros((h, w), np.uint8)
        cv2.fillConvexPoly(out, poly, 1, lineType=cv2.LINE_8, shift=2)
    if out is None:
        return np.zeros((hs, ws), bool)
    floor = seg == world.floor_geom
    if sample > 1:
        out = out[sample // 2 :: sample, sample // 2 :: sample]
    return (out > 0) & floor


def object_id_image(world: World, seg: np.ndarray) -> np.ndarray:
    """``(H, W)`` int16 novel-object id per pixel, −1 elsewhere."""
    return _object_ids(world, seg)[0]


def _object_ids(world: World, seg: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """:func:`object_id_image` and the ids it shows, ascending, in one pass (numba)."""
    from ..render.segmentation_kernels import object_ids

    geom_object = np.ascontiguousarray(world.geom_object, dtype=np.int64)
    ids, seen = object_ids(np.ascontiguousarray(seg, dtype=np.int32), geom_object)
    return ids, seen.tolist()


def grid_mask(mask: np.ndarray, patch: int = GRID_PATCH, hop: int = GRID_HOP, min_fraction: float = 0.5) -> np.ndarray:
    """Patch-grid mask: a cell is True when at least ``min_fraction`` of its patch is True."""
    h, w = mask.shape
    rows, cols = (h - patch) // hop + 1, (w - patch) // hop + 1
    if rows < 1 or cols < 1:
        return np.zeros((max(rows, 0), max(cols, 0)), bool)
    integral = cv2.integral(mask.astype(np.uint8), sdepth=cv2.CV_32S)
    r0 = np.arange(rows) * hop
    c0 = np.arange(cols) * hop
    s = (
        integral[np.ix_(r0 + patch, c0 + patch)]
        - integral[np.ix_(r0, c0 + patch)]
        - integral[np.ix_(r0 + patch, c0)]
        + integral[np.ix_(r0, c0)]
    )
    return s >= min_fraction * patch * patch


def object_grid(ids: np.ndarray, object_ids: list[int], patch: int = GRID_PATCH, hop: int = GRID_HOP) -> np.ndarray:
    """Patch-grid object id (the object covering at least half the patch), −1 elsewhere."""
    h, w = ids.shape
    rows, cols = (h - patch) // hop + 1, (w - patch) // hop + 1
    out = np.full((max(rows, 0), max(cols, 0)), -1, np.int16)
    for oid in object_ids:
        m = ids == oid
        if m.any():
            out[grid_mask(m, patch, hop)] = oid
    return out


FLOOR_KIND = GEOM_KINDS.index("floor")


def person_pixels(world: World, seg: np.ndarray) -> np.ndarray:
    """Boolean ``(H, W)``: where a person (:mod:`sim_worlds.plan.people`) is drawn."""
    if not world.person_geoms.size:
        return np.zeros(seg.shape, bool)
    return (world.geom_person[np.clip(seg, 0, None)] > 0) & (seg >= 0)


def person_grid(world: World, seg: np.ndarray, patch: int = GRID_PATCH, hop: int = GRID_HOP) -> np.ndarray:
    """Patch-grid mask of the people: a cell is True when a person is most of its patch."""
    h, w = seg.shape
    if not world.person_geoms.size:
        return np.zeros((max((h - patch) // hop + 1, 0), max((w - patch) // hop + 1, 0)), bool)
    return _grid_of(seg, world.geom_person, 0, patch, hop) > 0


def _grid_masks(world: World, seg: np.ndarray, x: float, y: float, yaw: float, sample: int):
    """The patch-grid masks from a segmentation ``sample`` times smaller than the frame (1: every
    pixel), with the object-id and mirror images they come from."""
    k, step = GRID_PATCH // sample, GRID_HOP // sample
    ids, visible = _object_ids(world, seg)
    refl = reflection_mask(world, x, y, yaw, seg, sample)
    grids = {
        "object_grid": object_grid(ids, visible, k, step),
        "reflection_grid": grid_mask(refl, k, step),
        "fixture_grid": fixture_grid(world, seg, k, step),
        "material_grid": material_grid(world, seg, k, step),
        "person_grid": person_grid(world, seg, k, step),
    }
    return visible, ids, refl, grids


def frame_masks(world: World, renderer, x: float, y: float, yaw: float) -> tuple[list[int], dict]:
    """One segmentation render → the visible novel objects and every mask of the frame:
    ``object_pixels``, ``reflection_pixels``, ``object_grid``, ``reflection_grid``, ``fixture_grid``,
    ``material_grid``, ``person_pixels``, ``person_grid``."""
    seg = renderer.segmentation()
    visible, ids, refl, grids = _grid_masks(world, seg, x, y, yaw, 1)
    return visible, {
        "object_pixels": ids,
        "reflection_pixels": refl,
        "person_pixels": person_pixels(world, seg),
        **grids,
    }


GRID_SAMPLE = int(np.gcd(GRID_PATCH, GRID_HOP))
"""The pixel pitch of the grid's own resolution: patches of 15 pixels every 10 are made of 5×5-pixel
blocks, so a segmentation rendered at a fifth of the frame's size samples each block at its centre
(its middle pixel), and a patch is 3×3 such samples."""


def grid_frame_masks(world: World, renderer, x: float, y: float, yaw: float) -> tuple[list[int], dict]:
    """:func:`frame_masks` from a segmentation rendered at the grid's resolution: ``renderer``
    draws frames :data:`GRID_SAMPLE` times smaller than the tour's, one sample per block of the
    patch grid. The patch-grid masks come from each patch's 3×3 samples (an object or a mirrored
    light on at least 5 of them; the majority fixture class and material); there are no pixel
    masks, and a novel object is visible when a sample shows it."""
    visible, _, _, grids = _grid_masks(world, renderer.segmentation(), x, y, yaw, GRID_SAMPLE)
    return visible, grids


def _grid_of(seg: np.ndarray, lut: np.ndarray, bg: int, patch: int, hop: int) -> np.ndarray:
    h, w = seg.shape
    rows, cols = (h - patch) // hop + 1, (w - patch) // hop + 1
    if rows < 1 or cols < 1:
        return np.full((max(rows, 0), max(cols, 0)), -1, np.int32)
    g = int(np.gcd(patch, hop))
    seg = np.ascontiguousarray(seg, dtype=np.int32)
    lut = np.ascontiguousarray(lut, dtype=np.int64)
    from ..render.segmentation_kernels import patch_majority  # numba only where a grid is computed, not to read a tour

    return patch_majority(seg, lut, int(bg), g, patch // g, hop // g, rows, cols)


def label_grid(labels: np.ndarray, patch: int = GRID_PATCH, hop: int = GRID_HOP) -> np.ndarray:
    """Patch-grid majority of a per-pixel label image (labels >= 0; −1 is background and never
    wins): ``(rows, cols)`` int32, −1 where a patch holds only background. Ties go to the lower
    label, as ``np.bincount(...).argmax()`` would. Counts once per block of ``gcd(patch, hop)``
    pixels, then adds each patch's blocks (numba)."""
    top = int(labels.max()) + 1 if labels.size else 0
    return _grid_of(labels, np.arange(max(top, 1)), -1, patch, hop)


def material_grid(world: World, seg: np.ndarray, patch: int = GRID_PATCH, hop: int = GRID_HOP) -> np.ndarray:
    """Patch-grid material id (the majority material of each patch's pixels; −1 background):
    labels for supervised training, as the thesis's first system was labelled by hand."""
    return _grid_of(seg, world.model.geom_matid, -1, patch, hop)


def fixture_grid(world: World, seg: np.ndarray, patch: int = GRID_PATCH, hop: int = GRID_HOP) -> np.ndarray:
    """Patch-grid fixture class (indexes :data:`sim_worlds.plan.fittings.FIXTURE_CLASSES`; the majority
    class of each patch's pixels, 0 = none, also where nothing is drawn), int8."""
    return np.maximum(_grid_of(seg, world.geom_fixture, 0, patch, hop), 0).astype(np.int8)
