"""The numba kernel behind :meth:`sim_worlds.render.camera.Camera.apply`: a frame's gains, noise, rounding
and clipping in one pass over its pixels, with numpy's float32 arithmetic step for step (the same
bytes as the array expressions it replaced, at a fraction of their memory traffic)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def develop(frame, gains, noise, sigma, out):  # pragma: no cover - compiled
    """``out = clip(round(x + noise · sigma · sqrt(clip(x, 0, 255) / 127.5 + 1/9)), 0, 255)`` with
    ``x = frame · gains[c]`` (float32; ``gains`` per channel, white balance and exposure together,
    applied one after the other as the camera does), for a uint8 ``(H, W, 3)`` frame; ``noise`` the
    frame's standard normal draws, flat (empty: no noise)."""
    h, w, _ = frame.shape
    third = np.float32(1.0 / 9.0)
    half = np.float32(127.5)
    for i in range(h):
        for j in range(w):
            for c in range(3):
                x = np.float32(frame[i, j, c]) * gains[0, c]
                x = x * gains[1, c]
                if noise.size:
                    lvl = min(max(x, np.float32(0.0)), np.float32(255.0)) / half
                    s = sigma * np.sqrt(lvl + third)
                    x = x + noise[(i * w + j) * 3 + c] * s
                out[i, j, c] = np.uint8(min(max(np.rint(x), np.float32(0.0)), np.float32(255.0)))
