"""Nearest remembered patches (``PatchMemory``) and frames (``FrameMemory``, ``FrameTracker``)."""

from .frames import FrameMatch, FrameMemory, FrameTracker, bright_cells
from .patches import FOLDED_FEATURES, IndexConfig, PatchMemory, set_search_threads

__all__ = [
    "FOLDED_FEATURES",
    "FrameMatch",
    "FrameMemory",
    "FrameTracker",
    "IndexConfig",
    "PatchMemory",
    "bright_cells",
    "set_search_threads",
]
