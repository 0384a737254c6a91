"""The memories of remembered patches and frames (hdloc.memory): PatchMemory, FrameMemory, FrameTracker."""

import numpy as np
import pytest
from conftest import WORLD_H, WORLD_W

import hdloc
from hdloc import NoveltyConfig
from hdloc.novelty import NovelObjectDetector

W, H = WORLD_W, WORLD_H


# ---------------------------------------------------------------- the patch memory (beyond the thesis)
def _unit_rows(rng, n, d, nnz=4):
    m = np.zeros((n, d), np.float32)
    for r in range(n):
        m[r, rng.choice(d, nnz, replace=False)] = rng.random(nnz) + 0.1
    return m / np.linalg.norm(m, axis=1, keepdims=True)


def _features(dense, grid):
    rows, cols = np.nonzero(dense)
    indptr = np.zeros(dense.shape[0] + 1, np.int64)
    np.add.at(indptr, rows + 1, 1)
    return hdloc.PatchFeatures(
        np.cumsum(indptr), cols.astype(np.int32), dense[rows, cols], grid, (0, 0), dense.shape[1]
    )


def test_greedy_leaders_matches_a_plain_loop(rng):
    from hdloc.memory._kernels import greedy_leaders

    for n, bins, nnz, min_dot in ((60, 12, 2, 0.8), (300, 40, 4, 0.5), (300, 40, 4, 0.2), (20, 12, 2, 0.0)):
        dense = _unit_rows(rng, n, bins, nnz=nnz)
        f = _features(dense, (n, 1))
        cand = rng.permutation(n).astype(np.int64)[: n - 5]
        got = greedy_leaders(f.indptr, f.indices, f.values, cand, min_dot)
        kept = []
        for p in cand:
            if all(dense[p] @ dense[q] < min_dot for q in kept):
                kept.append(p)
        np.testing.assert_array_equal(cand[got], kept)
        assert 1 <= len(kept) < len(cand) or min_dot == 0.0
    assert not greedy_leaders(f.indptr, f.indices, f.values, cand[:0], 0.5).size


def test_patch_memory_covers_its_frames_and_scores_exactly(rng, tmp_path):
    frames = [_features(np.vstack([_unit_rows(rng, 6, 40, 3) for _ in range(2)]), (3, 4)) for _ in range(12)]
    mem = hdloc.memory.PatchMemory(0.6).fit_features(frames)
    dense_all = np.vstack([f.to_dense() for f in frames]).astype(np.float64)
    dense_mem = (
        hdloc.PatchFeatures(mem.indptr_, mem.indices_, mem.values_, (len(mem), 1), (0, 0), 40)
        .to_dense()
        .astype(np.float64)
    )
    # every training patch lies within the radius of a kept one; kept ones are >= radius apart
    d_all = np.sqrt(np.maximum(2 - 2 * dense_all @ dense_mem.T, 0))
    assert d_all.min(1).max() < 0.6 + 1e-6
    d_mem = np.sqrt(np.maximum(2 - 2 * dense_mem @ dense_mem.T, 0)) + 10 * np.eye(len(mem))
    assert d_mem.min() >= 0.6 - 1e-6
    # scores are the exact nearest-remembered distances
    q = _features(_unit_rows(rng, 12, 40, 3), (3, 4))
    ref = np.sqrt(np.maximum(2 - 2 * (q.to_dense().astype(np.float64) @ dense_mem.T).max(1), 0)).reshape(3, 4)
    np.testing.assert_allclose(mem.distances_features(q), ref, atol=1e-5)
    assert mem.threshold(2.0) == pytest.approx(mem.median_ + 2.0 * mem.spread_)
    # persistence: a round trip, and clear errors for bad files and inputs
    path = mem.save(tmp_path / "mem.npz")
    back = hdloc.memory.PatchMemory.load(path)
    np.testing.assert_allclose(back.distances_features(q), mem.distances_features(q))
    assert back.threshold() == mem.threshold()
    bad = tmp_path / "bad.npz"
    bad.write_bytes(path.read_bytes()[:100])
    with pytest.raises(hdloc.ModelFormatError, match="truncated or corrupt"):
        hdloc.memory.PatchMemory.load(bad)
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(hdloc.ModelFormatError, match="not an hdloc patch memory"):
        hdloc.memory.PatchMemory.load(tmp_path / "other.npz")
    with pytest.raises(hdloc.HdlocError, match="at least 10 frames"):
        hdloc.memory.PatchMemory().fit_features(frames[:4])
    with pytest.raises(hdloc.HdlocError, match="bins"):
        mem.distances_features(_features(_unit_rows(rng, 12, 30, 3), (3, 4)))
    with pytest.raises(hdloc.HdlocError, match="not calibrated"):
        hdloc.memory.PatchMemory().fit_features(frames[:4], calibrate=False).threshold()


