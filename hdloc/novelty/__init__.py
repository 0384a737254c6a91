"""Novel objects, moved objects and novel regions (Costello (2011), Ch. V), and the NoveltyMonitor that
learns what it finds."""

from .detectors import MovedObjectDetector, NovelObject, NovelObjectDetector, NoveltyConfig
from .monitor import MONITOR_CONFIG, MonitorConfig, NoveltyMonitor, NoveltyStep
from .regions import NovelRegionDetector, NovelRegionEvent

__all__ = [
    "MONITOR_CONFIG",
    "MonitorConfig",
    "MovedObjectDetector",
    "NovelObject",
    "NovelObjectDetector",
    "NovelRegionDetector",
    "NovelRegionEvent",
    "NoveltyConfig",
    "NoveltyMonitor",
    "NoveltyStep",
]
