"""Local regions: the perceptual-change curve and its borders (Costello (2011), Ch. IV §III.H, eq. 4.3/4.4),
and regions that should be two."""

from .change import Regions, chamfer_distance, discover_regions, find_borders, perceptual_change
from .splits import SplitCandidate, find_split_candidates

__all__ = [
    "Regions",
    "chamfer_distance",
    "discover_regions",
    "find_borders",
    "perceptual_change",
    "SplitCandidate",
    "find_split_candidates",
]
