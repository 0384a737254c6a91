"""A frame as a place descriptor: per-cell histograms in the thesis's 10,000-bin HSV space, after
resizing, white balance and value equalisation, and its similarity to remembered ones (``docs/recognition.md``)."""

from __future__ import annotations

import threading
from dataclasses import dataclass

import cv2
import numpy as np

from .._core.validation import check_frame
from ..config import PlaceConfig
from ..features.colour import equalize_value, prepare_rgb
from ..features.gradients import GRADIENT_CELLS, cell_map, gradient_histograms
from ..features.thumbnails import patch_normalised_thumbnail
from ._kernels import row_dots, sparse_cell_histograms


def prepare_hsv(frame: np.ndarray, config: PlaceConfig) -> np.ndarray:
    """The frame as uint8 HSV (OpenCV's ``RGB2HSV_FULL``: every channel 0..255) after resizing to
    ``config.width``, white balance and value equalisation."""
    img = frame
    if config.width is not None and img.shape[1] > config.width:
        h = max(1, round(img.shape[0] * config.width / img.shape[1]))
        img = cv2.resize(img, (config.width, h), interpolation=cv2.INTER_AREA)
    img = prepare_rgb(img, config.white_balance)
    hsv = cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2HSV_FULL)
    if config.equalize_value:
        equalize_value(hsv)
    return hsv


def bin_lut(n: int, soft: bool, circular: bool) -> tuple[np.ndarray, np.ndarray]:
    """For each uint8 level (read as ``level / 255`` in [0, 1]): its two bins and their weights.
    Hard: ``min(floor(x * n), n - 1)`` with weight 1 (the patch features' rule). Soft: linear
    between the two nearest bin centres (hue wraps round; beyond the first or last centre all
    weight goes to that bin)."""
    x = np.arange(256) / 255.0
    idx = np.zeros((256, 2), np.int64)
    w = np.zeros((256, 2), np.float32)
    if not soft:
        idx[:, 0] = np.minimum((x * n).astype(np.int64), n - 1)
        w[:, 0] = 1.0
        return idx, w
    u = x * n - 0.5
    i0 = np.floor(u).astype(np.int64)
    w1 = u - i0
    i1 = i0 + 1
    if circular:
        i0, i1 = i0 % n, i1 % n
    else:
        edge = (i0 < 0) | (i1 > n - 1)
        i0 = np.where(i0 < 0, 0, np.minimum(i0, n - 1))
        i1 = np.where(edge, i0, i1)
        w1 = np.where(edge, 0.0, w1)
    idx[:, 0], idx[:, 1] = i0, i1
    w[:, 0], w[:, 1] = 1.0 - w1, w1
    return idx, w


def normalise_cells(hist: np.ndarray, power: float) -> np.ndarray:
    """Each cell's histogram raised to ``power`` and scaled to unit length; the whole descriptor to
    unit length (so the dot product of two descriptors is the mean cosine over cells)."""
    hist = np.power(hist, power, dtype=np.float32) if power != 1 else hist.astype(np.float32)
    norms = np.linalg.norm(hist, axis=1, keepdims=True)
    hist = hist / np.maximum(norms, 1e-12)
    return hist * np.float32(1.0 / np.sqrt(max(int((norms > 0).sum()), 1)))


@dataclass(frozen=True)
class PlaceDescriptor:
    """One frame: the sparse colour descriptor (``indices``, ``values``), the unit-length descriptor for
    grey frames (``grey``: ``PlaceConfig.grey``'s, by default the per-cell gradient orientations of
    :func:`~hdloc.features.gradients.gradient_histograms`) and the frame's mean saturation
    (how much colour it has)."""

    indices: np.ndarray
    values: np.ndarray
    grey: np.ndarray
    saturation: float


def describe_place(
    frame: np.ndarray, config: PlaceConfig | None = None, _cache: dict | None = None, checked: bool = False
) -> PlaceDescriptor:
    """The :class:`PlaceDescriptor` of an RGB uint8 frame (``checked``: the caller has checked it)."""
    config = config or PlaceConfig()
    if not checked:
        frame = check_frame(frame)
    hsv = prepare_hsv(frame, config)
    cache = {} if _cache is None else _cache
    key = (hsv.shape[:2], threading.get_ident())  # the buffers are per thread
    n_cells = config.cells[0] * config.cells[1]
    if key not in cache:
        luts = (bin_lut(config.hue_bins, config.soft, True), bin_lut(config.sat_bins, config.soft, False))
        n_bins = n_cells * config.hue_bins * config.sat_bins * config.val_bins
        room = min(n_bins, hsv.shape[0] * hsv.shape[1] * (8 if config.soft else 1))
        buffers = (np.zeros(n_bins, np.float32), np.empty(room, np.int64))
        value_lut = bin_lut(config.val_bins, config.soft, False)
        cache[key] = (cell_map(hsv.shape[:2], config.cells), luts, value_lut, buffers)
    cells, ((lh, wh), (ls, ws)), (lv, wv), (work, touched) = cache[key]
    idx, val, grey = sparse_cell_histograms(
        hsv, cells, n_cells, lh, wh, ls, ws, lv, wv, config.sat_bins, config.val_bins, config.hue_bins,
        float(config.power), work, touched,
    )  # fmt: skip
    saturation = float(cv2.mean(hsv[..., 1])[0]) / 255.0
    if config.grey == "gradients":  # for grey frames: the layout of edges, whatever the light
        grey = gradient_histograms(frame)
    else:
        grey = patch_normalised_thumbnail(frame)
        grey /= max(float(np.linalg.norm(grey)), 1e-12)
    return PlaceDescriptor(idx, val, grey, saturation)


