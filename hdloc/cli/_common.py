"""What the commands share, re-exported from where it lives (``hdloc.studies.outputs``,
``hdloc.studies.tours``, ``hdloc.evaluation.metrics``), and the per-hallway table they print."""

from __future__ import annotations

from ..evaluation.metrics import region_mapping
from ..studies.outputs import MANIFEST, METRICS_VERSION, OutputDir, check_distinct_outputs, check_new_file, write_json
from ..studies.tours import check_size, frame_size, open_tour
from ..studies.tours import sim_worlds as _sim

__all__ = [
    "METRICS_VERSION",
    "MANIFEST",
    "OutputDir",
    "check_distinct_outputs",
    "check_new_file",
    "open_tour",
    "region_mapping",
    "write_json",
    "check_size",
    "frame_size",
    "_sim",
    "print_table",
]


def print_table(title: str, table: dict, by: str) -> None:
    print(f"\n{title}")
    print(f"{by:<16} {'frames':>7} {'% correct':>10}")
    for name, e in table["per_label"].items():
        print(f"{name:<16} {e['frames']:>7} {100 * e['accuracy']:>9.1f}%")
    print(f"{'overall':<16} {sum(e['frames'] for e in table['per_label'].values()):>7} {100 * table['overall']:>9.1f}%")
    print(f"{'macro average':<16} {'':>7} {100 * table['macro']:>9.1f}%")
