"""The saved :class:`~hdloc.LocationModel`'s format: writing it (no pickle; a temporary file, then
rename) and reading it, where every member and header field is checked (shape, dtype, range,
required keys) and a bad file raises :class:`~hdloc.ModelFormatError` naming the file and the field."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .._core.npz import load_npz, save_npz_atomic
from ..config import LocationConfig
from ..errors import ModelFormatError
from .info import ModelInfo
from .state import FORMAT_VERSION, ModelState

__all__ = ["read_model", "write_model"]

ARRAYS = (
    "percepts",
    "percept_counts",
    "local_means",
    "local_counts",
    "borders",
    "curve",
    "smoothed_curve",
    "tours",
    "meta_json",
)


def _int_field(path, meta: dict, key: str, minimum: int) -> int:
    v = meta.get(key)
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise ModelFormatError(f"{path}: header field {key!r} must be an int >= {minimum}; got {v!r}")
    return v


def _header(path, meta: dict) -> tuple[LocationConfig, tuple[int, int], int, int]:
    if not isinstance(meta.get("config"), dict):
        raise ModelFormatError(f"{path}: header field 'config' must be a JSON object; got {meta.get('config')!r}")
    try:
        config = LocationConfig.from_dict(meta["config"])
    except (TypeError, ValueError, KeyError, AttributeError) as exc:
        raise ModelFormatError(f"{path}: header field 'config' is not a valid configuration: {exc}") from None
    shape = meta.get("frame_shape")
    patch = config.features.patch_size
    if (
        not isinstance(shape, list)
        or len(shape) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) and v >= patch for v in shape)
    ):
        raise ModelFormatError(
            f"{path}: header field 'frame_shape' must be [height, width], each >= the {patch}-pixel patch; "
            f"got {shape!r}"
        )
    j = _int_field(path, meta, "n_regions", 1)
    m = _int_field(path, meta, "n_percepts", 1)
    if "info" in meta and not isinstance(meta["info"], dict):
        raise ModelFormatError(f"{path}: header field 'info' must be a JSON object; got {type(meta['info']).__name__}")
    return config, (shape[0], shape[1]), j, m


def _check_arrays(path, a: dict, j: int, m: int, d: int) -> None:
    shapes = {
        "percepts": (m, d),
        "percept_counts": (m,),
        "local_means": (j, m, d),
        "local_counts": (j, m),
        "tours": (j,),
    }
    for k, shape in shapes.items():
        if a[k].shape != shape:
            raise ModelFormatError(f"{path}: array {k!r} has shape {a[k].shape}, the header says {shape}")
    kinds = {"percepts": "f", "local_means": "f", "curve": "f", "smoothed_curve": "f"}
    for k in ("percept_counts", "local_counts", "borders", "tours"):
        kinds[k] = "iu"
    for k, kind in kinds.items():
        if a[k].dtype.kind not in kind:
            want = "floats" if kind == "f" else "integers"
            raise ModelFormatError(f"{path}: array {k!r} must hold {want}; got dtype {a[k].dtype}")
    for k in ("percepts", "local_means"):  # the change curves are NaN where no lag reaches back
        if not np.isfinite(a[k]).all():
            raise ModelFormatError(f"{path}: array {k!r} holds NaN or infinite values")
    for k in ("percept_counts", "local_counts", "tours"):
        if a[k].size and a[k].min() < 0:
            raise ModelFormatError(f"{path}: array {k!r} holds negative counts")
    curve, borders = a["curve"], a["borders"]
    if curve.ndim != 1 or a["smoothed_curve"].shape != curve.shape:
        raise ModelFormatError(f"{path}: arrays 'curve' and 'smoothed_curve' must be 1-D of equal length")
    n = curve.size
    if borders.ndim != 1 or borders.size > j - 1:
        raise ModelFormatError(f"{path}: array 'borders' must be 1-D with at most n_regions - 1 = {j - 1} entries")
    if borders.size and (borders.min() < 1 or (n and borders.max() >= n) or np.any(np.diff(borders) <= 0)):
        raise ModelFormatError(
            f"{path}: array 'borders' must rise strictly within the training tour's frames 1..{max(n - 1, 1)}; "
            f"got {borders.tolist()[:8]}"
        )


def write_model(model, path: str | os.PathLike) -> Path:
    """Write a fitted model's arrays, its place memory when it has one, and a JSON header."""
    meta = {
        "format": "hdloc-location-model",
        "format_version": FORMAT_VERSION,
        "config": model.config.to_dict(),
        "frame_shape": list(model.frame_shape_),
        "info": model.info_.to_dict(),
        "n_regions": model.n_regions,
        "n_percepts": model.n_percepts,
    }
    arrays = dict(
        percepts=model.percepts_,
        percept_counts=model.percept_counts_,
        local_means=model.local_means_,
        local_counts=model.local_counts_,
        borders=model.borders_,
        curve=model.curve_,
        smoothed_curve=model.smoothed_curve_,
        tours=model.tours_,
        meta_json=np.frombuffer(json.dumps(meta).encode(), np.uint8),
    )
    if getattr(model, "frame_region_", None) is not None:
        arrays["frame_region"] = np.asarray(model.frame_region_, np.int64)
    if getattr(model, "places_", None) is not None:
        arrays.update(model.places_.to_arrays("places_"))
    return save_npz_atomic(Path(path), arrays)


def read_model(path: str | os.PathLike) -> tuple[LocationConfig, ModelState, object]:
    """The config, the state and the place memory (or ``None``) of a model file written by
    :meth:`LocationModel.save`; says clearly what is wrong with a bad file."""
    from .places import ARRAYS as PLACE_ARRAYS
    from .places import OPTIONAL as PLACE_OPTIONAL
    from .places import from_arrays

    optional = tuple("places_" + k for k in PLACE_ARRAYS)
    extra = ("frame_region", *("places_" + k for k in PLACE_OPTIONAL))
    a, meta = load_npz(path, ARRAYS, "model", "hdloc-location-model", FORMAT_VERSION, optional=optional + extra)
    config, frame_shape, j, m = _header(path, meta)
    _check_arrays(path, a, j, m, config.features.n_features)
    try:
        info = ModelInfo.from_dict(meta.get("info", {}))
    except (TypeError, ValueError) as exc:
        raise ModelFormatError(f"{path}: header field 'info': {exc}") from None
    frame_region = None
    if "frame_region" in a:
        fr = a["frame_region"]
        if fr.ndim != 1 or fr.dtype.kind not in "iu" or (fr.size and (fr.min() < 0 or fr.max() >= j)):
            raise ModelFormatError(f"{path}: array 'frame_region' must hold a region in 0..{j - 1} per training frame")
        frame_region = fr.astype(np.int64)
    present = [k for k in optional if k in a]
    if present and len(present) != len(optional):
        missing = sorted(set(optional) - set(present))
        raise ModelFormatError(f"{path}: the place memory is incomplete: it lacks {missing}")
    places = None
    if present:
        try:
            pmeta = json.loads(a["places_meta_json"].tobytes().decode())
        except (UnicodeDecodeError, ValueError) as exc:
            raise ModelFormatError(f"{path}: the place memory's header is corrupt: {exc}") from exc
        if not isinstance(pmeta, dict):
            raise ModelFormatError(f"{path}: the place memory's header must be a JSON object")
        places = from_arrays(a, pmeta, path, "places_")
    state = ModelState(
        a["percepts"],
        a["percept_counts"],
        a["local_means"],
        a["local_counts"],
        a["borders"],
        a["curve"],
        a["smoothed_curve"],
        a["tours"],
        frame_shape,
        info,
        frame_region,
    )
    return config, state, places
