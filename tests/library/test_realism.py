"""Frame statistics (hdloc.evaluation.realism) against plain numpy references."""

import cv2
import numpy as np
import pytest

import hdloc
from hdloc.evaluation.realism import HSV_BINS, compare_footage, frame_sheet, frame_statistics, histogram_distances


def _frames(seed, n=3, shape=(64, 96)):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        f = np.zeros((*shape, 3), np.uint8)
        f[:] = rng.integers(0, 255, 3)
        f[10:40, 20:70] = rng.integers(0, 255, (30, 50, 3))  # a noisy block: many bins, many edges
        out.append(f)
    return out


def test_statistics_match_a_plain_reference():
    frames = _frames(0)
    st = frame_statistics(frames)
    nz, distinct, edges = [], [], []
    for f in frames:
        pf = hdloc.extract_features(f)
        dense = pf.to_dense()
        nz.append((dense > 0).sum(1).mean())
        distinct.append((dense > 0).any(0).sum())
        grey = cv2.cvtColor(f, cv2.COLOR_RGB2GRAY)
        edges.append((cv2.Canny(grey, 100, 200) > 0).mean())
    assert st.frames == 3
    assert st.nonzero_bins_per_patch == pytest.approx(np.mean(nz))
    assert st.distinct_bins_per_frame == pytest.approx(np.mean(distinct))
    assert st.edge_density == pytest.approx(np.mean(edges))
    assert 0 < st.edge_density < 1 and st.nonzero_bins_per_patch > 1
    for h in (st.hue, st.saturation, st.value):
        assert h.shape == (HSV_BINS,) and h.sum() == pytest.approx(1.0)


def test_histogram_distances():
    a = frame_statistics(_frames(1))
    assert histogram_distances(a, a) == {"hue": 0.0, "saturation": 0.0, "value": 0.0}
    dark = frame_statistics([np.zeros((32, 32, 3), np.uint8)])
    bright = frame_statistics([np.full((32, 32, 3), 255, np.uint8)])
    d = histogram_distances(dark, bright)
    # all the mass moves from the first value bin to the last: (HSV_BINS - 1) / HSV_BINS of the range
    assert d["value"] == pytest.approx((HSV_BINS - 1) / HSV_BINS, abs=1e-4) and d["saturation"] == 0.0
    red = frame_statistics(
        [np.dstack([np.full((32, 32), 255), np.zeros((32, 32)), np.zeros((32, 32))]).astype(np.uint8)]
    )
    magenta = frame_statistics([np.array([[[255, 0, 200]]], np.uint8).repeat(32, 0).repeat(32, 1)])
    # hue is circular: red (bin 0) and this magenta (OpenCV hue 156 of 180, bin 27) are 5 bins apart, not 27
    assert histogram_distances(red, magenta)["hue"] == pytest.approx(5 / HSV_BINS, abs=1e-4)
    with pytest.raises(ValueError, match="no frames"):
        frame_statistics([])


def test_compare_footage_and_the_sheet():
    rng = np.random.default_rng(1)
    flat = [np.full((48, 64, 3), (40, 80, 160), np.uint8) for _ in range(3)]
    noisy = [rng.integers(0, 256, (48, 64, 3), dtype=np.uint8) for _ in range(2)]
    c = compare_footage(flat, noisy)
    assert c["frames"]["frames"] == 3 and c["real"]["frames"] == 2
    assert c["ratio"]["edge_density"] == 0 and 0 < c["ratio"]["distinct_bins_per_frame"] < 0.01
    assert c["emd"] == histogram_distances(frame_statistics(flat), frame_statistics(noisy))
    sheet = frame_sheet([noisy, flat], 32, 20)  # 64x48 scaled to 32x24, cut to 20 rows
    assert sheet.shape == (40, 96, 3)
    assert (sheet[:, 64:][:20] == 0).all()  # the short first row is padded on the right
    np.testing.assert_array_equal(sheet[20:, :32], cv2.resize(flat[0], (32, 24), interpolation=cv2.INTER_AREA)[:20])
    with pytest.raises(ValueError, match="no frames"):
        frame_sheet([[]], 32, 20)
