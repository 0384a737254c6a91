"""hdloc places: descriptors against numpy references, the filter on hand-made sequences, persistence."""

import dataclasses
import warnings

import cv2
import naive
import numpy as np
import pytest

import hdloc
from hdloc.config import PlaceConfig
from hdloc.recognition import places as P
from hdloc.recognition._kernels import row_dots, sparse_cell_histograms, sparse_cells


def _hsv(rng, h=23, w=31):
    return rng.integers(0, 256, (h, w, 3), dtype=np.uint8)


@pytest.mark.parametrize("soft", [False, True])
def test_sparse_cell_histograms_match_plain_loops(rng, soft):
    hsv = _hsv(rng)
    hsv[0, :5] = [0, 0, 0]  # the channel ends: bins clamp (saturation, value) or wrap (hue)
    hsv[1, :5] = [255, 255, 255]
    hsv[2:5, :6] = 7  # a flat patch: bins with many pixels
    h, w = hsv.shape[:2]
    cfg = PlaceConfig(hue_bins=7, sat_bins=3, val_bins=4, cells=(2, 3), soft=soft)
    cells = P.cell_map((h, w), cfg.cells)
    (lh, wh), (ls, ws), (lv, wv) = (P.bin_lut(n, soft, c) for n, c in ((7, True), (3, False), (4, False)))
    want_c, want_g = naive.cell_histograms(hsv, (2, 3), (7, 3, 4), soft)
    work, touched = np.zeros(6 * 84, np.float32), np.empty(6 * 84, np.int64)
    for power in (1.0, 0.5, 0.5):  # the buffer is left zeroed: the next frame gives the right answer too
        idx, val, grey = sparse_cell_histograms(hsv, cells, 6, lh, wh, ls, ws, lv, wv, 3, 4, 7, power, work, touched)
        dense = np.zeros(6 * 84)
        dense[idx] = val
        assert np.all(np.diff(idx) > 0) and not work.any()
        np.testing.assert_allclose(dense, naive.sparse_cells(want_c, power), atol=1e-6)
        np.testing.assert_allclose(grey, want_g, atol=1e-5)
    # every pixel counted once, whatever the binning
    np.testing.assert_allclose(grey.sum(), h * w, rtol=1e-6)
    np.testing.assert_allclose(want_c.sum(), h * w, rtol=1e-6)


def test_sparse_cells_and_row_dots_match_numpy(rng):
    hist = rng.random((4, 50)).astype(np.float32)
    hist[hist < 0.6] = 0
    hist[2] = 0  # an empty cell
    idx, val = sparse_cells(hist, 0.5)
    dense = np.zeros(hist.size)
    dense[idx] = val
    np.testing.assert_allclose(dense, naive.sparse_cells(hist, 0.5), atol=1e-6)
    rows = [sparse_cells(rng.random((4, 50)).astype(np.float32) * (rng.random((4, 50)) > 0.5), 0.5) for _ in range(6)]
    ip = np.r_[0, np.cumsum([r[0].size for r in rows])].astype(np.int64)
    post = hdloc._core.sparse.postings(
        ip, np.concatenate([r[0] for r in rows]), np.concatenate([r[1] for r in rows]), 200
    )
    dots = row_dots(idx, val, *post, 6)
    mats = np.zeros((6, 200))
    for k, (i, v) in enumerate(rows):
        mats[k, i] = v
    np.testing.assert_allclose(dots, mats @ dense, atol=1e-6)


def test_gradient_histograms_match_plain_loops(rng):
    from hdloc.features.gradients import gradient_histograms

    frame = rng.integers(0, 256, (30, 44, 3), dtype=np.uint8)
    frame[5:20, 10:30] = 200  # a bright block: strong edges in a few orientations
    grey = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY).astype(np.float64)
    want = naive.gradient_histograms(grey, (3, 4), 6)
    np.testing.assert_allclose(gradient_histograms(frame, (3, 4), 6), want, atol=2e-5)
    wide = cv2.resize(frame, (300, 200), interpolation=cv2.INTER_NEAREST)
    small = cv2.cvtColor(wide, cv2.COLOR_RGB2GRAY)
    small = cv2.resize(small, (120, 80), interpolation=cv2.INTER_AREA).astype(np.float64)  # wider frames: 120 px first
    np.testing.assert_allclose(gradient_histograms(wide), naive.gradient_histograms(small), atol=2e-5)
    # brightness and contrast drop out; the descriptor is unit length
    brighter = np.clip(frame.astype(float) * 0.5 + 40, 0, 255).astype(np.uint8)
    assert float(gradient_histograms(brighter) @ gradient_histograms(frame)) > 0.97
    assert np.linalg.norm(gradient_histograms(frame)) == pytest.approx(1.0, abs=1e-5)


