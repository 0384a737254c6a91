"""A camera like a real robot's, applied to every rendered frame: auto white balance that is never
quite right, auto exposure, sensor noise and JPEG compression. ``ideal`` leaves the rendered
picture as it is.

Every effect is a function of the tour's seed and the frame's index only, so a tour resumed half
way gives the same bytes as one written in one go.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import SpecError


@dataclass(frozen=True)
class CameraModel:
    """What the camera does to a rendered frame.

    white_balance : float
        Auto white balance error: per-channel gains ``exp(e)`` with ``e`` drifting slowly along
        the tour (amplitude, in natural-log units; 0.06 is about ±6%).
    exposure : bool
        Auto exposure: a global gain pulls the frame's mean level part of the way
        (``exposure_strength``) to ``exposure_target`` (in [0, 1]).
    noise : float
        Sensor noise: Gaussian, standard deviation ``noise`` 8-bit levels at mid grey, growing with
        the square root of the level (shot noise) over a read-noise floor of a third of it.
    jpeg : int or None
        JPEG quality the frame is stored at (4:2:0 chroma, OpenCV's encoder); ``None``: none.
    grey : bool
        A monochrome picture (luminance in all three channels), as many robot cameras switch to at
        night; after the noise, so the noise is the luminance's.
    blur : float
        Motion blur of a long exposure: a horizontal box of ``blur`` pixels at 720 pixels' width
        (scaled with the frame's width), before the gains and the noise.
    """

    white_balance: float = 0.0
    exposure: bool = False
    exposure_target: float = 0.45
    exposure_strength: float = 0.7
    noise: float = 0.0
    jpeg: int | None = None
    grey: bool = False
    blur: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.grey, bool):
            raise SpecError(f"CameraModel.grey must be True or False; got {self.grey!r}")
        for name in ("white_balance", "noise", "blur"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not 0 <= v < 1e3:
                raise SpecError(f"CameraModel.{name} must be a number >= 0; got {v!r}")
        if self.jpeg is not None and (not isinstance(self.jpeg, int) or not 1 <= self.jpeg <= 100):
            raise SpecError(f"CameraModel.jpeg must be None or an int in [1, 100]; got {self.jpeg!r}")

    @property
    def ideal(self) -> bool:
        return (
            self.white_balance == 0
            and not self.exposure
            and self.noise == 0
            and self.jpeg is None
            and not self.grey
            and self.blur == 0
        )


CAMERAS = {
    "ideal": CameraModel(),
    "robot": CameraModel(white_balance=0.06, exposure=True, noise=3.0, jpeg=80),
    # a robot camera at night: monochrome, auto exposure at high gain (about five times the robot camera's noise),
    # a long exposure's motion blur
    "night": CameraModel(exposure=True, exposure_strength=0.9, noise=16.0, jpeg=80, grey=True, blur=6.0),
}


def get_camera(name: str) -> CameraModel:
    if name not in CAMERAS:
        raise SpecError(f"unknown camera {name!r}; choose one of {sorted(CAMERAS)}")
    return CAMERAS[name]


class Camera:
    """A :class:`CameraModel` on one tour (``seed``): ``apply(frame, i)`` gives frame ``i`` as
    that camera stores it."""

    def __init__(self, model: CameraModel, seed: int) -> None:
        self.model = model
        self.seed = int(seed)
        rng = np.random.default_rng([self.seed, 0xCA3E])
        # white balance error per channel: a sum of three slow sinusoids (periods 150-900 frames)
        self._freq = rng.uniform(1 / 900, 1 / 150, (3, 3))
        self._phase = rng.uniform(0, 2 * np.pi, (3, 3))
        self._amp = rng.normal(0, 1, (3, 3)) / np.sqrt(3)

    def gains(self, i: int) -> np.ndarray:
        """The white balance gains (R, G, B) at frame ``i``."""
        e = (self._amp * np.sin(2 * np.pi * self._freq * i + self._phase)).sum(1) * self.model.white_balance
        return np.exp(e - e.mean())

    def apply(self, frame: np.ndarray, i: int) -> np.ndarray:
        m = self.model
        if m.ideal:
            return frame
        from .camera_kernels import develop

        frame = np.ascontiguousarray(frame, np.uint8)
        if m.blur > 0:
            n = max(1, round(m.blur * frame.shape[1] / 720))
            if n > 1:
                frame = cv2.blur(frame, (n, 1), borderType=cv2.BORDER_REPLICATE)
        gains = np.ones((2, 3), np.float32)  # white balance, then exposure
        if m.white_balance > 0:
            gains[0] = self.gains(i).astype(np.float32)
        if m.exposure:
            mean = float((frame.astype(np.float32) * gains[0]).mean()) / 255.0  # as numpy sums it
            if mean > 1e-3:
                gains[1] = np.float32((m.exposure_target / mean) ** m.exposure_strength)
        noise = np.zeros(0, np.float32)
        if m.noise > 0:
            rng = np.random.default_rng([self.seed, 0x0015E, int(i)])
            noise = rng.standard_normal(frame.shape, dtype=np.float32).ravel()
        out = np.empty(frame.shape, np.uint8)
        develop(frame, gains, noise, np.float32(m.noise), out)
        if m.grey:
            out = np.ascontiguousarray(np.repeat(cv2.cvtColor(out, cv2.COLOR_RGB2GRAY)[..., None], 3, axis=2))
        if m.jpeg is not None:
            ok, buf = cv2.imencode(".jpg", cv2.cvtColor(out, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, m.jpeg])
            out = np.ascontiguousarray(cv2.cvtColor(cv2.imdecode(buf, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB))
        return out