def test_memory_with_its_own_features(world_model, tmp_path):
    model, frames = world_model
    mem = hdloc.memory.PatchMemory().fit(frames[:40])
    assert mem.config.achromatic_saturation == 0.15
    det = NovelObjectDetector(model, NoveltyConfig(multiplier=3.0), memory=mem)
    grid = det.scores(frames[41])
    ref = mem.distances_features(hdloc.features.FeatureExtractor(mem.config)(frames[41]))
    np.testing.assert_array_equal(grid, ref)
    assert not np.array_equal(
        grid,
        hdloc.memory.PatchMemory()
        .fit_features([model.features(f) for f in frames[:40]])
        .distances_features(model.features(frames[41])),
    )
    with pytest.raises(hdloc.HdlocError, match=r"scores\(frame\)"):
        det.scores_features(model.features(frames[41]))
    back = hdloc.memory.PatchMemory.load(mem.save(tmp_path / "m.npz"))
    assert back.config == mem.config
    np.testing.assert_array_equal(back.distances(frames[41]), grid)
    with pytest.raises(hdloc.HdlocError, match=r"fit\(frames\)"):
        hdloc.memory.PatchMemory().fit_features([model.features(f) for f in frames[:10]]).features(frames[0])
    # the thesis's path through scores(frame): the model's D_p
    plain = NovelObjectDetector(model)
    np.testing.assert_array_equal(plain.scores(frames[41]), model.recognize(frames[41]).patch_distances)


# ---------------------------------------------------------------- the frame memory (beyond the thesis)
def _l1_reference(train_desc, q):
    return np.abs(train_desc - q[None]).sum(1)