def test_grey_world_white_balance_matches_numpy(rng):
    frame = rng.integers(0, 256, (40, 60, 3), dtype=np.uint8)
    frame[..., 2] //= 3  # a yellow cast
    cfg = PlaceConfig(equalize_value=False, width=None)
    got = P.prepare_hsv(frame, cfg)
    want = cv2.cvtColor(naive.greyworld(frame), cv2.COLOR_RGB2HSV_FULL)
    assert np.mean(np.abs(got.astype(int) - want.astype(int)) > 1) < 0.01
    balanced = naive.greyworld(frame).reshape(-1, 3).mean(0)
    assert np.ptp(balanced) < 2  # the channels' means are equal after it


def test_a_colour_cast_and_exposure_change_little(rng):
    """White balance and value equalisation: the same scene under a warm cast and a darker
    exposure stays closer to itself than to another scene."""
    a = rng.integers(0, 256, (8, 12, 3), dtype=np.uint8).repeat(20, 0).repeat(20, 1)
    b = rng.integers(0, 256, (8, 12, 3), dtype=np.uint8).repeat(20, 0).repeat(20, 1)
    warm = np.clip(a * np.array([1.0, 0.85, 0.6]) * 0.7, 0, 255).astype(np.uint8)
    rec = P.PlaceRecognizer(PlaceConfig(sequence="none")).fit([a, b])
    sims = rec.similarities(rec.describe(warm))
    assert sims[0] > sims[1] + 0.1
    plain = P.PlaceRecognizer(PlaceConfig(sequence="none", white_balance=None, equalize_value=False)).fit([a, b])
    assert plain.similarities(plain.describe(warm))[0] < sims[0]


def test_filter_matches_the_transition_matrix_reference(rng):
    cfg = PlaceConfig(steps=(0.2, 0.5, 0.2, 0.1), jump=1e-3, sharpness=0.7)
    chain_start = np.array([0, 0, 0, 0, 4, 4, 4])  # two remembered tours
    sims = rng.random((9, 7))
    want = naive.hmm_forward(sims, chain_start, cfg.steps, cfg.jump, cfg.sharpness)
    a = None
    for t, s in enumerate(sims):
        prior = np.full(7, 1 / 7) if a is None else P.transition_step(a, chain_start, cfg)
        a = prior * P.emission(s, cfg.sharpness)
        a /= a.sum()
        np.testing.assert_allclose(a, want[t], rtol=1e-9, atol=1e-12)


def _poses_with_holes(rng, n=23):
    """Poses on a 6 m x 4 m floor at 12 headings, a few of them unknown (NaN), over three tours."""
    poses = np.c_[rng.uniform(0, 6, n), rng.uniform(0, 4, n), np.deg2rad(30 * rng.integers(-6, 6, n))]
    poses[[3, 4, 17]] = np.nan
    return poses, np.repeat([0, 1, 2], [8, 9, 6])


