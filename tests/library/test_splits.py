"""Tour alignment (DTW) and a trained region that should be two (Costello (2011), Ch. V §IV.B's first case)."""

import copy

import naive
import numpy as np
import pytest
from conftest import WORLD_H, WORLD_W

import hdloc
from hdloc.memory._kernels import dtw_alignment


@pytest.mark.parametrize("shape", [(1, 1), (1, 5), (5, 1), (4, 6), (7, 5), (6, 6)])
def test_dtw_alignment_is_a_minimum_cost_path_by_exhaustive_search(rng, shape):
    for _ in range(5):
        dist = rng.random(shape)
        out = dtw_alignment(dist)
        cost, paths = naive.dtw_paths(dist)
        firsts = [naive.best_column_per_row(p, dist) for p in paths]
        assert any(np.array_equal(out, f) for f in firsts), (out, firsts)
        assert np.all(np.diff(out) >= 0)


def test_dtw_alignment_follows_a_tour_with_frames_dropped_and_repeated(rng):
    route = rng.random((60, 8))
    # the tour drives the route at another pace: slower first (every 5th frame twice), then faster (every 4th skipped)
    idx = np.concatenate([np.sort(np.r_[np.arange(30), np.arange(0, 30, 5)]), [k for k in range(30, 60) if k % 4 != 2]])
    tour = route[idx] + rng.normal(0, 0.01, (idx.size, 8))
    dist = np.abs(tour[:, None] - route[None]).sum(-1)
    assert np.array_equal(dtw_alignment(dist), idx)


@pytest.fixture(scope="module")
def cloudy_and_sunny():
    """200 frames of the partial route (H1, the first half of H2) on a cloudy and on a sunny day:
    the sunlit stretch of H2 gives the sunny tour a border the cloudy tour's curve hides (the
    thesis's cloudy first tour, Ch. IV §IV). The plain world the thesis describes: with the
    fittings the sunny tour's border is found, but in another region than the merged one."""
    from sim_worlds import TourGenerator, TourSpec

    out = {}
    for day, seed in (("cloudy", 0), ("sunny", 1)):
        g = TourGenerator(
            TourSpec(
                route="partial",
                frames=200,
                width=WORLD_W,
                height=WORLD_H,
                day=day,
                seed=seed,
                masks=False,
                details=False,
            )
        )
        out[day] = [g.render(i, False)[0] for i in range(len(g))]
    cfg = hdloc.LocationConfig(percepts=hdloc.PerceptConfig(k=16, min_cluster_size=0.005))
    model = hdloc.train_location_model(out["cloudy"], cfg)
    return hdloc.NoveltyMonitor(model, hdloc.MonitorConfig(lighting=False)).fit(out["cloudy"]), out


def test_frame_memory_aligns_another_day_of_the_route(cloudy_and_sunny):
    mon, tours = cloudy_and_sunny
    feats = [mon.patches_.features(f) for f in tours["sunny"]]
    path, dist = mon.frames_.align(feats)
    assert path.shape == dist.shape == (200,)
    assert np.all(np.diff(path) >= 0)
    assert np.abs(path - np.arange(200)).max() <= 3  # same route, same pace: frame i is frame i
    with pytest.raises(hdloc.HdlocError, match="empty"):
        mon.frames_.align([])
    with pytest.raises(ValueError, match="frames must lie"):
        mon.frames_.align(feats, frames=0)


def test_a_region_the_cloudy_tour_merged_is_split_where_the_sunny_tour_has_a_border(cloudy_and_sunny, tmp_path):
    base, tours = cloudy_and_sunny
    mon = copy.deepcopy(base)
    n0 = mon.model.n_regions
    assert mon.find_splits(tours["cloudy"]) == []  # its own tour: nothing to cut
    cands = mon.find_splits(tours["sunny"])
    assert len(cands) == 1
    c = cands[0]
    lo, hi = c.training_start, c.training_end
    assert lo in mon.model.region_starts and (hi in mon.model.region_starts or hi == 200)
    assert all(lo + 20 <= t <= hi - 20 for t in c.training_borders)
    assert mon.model.n_regions == n0 and c.regions == []  # finding changes nothing
    regions = mon.apply_split(c)
    assert regions[0] == c.region and len(regions) == len(c.borders) + 1
    assert mon.model.n_regions == n0 + len(c.borders)
    # the training frames of the later piece now carry its label, in the model and the memory
    t = c.training_borders[0]
    tr = mon.model.training_regions(200)
    assert tr[t - 1] == c.region and np.all(tr[t:hi] == regions[1])
    assert np.array_equal(mon.frames_.labels_[:200], tr)
    # the sunny tour's frames of each piece are recognised as that piece by the split model's A_j
    rec = np.array([mon.model.recognize(f).region for f in tours["sunny"][c.start : c.end]])
    b = c.borders[0] - c.start
    assert np.mean(rec[:b] == regions[0]) > 0.5 and np.mean(rec[b:] == regions[1]) > 0.5
    with pytest.raises(hdloc.HdlocError, match="applied already"):
        mon.apply_split(c)
    # a saved monitor keeps the split (the model's record of its training tour, the labels)
    loaded = hdloc.NoveltyMonitor.load(mon.save(tmp_path / "mon"))
    assert np.array_equal(loaded.model.training_regions(200), tr)
    assert np.array_equal(loaded.frames_.labels_, mon.frames_.labels_)
    assert loaded.find_splits(tours["sunny"]) == []  # the cut is there now


def test_split_checks_its_input(cloudy_and_sunny):
    mon, tours = cloudy_and_sunny
    with pytest.raises(hdloc.HdlocError, match="empty"):
        mon.find_splits([])
    with pytest.raises(hdloc.errors.IncompatibleFramesError, match=r"frames\[0\]: 100x160"):
        mon.find_splits([np.ascontiguousarray(tours["sunny"][0][:, :100])])
    with pytest.raises(hdloc.errors.InputError, match="C-contiguous"):
        mon.find_splits([tours["sunny"][0][:, :100]])
    with pytest.raises(hdloc.HdlocError, match="more than"):
        mon.find_splits(tours["sunny"][:50])
    model = copy.deepcopy(mon.model)
    with pytest.raises(ValueError, match="cuts"):
        model.split_region(0, tours["sunny"][:30], cuts=[0])
    with pytest.raises(ValueError, match="cuts"):
        model.split_region(0, tours["sunny"][:30], cuts=[20, 10])
    n = model.n_regions
    assert model.split_region(0, tours["sunny"][:30], cuts=[15]) == [0, n]
    with pytest.raises(ValueError, match="start < end"):
        model.record_training_split(5, 5, 0)