def _place_tour(rng, n_places):
    """10 frames of 12 patches from each of ``n_places`` "places" (8 patches each, over bins 0..29
    of 40: bins 30.. unused), with a patch memory (radius 0.3) of them."""
    places = [np.pad(_unit_rows(rng, 8, 30, 3), ((0, 0), (0, 10))) for _ in range(n_places)]
    frames = [_features(places[k // 10][rng.integers(0, 8, 12)], (3, 4)) for k in range(10 * n_places)]
    return places, frames, hdloc.memory.PatchMemory(0.3).fit_features(frames)


def test_frame_memory_matches_a_plain_l1_search(rng, tmp_path):
    # 30 frames of 12 patches over 40 bins, each frame drawing its patches from one of 3 "places"
    places, frames, mem = _place_tour(rng, 3)
    labels = np.repeat([0, 1, 2], 10)
    fm = hdloc.memory.FrameMemory(mem, exclude=2).fit_features(frames, labels)
    assert len(fm) == 30 and fm.threshold(2.0) == pytest.approx(fm.median_ + 2.0 * fm.spread_)
    # descriptors: histograms of nearest remembered patches, column 0 the novel ones, summing to 1
    idx, dist = mem.nearest(frames[4])
    want = np.zeros(len(mem) + 1)
    for i, d in zip(idx.ravel(), dist.ravel()):
        want[0 if d > fm.novel_distance_ else i + 1] += 1 / 12
    np.testing.assert_allclose(fm.describe(frames[4]), want, atol=1e-6)
    # a query is matched to the nearest remembered frame by plain L1
    train = np.array([fm.describe(f) for f in frames])
    q = _features(places[1][rng.integers(0, 8, 12)], (3, 4))
    m = fm.match_features(q)
    ref = _l1_reference(train, fm.describe(q))
    assert m.distance == pytest.approx(ref.min(), abs=1e-5) and ref[m.frame] == pytest.approx(ref.min(), abs=1e-5)
    assert m.label == 1
    # a frame of bins no training patch uses is wholly novel: distance 2, over the threshold
    alien = np.zeros((12, 40), np.float32)
    alien[:, 35] = 1.0
    far = fm.match_features(_features(alien, (3, 4)))
    assert far.distance == pytest.approx(2.0) and far.distance > fm.threshold()
    # remembering it (label 7) makes it a known view of label 7
    assert fm.remember([_features(alien, (3, 4))], 7) == 31
    again = fm.match_features(_features(alien, (3, 4)))
    assert again.distance == pytest.approx(0.0, abs=1e-6) and again.label == 7
    # persistence
    back = hdloc.memory.FrameMemory.load(fm.save(tmp_path / "fm.npz"))
    assert back.match_features(q) == fm.match_features(q) and back.threshold() == fm.threshold() and len(back) == 31
    bad = tmp_path / "bad.npz"
    bad.write_bytes((tmp_path / "fm.npz").read_bytes()[:200])
    with pytest.raises(hdloc.ModelFormatError):
        hdloc.memory.FrameMemory.load(bad)
    with pytest.raises(hdloc.ModelFormatError, match="not an hdloc frame memory"):
        hdloc.memory.FrameMemory.load(mem.save(tmp_path / "patches.npz"))
    # bad input
    with pytest.raises(ValueError, match="one label per frame"):
        hdloc.memory.FrameMemory(mem).fit_features(frames, labels[:5])
    with pytest.raises(hdloc.HdlocError, match="at least"):
        hdloc.memory.FrameMemory(mem, exclude=2).fit_features(frames[:8])
    with pytest.raises(hdloc.HdlocError, match="at least one frame"):
        hdloc.memory.FrameMemory(mem).fit_features([])


def test_frame_descriptors_kept_sparse_give_the_dense_distances(rng, tmp_path):
    """The frame memory keeps its descriptors as CSR rows: L1 by the kernel equals the dense
    formula, stacking and the columns used are those of the dense rows, and a file holding an
    entry twice is refused."""
    from hdloc.memory._kernels import l1_to_rows
    from hdloc.memory._rows import Rows

    dense = rng.random((9, 30)).astype(np.float32) * (rng.random((9, 30)) < 0.3)
    dense[4] = 0.0  # a frame with no entry at all
    dense /= np.maximum(dense.sum(1, keepdims=True), 1e-9)
    rows = Rows.of(list(dense[:5]) + [d[: 10 + i] for i, d in enumerate(dense[5:])], 30)
    np.testing.assert_array_equal(
        rows.dense(), np.vstack([dense[:5], *[np.pad(d[: 10 + i], (0, 20 - i)) for i, d in enumerate(dense[5:])]])
    )
    x = rng.random(34).astype(np.float32)  # longer than the rows: words newer than every frame
    x /= x.sum()
    ref = np.maximum(2 - 2 * np.minimum(rows.dense(), x[:30]).astype(np.float64).sum(1), 0)
    np.testing.assert_allclose(rows.l1(x), ref, atol=1e-6)
    np.testing.assert_allclose(l1_to_rows(rows.indptr, rows.indices, rows.values, 2, 7, x), ref[2:7], atol=1e-6)
    np.testing.assert_allclose(
        rows.l1(x[:20]), np.maximum(2 - 2 * np.minimum(rows.dense()[:, :20], x[:20]).sum(1), 0), atol=1e-6
    )
    both = rows.stack(Rows.of(dense[:2]))
    np.testing.assert_array_equal(both.dense(), np.vstack([rows.dense(), dense[:2]]))
    np.testing.assert_array_equal(rows.columns(1, 4), np.flatnonzero(rows.dense()[1:4].sum(0)))
    # a FrameMemory's file: entries written once; a file holding one twice is refused
    _, frames, mem = _place_tour(rng, 3)
    fm = hdloc.memory.FrameMemory(mem, exclude=2).fit_features(frames)
    assert isinstance(fm.descriptors_, np.ndarray) and fm.descriptors_.shape == (30, len(mem) + 1)
    np.testing.assert_allclose(fm.descriptors_.sum(1), 1.0, atol=1e-6)
    path = fm.save(tmp_path / "fm.npz")
    np.testing.assert_array_equal(hdloc.memory.FrameMemory.load(path).descriptors_, fm.descriptors_)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    for k in ("d_rows", "d_cols", "d_vals"):
        arrays[k] = np.concatenate([arrays[k], arrays[k][:1]])
    np.savez(tmp_path / "twice.npz", **arrays)
    with pytest.raises(hdloc.ModelFormatError, match="twice"):
        hdloc.memory.FrameMemory.load(tmp_path / "twice.npz")


def test_frame_tracker_matches_a_stretch_of_frames(rng):
    _, frames, mem = _place_tour(rng, 4)
    fm = hdloc.memory.FrameMemory(mem, exclude=2, calibrate=False).fit_features(frames)
    # restricted matching is the plain search over the window
    q = frames[25]
    full = np.array([np.abs(fm.describe(f) - fm.describe(q)).sum() for f in frames])
    m = fm.match_features(q, around=5, window=3)
    assert 2 <= m.frame <= 8 and m.distance == pytest.approx(full[2:9].min(), abs=1e-5)
    with pytest.raises(ValueError, match="outside"):
        fm.match_features(q, around=100, window=3)
    # the tracker against a plain reference: argmin_j sum_k d(t-k, j-k)
    tour = [frames[i] for i in range(12, 20)]
    d = np.array([[np.abs(fm.describe(f) - fm.describe(g)).sum() for g in frames] for f in tour])
    tr = hdloc.memory.FrameTracker(fm, length=4)
    for t, f in enumerate(tour):
        got = tr.step_features(f)
        ref = np.full(40, np.inf)
        for j in range(40):
            ks = range(min(4, t + 1))
            if j - max(ks) >= 0:
                ref[j] = sum(d[t - k, j - k] for k in ks)
        assert got.frame == int(np.argmin(ref)) and got.distance == pytest.approx(d[t, got.frame], abs=1e-5)
        own = tr.nearest()  # the frame's own nearest, from the same distances: FrameMemory.match
        assert own == fm.match_features(f) and own.distance == pytest.approx(d[t].min(), abs=1e-5)
    assert tr.last.frame == 19  # driven in step with the memory: it lands on the same frame
    # a frame remembered since the tracker started: the old distances are padded
    fm.remember([frames[0]], 9)
    assert tr.step_features(frames[20]).frame <= 40
    tr.reset()
    with pytest.raises(hdloc.HdlocError, match="before any step"):
        tr.nearest()
    assert tr.last is None and tr.step_features(frames[33]).frame == 33
    with pytest.raises(ValueError):
        hdloc.memory.FrameTracker(fm, length=0)


def test_local_distances_use_only_the_words_of_nearby_frames(rng):
    places, frames, mem = _place_tour(rng, 3)
    fm = hdloc.memory.FrameMemory(mem, exclude=2, calibrate=False).fit_features(frames)
    dense_mem = (
        hdloc.PatchFeatures(mem.indptr_, mem.indices_, mem.values_, (len(mem), 1), (0, 0), 40)
        .to_dense()
        .astype(np.float64)
    )
    q = _features(np.vstack([places[0][:6], places[2][:6]]), (3, 4))  # half from place 0, half from place 2
    span = 3
    words = sorted({int(i) for k in range(20 - span, 20 + span + 1) for i in mem.nearest(frames[k])[0].ravel()})
    ref = np.sqrt(np.maximum(2 - 2 * (q.to_dense().astype(np.float64) @ dense_mem[words].T).max(1), 0)).reshape(3, 4)
    got = fm.local_distances(q, 20, span)
    np.testing.assert_allclose(got, ref, atol=1e-5)
    assert got.ravel()[6:].max() < 0.3 and got.ravel()[:6].min() > 0.3  # place 2's patches known there, place 0's not
    with pytest.raises(ValueError, match="frame must lie"):
        fm.local_distances(q, 30)
    # local_known: the same cells as thresholding those distances, for thresholds either side of them
    for within in (0.1, 0.3, float(np.median(ref)), 1.0, 1.5):
        np.testing.assert_array_equal(fm.local_known(q, 20, span, within), ref <= within)
    with pytest.raises(ValueError, match="within must be"):
        fm.local_known(q, 20, span, -1.0)


def test_the_index_of_some_rows_is_the_index_made_anew(rng):
    """_rows_index filters an index's postings (row order and value order) to some rows instead of
    sorting them again: the same RowIndex as row_index of those rows."""
    from hdloc._core.sparse import row_index
    from hdloc.features.extract import csr_rows
    from hdloc.memory.frames import _rows_index

    db = _unit_rows(rng, 200, 30, 4)
    db[50] = db[7]  # equal values in a bin: the lower row comes first in the value order
    m = _features(db, (200, 1))
    full = row_index(m.indptr, m.indices, m.values, 30)
    for rows in (np.arange(200), np.sort(rng.choice(200, 37, replace=False)), np.array([7, 50]), np.array([3])):
        got = _rows_index(full, rows)
        want = row_index(*csr_rows(m.indptr, m.indices, m.values, rows), 30)
        for name, a, b in zip(got._fields, got, want):
            np.testing.assert_array_equal(a, b, err_msg=name)
    # the kernel against a plain filter: per bin, the kept rows' entries in their order, renumbered
    from hdloc.memory._kernels import kept_postings

    new_id = np.full(200, -1, np.int64)
    new_id[rows := np.array([0, 7, 50, 120, 199])] = np.arange(rows.size)
    ptr, r, v = kept_postings(full.colptr, full.v_rows, full.v_vals, new_id)
    for b in range(30):
        seg = slice(full.colptr[b], full.colptr[b + 1])
        keep = new_id[full.v_rows[seg]] >= 0
        np.testing.assert_array_equal(r[ptr[b] : ptr[b + 1]], new_id[full.v_rows[seg]][keep])
        np.testing.assert_array_equal(v[ptr[b] : ptr[b + 1]], full.v_vals[seg][keep])


def test_bright_cells_match_a_plain_loop(rng):
    cfg = hdloc.FeatureConfig(patch_size=5, hop=3)
    frame = (rng.random((20, 26, 3)) * 255).astype(np.uint8)
    frame[2:12, 4:15] = 255
    got = hdloc.memory.bright_cells(frame, cfg)
    import cv2

    v = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV_FULL)[..., 2] >= 0.95 * 255
    rows, cols = cfg.grid_shape(20, 26)
    ref = np.array([[v[r * 3 : r * 3 + 5, c * 3 : c * 3 + 5].mean() >= 0.5 for c in range(cols)] for r in range(rows)])
    np.testing.assert_array_equal(got, ref)
    assert got.any() and not got.all()


def test_a_computed_nearest_search_stands_in_for_the_features(rng):
    _, frames, mem = _place_tour(rng, 3)
    fm = hdloc.memory.FrameMemory(mem, exclude=2, calibrate=False).fit_features(frames)
    q = frames[17]
    nn = mem.nearest(q)
    np.testing.assert_array_equal(fm.describe(None, nn), fm.describe(q))
    assert fm.match_features(None, nearest=nn) == fm.match_features(q)
    a, b = hdloc.memory.FrameTracker(fm), hdloc.memory.FrameTracker(fm)
    assert [a.step_features(f) for f in frames[10:15]] == [b.step_features(None, mem.nearest(f)) for f in frames[10:15]]


def _remember_one_by_one(fm, features, labels):
    """The reference: each frame's patches remembered in turn, then every frame described against
    the grown memory (what ``FrameMemory.remember`` did before ``remember_frames``)."""
    added = [fm.patches.remember(f) for f in features]
    return fm.remember(features, labels, patches=False), added


def test_remembering_frames_at_once_equals_one_by_one(rng, world_model):
    import copy

    _, frames, _ = _place_tour(rng, 3)
    extra = _place_tour(rng, 2)[1]  # other "places": most of their patches are new rows
    model, world = world_model
    wm = hdloc.memory.PatchMemory().fit(world[:40:2])
    cases = [
        (hdloc.memory.FrameMemory(_place_tour(rng, 3)[2], calibrate=False).fit_features(frames), extra),
        (
            hdloc.memory.FrameMemory(wm, calibrate=False).fit_features([wm.features(f) for f in world[:40:2]]),
            [wm.features(f) for f in world[41:120:3]],
        ),
    ]
    zero = False  # some frame added no row (the numbering of the rows' frames must not slip)
    for fm, new in cases:
        a, b = copy.deepcopy(fm), copy.deepcopy(fm)
        n_rows, first = len(fm.patches), int(fm.patches.frame_of_.max()) + 1
        size, added = _remember_one_by_one(a, new, 5)
        assert size == b.remember(new, 5) == len(fm) + len(new)
        assert len(b.patches) > n_rows  # rows were added
        zero = zero or 0 in added
        for attr in ("indptr_", "indices_", "values_"):
            np.testing.assert_array_equal(getattr(a.patches, attr), getattr(b.patches, attr))
        # each row is credited to the frame of the batch that added it
        np.testing.assert_array_equal(b.patches.frame_of_[n_rows:], np.repeat(first + np.arange(len(new)), added))
        np.testing.assert_array_equal(a.descriptors_, b.descriptors_)
        np.testing.assert_array_equal(a.labels_, b.labels_)
        # the nearest grids it returns are those of the grown memory
        c = copy.deepcopy(fm)
        for f, (idx, dist) in zip(new, c.patches.remember_frames(new)):
            ref_i, ref_d = c.patches.nearest(f)
            np.testing.assert_array_equal(idx, ref_i)
            np.testing.assert_array_equal(dist, ref_d)
    assert zero
    assert fm.patches.remember_frames([]) == []
    with pytest.raises(hdloc.HdlocError, match="bins per patch"):
        cases[0][0].patches.remember_frames([wm.features(world[0])])


def test_a_search_within_a_distance_is_exact_up_to_it_and_keeps_the_word_histograms(world_model):
    """nearest(within=t) gives the exact row and distance of every patch up to t and a distance
    beyond t to the others; a frame memory describes frames with it (its novel-patch threshold),
    and the histograms are those of the exact search."""
    _, frames = world_model
    fm = hdloc.memory.FrameMemory(calibrate=False).fit(frames[:60:2])
    mem, t = fm.patches, fm.novel_distance_
    far_seen = 0
    for x in frames[61:120:15]:
        f = mem.features(x)
        ref_i, ref_d = mem.nearest(f)
        got_i, got_d = mem.nearest(f, within=t)
        near = ref_d <= t
        np.testing.assert_array_equal(got_i[near], ref_i[near])
        np.testing.assert_array_equal(got_d[near], ref_d[near])
        assert np.all(got_d[~near] > t) and np.all(got_d[~near] >= ref_d[~near])
        far_seen += int((~near).sum())
        np.testing.assert_array_equal(fm.describe(f), fm.describe(f, (ref_i, ref_d)))
    assert far_seen > 0  # the frames had patches beyond the threshold
    with pytest.raises(ValueError, match="within"):
        mem.nearest(f, within=-0.1)


def test_fit_on_frames_shares_the_patch_memorys_calibration_and_gives_the_same_memory(world_model):
    """``FrameMemory.fit`` calibrates on the patch memory's own memory of the even frames
    and its odd frames' nearest patches, built once: the same words, threshold, calibration and
    histograms as a frame memory fitted on an already fitted patch memory (which builds its own)."""
    _, frames = world_model
    shared = hdloc.memory.FrameMemory().fit(frames[:64])
    patches = hdloc.memory.PatchMemory().fit(frames[:64])
    own = hdloc.memory.FrameMemory(patches).fit_features([patches.features(f) for f in frames[:64]])
    np.testing.assert_array_equal(shared.patches.indices_, own.patches.indices_)
    assert (shared.patches.median_, shared.patches.spread_) == (own.patches.median_, own.patches.spread_)
    assert (shared.median_, shared.spread_, shared.novel_distance_) == (own.median_, own.spread_, own.novel_distance_)
    np.testing.assert_array_equal(shared.descriptors_, own.descriptors_)
    assert shared.threshold() > 0 and shared.spread_ > 0  # the calibration scored frames


@pytest.mark.parametrize("threads", [2, 3])
def test_the_nearest_patch_search_gives_the_same_answer_in_threads(world_model, monkeypatch, threads):
    from hdloc._core import threads as _threads
    from hdloc._core.sparse import nearest_neighbour
    from hdloc.memory import _search as _memory

    _, frames = world_model
    mem = hdloc.memory.PatchMemory().fit(frames[:60:3])
    f = mem.features(frames[100])
    assert f.n_patches >= 2 * _memory._MIN_ROWS  # it is split
    want = nearest_neighbour(f.indptr, f.indices, f.values, *mem._post[:3], len(mem))  # the plain search
    monkeypatch.setattr(_threads, "THREADS", threads)
    idx, dist = mem.nearest(f)
    np.testing.assert_array_equal(idx.ravel(), want[0])
    np.testing.assert_array_equal(dist.ravel(), np.sqrt(np.maximum(2.0 - 2.0 * want[1], 0.0)).astype(np.float32))
    monkeypatch.setattr(_threads, "THREADS", 1)
    np.testing.assert_array_equal(mem.nearest(f)[0], idx)


def test_the_threaded_search_survives_a_fork(world_model):
    """A vector env forks workers after the parent searched: the child must not wait on the
    parent's (absent) search threads."""
    import multiprocessing as mp

    _, frames = world_model
    mem = hdloc.memory.PatchMemory().fit(frames[:40:4])
    f = mem.features(frames[50])
    want = mem.nearest(f)[0]  # the parent's pool exists now
    ctx = mp.get_context("fork")
    with ctx.Pool(1) as pool:
        got = pool.apply_async(_nearest_rows, (mem, f)).get(timeout=60)
    np.testing.assert_array_equal(got, want)


def _nearest_rows(mem, f):
    return mem.nearest(f)[0]


def test_set_threads_is_checked_and_returns_the_previous_number():
    from hdloc._core import threads as _threads

    prev = hdloc.set_threads(3)
    try:
        assert _threads.THREADS == 3 and hdloc.set_threads(1) == 3
        with pytest.raises(ValueError, match="int >= 1"):
            hdloc.set_threads(0)
    finally:
        hdloc.set_threads(prev)
    for old in ("memory.set_search_threads", "percepts.set_label_threads"):
        sub, name = old.split(".")
        with pytest.raises(AttributeError, match="hdloc.set_threads"):
            getattr(getattr(hdloc, sub), name)


def test_the_inverted_file_search_matches_a_plain_search_of_the_probed_lists(rng):
    """probe_nearest against numpy: the nearest row among the rows of the lists whose centroids
    have the largest dots with the patch (ties: lower list, lower row)."""
    from hdloc.memory._kernels import list_postings, probe_nearest

    db = _unit_rows(rng, 300, 40, 4)
    cent = _unit_rows(rng, 12, 40, 10)
    cent = np.vstack([cent, cent[3]])  # list 12: a twin of list 3 that no row is filed under (probed, empty)
    lists = np.argmax(db @ cent.T, axis=1).astype(np.int32)
    assert not (lists == 12).any()
    q = np.vstack([_unit_rows(rng, 60, 40, 3), db[:5]])  # some patches equal to remembered rows
    f, m = _features(q, (q.shape[0], 1)), _features(db, (db.shape[0], 1))
    layout = list_postings(m.indptr, m.indices, m.values, lists, cent.shape[0], 40)
    cent_t = np.ascontiguousarray(cent.T)
    for probe in (1, 3, 13):
        idx, dot = probe_nearest(f.indptr, f.indices, f.values, cent_t, probe, layout, len(db), 0, len(q))
        for p in range(len(q)):
            c = q[p] @ cent.T
            chosen = np.argsort(-c, kind="stable")[:probe]
            rows = np.flatnonzero(np.isin(lists, chosen))
            d = db[rows] @ q[p]
            want = rows[np.argmax(d)] if d.size and d.max() > 0 else 0
            assert idx[p] == want and dot[p] == pytest.approx(max(d.max(initial=0.0), 0.0), abs=1e-6)
    # the lists chosen once (probe_lists) and searched (probe_chosen), over a range of patches: the same
    from hdloc.memory._kernels import probe_chosen, probe_lists

    for probe, (lo, hi) in ((1, (0, len(q))), (3, (7, 40)), (30, (0, len(q)))):
        chosen, count = probe_lists(f.indptr, f.indices, f.values, cent_t, probe, lo, hi)
        assert chosen.shape == (hi - lo, probe) and (count == min(probe, cent.shape[0])).all()
        dense = q[lo:hi].astype(np.float64) @ cent.T.astype(np.float64)  # largest first; ties (the twin, 0): lower list
        want_lists = np.argsort(-dense, axis=1, kind="stable")[:, :probe]
        np.testing.assert_array_equal(chosen[:, : want_lists.shape[1]], want_lists)
        got = probe_chosen(f.indptr, f.indices, f.values, chosen, count, layout, len(db), lo, hi, np.inf)
        want = probe_nearest(f.indptr, f.indices, f.values, cent_t, probe, layout, len(db), lo, hi)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])
        for enough in (0.3, 0.6):  # stopping at a row that reaches it: the same patches reach it
            some = probe_chosen(f.indptr, f.indices, f.values, chosen, count, layout, len(db), lo, hi, enough)
            np.testing.assert_array_equal(some[1] >= enough, want[1] >= enough)
            below = want[1] < enough
            np.testing.assert_array_equal(some[0][below], want[0][below])
            rows = some[0][~below]
            np.testing.assert_allclose(np.sum(db[rows] * q[lo:hi][~below], axis=1), some[1][~below], atol=1e-6)
    # dense columns for a list's common bins (every bin, none, the default) change no answer, bit for bit
    for share in (0.0, 2.0):
        other = list_postings(m.indptr, m.indices, m.values, lists, cent.shape[0], 40, share)
        assert (other[7] >= 0).all() if share == 0.0 else (other[7] < 0).all()
        for probe in (1, 3):
            got = probe_nearest(f.indptr, f.indices, f.values, cent_t, probe, other, len(db), 0, len(q))
            want = probe_nearest(f.indptr, f.indices, f.values, cent_t, probe, layout, len(db), 0, len(q))
            np.testing.assert_array_equal(got[0], want[0])
            np.testing.assert_array_equal(got[1], want[1])
    assert (layout[7] >= 0).any() and (layout[7] < 0).any()  # the default mixes both
    # probing every list is the exact search
    from hdloc._core.sparse import nearest_neighbour, postings

    exact = nearest_neighbour(f.indptr, f.indices, f.values, *postings(m.indptr, m.indices, m.values, 40), len(db))
    np.testing.assert_array_equal(idx, exact[0])
    np.testing.assert_array_equal(dot, exact[1])