def test_pose_filter_matches_the_transition_matrix_reference(rng):
    """sequence="poses": the links against a pair-by-pair reference, the forward pass against the
    explicit matrix, the Viterbi path against every path."""
    from hdloc.recognition import place_filter as F

    cfg = PlaceConfig(sequence="poses", reach=2.0, turn=30.0, jump=1e-3)
    poses, tour = _poses_with_holes(rng)
    T = naive.pose_transitions(poses, tour, cfg.reach, cfg.turn, cfg.max_step)
    ip, ix, w = F.pose_links(poses, tour, cfg)
    dense = np.zeros_like(T)
    np.add.at(dense, (np.repeat(np.arange(len(tour)), np.diff(ip)), ix), w)
    np.testing.assert_allclose(dense, T, atol=1e-12)
    assert (T > 0).sum() > 2 * len(tour)  # frames link to others, not only to themselves
    a = rng.random(len(tour))
    a /= a.sum()
    np.testing.assert_allclose(F.pose_step(a, (ip, ix, w), cfg.jump), (1 - cfg.jump) * a @ T + cfg.jump / len(tour))
    small = PlaceConfig(sequence="poses", reach=2.5, turn=60.0, jump=0.05)
    poses, tour = poses[:5], tour[:5]
    links = F.pose_links(poses, tour, small)
    T = naive.pose_transitions(poses, tour, small.reach, small.turn, small.max_step)
    log_t = np.maximum(np.log((1 - small.jump) * T + 1e-300), np.log(small.jump / 5))  # a step or a jump
    log_e = np.log(rng.random((5, 5)))
    np.testing.assert_array_equal(F.pose_viterbi_path(list(log_e), links, small.jump), naive.best_path(log_e, log_t))


def test_motion_links_match_the_explicit_reference(rng):
    from hdloc.recognition import place_filter as F

    cfg = PlaceConfig(sequence="poses", reach=2.0, turn=30.0)
    poses, tour = _poses_with_holes(rng)
    for forward, turn in ((1.0, 0.0), (0.0, np.pi / 6), (0.5, -np.pi / 6)):
        T = naive.motion_transitions(poses, tour, cfg.reach, cfg.turn, cfg.max_step, forward, turn)
        ip, ix, w = F.motion_links(poses, tour, cfg, forward, turn)
        dense = np.zeros_like(T)
        np.add.at(dense, (np.repeat(np.arange(len(tour)), np.diff(ip)), ix), w)
        np.testing.assert_allclose(dense, T, atol=1e-12)


def test_odometry_carries_the_pose_filter_through_views_that_say_nothing(rng):
    """Driving a remembered route, a stretch of views that say nothing (noise): told each step's motion,
    the pose filter keeps its place through it; without, it loses it."""
    route = _blocks(rng, 40)
    poses = np.c_[0.3 * np.arange(40), np.zeros(40), np.zeros(40)]
    query = _noisy(rng, route, 30.0)
    for k in range(12, 28):
        query[k] = rng.integers(0, 256, route[0].shape, dtype=np.uint8)
    memory = P.PlaceRecognizer(PlaceConfig(sequence="poses", reach=0.45)).fit(route, poses=poses)
    near = {}
    for motion in (None, (0.3, 0.0)):
        stream = memory.stream()
        got = np.array([stream.step(f, motion).frame for f in query])
        near[motion] = (np.mean(np.abs(got[12:28] - np.arange(12, 28)) <= 1), np.mean(np.abs(got - np.arange(40)) <= 1))
    assert near[(0.3, 0.0)][0] >= 0.3 and near[None][0] <= 0.1, near
    assert near[(0.3, 0.0)][1] >= near[None][1] + 0.3, near


def test_the_pose_filter_follows_a_robot_driving_the_other_way(rng):
    """A route remembered with its poses; driven backwards (with noise), the tour filter cannot
    follow (its transitions go one way), the pose filter does, and so does its offline decoding."""
    route = _blocks(rng, 40)
    poses = np.c_[0.3 * np.arange(40), np.zeros(40), np.zeros(40)]
    query = _noisy(rng, route[::-1], 30.0)
    want = np.arange(40)[::-1]
    hmm = P.PlaceRecognizer().fit(route, poses=poses)
    by_pose = P.PlaceRecognizer(PlaceConfig(sequence="poses")).fit(route, poses=poses)
    near = lambda got: np.mean(np.abs(np.asarray(got) - want) <= 1)  # noqa: E731
    assert near([m.frame for m in by_pose.match(query)]) >= 0.95
    assert near([m.frame for m in hmm.match(query)]) < near([m.frame for m in by_pose.match(query)])
    assert near(by_pose.decode(query)) >= 0.95 and near(hmm.decode(query)) <= 0.5
    assert all(0 < m.frame_confidence <= 1 for m in by_pose.match(query))


