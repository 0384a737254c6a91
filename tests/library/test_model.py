"""The location model on a small rendered tour: training, recognition, update, persistence."""

import copy

import numpy as np
import pytest

import hdloc
from hdloc import LocationConfig, PerceptConfig, load_model, train_location_model
from hdloc.errors import IncompatibleFramesError
from hdloc.features import FeatureExtractor
from sim_worlds import TourGenerator, TourSpec

CFG = LocationConfig(percepts=PerceptConfig(k=12, min_cluster_size=0.01))


def _frames(day="sunny", seed=1, n=140, route="partial"):
    # the plain world the thesis describes (painted walls, tiles): the thesis's model summarises a
    # region by one mean per percept, and on the fittings' finer surfaces it recognises far less
    # (the README's figures); these tests check the model's mechanics where its premise holds
    g = TourGenerator(TourSpec(day=day, seed=seed, route=route, frames=n, width=128, height=96, details=False))
    out, labels = [], []
    for i in range(len(g)):
        f, t, _ = g.render(i, with_truth=False)
        out.append(f)
        labels.append(t["hallway"])
    return out, labels


@pytest.fixture(scope="module")
def tour():
    return _frames()


@pytest.fixture(scope="module")
def cloudy():
    """A further tour of the route on another day, for the updates."""
    return _frames(day="cloudy", seed=3)


@pytest.fixture(scope="module")
def model(tour):
    return train_location_model(tour[0], CFG, seed=0)


def test_training_finds_percepts_and_regions(model, tour):
    frames, labels = tour
    assert 2 <= model.n_percepts <= 12
    np.testing.assert_allclose(np.linalg.norm(model.percepts_, axis=1), 1, atol=1e-5)
    assert model.n_regions >= 2
    assert model.borders_.tolist() == sorted(model.borders_.tolist())
    assert model.curve_.shape == (len(frames),)
    # the H1 -> H2 transition (blue walls to white) is found within 15 frames
    true = labels.index("H2")
    assert np.min(np.abs(model.borders_ - true)) <= 15


def test_same_seed_same_model(tour, model):
    again = train_location_model(tour[0], CFG, seed=0)
    np.testing.assert_array_equal(again.percepts_, model.percepts_)
    np.testing.assert_array_equal(again.borders_, model.borders_)
    # one thread or two (features, thinning, K-means, the change curve, calibration): the same model
    serial = train_location_model(tour[0], CFG, seed=0, threads=1)
    for name in ("percepts_", "local_means_", "borders_", "curve_"):
        np.testing.assert_array_equal(getattr(serial, name), getattr(model, name))
    assert serial.novelty_threshold_ == model.novelty_threshold_


def test_recognition_of_training_frames(model, tour):
    frames, _ = tour
    res = [model.recognize(f) for f in frames]
    r = res[10]
    assert r.distances.shape == (model.n_regions,)
    assert r.region == int(np.argmin(r.distances))
    assert r.labels.shape == (9, 12) and r.patch_distances.shape == (9, 12)
    acc = np.mean([x.region == t for x, t in zip(res, model.frame_region_)])
    assert acc > 0.7


def test_another_day_is_recognised_better_than_chance(model, tour):
    frames, labels = _frames(day="cloudy", seed=5)
    # map regions to hallways by majority over the training tour
    train_labels = tour[1]
    maj = {}
    for j in range(model.n_regions):
        hs = [h for h, r in zip(train_labels, model.frame_region_) if r == j]
        maj[j] = max(set(hs), key=hs.count)
    pred = [maj[model.recognize(f).region] for f in frames]
    acc = np.mean([p == h for p, h in zip(pred, labels)])
    assert acc > 0.6


