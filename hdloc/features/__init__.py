"""Patch features: sparse, unit-length 10,000-bin HSV histograms of 15-pixel patches (Costello (2011),
Ch. IV §III.A–B)."""

from .extract import FeatureExtractor, PatchFeatures, extract_features

__all__ = ["FeatureExtractor", "PatchFeatures", "extract_features"]
