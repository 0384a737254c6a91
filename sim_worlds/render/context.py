"""One OpenGL context per thread, shared by every renderer drawn in that thread.

On Mesa's software GL, a new GL context pays for the driver's first textures (uploaded with mipmaps)
before its first world's frame, several times what a further world's MuJoCo render context costs in a
context that has drawn before (docs/performance.md). A tour generator or an environment made per test,
per episode or per level therefore pays that once per thread, not once per renderer. Each
:class:`OffscreenScene` keeps its own MuJoCo render context (its textures, its offscreen buffer) and
binds it before it draws; the pixels are those of ``mujoco.Renderer``.

A renderer draws in the thread that made it (as a ``mujoco.Renderer`` does); after a fork the
child makes contexts of its own.
"""

from __future__ import annotations

import contextlib
import os
import threading

import numpy as np

from ..errors import SpecError
from .backend import ensure_backend

_local = threading.local()


def shared_context():
    """This thread's GL context (made on first use, and again in a forked child), made current."""
    ctx = getattr(_local, "context", None)
    if ctx is None or _local.pid != os.getpid():
        ensure_backend()
        from mujoco.rendering.classic import gl_context

        ctx = gl_context.GLContext(16, 16)  # the size of a default framebuffer MuJoCo never draws to
        _local.context, _local.pid = ctx, os.getpid()
    ctx.make_current()
    return ctx


class OffscreenScene:
    """A model's scene drawn offscreen in this thread's shared GL context — ``mujoco.Renderer``'s RGB
    path (``mjv_updateScene``, ``mjr_render``, ``mjr_readPixels``, the rows flipped) through public
    MuJoCo calls, with the viewport as an argument."""

    def __init__(self, model, height: int, width: int, max_geom: int = 10000) -> None:
        import mujoco

        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise SpecError(f"{width}x{height} exceeds the model's offscreen buffer (vis.global_.offwidth/offheight)")
        self.model, self.width, self.height = model, int(width), int(height)
        self.scene = mujoco.MjvScene(model=model, maxgeom=max_geom)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._context, self._pid = shared_context(), os.getpid()
        self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._mjr)

    def update_scene(self, data, camera: int) -> None:
        import mujoco

        self._camera.fixedcamid = int(camera)
        if camera == -1:  # as mujoco.Renderer: the model's default free camera
            self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
            mujoco.mjv_defaultFreeCamera(self.model, self._camera)
        mujoco.mjv_updateScene(
            self.model, data, self._option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL.value, self.scene
        )

    def render(self, width: int | None = None, height: int | None = None) -> np.ndarray:
        """``(height, width, 3)`` uint8 RGB of the scene drawn into the viewport at the buffer's
        corner (by default the whole ``self.width × self.height``)."""
        import mujoco

        if self._mjr is None:
            raise RuntimeError("render cannot be called after close")
        w, h = self.width if width is None else int(width), self.height if height is None else int(height)
        rect = mujoco.MjrRect(0, 0, w, h)
        self._context.make_current()
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._mjr)  # this scene's buffer
        mujoco.mjr_render(rect, self.scene, self._mjr)
        out = np.empty((h, w, 3), np.uint8)
        mujoco.mjr_readPixels(out, None, rect, self._mjr)
        return np.ascontiguousarray(out[::-1])

    def close(self) -> None:
        """Free this scene's render context (the shared GL context stays for the next one)."""
        mjr, self._mjr = self._mjr, None
        if mjr is not None and self._pid == os.getpid():
            self._context.make_current()
            mjr.free()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # at interpreter exit the GL library may be gone
            self.close()