def test_update_averages_local_means(model, cloudy):
    frames, _ = cloudy
    before = model.local_means_.copy()
    import copy

    m2 = copy.deepcopy(model)
    m2.update(frames)
    assert m2.info_.n_tours == 2
    assert not np.array_equal(m2.local_means_, before)
    np.testing.assert_allclose(np.linalg.norm(m2.local_means_, axis=2), 1, atol=1e-5)
    np.testing.assert_array_equal(model.local_means_, before)  # the original is untouched
    with pytest.raises(ValueError, match="one region per frame"):
        copy.deepcopy(model).update(frames, labels=[0, 1])


def _reference_update(means, tours, frames, labels, model, halves):
    """Plain numpy: the tour's normalised local means averaged with the current ones (weights: the
    tours seen so far, or one half each), percepts the tour did not show left as they were."""
    from hdloc.percepts import NearestMeanClassifier

    clf = NearestMeanClassifier(model.percepts_)
    k, d = model.percepts_.shape
    sums, counts = np.zeros((model.n_regions, k, d)), np.zeros((model.n_regions, k))
    for f, r in zip(frames, labels):
        feats = model.features(f)
        lab = clf.dots(feats)[0]
        dense = np.zeros((len(lab), d))
        for p in range(len(lab)):
            cols = slice(feats.indptr[p], feats.indptr[p + 1])
            dense[p, feats.indices[cols]] = feats.values[cols]
        np.add.at(sums[r], lab, dense)
        np.add.at(counts[r], lab, 1)
    new = sums / np.maximum(np.linalg.norm(sums, axis=2, keepdims=True), 1e-30)
    t = np.minimum(tours, 1) if halves else tours
    avg = np.where((counts > 0)[..., None], (means * t[:, None, None] + new) / (t[:, None, None] + 1), means)
    return avg / np.linalg.norm(avg, axis=2, keepdims=True)


@pytest.mark.parametrize("average", ["tours", "halves"])
def test_update_average_matches_the_reference(model, average):
    """Two later tours with given regions: every tour weighs the same, or the new set and the current
    one half each (the two readings of the thesis's "average the new set with the current set")."""
    import dataclasses

    m = copy.deepcopy(model)
    m.config = dataclasses.replace(m.config, recognition=hdloc.RecognitionConfig(update_average=average))
    want = m.local_means_.astype(np.float64)
    for day, seed in (("cloudy", 3), ("evening", 5)):
        frames, _ = _frames(day=day, seed=seed, n=40)
        labels = np.arange(len(frames)) * m.n_regions // len(frames)
        want = _reference_update(want, m.tours_.astype(np.float64), frames, labels, m, average == "halves")
        m.update(frames, labels=labels)
        np.testing.assert_allclose(m.local_means_, want, atol=2e-5)
    with pytest.raises(ValueError, match="update_average must be one of"):
        hdloc.RecognitionConfig(update_average="latest")


def test_save_load_round_trip(model, tour, tmp_path):
    p = model.save(tmp_path / "m.npz")
    m2 = load_model(p)
    f = tour[0][30]
    a, b = model.recognize(f), m2.recognize(f)
    np.testing.assert_array_equal(a.distances, b.distances)
    assert m2.config == model.config and m2.n_regions == model.n_regions
    # the fitted attributes and the typed record survive
    np.testing.assert_array_equal(m2.frame_region_, model.frame_region_)
    assert m2.info_ == model.info_ and m2.info_.n_frames == len(tour[0])
    assert m2.novelty_threshold_ == model.novelty_threshold_