def test_list_bitmaps_and_dense_columns_over_many_words_match_numpy(rng):
    """Bins over several 64-bin words, dense columns for every bin, none, or the default share:
    probe_nearest is the numpy search of the probed lists, the same bit for bit in every layout."""
    from hdloc.memory._kernels import list_postings, probe_nearest

    d = 300
    db = np.vstack([_unit_rows(rng, 150, d, 6), _unit_rows(rng, 100, 70, 8) @ np.eye(70, d, 200, np.float32)])
    cent = _unit_rows(rng, 7, d, 60)
    lists = np.argmax(db @ cent.T, axis=1).astype(np.int32)
    q = np.vstack([_unit_rows(rng, 50, d, 5), db[::25]])
    f, m = _features(q, (q.shape[0], 1)), _features(db, (db.shape[0], 1))
    cent_t = np.ascontiguousarray(cent.T)
    answers = []
    for share in (0.0, 0.25, 2.0):
        layout = list_postings(m.indptr, m.indices, m.values, lists, cent.shape[0], d, share)
        lptr, dir_bin, dense_at, bits, rank = layout[0], layout[1], layout[7], layout[9], layout[10]
        assert bits.shape == (7, 5) and (
            (dense_at >= 0).all() if share == 0.0 else (dense_at >= 0).any() != (share > 1)
        )
        for c in range(7):  # each list's bitmap holds its bins; the ranks count its bins below each word
            bins = dir_bin[lptr[c] : lptr[c + 1]]
            flags = np.unpackbits(bits[c].view(np.uint8), bitorder="little")[:d].astype(bool)
            np.testing.assert_array_equal(np.flatnonzero(flags), bins)
            np.testing.assert_array_equal(rank[c], np.searchsorted(bins, 64 * np.arange(bits.shape[1])))
        idx, dot = probe_nearest(f.indptr, f.indices, f.values, cent_t, 2, layout, len(db), 0, len(q))
        for p in range(len(q)):
            rows = np.flatnonzero(np.isin(lists, np.argsort(-(q[p] @ cent.T), kind="stable")[:2]))
            dd = db[rows] @ q[p]
            assert idx[p] == (rows[np.argmax(dd)] if dd.size and dd.max() > 0 else 0)
            assert dot[p] == pytest.approx(max(dd.max(initial=0.0), 0.0), abs=1e-6)
        answers.append((idx, dot))
    for idx, dot in answers[1:]:
        np.testing.assert_array_equal(idx, answers[0][0])
        np.testing.assert_array_equal(dot, answers[0][1])


