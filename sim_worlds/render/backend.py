"""The one module that owns the render backend (after ``dm_control/_render``).

``MUJOCO_GL`` picks the backend (``egl`` by default, ``osmesa`` as fallback). Library code
never writes ``os.environ`` at import: :func:`ensure_backend` sets it only when a frame is
first asked for and nothing was chosen, tries each backend in order, logs why each failed,
and raises with the package to install when none works.
"""

from __future__ import annotations

import logging
import os

log = logging.getLogger(__name__)

ALLOWED = ("egl", "osmesa", "glfw")
_INSTALL = {
    "egl": "the EGL and Mesa libraries (Debian: apt-get install -y libegl1 libgl1-mesa-dri)",
    "osmesa": "OSMesa (Debian: apt-get install -y libosmesa6)",
    "glfw": "a display and GLFW (pip install glfw)",
}
_checked: str | None = None


class RenderBackendError(RuntimeError):
    """No OpenGL backend could create an offscreen context."""


def check_gl_variable() -> None:
    """Raise :class:`RenderBackendError` now if ``MUJOCO_GL`` names no backend (importing mujoco
    would otherwise fail with a bare ``RuntimeError``)."""
    chosen = os.environ.get("MUJOCO_GL")
    if chosen is not None and chosen.lower() not in ALLOWED:
        raise RenderBackendError(f"MUJOCO_GL={chosen!r} is not one of {ALLOWED}; unset it or pick one of those")


def _probe(backend: str):
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        from mujoco.glfw import GLContext
    ctx = GLContext(16, 16)
    ctx.make_current()
    ctx.free()
    return GLContext


def ensure_backend() -> str:
    """Pick and check the backend once per process; return its name."""
    global _checked
    if _checked is not None:
        return _checked
    check_gl_variable()
    chosen = os.environ.get("MUJOCO_GL")
    order = [chosen.lower()] if chosen else ["egl", "osmesa"]
    errors = []
    for backend in order:
        if not chosen:
            # must be set before mujoco.Renderer's first import of its GL module
            os.environ["MUJOCO_GL"] = backend
            os.environ.setdefault("PYOPENGL_PLATFORM", backend)
        try:
            cls = _probe(backend)
        except Exception as exc:  # noqa: BLE001 - every failure is reported below
            log.warning("render backend %s failed: %s", backend, exc)
            errors.append(f"{backend}: {exc} (needs {_INSTALL[backend]})")
            if not chosen:
                os.environ.pop("MUJOCO_GL", None)
            continue
        # mujoco picks its GL class when it is first imported; point its Renderer at ours
        from mujoco.rendering.classic import gl_context

        gl_context.GLContext = cls
        _checked = backend
        log.info("render backend: %s", backend)
        return backend
    raise RenderBackendError("no MuJoCo render backend works here:\n  " + "\n  ".join(errors))
