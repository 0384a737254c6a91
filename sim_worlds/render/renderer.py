"""The frame renderer: RGB and segmentation frames of a world's robot camera, through the backend
that :mod:`sim_worlds.render.backend` picks."""

from __future__ import annotations

import numpy as np

from ..errors import SpecError
from .context import OffscreenScene


class FrameRenderer:
    """RGB and segmentation frames of a :class:`~sim_worlds.build.world.World`'s robot camera.

    The render context is created on the first frame (not in ``__init__``), so objects holding a
    renderer can be pickled or forked before rendering; it lives in the thread's shared GL context
    (:mod:`sim_worlds.render.context`), so a further renderer costs little to make.
    """

    def __init__(self, world, width: int = 720, height: int = 480) -> None:
        self.world = world
        self.width, self.height = int(width), int(height)
        self._r = None

    def _renderer(self) -> OffscreenScene:
        if self._r is None:
            m = self.world.model
            m.vis.global_.offwidth = max(m.vis.global_.offwidth, self.width)
            m.vis.global_.offheight = max(m.vis.global_.offheight, self.height)
            self._r = OffscreenScene(m, self.height, self.width)
        return self._r

    def rgb(self) -> np.ndarray:
        r = self._renderer()
        r.update_scene(self.world.data, camera=self.world.cam_id)
        return r.render()

    def segmentation(self, sample: int = 1) -> np.ndarray:
        """``(H, W)`` int32 geom id per pixel, −1 for background (reflections are not drawn);
        ``sample > 1``: ``(H // sample, W // sample)``, the picture a renderer that many times
        smaller would draw, drawn into a corner of this one's buffer (no second GL context).

        The scene is drawn in MuJoCo's id colours (``mjRND_SEGMENT`` and ``mjRND_IDCOLOR``: each
        scene geom in the colour of its index + 1) through the ordinary RGB read, and the colours
        are looked up in a table of the scene's geoms: the same ids as
        ``enable_segmentation_rendering``, without its per-pixel pairs."""
        import mujoco

        r = self._renderer()
        r.update_scene(self.world.data, camera=self.world.cam_id)
        flags = r.scene.flags
        old = flags[mujoco.mjtRndFlag.mjRND_SEGMENT], flags[mujoco.mjtRndFlag.mjRND_IDCOLOR]
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
        try:
            rgb = r.render(self.width // sample, self.height // sample)
        finally:
            flags[mujoco.mjtRndFlag.mjRND_SEGMENT], flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = old
        geom = int(mujoco.mjtObj.mjOBJ_GEOM)
        lut = np.full(r.scene.ngeom + 2, -1, np.int32)  # colour 0: background
        for g in r.scene.geoms[: r.scene.ngeom]:
            if g.segid >= 0 and g.objtype == geom:
                lut[g.segid + 1] = g.objid
        from .segmentation_kernels import decode_ids  # numba only where frames are drawn

        return decode_ids(np.ascontiguousarray(rgb), lut)

    def sampled(self, sample: int) -> SampledRenderer:
        """The segmentation of this renderer's camera at ``1 / sample`` of its size, as a renderer."""
        return SampledRenderer(self, sample)

    def close(self) -> None:
        if self._r is not None:
            self._r.close()
            self._r = None

    def __getstate__(self):
        d = self.__dict__.copy()
        d["_r"] = None
        return d


class SampledRenderer:
    """A :class:`FrameRenderer`'s segmentation ``sample`` times smaller (``width`` and ``height``
    are the small picture's), drawn with that renderer's GL context and scene. Closing it leaves
    the frame renderer open: the frame renderer owns the context."""

    def __init__(self, frames: FrameRenderer, sample: int) -> None:
        if sample < 1 or frames.width % sample or frames.height % sample:
            raise SpecError(f"sample must divide the frame size {frames.width}x{frames.height}; got {sample}")
        self.frames, self.sample = frames, int(sample)
        self.width, self.height = frames.width // sample, frames.height // sample

    def segmentation(self) -> np.ndarray:
        return self.frames.segmentation(self.sample)

    def close(self) -> None:
        pass