def test_an_indexed_memory_finds_nearly_every_nearest_patch_and_saves(world_model, tmp_path):
    model, frames = world_model
    exact = hdloc.memory.PatchMemory().fit(frames[:60])
    index = hdloc.memory.IndexConfig(probe=4)
    fast = hdloc.memory.PatchMemory(index=index).fit(frames[:60])
    assert fast.centroids_ is not None and fast.lists_.shape == (len(fast),)
    # every row is in the list of its nearest centroid
    f = fast._as_features()
    np.testing.assert_array_equal(fast.lists_, hdloc.percepts.NearestMeanClassifier(fast.centroids_).dots(f)[0])
    test = [fast.features(x) for x in frames[60:80]]
    # leader selection by the index keeps a few more patches (a patch whose near leader it misses)
    assert len(exact) <= len(fast) <= 1.25 * len(exact)
    # against the exact search of the same rows: never nearer, and the same row for most patches
    same_rows = hdloc.memory.PatchMemory(fast.radius, fast.config)._set(
        fast.indptr_, fast.indices_, fast.values_, fast.n_features_, fast.frame_of_
    )
    got = [fast.nearest(t) for t in test]
    ref = [same_rows.nearest(t) for t in test]
    assert all(np.all(g[1] >= r[1] - 1e-6) for g, r in zip(got, ref))
    assert np.mean(np.concatenate([(g[0] == r[0]).ravel() for g, r in zip(got, ref)])) >= 0.9
    full = hdloc.memory.PatchMemory(index=hdloc.memory.IndexConfig(probe=10_000)).fit(frames[:60])
    np.testing.assert_array_equal(  # probing every list: the exact memory and search
        np.concatenate([full.distances_features(t).ravel() for t in test]),
        np.concatenate([exact.distances_features(t).ravel() for t in test]),
    )
    back = hdloc.memory.PatchMemory.load(fast.save(tmp_path / "ix.npz"))
    assert back.index == index
    np.testing.assert_array_equal(back.lists_, fast.lists_)
    np.testing.assert_array_equal(back.distances_features(test[0]), fast.distances_features(test[0]))
    places = hdloc.memory.FrameMemory(patches=fast, calibrate=False).fit_features(
        [fast.features(x) for x in frames[:60]]
    )
    again = hdloc.memory.FrameMemory.load(places.save(tmp_path / "frames.npz"))  # its patch memory's index too
    np.testing.assert_array_equal(again.patches.centroids_, fast.centroids_)
    np.testing.assert_array_equal(again.patches.lists_, fast.lists_)
    assert again.match_features(test[3]) == places.match_features(test[3])
    added = fast.remember(test[0])  # rows appended get their lists
    assert fast.lists_.shape == (len(fast),) and added >= 0
    assert fast.remember(test[0]) == 0  # searched through the memory's own filing: nothing new the second time
    with pytest.raises(ValueError, match="probe"):
        hdloc.memory.IndexConfig(probe=0)


