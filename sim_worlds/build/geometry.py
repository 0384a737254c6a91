"""Geometry helpers the builder, the lifts and the stairs share: orientations as MuJoCo quaternions."""

from __future__ import annotations

import numpy as np

from ..render.backend import check_gl_variable

check_gl_variable()  # a clear error, before mujoco's own on a bad MUJOCO_GL
import mujoco  # noqa: E402


def quat_from_axes(x, y, z) -> np.ndarray:
    """The quaternion of the rotation whose columns are the axes ``x``, ``y``, ``z``."""
    mat = np.column_stack([x, y, z]).astype(np.float64).ravel()
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, mat)
    return q


def wall_quat(normal) -> np.ndarray:
    """The orientation of a wall piece facing ``normal`` (x, y): its x along the wall, z up."""
    nx, ny = normal
    return quat_from_axes((-ny, nx, 0.0), (0.0, 0.0, 1.0), (nx, ny, 0.0))
