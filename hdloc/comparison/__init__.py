"""What hdloc is compared with: the thesis's earlier methods (Ch. III and VI) and the baselines
(global HSV histogram, ORB bag of words, SeqSLAM-style sequences)."""

from .baselines import GlobalHistogram, OrbBagOfWords, SeqSLAM
from .earlier import ExactNearestNeighbour, LabelledVectors, SearchTree, auto_cuts, hunter_thinning, mst_clusters

__all__ = [
    "GlobalHistogram",
    "OrbBagOfWords",
    "SeqSLAM",
    "ExactNearestNeighbour",
    "LabelledVectors",
    "SearchTree",
    "auto_cuts",
    "hunter_thinning",
    "mst_clusters",
]