def _blocks(rng, n):
    """n distinct synthetic 'places' (random colour blocks) and a drive through them."""
    return [rng.integers(0, 256, (6, 8, 3), dtype=np.uint8).repeat(16, 0).repeat(16, 1) for _ in range(n)]


def _noisy(rng, frames, sigma=40.0):
    return [np.clip(f + rng.normal(0, sigma, f.shape), 0, 255).astype(np.uint8) for f in frames]


def test_the_filter_follows_a_route_single_frames_cannot(rng):
    """A remembered route of 40 places; the query drives it again with heavy noise, and every
    5th frame replaced by a view of a random place (a glare, a passer-by): single frames are
    fooled by those, the filter is not."""
    route = _blocks(rng, 40)
    labels = np.arange(40) // 10
    query = _noisy(rng, route)
    for k in range(4, 40, 5):
        query[k] = route[(k * 7 + 13) % 40]
    single = P.PlaceRecognizer(PlaceConfig(sequence="none")).fit(route, labels)
    hmm = P.PlaceRecognizer().fit(route, labels)
    frames_single = [m.frame for m in single.match(query)]
    frames_hmm = [m.frame for m in hmm.match(query)]
    assert np.mean(np.array(frames_single) == np.arange(40)) <= 0.85
    assert np.mean(np.abs(np.array(frames_hmm[3:]) - np.arange(3, 40)) <= 1) >= 0.95
    assert [m.label for m in hmm.match(query)][5:] == list(labels[5:])
    # offline decoding sees the whole sequence
    assert np.mean(np.abs(hmm.decode(query) - np.arange(40)) <= 1) >= 0.95


def test_mirror_matches_each_frame_and_its_mirror_image(rng):
    """``PlaceConfig.mirror``: the mirrored descriptor is the descriptor of the mirrored frame (its
    cells' columns swapped), and a remembered place seen mirrored — its walls on the other sides —
    is found as itself, as the unmirrored memory finds the frame seen straight."""
    from hdloc.recognition.descriptors import mirror_indices, mirrored_cells

    route = _blocks(rng, 12)
    cfg = PlaceConfig(sequence="none")
    for f in route[:4]:
        d, dm = P.describe_place(f, cfg), P.describe_place(np.ascontiguousarray(f[:, ::-1]), cfg)
        got = mirror_indices(d.indices, mirrored_cells(cfg.cells), cfg.n_bins)
        order = np.argsort(got)
        assert np.array_equal(got[order], dm.indices) and np.allclose(d.values[order], dm.values)
    flipped = _noisy(rng, [np.ascontiguousarray(f[:, ::-1]) for f in route], 10.0)
    plain = P.PlaceRecognizer(cfg).fit(route)
    mirror = P.PlaceRecognizer(dataclasses.replace(cfg, mirror=True)).fit(route)
    assert np.mean([m.frame == k for k, m in enumerate(plain.match(flipped))]) <= 0.5
    assert [m.frame for m in mirror.match(flipped)] == list(range(12))
    straight = _noisy(rng, route, 10.0)
    assert [m.frame for m in mirror.match(straight)] == [m.frame for m in plain.match(straight)] == list(range(12))


