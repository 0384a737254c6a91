"""hdloc: appearance-based indoor location recognition in a 10,000-bin HSV patch space.

A Python implementation of C. Costello, *Location Recognition Using a Very High Dimensional
Feature Space* (Vanderbilt, 2011). The public API is re-exported here; the modules with a
leading underscore are private.
"""

from __future__ import annotations

from ._core.errors import (
    HdlocError,
    IncompatibleFramesError,
    MissingDependencyError,
    ModelFormatError,
    NotFittedError,
)
from .comparison.earlier import (
    ExactNearestNeighbour,
    LabelledVectors,
    SearchTree,
    auto_cuts,
    hunter_thinning,
    mst_clusters,
)
from .config import FeatureConfig, LocationConfig, PerceptConfig, PlaceConfig, RecognitionConfig, RegionConfig
from .features.extract import FeatureExtractor, PatchFeatures, extract_features
from .memory.memory import FrameMatch, FrameMemory, FrameTracker, PatchMemory, bright_cells
from .novelty.detectors import (
    MovedObjectDetector,
    NovelObject,
    NovelObjectDetector,
    NovelRegionDetector,
    NovelRegionEvent,
    NoveltyConfig,
)
from .novelty.monitor import NoveltyMonitor, NoveltyStep
from .percepts.learning import kmeans_sparse, learn_percepts, prune_and_merge, thin_frame
from .percepts.segment import NearestMeanClassifier, image_percept_means, segment_nearest_mean
from .recognition.model import LocationModel, Recognition, load_model
from .recognition.places import GreyFootageWarning, PlaceMatch, PlaceRecognizer, load_places
from .recognition.streaming import StreamingRecognizer
from .recognition.training import train_location_model
from .reflections.blobs import (
    PERCEPT_CLASSES,
    Blob,
    BlobTracker,
    PerceptClassifier,
    ReflectionDetector,
    Track,
    bright_percepts,
    extract_blobs,
)
from .regions.change import chamfer_distance, discover_regions, find_borders, perceptual_change
from .regions.splits import SplitCandidate, find_split_candidates

__version__ = "0.1.0"

__all__ = [
    "PlaceConfig",
    "PlaceRecognizer",
    "PlaceMatch",
    "load_places",
    "GreyFootageWarning",
    "FeatureConfig",
    "PerceptConfig",
    "RegionConfig",
    "RecognitionConfig",
    "LocationConfig",
    "LocationModel",
    "Recognition",
    "StreamingRecognizer",
    "train_location_model",
    "load_model",
    "NoveltyConfig",
    "NovelObject",
    "NovelObjectDetector",
    "PatchMemory",
    "FrameMemory",
    "FrameMatch",
    "FrameTracker",
    "bright_cells",
    "MovedObjectDetector",
    "NovelRegionDetector",
    "NovelRegionEvent",
    "NoveltyMonitor",
    "NoveltyStep",
    "SplitCandidate",
    "find_split_candidates",
    "Blob",
    "extract_blobs",
    "BlobTracker",
    "Track",
    "ReflectionDetector",
    "bright_percepts",
    "PerceptClassifier",
    "PERCEPT_CLASSES",
    "LabelledVectors",
    "ExactNearestNeighbour",
    "SearchTree",
    "mst_clusters",
    "auto_cuts",
    "hunter_thinning",
    "thin_frame",
    "kmeans_sparse",
    "prune_and_merge",
    "learn_percepts",
    "chamfer_distance",
    "perceptual_change",
    "find_borders",
    "discover_regions",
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
