"""Percept blobs, their tracks, reflections of distant lights and the behaviour classes of percept blobs
(Costello (2011), Ch. V §III)."""

from .blobs import (
    PERCEPT_CLASSES,
    Blob,
    BlobTracker,
    PerceptClassifier,
    ReflectionDetector,
    Track,
    bright_percepts,
    extract_blobs,
)

__all__ = [
    "PERCEPT_CLASSES",
    "Blob",
    "BlobTracker",
    "PerceptClassifier",
    "ReflectionDetector",
    "Track",
    "bright_percepts",
    "extract_blobs",
]
