"""Scoring, metrics only: accuracy per hallway, region and border scores, novelty judging,
correspondence between two traversals (recall@K, PR AUC). The reports' tables and pictures are in
:mod:`hdloc.studies.reports`."""

from .metrics import (
    accuracy_table,
    border_scores,
    confusion_matrix,
    map_regions,
    novel_region_scores,
    novel_stretches,
    region_purity,
    true_transitions,
)

__all__ = [
    "accuracy_table",
    "border_scores",
    "confusion_matrix",
    "map_regions",
    "novel_region_scores",
    "novel_stretches",
    "region_purity",
    "true_transitions",
]