def test_shift_finds_a_view_moved_sideways_by_whole_cells(rng):
    """``PlaceConfig.shift`` (``grey_shift``): a view moved one cell column sideways (a lane over) holds the moved
    descriptor in the columns both views share, scores as the unmoved view (1 for the same picture),
    and is found where the unmoved memory is not — in colour (by a colour column) and in grey (by a
    column of the gradient cells)."""
    from hdloc.recognition.descriptors import shift_columns

    cfg = PlaceConfig(sequence="none", white_balance=None, equalize_value=False, width=None)
    route = [rng.integers(0, 256, (4, 16, 3), dtype=np.uint8).repeat(24, 0).repeat(24, 1) for _ in range(10)]

    def moved(by):  # each view moved right by ``by`` pixels, the frame's far edge coming in on the left
        return [np.ascontiguousarray(np.concatenate([f[:, -by:], f[:, :-by]], 1)) for f in route]

    d, dm = P.describe_place(route[0], cfg), P.describe_place(moved(96)[0], cfg)
    i, v = shift_columns(d.indices, d.values, cfg.cells, cfg.n_bins, 1)
    came_in = (dm.indices // cfg.n_bins) % cfg.cells[1] == 0  # the column the move brought in
    order = np.argsort(i)
    assert np.array_equal(i[order], dm.indices[~came_in]) and np.allclose(v[order], dm.values[~came_in])
    for grey, by in ((False, 96), (True, 48)):  # a column of 4 colour cells, of 8 gradient cells
        c = dataclasses.replace(cfg, achromatic=grey, shift=0, grey_shift=0)
        plain = P.PlaceRecognizer(c).fit(route)
        shifted = P.PlaceRecognizer(dataclasses.replace(c, **{"grey_shift" if grey else "shift": 1})).fit(route)
        got = shifted.match(moved(by))
        assert [m.frame for m in got] == list(range(10)), grey
        assert np.mean([m.frame == k for k, m in enumerate(plain.match(moved(by)))]) < 1.0, grey
        if not grey:
            assert min(m.similarity for m in got) == pytest.approx(1.0, abs=1e-5)  # 3 of 4 columns, scaled to 4
        assert [m.frame for m in shifted.match(route)] == list(range(10))  # the unmoved views as before


def test_the_filter_refinds_the_route_after_a_jump(rng):
    """Kidnapped: the query drives places 0-19, then is carried to place 30 and drives on."""
    route = _blocks(rng, 50)
    hmm = P.PlaceRecognizer().fit(route)
    query = _noisy(rng, route[:20] + route[30:50], 20.0)
    got = np.array([m.frame for m in hmm.match(query)])
    want = np.r_[np.arange(20), np.arange(30, 50)]
    late = np.flatnonzero(np.abs(got - want) > 1)
    assert late.size == 0 or late.max() < 20 + 15  # found again within 15 frames of the jump


def test_streams_interleaved_answer_as_each_alone(rng):
    """Two streams over one recogniser, stepped in turn, each answer as it does alone; the default
    stream (reset/step) and match() are untouched by them."""
    route = _blocks(rng, 30)
    hmm = P.PlaceRecognizer().fit(route)
    qa, qb = _noisy(rng, route[:20], 20.0), _noisy(rng, route[25:5:-1], 20.0)
    alone = [[m.frame for m in hmm.match(q)] for q in (qa, qb)]
    hmm.reset()
    first = hmm.step(qa[0]).frame
    a, b = hmm.stream(), hmm.stream()
    got = [[], []]
    for fa, fb in zip(qa, qb):
        got[0].append(a.step(fa).frame)
        got[1].append(b.step(fb).frame)
    assert got == alone and alone[0] != alone[1]
    a.reset()
    assert a.step(qb[0]).frame == alone[1][0]
    assert hmm.step(qa[1]).frame == alone[0][1] and first == alone[0][0]  # the default stream went on alone


def test_update_adds_a_tour_and_labels_it_by_recognition(rng):
    route = _blocks(rng, 30)
    labels = np.arange(30) // 10
    rec = P.PlaceRecognizer().fit(route, labels)
    second = _noisy(rng, route, 15.0)
    rec.update(second)
    assert rec.n_tours_ == 2 and len(rec.labels_) == 60
    assert np.mean(rec.labels_[30:] == labels) >= 0.9
    assert list(rec.tour_[[0, 29, 30, 59]]) == [0, 0, 1, 1]


def test_save_load_round_trip(tmp_path, rng):
    route = _blocks(rng, 12)
    rec = P.PlaceRecognizer(PlaceConfig(soft=True)).fit(route, np.arange(12) % 3)
    rec.update(_noisy(rng, route, 10.0))
    path = rec.save(tmp_path / "places.npz")
    back = P.PlaceRecognizer.load(path)
    assert back.config == rec.config and back.n_tours_ == 2
    q = _noisy(rng, route, 20.0)
    assert [m.frame for m in back.match(q)] == [m.frame for m in rec.match(q)]
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(hdloc.ModelFormatError):
        P.PlaceRecognizer.load(tmp_path / "bad.npz")


def test_poses_are_remembered_per_frame_saved_and_checked(tmp_path, rng):
    """Where each remembered frame was taken (``poses_``): kept beside its frame, NaN for a tour
    given without, through saving; a match's frame finds its pose."""
    route = _blocks(rng, 12)
    poses = np.c_[np.arange(12.0), np.zeros(12), np.linspace(0, np.pi, 12)]
    rec = P.PlaceRecognizer().fit(route, poses=poses)
    assert rec.poses_.shape == (12, 3) and np.array_equal(rec.poses_, poses)
    m = rec.match(_noisy(rng, route, 10.0))
    assert np.mean([np.array_equal(rec.poses_[x.frame], poses[k]) for k, x in enumerate(m)]) >= 0.9
    rec.update(_noisy(rng, route, 10.0))  # a tour without poses: NaN rows, the first tour's kept
    assert rec.poses_.shape == (24, 3) and np.isnan(rec.poses_[12:]).all() and np.array_equal(rec.poses_[:12], poses)
    back = P.PlaceRecognizer.load(rec.save(tmp_path / "p.npz"))
    np.testing.assert_array_equal(back.poses_, rec.poses_)
    assert P.PlaceRecognizer.load(P.PlaceRecognizer().fit(route).save(tmp_path / "q.npz")).poses_ is None
    with pytest.raises(hdloc.InputError, match="one row per frame"):
        P.PlaceRecognizer().fit(route, poses=poses[:5])
    with pytest.raises(hdloc.InputError, match="3 columns"):
        rec.update(route, poses=poses[:, :2])
    assert len(rec.labels_) == 24  # the refused tour changed nothing


def test_grey_footage_warns_and_still_matches(rng):
    route = [cv2.cvtColor(cv2.cvtColor(f, cv2.COLOR_RGB2GRAY), cv2.COLOR_GRAY2RGB) for f in _blocks(rng, 20)]
    rec = P.PlaceRecognizer().fit(route)
    with pytest.warns(P.GreyFootageWarning, match="^grey footage"):
        got = [m.frame for m in rec.match(_noisy(rng, route, 5.0))]
    assert np.mean(np.abs(np.array(got[2:]) - np.arange(2, 20)) <= 1) >= 0.8
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        P.PlaceRecognizer().fit(_blocks(rng, 3)).match(_blocks(rng, 2))  # colour: no warning
    with pytest.warns(P.GreyFootageWarning, match="a frame without hue or saturation"):  # a white wall, say
        P.PlaceRecognizer().fit(_blocks(rng, 3)).match([np.full((96, 128, 3), 200, np.uint8)])


def test_night_frames_are_matched_by_their_grey_layout(rng):
    """A night camera: grey frames, darker, lit in pools (a smooth gain from 0.25 to 1 across the
    frame), noisy. The remembered colour frames' grey thumbnails still find them, frame for frame."""
    from hdloc.features.thumbnails import patch_normalised_thumbnail

    route = _blocks(rng, 30)
    rec = P.PlaceRecognizer().fit(route)
    yy, xx = np.mgrid[0:96, 0:128]
    pool = 0.25 + 0.75 * np.exp(-((xx - 40.0) ** 2 + (yy - 30.0) ** 2) / 3000.0)
    night = []
    for f in route:
        g = cv2.cvtColor(f, cv2.COLOR_RGB2GRAY).astype(float) * 0.6 * pool + rng.normal(0, 4, pool.shape)
        night.append(cv2.cvtColor(np.clip(g, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2RGB))
    with pytest.warns(P.GreyFootageWarning, match="a frame without hue or saturation"):
        got = np.array([m.frame for m in rec.match(night)])
    assert np.mean(np.abs(got[2:] - np.arange(2, 30)) <= 1) >= 0.9
    unit = lambda f: (lambda v: v / np.linalg.norm(v))(patch_normalised_thumbnail(f))  # noqa: E731
    same = [float(unit(a) @ unit(b)) for a, b in zip(route, night)]
    other = [float(unit(a) @ unit(b)) for a, b in zip(route, night[1:] + night[:1])]
    assert min(same) > max(other)


def test_bad_settings_and_frames_are_refused(rng):
    with pytest.raises(ValueError, match="PlaceConfig.sequence"):
        PlaceConfig(sequence="kalman")
    with pytest.raises(ValueError, match="PlaceConfig.steps"):
        PlaceConfig(steps=(0.5, 0.6))
    with pytest.raises(ValueError, match="PlaceConfig.white_balance"):
        PlaceConfig(white_balance="auto")
    with pytest.raises(hdloc.InputError, match="PlaceConfig.grey must be one of"):
        PlaceConfig(grey="value")
    with pytest.raises(hdloc.InputError, match="PlaceConfig.reach must be a number > 0"):
        PlaceConfig(sequence="poses", reach=0)
    with pytest.raises(hdloc.InputError, match="PlaceConfig.turn must be a number of degrees"):
        PlaceConfig(sequence="poses", turn=200)
    assert PlaceConfig.from_dict(PlaceConfig(sequence="poses", reach=2.0).to_dict()).reach == 2.0
    with pytest.raises(hdloc.NotFittedError):
        P.PlaceRecognizer().step(_blocks(rng, 1)[0])
    rec = P.PlaceRecognizer().fit(_blocks(rng, 3))
    with pytest.raises(hdloc.IncompatibleFramesError, match="remembers 128x96"):
        rec.step(np.zeros((50, 60, 3), np.uint8))
    with pytest.raises(ValueError, match="one label per frame"):
        P.PlaceRecognizer().fit(_blocks(rng, 3), [0, 1])
    assert dataclasses.replace(PlaceConfig(), cells=[2, 2]).cells == (2, 2)
    for bad in (-1, 4, 1.5, True):  # shift: whole columns, fewer than the 4 colour columns
        with pytest.raises((hdloc.InputError, hdloc.InputTypeError), match="PlaceConfig.shift"):
            PlaceConfig(shift=bad)
    with pytest.raises(hdloc.InputError, match="PlaceConfig.grey_shift"):
        PlaceConfig(grey_shift=8)  # the gradient cells have 8 columns
    assert PlaceConfig.from_dict(PlaceConfig(shift=2, mirror=True).to_dict()).shift == 2


GP = __import__("pathlib").Path(__file__).parents[1] / "data" / "gardens_point"


def test_real_footage_pair_is_matched_frame_for_frame():
    """40 frames of Gardens Point, day_left -> day_right (another side of the path): the filter
    finds the corresponding frame within ±3 for nearly every query (single frames do worse)."""
    from sim_worlds import read_tour

    ref = list(read_tour(GP / "day_left").frames())
    query = list(read_tour(GP / "day_right").frames())
    hmm = [m.frame for m in P.PlaceRecognizer().fit(ref).match(query)]
    assert np.mean(np.abs(np.array(hmm) - np.arange(len(query))) <= 3) >= 0.9


def test_the_model_keeps_its_place_memory(world_model, tmp_path):
    model, frames = world_model
    m = hdloc.load_model(model.save(tmp_path / "m.npz"))
    m.fit_places(frames)
    assert len(m.places_.labels_) == len(frames)
    assert list(m.places_.labels_) == list(m.training_regions(len(frames)))
    back = hdloc.load_model(m.save(tmp_path / "m2.npz"))
    stream = back.stream()
    rs = [stream.step(f) for f in frames[:30]]
    assert all(r.place is not None for r in rs)
    assert np.mean([r.place.label == g for r, g in zip(rs, back.training_regions(len(frames)))]) >= 0.9
    back.update(frames[::-1])  # a tour the other way round joins the memory, labelled by its own decoding
    assert back.places_.n_tours_ == 2 and len(back.places_.labels_) == 2 * len(frames)
    poses = np.c_[np.arange(len(frames), dtype=float), np.ones(len(frames)), np.zeros(len(frames))]
    posed = hdloc.load_model(m.fit_places(frames, poses=poses).save(tmp_path / "m3.npz"))  # saved with the model
    np.testing.assert_array_equal(posed.places_.poses_, poses)


def test_fitting_from_descriptors_equals_fitting_from_frames(rng):
    route = _blocks(rng, 15)
    a = P.PlaceRecognizer().fit(route, np.arange(15) // 5)
    b = P.PlaceRecognizer().fit_features(a.descriptors_, a.frame_shape_, np.arange(15) // 5)
    q = _noisy(rng, route, 20.0)
    assert [m.frame for m in a.match(q)] == [m.frame for m in b.match(q)]
    second = _noisy(rng, route, 10.0)
    a.update(second)
    b.update_features([b.describe(f) for f in second])
    assert list(a.labels_) == list(b.labels_)


def test_any_hashable_labels_come_back_and_survive_saving(tmp_path):
    """The README's example: hallway names as labels (#41); a standalone recogniser saves and loads."""
    rng = np.random.default_rng(3)
    frames = [rng.integers(0, 256, (64, 96, 3), dtype=np.uint8) for _ in range(12)]
    names = ["H1"] * 6 + ["H2"] * 6
    rec = hdloc.PlaceRecognizer().fit(frames, names)
    assert rec.classes_ == ["H1", "H2"] and rec.labels_.tolist() == [0] * 6 + [1] * 6
    assert [m.label for m in rec.match(frames)] == names
    rec.save(tmp_path / "p.npz")
    back = hdloc.PlaceRecognizer.load(tmp_path / "p.npz")
    assert back.classes_ == ["H1", "H2"] and [m.label for m in back.match(frames)] == names
    ints = hdloc.PlaceRecognizer().fit(frames, list(range(12)))
    assert ints.classes_ is None and type(ints.match(frames[:1])[0].label) is int
    with pytest.raises(hdloc.errors.InputError, match="one label per frame"):
        hdloc.PlaceRecognizer().fit(frames, names[:5])


def test_a_frame_is_checked_once_on_its_way_in(monkeypatch):
    """#39: ``fit`` checked each frame three times (fit, describe, describe_place)."""
    from hdloc.recognition import descriptors as D

    calls = []
    real = P.check_frame

    def counting(frame, *args, **kwargs):
        calls.append(1)
        return real(frame, *args, **kwargs)

    monkeypatch.setattr(P, "check_frame", counting)
    monkeypatch.setattr(D, "check_frame", counting)
    frames = [np.full((64, 96, 3), v, np.uint8) for v in (10, 120, 240)]
    rec = P.PlaceRecognizer().fit(frames)
    assert len(calls) == 3
    with pytest.raises(hdloc.IncompatibleFramesError):
        rec.update([frames[0], np.zeros((32, 48, 3), np.uint8)])


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_a_whole_sequence_is_matched_as_frame_by_frame(rng, monkeypatch, threads):
    """match_features / decode_features make a block of similarities at once, over threads: the
    answers of the one-frame-at-a-time stream, grey frames among colour ones included."""
    from hdloc._core import threads as _threads

    route = _blocks(rng, 30)
    query = _noisy(rng, route, 20.0)
    for k in (3, 17):  # frames without colour: matched on their grey layout
        query[k] = np.repeat(query[k].mean(axis=2, keepdims=True), 3, axis=2).astype(np.uint8)
    hmm = P.PlaceRecognizer().fit(route, np.arange(30) // 10)
    descs = [hmm.describe(f) for f in query]
    with pytest.warns(P.GreyFootageWarning):
        stepped = [hmm.step(f) for f in query]
    monkeypatch.setattr(_threads, "THREADS", threads)
    monkeypatch.setattr(P, "_BLOCK", 7)  # several blocks
    assert hmm.match_features(descs) == stepped
    logs = []
    for d in descs:
        sim = hmm.similarities(d)
        z = (sim - sim.mean()) / sim.std()
        logs.append(hmm.config.sharpness * (z - z.max()))
    want = P.viterbi_path(logs, hmm._chain_start, hmm.config)
    np.testing.assert_array_equal(hmm.decode_features(descs), want)


def test_map_threads_keeps_the_order_of_its_items():
    from hdloc._core.threads import map_threads

    for n in (1, 2, 3, 8):
        assert map_threads(lambda x: x * x, range(11), n) == [x * x for x in range(11)]
    assert map_threads(str, [], 2) == [] and map_threads(str, [5], 2) == ["5"]
