"""hdloc: appearance-based indoor location recognition in a 10,000-bin HSV patch space.
A Python implementation of C. Costello, *Location Recognition Using a Very High Dimensional
Feature Space* (Vanderbilt, 2011).

This module names the workflow: train or load a model (:func:`train_location_model`,
:func:`load_model`), recognise places (:class:`PlaceRecognizer`, ``LocationModel.stream``),
notice what is new (:class:`NoveltyMonitor`), the settings and the errors. Each stage's own API
is public in its subpackage, in the order data flows: ``hdloc.features``, ``percepts``,
``regions``, ``recognition``, ``memory``, ``novelty``, ``reflections``, ``comparison``,
``evaluation``. Modules with a leading underscore are private.
"""

from __future__ import annotations

import importlib
import importlib.abc
import sys

from ._core.threads import set_threads
from .config import FeatureConfig, LocationConfig, PerceptConfig, PlaceConfig, RecognitionConfig, RegionConfig
from .errors import (
    HdlocError,
    IncompatibleFramesError,
    InputError,
    InputTypeError,
    MissingDependencyError,
    ModelFormatError,
    NotFittedError,
)
from .features import PatchFeatures, extract_features
from .novelty import MonitorConfig, NoveltyConfig, NoveltyMonitor, NoveltyStep
from .recognition import RENAMED as _RENAMED  # functions of earlier releases now a method (for one release)
from .recognition import (
    GreyFootageWarning,
    LocationModel,
    PlaceMatch,
    PlaceRecognizer,
    Recognition,
    StreamingRecognizer,
    load_model,
    train_location_model,
)

__version__ = "0.1.0"

__all__ = [
    "train_location_model",
    "load_model",
    "LocationModel",
    "Recognition",
    "StreamingRecognizer",
    "PlaceRecognizer",
    "PlaceMatch",
    "GreyFootageWarning",
    "NoveltyMonitor",
    "NoveltyStep",
    "extract_features",
    "PatchFeatures",
    "FeatureConfig",
    "PerceptConfig",
    "RegionConfig",
    "RecognitionConfig",
    "LocationConfig",
    "PlaceConfig",
    "NoveltyConfig",
    "MonitorConfig",
    "HdlocError",
    "ModelFormatError",
    "IncompatibleFramesError",
    "NotFittedError",
    "MissingDependencyError",
    "InputError",
    "InputTypeError",
    "set_threads",
]

# Names that earlier releases also offered here and whose home is a subpackage: ``hdloc.FrameMemory``
# fails with a message naming ``hdloc.memory.FrameMemory`` (for one release).
_MOVED = {
    "Blob": "reflections",
    "BlobTracker": "reflections",
    "ExactNearestNeighbour": "comparison",
    "FeatureExtractor": "features",
    "FrameMatch": "memory",
    "FrameMemory": "memory",
    "FrameTracker": "memory",
    "LabelledVectors": "comparison",
    "MovedObjectDetector": "novelty",
    "NearestMeanClassifier": "percepts",
    "NovelObject": "novelty",
    "NovelObjectDetector": "novelty",
    "NovelRegionDetector": "novelty",
    "NovelRegionEvent": "novelty",
    "PERCEPT_CLASSES": "reflections",
    "PatchMemory": "memory",
    "PerceptClassifier": "reflections",
    "ReflectionDetector": "reflections",
    "SearchTree": "comparison",
    "SplitCandidate": "regions",
    "Track": "reflections",
    "auto_cuts": "comparison",
    "bright_cells": "memory",
    "bright_percepts": "reflections",
    "chamfer_distance": "regions",
    "discover_regions": "regions",
    "extract_blobs": "reflections",
    "find_borders": "regions",
    "find_split_candidates": "regions",
    "hunter_thinning": "comparison",
    "image_percept_means": "percepts",
    "kmeans_sparse": "percepts",
    "learn_percepts": "percepts",
    "mst_clusters": "comparison",
    "perceptual_change": "regions",
    "prune_and_merge": "percepts",
    "segment_nearest_mean": "percepts",
    "thin_frame": "percepts",
}


#: modules of earlier releases that moved into the studies room; importing one fails naming its new
#: home (for one release)
MOVED_MODULES = {
    "hdloc.experiment": "hdloc.studies.experiment",
    "hdloc.sweep": "hdloc.studies.sweep",
    "hdloc.evaluation.report": "hdloc.studies.reports.plots",
    "hdloc.evaluation.experiment_report": "hdloc.studies.reports.experiment",
    "hdloc.evaluation.sweep_report": "hdloc.studies.reports.sweep",
}


class _MovedModules(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        for old, new in MOVED_MODULES.items():
            if fullname == old or fullname.startswith(old + "."):
                raise ModuleNotFoundError(f"{fullname} moved to {new}{fullname[len(old) :]}", name=fullname)
        return None


if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
    sys.meta_path.insert(0, _MovedModules())

_SUBPACKAGES = ("features", "percepts", "regions", "recognition", "memory", "novelty", "reflections", "comparison")


def __getattr__(name: str):
    if name in _SUBPACKAGES or name == "evaluation":
        return importlib.import_module(f".{name}", __name__)
    if f"hdloc.{name}" in MOVED_MODULES:
        raise AttributeError(f"hdloc.{name} moved to {MOVED_MODULES[f'hdloc.{name}']}")
    if name in _RENAMED:
        raise AttributeError(f"hdloc.{name} is now hdloc.{_RENAMED[name]}", name=name)
    home = _MOVED.get(name)
    if home is not None:
        raise AttributeError(f"hdloc.{name} is hdloc.{home}.{name}: import it from there")
    raise AttributeError(f"module 'hdloc' has no attribute {name!r}")
