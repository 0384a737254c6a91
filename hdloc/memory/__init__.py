"""Nearest remembered patches (``PatchMemory``) and frames (``FrameMemory``, ``FrameTracker``)."""

from .frames import FrameMatch, FrameMemory, FrameTracker, bright_cells
from .patches import FOLDED_FEATURES, IndexConfig, PatchMemory

__all__ = [
    "FOLDED_FEATURES",
    "FrameMatch",
    "FrameMemory",
    "FrameTracker",
    "IndexConfig",
    "PatchMemory",
    "bright_cells",
]


def __getattr__(name: str):
    if name == "set_search_threads":  # an earlier release's setter (for one release)
        raise AttributeError("hdloc.memory.set_search_threads is hdloc.set_threads: one setting for every kernel")
    raise AttributeError(f"module 'hdloc.memory' has no attribute {name!r}")
