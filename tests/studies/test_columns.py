"""The main job's columns built tour by tour: one place memory for two labellings answers as two
recognisers would, and a tour read over threads is the tour read frame by frame."""

import numpy as np
import pytest

from hdloc.config import LocationConfig, PlaceConfig
from hdloc.recognition.places import PlaceRecognizer
from hdloc.studies.columns import PlacesColumns, TourPass, TourReader, baselines


def _route(rng, n):
    return [rng.integers(0, 256, (6, 8, 3), dtype=np.uint8).repeat(16, 0).repeat(16, 1) for _ in range(n)]


def _noisy(rng, frames, sigma):
    return [np.clip(f + rng.normal(0, sigma, f.shape), 0, 255).astype(np.uint8) for f in frames]


class _Model:  # what PlacesColumns reads of the thesis's model: the first tour's discovered regions
    def __init__(self, frame_region):
        self.frame_region_ = frame_region


def _pass(describer, frames, hallways):
    return TourPass(
        [], [describer.describe(f) for f in frames], [], [{"hallway": h} for h in hallways], {"places": 0.0}
    )


def test_one_memory_labels_as_two_recognisers_would(rng):
    route = _route(rng, 36)
    hallways = [f"H{k // 12 + 1}" for k in range(36)]
    regions = np.arange(36) // 6  # the model's discovered regions: finer than the hallways
    mapping = {g: f"H{g // 2 + 1}" for g in range(6)}
    describer = PlaceRecognizer(PlaceConfig())
    first, test = _pass(describer, route, hallways), _pass(describer, _noisy(rng, route, 30.0), hallways)
    later = [_pass(describer, _noisy(rng, route, 20.0), hallways) for _ in range(3)]
    cols = PlacesColumns("hallway", test, _Model(regions), mapping)
    cols.first(first, route[0].shape[:2])
    # the two recognisers the columns stand for, each learning the further tours by its own decoding
    names = sorted(set(hallways))
    labelled = PlaceRecognizer().fit_features(first.places, route[0].shape[:2], [names.index(h) for h in hallways])
    by_region = PlaceRecognizer().fit_features(first.places, route[0].shape[:2], list(regions))
    for k, p in enumerate(later, 2):
        cols.add(p)
        labelled.update_features(p.places)
        by_region.update_features(p.places)
        np.testing.assert_array_equal(cols.memory.labels_, labelled.labels_)
        np.testing.assert_array_equal(cols.regions, by_region.labels_)
        if k in (3, 4):
            cols.score(k)
            got = cols.finish()
            want_h = [names[m.label] for m in labelled.match_features(test.places)]
            want_r = [mapping.get(m.label, "?") for m in by_region.match_features(test.places)]
            assert got[f"hdloc places, {k} tours"]["predicted"] == want_h
            assert got[f"hdloc places, discovered regions, {k} tours"]["predicted"] == want_r
    assert set(cols.finish()) >= {"hdloc places, single frames, 1 tour", "hdloc places, discovered regions, 1 tour"}


@pytest.mark.parametrize("threads", [1, 2])
def test_a_tour_read_over_threads_is_the_tour_read_frame_by_frame(rng, monkeypatch, threads):
    from hdloc._core import threads as _threads
    from hdloc.features import FeatureExtractor
    from hdloc.studies import columns

    frames = _noisy(rng, _route(rng, 9), 10.0)
    tour = [(f, {"frame": i}) for i, f in enumerate(frames)]
    config = LocationConfig()
    base = baselines()
    monkeypatch.setattr(_threads, "THREADS", threads)
    monkeypatch.setattr(columns, "_BLOCK", 4)  # several blocks
    got = TourReader(config, base)(tour, "test")
    ext, describer = FeatureExtractor(config.features), PlaceRecognizer(PlaceConfig())
    for i, f in enumerate(frames):
        want = ext.extract(f)
        assert np.array_equal(got.feats[i].indices, want.indices) and np.array_equal(got.feats[i].values, want.values)
        d = describer.describe(f)
        assert np.array_equal(got.places[i].indices, d.indices) and np.array_equal(got.places[i].grey, d.grey)
        for k, b in enumerate(base):
            assert np.array_equal(np.asarray(got.base[k][i]), np.asarray(b.describe(f)))
    assert got.truth == [t for _, t in tour]
    assert set(got.ms) == {"features", "places"} | {b.name for b in base} and all(v >= 0 for v in got.ms.values())