def test_an_indexed_search_is_exact_beyond_a_distance(world_model):
    """exact_above: every patch the index puts beyond the distance is searched exactly up to it, so
    each patch lies on the exact search's side of a threshold there, and one within it that the
    index put beyond gets the exact search's nearest patch."""
    model, frames = world_model
    fast = hdloc.memory.PatchMemory(index=hdloc.memory.IndexConfig(probe=2)).fit(frames[:60])
    same_rows = hdloc.memory.PatchMemory(fast.radius, fast.config)._set(
        fast.indptr_, fast.indices_, fast.values_, fast.n_features_, fast.frame_of_
    )
    test = [fast.features(x) for x in frames[60:80]]

    def both(mem, **kw):
        out = [mem.nearest(t, **kw) for t in test]
        return np.concatenate([i.ravel() for i, _ in out]), np.concatenate([d.ravel() for _, d in out])

    ref_i, ref = both(same_rows)
    _, plain = both(fast)
    thr = float(np.quantile(ref, 0.8))
    got_i, got = both(fast, exact_above=thr)
    assert np.mean(plain > ref + 1e-6) > 0.01  # the plain index does miss nearer patches here
    np.testing.assert_array_equal(got > thr, ref > thr)
    found = (plain > thr) & (ref <= thr)  # within the distance, but put beyond it by the index
    assert found.sum() > 0
    np.testing.assert_array_equal(got_i[found], ref_i[found])  # the exact search's nearest patch
    np.testing.assert_allclose(got[found], ref[found], atol=1e-6)
    np.testing.assert_array_equal(got[plain <= thr], plain[plain <= thr])  # the index's answer where it was within
    assert np.all(got >= ref - 1e-6) and np.all(got <= plain + 1e-6)
    with pytest.raises(ValueError, match="exact_above must be a distance"):
        fast.nearest(test[0], exact_above=-1.0)