def mirrored_cells(cells: tuple[int, int]) -> np.ndarray:
    """(rows * cols,) int64: the cell each cell becomes when the frame is mirrored left to right
    (cells row by row, as :func:`cell_map` numbers them)."""
    r, c = np.divmod(np.arange(cells[0] * cells[1]), cells[1])
    return r * cells[1] + (cells[1] - 1 - c)


def mirror_indices(indices: np.ndarray, mirror: np.ndarray, n_bins: int) -> np.ndarray:
    """A sparse colour descriptor's indices (``cell * n_bins + bin``) for the mirrored frame: a cell's
    histogram does not change when its pixels are mirrored, its place among the cells does (exact when
    the frame's width divides into the cells' columns)."""
    cell, b = np.divmod(indices.astype(np.int64), n_bins)
    return (mirror[cell] * n_bins + b).astype(np.int32)


def shift_columns(indices: np.ndarray, values: np.ndarray, cells: tuple[int, int], n_bins: int, s: int):
    """A sparse colour descriptor as a view moved ``s`` cell columns to the right would hold it: cell
    ``(r, c)`` becomes ``(r, c + s)``, the columns moved out of the frame are dropped. Returns
    ``(indices, values)`` (unsorted)."""
    cell, b = np.divmod(indices.astype(np.int64), n_bins)
    r, c = np.divmod(cell, cells[1])
    c = c + s
    keep = (c >= 0) & (c < cells[1])
    return ((r[keep] * cells[1] + c[keep]) * n_bins + b[keep]).astype(np.int32), values[keep]


def shifted_similarities(memory: np.ndarray, query: np.ndarray, cells: tuple[int, int], shift: int) -> np.ndarray:
    """Per remembered descriptor (rows of ``memory``, dense, cells row by row), its best similarity to
    ``query`` with the query's cell columns moved by up to ``shift`` either way, each moved product
    over the columns both share scaled by ``cols / shared columns`` (so a view moved by whole cells
    scores as the unmoved view would)."""
    n, (rows, cols) = memory.shape[0], cells
    m, q = memory.reshape(n, rows, cols, -1), query.reshape(rows, cols, -1)
    best = memory @ query
    for s in range(1, shift + 1):
        w = np.float32(cols / (cols - s))
        np.maximum(best, w * np.einsum("nrcb,rcb->n", m[:, :, s:], q[:, : cols - s]), out=best)
        np.maximum(best, w * np.einsum("nrcb,rcb->n", m[:, :, : cols - s], q[:, s:]), out=best)
    return best


def colour_similarities(d: PlaceDescriptor, post: tuple, n: int, config: PlaceConfig) -> np.ndarray:
    """A colour descriptor's similarity to each of ``n`` remembered ones (their inverted index
    ``post``): the best over the descriptor, its mirror image (``config.mirror``) and its views moved
    by up to ``config.shift`` cell columns."""
    sim = row_dots(d.indices, d.values, *post, n)
    cells, nb = config.cells, config.n_bins
    views = [d.indices] + ([mirror_indices(d.indices, mirrored_cells(cells), nb)] if config.mirror else [])
    for k, idx in enumerate(views):  # the mirror image: a hallway driven the other way
        for s in range(-config.shift, config.shift + 1):  # a view from a lane over: the scene moved sideways
            if k or s:
                i, v = shift_columns(idx, d.values, cells, nb, s) if s else (idx, d.values)
                np.maximum(sim, row_dots(i, v, *post, n) * (cells[1] / (cells[1] - abs(s))), out=sim)
    return sim


def grey_similarities(memory: np.ndarray, d: PlaceDescriptor, config: PlaceConfig) -> np.ndarray:
    """A grey descriptor's similarity to each remembered one (rows of ``memory``), over its views
    moved by up to ``config.grey_shift`` columns of the gradient cells (``grey="gradients"``)."""
    if not config.grey_shift or config.grey != "gradients":
        return memory @ d.grey
    return shifted_similarities(memory, d.grey, GRADIENT_CELLS, config.grey_shift)
