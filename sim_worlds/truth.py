"""Exact ground truth per frame: place, pose, visible novel objects with pixel and patch-grid
masks, and where distant light sources (windows, skylights) are mirrored in the floor.

Segmentation rendering does not draw reflections, so the mirror mask is derived
geometrically: each window or skylight panel is mirrored in the floor plane, projected into
the camera, kept where the floor itself is visible and the panel is in line of sight.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

from ._grid import GEOM_KINDS, GRID_HOP, GRID_PATCH
from .errors import SpecError

if TYPE_CHECKING:  # reading and writing truth rows does not need mujoco
    from .world import World

__all__ = [
    "TRUTH_COLUMNS",
    "TRUTH_DEFAULTS",
    "PLACE_KINDS",
    "truth_row",
    "camera_intrinsics",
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
    "LOOKALIKE_RGB",
    "stretch_lookalikes",
    "lookalike_of",
    "GRID_PATCH",
    "GRID_HOP",
]


#: the columns of ``truth.csv``, one row per frame (:func:`truth_row`)
TRUTH_COLUMNS = (
    "frame",
    "world",
    "floor",
    "hallway",
    "stretch",
    "x",
    "y",
    "yaw",
    "distance",
    "turning",
    "day",
    "objects",
    "reflection_cells",
    "place",
)

#: columns a tour written before them may lack, and the value they then read as
TRUTH_DEFAULTS = {"place": "hallway"}

#: what ``place`` says of a frame: in a hallway, a room, a lift's car, a stairwell, or in no free space
PLACE_KINDS = ("hallway", "room", "elevator", "stairs", "")


def truth_row(
    *,
    world: str,
    floor: int,
    hallway: str,
    stretch: str,
    x: float,
    y: float,
    yaw: float,
    day: str,
    frame: int | None = None,
    distance: float | None = None,
    turning: int | None = None,
    objects=(),
    masks: dict | None = None,
    place: str = "hallway",
) -> dict:
    """The ground truth of one frame, as every producer writes it (the tour generator, the
    environments' ``info``, ``RecordTour``): the :data:`TRUTH_COLUMNS` with their types, where
    ``frame``, ``distance`` (metres driven) and ``turning`` are left out when None (an agent's
    step has no frame number nor a scripted drive), and, from ``masks`` (:func:`frame_masks`), how
    many patch cells show a mirrored distant light; ``place`` is a :data:`PLACE_KINDS`."""
    row = {
        "frame": None if frame is None else int(frame),
        "world": str(world),
        "floor": int(floor),
        "hallway": str(hallway),
        "stretch": str(stretch),
        "x": float(x),
        "y": float(y),
        "yaw": float(yaw),
        "distance": None if distance is None else float(distance),
        "turning": None if turning is None else int(turning),
        "day": str(day),
        "objects": [int(o) for o in objects],
        "reflection_cells": int(masks["reflection_grid"].sum()) if masks else 0,
        "place": str(place),
    }
    return {k: v for k, v in row.items() if v is not None}


def camera_intrinsics(world: World, width: int, height: int) -> dict:
    fy = (height / 2) / np.tan(np.deg2rad(world.camera.fovy) / 2)
    return {
        "fx": float(fy),
        "fy": float(fy),
        "cx": width / 2,
        "cy": height / 2,
        "fovy": world.camera.fovy,
        "height_m": world.camera.height,
        "pitch_deg": world.camera.pitch,
    }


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
    from ._truth_kernels import object_ids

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
    }
    return visible, ids, refl, grids


def frame_masks(world: World, renderer, x: float, y: float, yaw: float) -> tuple[list[int], dict]:
    """One segmentation render → the visible novel objects and every mask of the frame:
    ``object_pixels``, ``reflection_pixels``, ``object_grid``, ``reflection_grid``, ``fixture_grid``,
    ``material_grid``."""
    visible, ids, refl, grids = _grid_masks(world, renderer.segmentation(), x, y, yaw, 1)
    return visible, {"object_pixels": ids, "reflection_pixels": refl, **grids}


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
    from ._truth_kernels import _patch_majority  # numba only where a grid is computed, not to read a tour

    return _patch_majority(seg, lut, int(bg), g, patch // g, hop // g, rows, cols)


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
    """Patch-grid fixture class (indexes :data:`sim_worlds.details.FIXTURE_CLASSES`; the majority
    class of each patch's pixels, 0 = none, also where nothing is drawn), int8."""
    return np.maximum(_grid_of(seg, world.geom_fixture, 0, patch, hop), 0).astype(np.int8)


# ---------------------------------------------------------------------------------------- look-alikes

LOOKALIKE_RGB = 0.05
"""Two colours of a plan are the same paint when no channel differs by more than this."""


def _same(a, b) -> bool:
    return all(abs(float(x) - float(y)) <= LOOKALIKE_RGB for x, y in zip(a, b))


def _looks(plan, label: str) -> tuple:
    """What a colour feature sees of a stretch: its wall's base colour, the floor's tile and stripe
    colours, the ceiling's colour (or none, for a stretch open to the sky)."""
    for h in plan.hallways:
        for st in h.stretches:
            if st.label == label:
                ceiling = None if label in plan.outdoor else plan.ceiling_rgb
                return st.wall.base, plan.tiles.base, plan.tiles.stripe, ceiling
    raise KeyError(f"{plan.name!r} has no stretch {label!r}")


def stretch_lookalikes(plan, trained: dict) -> dict:
    """Each stretch label of ``plan`` → the trained stretch it copies, or ``None``.

    ``trained`` maps trained floor plans' names to ``(plan, labels)``: the stretches a training tour
    drove. A stretch copies a trained one when its wall paint, the floor's tiles and the ceiling are
    the same colours (``LOOKALIKE_RGB``): wall patterns and accents (panels, seams, stripes), lamps
    and skylights are not compared, so X2's blue panels copy H1's blue paint. A trained stretch
    copies itself. The rule reads the plans' materials, never a rendered picture or a score."""
    out = {}
    for h in plan.hallways:
        for st in h.stretches:
            if st.label in out:
                continue
            mine = _looks(plan, st.label)
            match = None
            for other, labels in trained.values():
                if other.name == plan.name and st.label in labels:
                    match = st.label
                    break
                for lab in sorted(labels):
                    theirs = _looks(other, lab)
                    if (mine[3] is None) == (theirs[3] is None) and all(
                        _same(a, b) for a, b in zip(mine, theirs) if a is not None
                    ):
                        match = match or lab
            out[st.label] = match
    return out


def lookalike_of(
    tour_world: str, tour_stretches, train_world: str, train_stretches, tour_floors=None, train_floors=None
) -> list:
    """Per frame of a tour: the trained stretch (of the training tour, on ``train_world``) its
    stretch copies (:func:`stretch_lookalikes`), or ``None`` when its stretch looks like none.
    On a building of several floors, ``tour_floors`` (``train_floors``) give each frame's floor."""
    from .presets import world_building, world_floor

    def plans(world, floors, n):
        b = world_building(world)
        if b is None:
            return [world_floor(world)] * n
        if floors is None:
            raise SpecError(f"{world!r} is a building of several floors: give each frame's floor")
        storeys = {fp.level: fp for fp in b.storeys()}
        return [storeys[int(f)] for f in floors]

    tour_stretches, train_stretches = list(tour_stretches), list(train_stretches)
    trained: dict = {}
    for plan, label in zip(plans(train_world, train_floors, len(train_stretches)), train_stretches):
        trained.setdefault(plan.name, (plan, set()))[1].add(label)
    tables: dict = {}
    out = []
    for plan, label in zip(plans(tour_world, tour_floors, len(tour_stretches)), tour_stretches):
        if plan.name not in tables:
            tables[plan.name] = stretch_lookalikes(plan, trained)
        out.append(tables[plan.name].get(label))
    return out