def test_growing_lists_reach_what_a_search_of_all_rows_reaches(rng):
    """Leader selection's growing segments (GrowingLists) against one inverted file of every row
    added so far, built anew after each addition (the search the segments replace)."""
    from hdloc.memory._kernels import list_postings, probe_nearest
    from hdloc.memory._search import GrowingLists

    cent = _unit_rows(rng, 9, 40, 10)
    cent_t = np.ascontiguousarray(cent.T)
    grow = GrowingLists(40, cent_t, 3)
    rows = np.zeros((0, 40), np.float32)
    q = _features(_unit_rows(rng, 150, 40, 3), (150, 1))  # enough patches to split over threads
    for n in (5, 1, 0, 9, 3, 17, 2, 40):
        new = _unit_rows(rng, n, 40, 4) if n else np.zeros((0, 40), np.float32)
        lists = np.argmax(new @ cent.T, axis=1).astype(np.int32)
        nf = _features(new, (n, 1))
        grow.add(nf.indptr, nf.indices, nf.values, lists)
        rows = np.vstack([rows, new])
        m = _features(rows, (len(rows), 1))
        all_lists = np.argmax(rows @ cent.T, axis=1).astype(np.int32)
        layout = list_postings(m.indptr, m.indices, m.values, all_lists, 9, 40)
        dots = probe_nearest(q.indptr, q.indices, q.values, cent_t, 3, layout, len(rows), 0, q.n_patches)[1]
        for min_dot in (0.2, 0.5, 0.8):
            np.testing.assert_array_equal(grow.reaches(q, min_dot), dots >= min_dot)
    assert [p[3] for p in grow.parts] == sorted((p[3] for p in grow.parts), reverse=True)  # doubling segments
    assert sum(p[3] for p in grow.parts) == len(rows)


def test_growing_segments_reach_what_a_search_of_all_rows_reaches(rng):
    """The exact memory's growing segments (Growing): a patch reached by a larger segment skips the
    smaller ones, and reaching is still "some row added so far has a dot of at least min_dot"."""
    from hdloc.memory._search import Growing

    grow = Growing(40)
    rows = np.zeros((0, 40), np.float32)
    q = _features(_unit_rows(rng, 150, 40, 3), (10, 15))  # enough patches to split over threads
    most = 0
    for n in (5, 1, 0, 9, 3, 17, 2, 40, 9, 4):
        new = _unit_rows(rng, n, 40, 4) if n else np.zeros((0, 40), np.float32)
        nf = _features(new, (n, 1))
        grow.add(nf.indptr, nf.indices, nf.values)
        rows = np.vstack([rows, new])
        dots = (q.to_dense().astype(np.float64) @ rows.T.astype(np.float64)).max(1) if len(rows) else np.zeros(150)
        for min_dot in (0.2, 0.5, 0.8):
            np.testing.assert_array_equal(grow.reaches(q, min_dot), dots >= min_dot - 1e-9)
        most = max(most, len(grow.parts))
    assert most >= 3  # searched over several segments
