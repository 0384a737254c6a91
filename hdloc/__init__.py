"""hdloc: appearance-based indoor location recognition in a 10,000-bin HSV patch space.

A Python implementation of C. Costello, *Location Recognition Using a Very High Dimensional
Feature Space* (Vanderbilt, 2011). The public API is re-exported here; the modules with a
leading underscore are private.
"""

from __future__ import annotations

from ._config import FeatureConfig
from ._errors import (
    HdlocError,
    IncompatibleFramesError,
    MissingDependencyError,
    ModelFormatError,
    NotFittedError,
)
from ._features import FeatureExtractor, PatchFeatures, extract_features
from ._segment import NearestMeanClassifier, image_percept_means, segment_nearest_mean

__version__ = "0.1.0"

__all__ = [
    "FeatureConfig",
    "FeatureExtractor",
    "PatchFeatures",
    "extract_features",
    "NearestMeanClassifier",
    "segment_nearest_mean",
    "image_percept_means",
    "HdlocError",
    "NotFittedError",
    "MissingDependencyError",
    "ModelFormatError",
    "IncompatibleFramesError",
]
