import naive
import numpy as np
import pytest
from conftest import blocky_frame

from hdloc import extract_features
from hdloc.percepts import NearestMeanClassifier, image_percept_means, segment_nearest_mean


def random_means(rng, k, d=10_000, support=None):
    m = np.zeros((k, d), np.float32)
    for i in range(k):
        idx = rng.choice(support if support is not None else d, size=40, replace=False)
        m[i, idx] = rng.random(40)
    return (m / np.linalg.norm(m, axis=1, keepdims=True)).astype(np.float32)


def means_from_frame(rng, feats, k):
    """Means made of real patches plus noise, so that labels are not trivial."""
    dense = feats.to_dense()
    pick = rng.choice(dense.shape[0], size=k, replace=False)
    m = dense[pick] + 0.05 * rng.random((k, dense.shape[1])) * (dense[pick] > 0)
    return (m / np.linalg.norm(m, axis=1, keepdims=True)).astype(np.float32)


@pytest.mark.parametrize("k", [1, 3, 18, 108])
def test_matches_reference(rng, k):
    frame = blocky_frame(rng, 120, 160, n_colours=12)
    f = extract_features(frame)
    means = (
        means_from_frame(rng, f, min(k, f.n_patches)) if k <= 18 else random_means(rng, k, support=np.unique(f.indices))
    )
    labels, dist = segment_nearest_mean(f, means)
    ref_labels, ref_dist = naive.nearest_mean(f.to_dense(), means)
    assert labels.shape == dist.shape == f.grid_shape
    assert labels.dtype == np.int32 and dist.dtype == np.float32
    np.testing.assert_array_equal(labels.ravel(), ref_labels)
    np.testing.assert_allclose(dist.ravel(), ref_dist, atol=1e-5)


def test_hand_made_two_means():
    frame = np.zeros((15, 30, 3), np.uint8)
    frame[:, :15] = (255, 0, 0)
    frame[:, 15:] = (0, 255, 0)
    from hdloc import FeatureConfig

    f = extract_features(frame, FeatureConfig(hop=15))
    means = np.zeros((2, 10_000), np.float32)
    means[0, 3399] = 1.0  # green
    means[1, 99] = 1.0  # red
    labels, dist = segment_nearest_mean(f, means)
    assert labels.tolist() == [[1, 0]]
    np.testing.assert_allclose(dist, 0.0, atol=1e-6)
    means2 = np.zeros((1, 10_000), np.float32)
    means2[0, 5] = 1.0  # overlaps neither: distance sqrt(2)
    _, d2 = segment_nearest_mean(f, means2)
    np.testing.assert_allclose(d2, np.sqrt(2), atol=1e-6)


def test_classifier_reuse_equals_function(rng):
    f = extract_features(blocky_frame(rng))
    means = means_from_frame(rng, f, 5)
    clf = NearestMeanClassifier(means)
    a = clf.segment(f)
    b = segment_nearest_mean(f, means)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_image_percept_means_match_reference(rng):
    f = extract_features(blocky_frame(rng))
    means = means_from_frame(rng, f, 6)
    labels, _ = segment_nearest_mean(f, means)
    got, counts = image_percept_means(f, labels, 6)
    ref = naive.image_percept_means(f.to_dense(), labels.ravel(), 6)
    np.testing.assert_allclose(got, ref, atol=1e-5)
    assert counts.sum() == f.n_patches
    assert np.array_equal(counts, np.bincount(labels.ravel(), minlength=6))


@pytest.mark.parametrize(
    "means, exc, match",
    [
        (np.ones((3, 10_000), np.int32), TypeError, "float"),
        (np.ones((3, 500), np.float32) / np.sqrt(500), ValueError, "dimensions but the means have 500"),
        (np.ones((3, 10_000), np.float32), ValueError, "unit-length"),
        (np.full((3, 10_000), np.nan, np.float32), ValueError, "finite"),
        (np.asfortranarray(np.eye(3, 10_000, dtype=np.float32)), ValueError, "C-contiguous"),
        ("means", TypeError, "numpy array"),
    ],
)
def test_bad_means(means, exc, match):
    f = extract_features(np.zeros((15, 15, 3), np.uint8))
    with pytest.raises(exc, match=match):
        segment_nearest_mean(f, means)


def test_bad_features_and_labels(rng):
    means = np.eye(2, 10_000, dtype=np.float32)
    with pytest.raises(TypeError, match="PatchFeatures"):
        segment_nearest_mean(np.zeros((3, 10_000)), means)
    f = extract_features(np.zeros((15, 15, 3), np.uint8))
    with pytest.raises(ValueError, match="one entry per patch"):
        image_percept_means(f, np.zeros(5, int), 2)
    with pytest.raises(ValueError, match=r"lie in \[0, 2\)"):
        image_percept_means(f, np.array([3]), 2)
