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
        hdloc.features.FeatureExtractor(config={"patch_size": 3})


def test_colour_constancy_undoes_a_cast_and_gathers_noise():
    """Grey-world white balance gives a frame with a colour cast the bins of the frame without it; a blur
    gathers a noisy flat surface into fewer bins; exposure 'mean' brings the mean value to its target."""
    from hdloc.features.colour import EXPOSURE_TARGET, prepare_rgb, white_balance_gains

    rng = np.random.default_rng(5)
    frame = np.zeros((60, 90, 3), np.uint8)
    frame[:, :30] = (200, 60, 40)
    frame[:, 30:60] = (40, 90, 200)
    frame[:, 60:] = (100, 190, 100)  # the channels' means are equal: a grey world
    cast = np.clip(np.round(frame * np.array([1.0, 1.0, 1.15])), 0, 255).astype(np.uint8)  # 15 % too blue
    gains = white_balance_gains(cast, "grey_world")
    assert gains[2] < 1.0 < gains[0] and abs(gains.mean() - 1.0) < 0.02
    plain = hdloc.FeatureConfig()
    balanced = hdloc.FeatureConfig(white_balance="grey_world")
    ref = hdloc.extract_features(frame, plain)

    def same_bins(f):  # patches whose hue and saturation bins are those of the frame without the cast
        hs = lambda x, q: np.unique(x.patch(q)[0] // 10)  # noqa: E731 - the value bin dropped
        return np.mean([np.array_equal(hs(f, q), hs(ref, q)) for q in range(ref.n_patches)])

    # the balance keeps the channels' mean level, so only the value may move: hue and saturation return
    assert same_bins(hdloc.extract_features(cast, balanced)) == 1.0
    assert same_bins(hdloc.extract_features(cast, plain)) < 0.7  # without it, the cast moves them
    noisy = np.clip(frame.astype(np.float32) + rng.normal(0, 6, frame.shape), 0, 255).astype(np.uint8)
    sharp = hdloc.extract_features(noisy, plain)
    blurred = hdloc.extract_features(noisy, hdloc.FeatureConfig(blur=1.0))
    assert blurred.nnz < 0.8 * sharp.nnz
    dark = (frame * 0.4).astype(np.uint8)
    lit = prepare_rgb(dark, None, "mean")
    assert abs(lit.max(axis=2).mean() / 255.0 - EXPOSURE_TARGET) < 0.02
    np.testing.assert_array_equal(prepare_rgb(frame), frame)  # every step off: the frame as it is
    # value equalisation: a dark and a bright copy of a frame with a spread of levels share their value bins
    ramp = np.tile(np.linspace(40, 200, 90).astype(np.uint8)[None, :, None], (60, 1, 3))
    ramp[..., 0] = np.minimum(ramp[..., 0].astype(int) + 30, 255)
    eq = hdloc.FeatureConfig(exposure="equalize")
    dim = (ramp * 0.5).astype(np.uint8)

    def value_gap(config):  # mean L1 distance of the patches' value-bin profiles, bright copy against dim
        a, b = (hdloc.extract_features(x, config).to_dense().reshape(-1, 100, 10, 10).sum((1, 2)) for x in (ramp, dim))
        return np.abs(a - b).sum(1).mean()

    assert value_gap(eq) < 0.2 < 1.0 < value_gap(hdloc.FeatureConfig())
    with pytest.raises(ValueError, match="white_balance"):
        hdloc.FeatureConfig(white_balance="auto")
    with pytest.raises(ValueError, match="blur"):
        hdloc.FeatureConfig(blur=-1)
