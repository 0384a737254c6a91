"""Drawing frames: the backend selection (the one owner of ``MUJOCO_GL``), the frame renderer with
its segmentation pass, and the camera model (ideal or robot-like)."""

from .backend import ALLOWED, RenderBackendError, check_gl_variable, ensure_backend
from .renderer import FrameRenderer, SampledRenderer

__all__ = ["ALLOWED", "RenderBackendError", "check_gl_variable", "ensure_backend", "FrameRenderer", "SampledRenderer"]
