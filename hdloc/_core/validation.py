"""Input checks shared by the public functions: one message shape for bad input.

Every message names the argument, what was expected and what was received
(after scikit-learn's ``_param_validation``): :class:`InputTypeError` (a ``TypeError``) for
types, :class:`InputError` (a ``ValueError``) for values, never ``assert``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import IncompatibleFramesError, InputError, InputTypeError, NotFittedError


def describe(x: Any) -> str:
    if isinstance(x, np.ndarray):
        return f"an array of shape {x.shape} and dtype {x.dtype}"
    return f"{type(x).__name__} {x!r}"[:120]


def check_frame(frame: Any, name: str = "frame", min_size: tuple[int, int] = (1, 1)) -> np.ndarray:
    """Check an RGB ``uint8`` frame ``H×W×3``, C-contiguous; return it unchanged."""
    if not isinstance(frame, np.ndarray):
        raise InputTypeError(f"{name} must be a numpy array (H, W, 3) of dtype uint8; got {describe(frame)}")
    if frame.dtype != np.uint8:
        raise InputTypeError(
            f"{name} must have dtype uint8 (an RGB image); got dtype {frame.dtype}. "
            "Convert with (np.clip(x, 0, 1) * 255).astype(np.uint8) for float images in [0, 1]."
        )
    if frame.ndim != 3 or frame.shape[2] != 3:
        raise InputError(f"{name} must have shape (H, W, 3) with 3 RGB channels; got shape {frame.shape}")
    if frame.shape[0] < min_size[0] or frame.shape[1] < min_size[1]:
        raise InputError(
            f"{name} must be at least {min_size[0]}x{min_size[1]} pixels (one patch); got "
            f"{frame.shape[0]}x{frame.shape[1]}"
        )
    if not frame.flags.c_contiguous:
        raise InputError(
            f"{name} must be C-contiguous; got a strided view of shape {frame.shape}. Pass "
            f"np.ascontiguousarray({name})."
        )
    return frame


def check_positive_int(value: Any, name: str, owner: str, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputTypeError(f"{owner}.{name} must be an int >= {minimum}; got {describe(value)}")
    if value < minimum:
        raise InputError(f"{owner}.{name} must be an int >= {minimum}; got {value}")
    return int(value)


def check_fraction(value: Any, name: str, owner: str, *, open_low: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InputTypeError(f"{owner}.{name} must be a number in [0, 1]; got {describe(value)}")
    v = float(value)
    if not (0.0 <= v <= 1.0) or (open_low and v == 0.0) or np.isnan(v):
        raise InputError(f"{owner}.{name} must be a number in {'(0' if open_low else '[0'}, 1]; got {value}")
    return v


def check_means(means: Any, n_features: int, name: str = "means", tol: float = 1e-3) -> np.ndarray:
    """Check ``(K, n_features)`` unit-row means; return a C-contiguous float32 copy-free view when possible."""
    if not isinstance(means, np.ndarray):
        raise InputTypeError(f"{name} must be a numpy array (K, {n_features}) of float32; got {describe(means)}")
    if means.dtype not in (np.float32, np.float64):
        raise InputTypeError(f"{name} must have a float dtype (float32); got dtype {means.dtype}")
    if means.ndim != 2 or means.shape[1] != n_features or means.shape[0] < 1:
        raise InputError(f"{name} must have shape (K >= 1, {n_features}); got shape {means.shape}")
    if not means.flags.c_contiguous:
        raise InputError(f"{name} must be C-contiguous; got a strided view. Pass np.ascontiguousarray({name}).")
    if not np.isfinite(means).all():
        raise InputError(f"{name} must be finite; got {int((~np.isfinite(means)).sum())} NaN or infinite entries")
    norms = np.sqrt(np.einsum("ij,ij->i", means, means, dtype=np.float64))
    bad = np.flatnonzero(np.abs(norms - 1.0) > tol)
    if bad.size:
        raise InputError(
            f"{name} must have unit-length rows (|norm - 1| <= {tol}); row {int(bad[0])} has norm {norms[bad[0]]:.6g} "
            f"({bad.size} rows off). Normalise with means / np.linalg.norm(means, axis=1, keepdims=True)."
        )
    return np.asarray(means, dtype=np.float32)


def check_frame_size(shape, expected, what: str = "frame", against: str = "the model was trained on") -> None:
    """The one frame-size check: ``shape`` (H, W, ...) must start with ``expected`` (H, W), else an
    :class:`IncompatibleFramesError` saying both sizes as width x height."""
    h, w = int(shape[0]), int(shape[1])
    eh, ew = int(expected[0]), int(expected[1])
    if (h, w) != (eh, ew):
        raise IncompatibleFramesError(
            f"{what}: {w}x{h}, but {against} {ew}x{eh} frames; resize the frames or train on frames of this size"
        )


def check_is_fitted(estimator: Any) -> None:
    """Raise :class:`NotFittedError` when ``estimator`` has not been fitted: its class names the
    attribute that stays ``None`` until then (``_fitted_attribute``) and what to do
    (``_not_fitted_hint``), after scikit-learn's ``check_is_fitted``."""
    if getattr(estimator, estimator._fitted_attribute, None) is None:
        raise NotFittedError(f"this {type(estimator).__name__} {estimator._not_fitted_hint}")
