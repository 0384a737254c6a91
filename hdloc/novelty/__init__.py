"""Novel objects, moved objects and novel regions (Costello (2011), Ch. V), and the NoveltyMonitor that
learns what it finds."""

from .detectors import (
    MovedObjectDetector,
    NovelObject,
    NovelObjectDetector,
    NovelRegionDetector,
    NovelRegionEvent,
    NoveltyConfig,
)
from .monitor import NoveltyMonitor, NoveltyStep

__all__ = [
    "MovedObjectDetector",
    "NovelObject",
    "NovelObjectDetector",
    "NovelRegionDetector",
    "NovelRegionEvent",
    "NoveltyConfig",
    "NoveltyMonitor",
    "NoveltyStep",
]
