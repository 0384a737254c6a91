"""Scoring: accuracy per hallway, region and border scores, novelty judging, correspondence between two
traversals (recall@K, PR AUC); the report's tables and pictures live in ``report`` and
``experiment_report`` (matplotlib, imported only there)."""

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
