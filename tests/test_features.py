import naive
import numpy as np
import pytest
from conftest import blocky_frame

import hdloc
from hdloc import FeatureConfig, extract_features


def test_seed_resolution_gives_47_by_71_grid():
    frame = np.zeros((480, 720, 3), np.uint8)
    f = extract_features(frame)
    assert f.grid_shape == (47, 71)
    assert f.n_patches == 3337
    assert f.n_features == 10_000
    # a uniform black frame: every patch is one bin (h=0, s=0, v=0) with value 1
    assert np.all(np.diff(f.indptr) == 1)
    assert np.all(f.indices == 0)
    np.testing.assert_allclose(f.values, 1.0)


@pytest.mark.parametrize("achro", [None, 0.15])
def test_matches_numpy_reference_on_blocky_and_random_frames(rng, achro):
    cfg = FeatureConfig(achromatic_saturation=achro)
    for frame in (blocky_frame(rng, 65, 95), rng.integers(0, 256, (45, 55, 3), dtype=np.uint8)):
        got = extract_features(frame, cfg)
        ref = naive.patch_features_dense(frame, achromatic_saturation=achro)
        assert got.grid_shape == ((frame.shape[0] - 15) // 10 + 1, (frame.shape[1] - 15) // 10 + 1)
        np.testing.assert_allclose(got.to_dense(), ref, atol=1e-6)
        # rows are sorted and unit length
        for q in range(got.n_patches):
            idx, val = got.patch(q)
            assert np.all(np.diff(idx) > 0)
            assert abs(np.linalg.norm(val) - 1) < 1e-5


def test_bin_formula_on_hand_made_pixels():
    # pure red: H=0, S=1, V=1 -> h_bin 0, s_bin 9, v_bin 9 -> 99
    # pure green: H=1/3 -> floor(85/255*100)=33 -> 3300 + 99
    frame = np.zeros((15, 30, 3), np.uint8)
    frame[:, :15] = (255, 0, 0)
    frame[:, 15:] = (0, 255, 0)
    f = extract_features(frame, FeatureConfig(hop=15))
    assert f.grid_shape == (1, 2)
    assert f.patch(0)[0].tolist() == [99]
    assert f.patch(1)[0].tolist() == [3399]


def test_achromatic_folding_merges_white_of_different_hues():
    frame = np.zeros((15, 30, 3), np.uint8)
    frame[:, :15] = (250, 245, 245)  # slightly pink white
    frame[:, 15:] = (245, 245, 250)  # slightly blue white
    plain = extract_features(frame, FeatureConfig(hop=15))
    folded = extract_features(frame, FeatureConfig(hop=15, achromatic_saturation=0.1))
    assert plain.patch(0)[0].tolist() != plain.patch(1)[0].tolist()
    assert folded.patch(0)[0].tolist() == folded.patch(1)[0].tolist()


def test_texture_dimension(rng):
    frame = blocky_frame(rng, 45, 45)
    frame[:20, :20] = 128  # flat patch (and its border): no texture
    f = extract_features(frame, FeatureConfig(texture=True))
    assert f.n_features == 10_001
    idx0, _ = f.patch(0)
    assert 10_000 not in idx0.tolist()
    noisy = rng.integers(0, 256, (15, 15, 3), dtype=np.uint8)
    g = extract_features(noisy, FeatureConfig(texture=True))
    idx, val = g.patch(0)
    assert idx[-1] == 10_000 and val[-1] > 0
    assert abs(np.linalg.norm(val) - 1) < 1e-5


def test_patch_and_hop_options(rng):
    frame = blocky_frame(rng, 40, 50)
    f = extract_features(frame, FeatureConfig(patch_size=8, hop=4, hue_bins=20, sat_bins=5, val_bins=5))
    ref = naive.patch_features_dense(frame, 8, 4, 20, 5, 5)
    assert f.grid_shape == (9, 11) and f.n_features == 500
    np.testing.assert_allclose(f.to_dense(), ref, atol=1e-6)


def test_features_are_read_only():
    f = extract_features(np.zeros((15, 15, 3), np.uint8))
    with pytest.raises(ValueError):
        f.values[0] = 2


@pytest.mark.parametrize(
    "bad, exc, match",
    [
        (np.zeros((20, 20, 3), np.float32), TypeError, "dtype uint8"),
        (np.zeros((20, 20), np.uint8), ValueError, r"shape \(H, W, 3\)"),
        (np.zeros((20, 20, 4), np.uint8), ValueError, "3 RGB channels"),
        (np.zeros((10, 40, 3), np.uint8), ValueError, "at least 15x15"),
        (np.zeros((40, 40, 3), np.uint8)[:, ::2], ValueError, "C-contiguous"),
        ([[1, 2, 3]], TypeError, "numpy array"),
    ],
)
def test_bad_frames(bad, exc, match):
    with pytest.raises(exc, match=match):
        extract_features(bad)


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(patch_size=0), ValueError, "patch_size"),
        (dict(hop=1.5), TypeError, "hop"),
        (dict(hue_bins=300), ValueError, "hue_bins"),
        (dict(achromatic_saturation=1.5), ValueError, "achromatic_saturation"),
    ],
)
def test_bad_config(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        FeatureConfig(**kwargs)


def test_config_round_trip():
    cfg = FeatureConfig(texture=True, achromatic_saturation=0.2)
    assert FeatureConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="unknown keys"):
        FeatureConfig.from_dict({"patch": 3})
    with pytest.raises(TypeError, match="FeatureConfig"):
        hdloc.FeatureExtractor(config={"patch_size": 3})
