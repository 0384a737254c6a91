"""Many experiments at once: every (world, training day, test day, seed) cell of a grid as a Ray task.

A cell renders its two tours (or finds them in the tour cache, keyed by the hash of their
``TourSpec``), trains each method on the training tour, scores it on the test tour and returns one
row of metrics (:mod:`hdloc.studies.sweep.cells`). :func:`run_sweep` runs the cells on a local Ray instance
(or joins a cluster with ``address``), writes each finished row at once (a temporary file, then
renamed), so a sweep that is interrupted and started again runs only the cells it had not
finished, and writes ``results.csv``, ``summary.json`` and a report with pictures
(:mod:`hdloc.studies.sweep.runner`). Ray is an optional extra: ``pip install -e ".[scale]"``.
"""

from .cells import (
    DEFAULT_METHODS,
    METHODS,
    Cell,
    SweepConfig,
    cached_tour,
    cell_file,
    parse_days,
    parse_worlds,
    run_cell,
    tour_path,
    tour_specs,
)
from .conditions import CONDITIONS, parse_conditions
from .runner import run_sweep

__all__ = [
    "CONDITIONS",
    "parse_conditions",
    "DEFAULT_METHODS",
    "METHODS",
    "Cell",
    "SweepConfig",
    "cached_tour",
    "cell_file",
    "parse_days",
    "parse_worlds",
    "run_cell",
    "run_sweep",
    "tour_path",
    "tour_specs",
]