def test_bad_model_files(model, tmp_path):
    p = model.save(tmp_path / "m.npz")
    data = p.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(hdloc.ModelFormatError, match="truncated or corrupt"):
        load_model(tmp_path / "cut.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(hdloc.ModelFormatError, match="not an hdloc model"):
        load_model(tmp_path / "other.npz")
    import json

    with np.load(p) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(arrays["meta_json"].tobytes())
    meta["format_version"] = 99
    arrays["meta_json"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    np.savez(tmp_path / "v99.npz", **arrays)
    with pytest.raises(hdloc.ModelFormatError, match="version 99"):
        load_model(tmp_path / "v99.npz")
    with pytest.raises(FileNotFoundError):
        load_model(tmp_path / "nothing.npz")


def test_bad_training_input(tour):
    frames = tour[0]
    with pytest.raises(hdloc.HdlocError, match="empty tour"):
        train_location_model([], CFG)
    with pytest.raises(hdloc.HdlocError, match="at least 26 frames"):
        train_location_model(frames[:10], CFG)
    mixed = frames[:30] + [np.zeros((64, 64, 3), np.uint8)]
    with pytest.raises(IncompatibleFramesError, match="share one size"):
        train_location_model(mixed, CFG)
    with pytest.raises(ValueError, match="at least k=100000"):
        train_location_model(frames[:30], LocationConfig(percepts=PerceptConfig(k=100_000, min_cluster_size=0.01)))


def test_recognising_a_frame_of_another_size(model):
    with pytest.raises(IncompatibleFramesError, match="trained on 128x96"):
        model.recognize(np.zeros((64, 64, 3), np.uint8))
    with pytest.raises(hdloc.NotFittedError):
        hdloc.LocationModel().recognize(np.zeros((96, 128, 3), np.uint8))


def test_streaming_smoothing(model, tour):
    frames, _ = tour
    cfg = LocationConfig(CFG.features, CFG.percepts, CFG.regions, hdloc.RecognitionConfig(smoothing=5))
    import copy

    m = copy.deepcopy(model)
    m.config = cfg
    s = m.stream()
    regions = [s.step(f).region for f in frames[:40]]
    raw = [model.recognize(f).region for f in frames[:40]]
    switches = lambda seq: sum(a != b for a, b in zip(seq, seq[1:]))  # noqa: E731
    assert switches(regions) <= switches(raw)
    s.reset()
    assert s.n_frames == 0


def test_seed_border_rule_option():
    y = np.concatenate([np.arange(30), np.arange(29)[::-1], np.zeros(40)]).astype(float)
    cfg = hdloc.RegionConfig(method="seed", border_shift=0)
    assert hdloc.regions.find_borders(y, cfg).tolist() == [29]
    cfg2 = hdloc.RegionConfig(border_shift=0)
    assert hdloc.regions.find_borders(y, cfg2).tolist() == [29]


def test_streaming_leaves_reflections_out_of_area_distances(model, tour):
    frames, _ = tour
    # the thesis's plain rule over every percept: the floor ahead looks static at this speed and
    # is tracked as one (a light-only detector, the default, finds nothing on this tour)
    grid = model.config.features.grid_shape(*model.frame_shape_)
    s = model.stream(
        reflections=hdloc.reflections.ReflectionDetector(model.n_percepts, grid, 1.0)
    )  # 20 ft = 6 frames here
    any_reflection = False
    for f in frames[:60]:
        r = s.step(f)
        plain = model.recognize(f)
        assert r.reflection_cells.shape == plain.labels.shape and r.reflection_cells.dtype == bool
        if r.reflection_cells.any():
            any_reflection = True
            ex = model.recognize_features(model.features(f), exclude=r.reflection_cells)
            np.testing.assert_allclose(r.distances, ex.distances)
        else:
            np.testing.assert_allclose(r.distances, plain.distances)
    assert any_reflection
    with pytest.raises(TypeError, match="ReflectionDetector"):
        model.stream(reflections="yes")


def test_config_for_a_tour_scales_the_seeds_pruning():
    seed = LocationConfig.for_tour(615, 720, 480, percepts="literal")  # the thesis's tour: ~2 M patches
    assert seed.percepts.min_cluster_size == 1000 and seed.percepts.thin and seed.percepts.k == 40
    assert seed.percepts.thin_share is None and seed.percepts.thin_divisor == 20 and seed.percepts.merge == "neighbours"
    assert seed.features == LocationConfig().features  # the literal setting: no colour constancy
    small = LocationConfig.for_tour(615, 360, 240, percepts="literal")  # a quarter of the patches: of the members
    assert small.percepts.min_cluster_size == int(1000 * 615 * 23 * 35 / 2_002_200) and small.percepts.thin
    tiny = LocationConfig.for_tour(30, 96, 64, percepts="literal")  # 5 x 9 patches a frame: no thinning
    assert not tiny.percepts.thin and tiny.percepts.k == 30 * 45 // 100 and tiny.percepts.min_cluster_size == 20
    assert tiny.regions == LocationConfig().regions
    assert LocationConfig.for_tour(615, 360, 240, percepts="components").percepts.merge == "components"
    with pytest.raises(ValueError, match=">= 1"):
        LocationConfig.for_tour(0, 360, 240)


def test_config_for_a_tour_sets_the_thesis_outcomes():
    """The default: the thesis's rules with their constants set to the outcomes it states (a third kept,
    16-19 percepts, pruning at its share of the thinned database), after colour constancy."""
    from hdloc.config import THESIS_FRONT_END

    c = LocationConfig.for_tour(615, 360, 240)
    assert c.percepts.thin_share == pytest.approx(1 / 3) and c.percepts.merge_percepts == (16, 19)
    assert c.percepts.min_members(150_000) == 200 and c.percepts.merge == "neighbours"
    assert c.features.white_balance == THESIS_FRONT_END["white_balance"] and c.features.blur == THESIS_FRONT_END["blur"]
    tiny = LocationConfig.for_tour(30, 96, 64)
    assert not tiny.percepts.thin and tiny.percepts.min_cluster_size == 20  # no thinning: an absolute pruning
    with pytest.raises(ValueError, match="merge_percepts"):
        hdloc.PerceptConfig(merge_percepts=(19, 16))


def test_likelihood_score_is_the_least_mixture_cost(model, tour):
    import dataclasses

    import naive

    lik = model.with_config(
        dataclasses.replace(model.config, recognition=hdloc.RecognitionConfig(score="likelihood", temperature=0.5))
    )
    frames, _ = tour
    for i in (5, 70, 130):
        feats = model.features(frames[i])
        want = naive.mixture_cost(feats.to_dense(), model.local_means_, model.local_counts_, 0.5)
        r = lik.recognize_features(feats)
        assert r.region == int(np.argmin(want))
        # A_j is still reported, unchanged by the score
        np.testing.assert_allclose(r.distances, model.recognize_features(feats).distances)
    with pytest.raises(ValueError, match="score must be one of"):
        hdloc.RecognitionConfig(score="broad")
    with pytest.raises(ValueError, match="temperature"):
        hdloc.RecognitionConfig(score="likelihood", temperature=0)


def test_readings_from_one_segmentation_answer_as_each_reading_alone(model, tour):
    """``recognize_readings``: eq. 4.5's readings from one segmentation — the sum over the percepts
    present, the mean over them, the likelihood score — each as the numpy references compute it, and
    each what a model under that reading answers (``recognize_features``), patches left out or not."""
    import dataclasses

    import naive

    readings = [
        hdloc.RecognitionConfig(),
        hdloc.RecognitionConfig(normalize_by_present=True),
        hdloc.RecognitionConfig(score="likelihood", temperature=0.5),
        hdloc.RecognitionConfig(score="likelihood", temperature=2.0, normalize_by_present=True),
    ]
    frames, _ = tour
    means = model.local_means_
    for i in (5, 70, 130):
        feats = model.features(frames[i])
        dense = feats.to_dense()
        exclude = np.zeros(feats.grid_shape, bool)
        exclude[:2] = True  # the top rows left out of A_j (as reflections are)
        for ex in (None, exclude):
            keep = slice(None) if ex is None else ~ex.ravel()
            total = np.array([naive.area_distance(dense[keep], m) for m in means])
            present = np.array([np.unique(naive.nearest_mean(dense[keep], m)[0]).size for m in means])
            got = model.recognize_readings(feats, readings, ex)
            np.testing.assert_allclose(got[0].distances, total, rtol=1e-5)
            np.testing.assert_allclose(got[1].distances, total / present, rtol=1e-5)
            assert got[0].region == int(np.argmin(total)) and got[1].region == int(np.argmin(total / present))
            if ex is None:
                for g, r in zip(got[2:], readings[2:]):
                    cost = naive.mixture_cost(dense, means, model.local_counts_, r.temperature)
                    assert g.region == int(np.argmin(cost))
            for reading, g in zip(readings, got):
                alone = model.with_config(dataclasses.replace(model.config, recognition=reading))
                want = alone.recognize_features(feats, ex)
                assert (g.region, g.n_present) == (want.region, want.n_present)
                np.testing.assert_array_equal(g.distances, want.distances)
                np.testing.assert_array_equal(g.labels, want.labels)
                np.testing.assert_array_equal(g.patch_distances, want.patch_distances)


def test_fit_is_the_estimator_form_of_training(tour, model):
    again = hdloc.LocationModel(CFG, seed=0).fit(tour[0])
    assert isinstance(again, hdloc.LocationModel)
    np.testing.assert_array_equal(again.percepts_, model.percepts_)
    np.testing.assert_array_equal(again.borders_, model.borders_)
    with pytest.raises(TypeError, match="LocationConfig"):
        hdloc.LocationModel("thesis")


def test_the_features_forms_give_the_models_of_the_frames_forms(tour, model, cloudy):
    """fit_features / update_features on a tour's features: the arrays fit / update of its frames give."""
    ext = FeatureExtractor(CFG.features)
    again = hdloc.LocationModel(CFG, seed=0).fit_features([ext.extract(f) for f in tour[0]])
    for name in ("percepts_", "local_means_", "local_counts_", "borders_", "curve_", "frame_region_"):
        np.testing.assert_array_equal(getattr(again, name), getattr(model, name))
    assert (again.novelty_threshold_, again.frame_shape_) == (model.novelty_threshold_, model.frame_shape_)
    later = cloudy[0][:60]
    by_frames = copy.deepcopy(model).update(later)
    by_features = again.update_features([ext.extract(f) for f in later])
    np.testing.assert_array_equal(by_features.local_means_, by_frames.local_means_)
    np.testing.assert_array_equal(by_features.tours_, by_frames.tours_)
    with pytest.raises(TypeError, match="PatchFeatures"):
        hdloc.LocationModel(CFG).fit_features(list(tour[0]))
    with pytest.raises(ValueError, match="at least"):
        hdloc.LocationModel(CFG).fit_features([ext.extract(tour[0][0])])
    small = ext.extract(np.ascontiguousarray(tour[0][0][:64, :64]))
    with pytest.raises(IncompatibleFramesError, match="64x64"):
        copy.deepcopy(model).update_features([small])
    placed = copy.deepcopy(model).fit_places(tour[0][:20])
    with pytest.raises(ValueError, match="update\\(frames\\)"):
        placed.update_features([ext.extract(f) for f in later])


def test_grey_footage_trains_with_a_warning(rng):
    """#41: grey frames gave a 1-percept, 1-region model without a word."""
    import warnings

    grey = [np.repeat(rng.integers(0, 256, (96, 128, 1), dtype=np.uint8), 3, axis=2) for _ in range(40)]
    cfg = hdloc.LocationConfig(percepts=hdloc.PerceptConfig(thin=False, k=8, min_cluster_size=0.01))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = hdloc.train_location_model(grey, cfg)
    assert model.n_percepts < 3
    assert any(issubclass(w.category, hdloc.GreyFootageWarning) and "too few to tell" in str(w.message) for w in caught)


def test_fit_places_refuses_frames_of_another_size(world_model):
    model, frames = world_model
    m = copy.deepcopy(model)
    with pytest.raises(IncompatibleFramesError, match="frames\\[0\\]"):
        m.fit_places([f[: f.shape[0] // 2] for f in frames[:10]])
