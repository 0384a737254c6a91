"""Nearest remembered patches and frames (``PatchMemory``, ``FrameMemory``, ``FrameTracker``)."""

from . import memory as _memory
from .memory import FrameMatch, FrameMemory, FrameTracker, PatchMemory, bright_cells

__all__ = ["FrameMatch", "FrameMemory", "FrameTracker", "PatchMemory", "bright_cells", "set_search_threads"]


def set_search_threads(n: int) -> int:
    """Threads of the exact nearest-patch search (default: 2, or 1 on a one-core machine);
    returns the previous number. Results do not depend on it."""
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ValueError(f"set_search_threads: n must be an int >= 1; got {n!r}")
    prev, _memory.SEARCH_THREADS = _memory.SEARCH_THREADS, n
    return prev
