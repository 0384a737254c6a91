"""Rendered frames: reproducible, lit by the day, mirrored, the camera model, golden frames (``sim_worlds.render``)."""

from __future__ import annotations

import numpy as np
import pytest

import sim_worlds
from sim_worlds import ObjectPlacement, TourGenerator, TourSpec

SMALL = dict(width=96, height=64)
GOLDEN = __import__("pathlib").Path(__file__).parents[1] / "golden"


def test_same_seed_same_frames_different_seed_differs():
    a = TourGenerator(TourSpec(seed=1, frames=5, **SMALL))
    b = TourGenerator(TourSpec(seed=1, frames=5, **SMALL))
    c = TourGenerator(TourSpec(seed=2, frames=5, **SMALL))
    fa = [a.render(i, False)[0] for i in range(5)]
    fb = [b.render(i, False)[0] for i in range(5)]
    fc = [c.render(i, False)[0] for i in range(5)]
    assert all(np.array_equal(x, y) for x, y in zip(fa, fb))
    assert not all(np.array_equal(x, y) for x, y in zip(fa, fc))


def test_mirror_visible_in_floor_where_truth_says():
    g = TourGenerator(TourSpec(route="window", width=180, height=120))
    f, t, m = g.render(70)
    assert t["reflection_cells"] > 0
    refl = m["reflection_pixels"]
    floor = g.renderer.segmentation() == g.world.floor_geom
    # the mirrored window is much brighter than the rest of the floor
    assert f[refl].mean() > f[floor & ~refl].mean() + 40


def test_skylight_brighter_on_sunny_than_cloudy_day():
    sunny = TourGenerator(TourSpec(route="skylight", day="sunny", **SMALL))
    cloudy = TourGenerator(TourSpec(route="skylight", day="cloudy", **SMALL))
    i = 50  # inside the skylit stretch
    assert sunny.render(i, False)[1]["stretch"] == "H2-skylight"
    assert sunny.render(i, False)[0].mean() > cloudy.render(i, False)[0].mean() * 1.1


@pytest.mark.parametrize("details", [False, True])
@pytest.mark.parametrize("world, frame", [("thesis_floor3", 10), ("thesis_floor3", 130), ("other_building", 20)])
def test_golden_frames(world, frame, details, tmp_path):
    """Rendered frames against stored ones (tolerance for GL rounding), the plain world and the
    one with its fittings; on failure the expected, actual and difference images are written next
    to the test's tmp dir."""
    import cv2

    g = TourGenerator(TourSpec(world=world, frames=frame + 1, width=96, height=64, details=details))
    if details:
        assert (g.world.geom_kind == sim_worlds.build.world.GEOM_KINDS.index("detail")).sum() > 100
    else:
        assert not (g.world.geom_kind == sim_worlds.build.world.GEOM_KINDS.index("detail")).any()
    got = g.render(frame, False)[0]
    path = GOLDEN / f"{world}_{frame}{'_details' if details else ''}.png"
    if not path.exists():  # pragma: no cover - regenerate with HDLOC_WRITE_GOLDEN=1
        import os

        if os.environ.get("HDLOC_WRITE_GOLDEN"):
            GOLDEN.mkdir(exist_ok=True)
            cv2.imwrite(str(path), cv2.cvtColor(got, cv2.COLOR_RGB2BGR))
        pytest.fail(f"missing golden image {path}")
    want = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
    diff = np.abs(got.astype(int) - want.astype(int))
    if diff.mean() > 1.0 or (diff.max(axis=2) > 40).mean() > 0.01:
        for name, img in (("expected", want), ("actual", got), ("diff", np.clip(diff * 4, 0, 255).astype(np.uint8))):
            cv2.imwrite(str(tmp_path / f"{world}_{frame}_{name}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        pytest.fail(f"frame differs from {path}: mean abs diff {diff.mean():.2f}; images in {tmp_path}")


def test_rl_quality_has_no_mirror_and_says_so():
    fast = TourGenerator(TourSpec(route="window", frames=80, width=96, height=64))
    rl = TourGenerator(TourSpec(route="window", frames=80, width=96, height=64, quality="rl"))
    f_fast, t_fast, _ = fast.render(70)
    f_rl, t_rl, m_rl = rl.render(70)
    assert t_fast["reflection_cells"] > 0 and t_rl["reflection_cells"] == 0 and not m_rl["reflection_pixels"].any()
    assert float(rl.world.model.mat_reflectance[rl.world.model.geom_matid[0]]) == 0.0
    assert not np.array_equal(f_fast, f_rl)
    assert int(rl.world.model.light_active.sum()) <= 4
    with pytest.raises(ValueError, match="quality"):
        TourSpec(quality="ultra")


def test_the_robot_camera_changes_frames_reproducibly_and_per_frame():
    """The camera model: a function of the tour's seed and the frame index only (a resumed tour
    gives the same bytes), visibly different from the rendered picture, and its auto exposure
    pulls a dark frame towards the target level."""
    from sim_worlds.render.camera import CAMERAS, Camera, CameraModel, get_camera

    rng = np.random.default_rng(0)
    frame = (rng.random((48, 64, 3)) * 120).astype(np.uint8)  # a dark frame
    robot = Camera(get_camera("robot"), seed=5)
    a = robot.apply(frame, 17)
    assert np.array_equal(a, Camera(get_camera("robot"), seed=5).apply(frame, 17))
    assert not np.array_equal(a, robot.apply(frame, 18))  # new noise every frame
    assert not np.array_equal(a, Camera(get_camera("robot"), seed=6).apply(frame, 17))
    assert abs(a.mean() / 255 - 0.45) < abs(frame.mean() / 255 - 0.45)
    assert Camera(CAMERAS["ideal"], 5).apply(frame, 3) is frame
    g = robot.gains(0)
    assert np.isclose(np.log(g).mean(), 0) and np.all(np.abs(np.log(g)) < 0.3)
    with pytest.raises(ValueError, match="unknown camera"):
        get_camera("phone")
    with pytest.raises(ValueError, match="jpeg"):
        CameraModel(jpeg=101)


def test_the_night_camera_is_grey_noisy_and_blurred():
    """The night preset: one channel's worth of picture, more noise than the robot camera, and a
    horizontal smear (a bright column spreads sideways, not up and down)."""
    from sim_worlds.render.camera import Camera, CameraModel, get_camera

    frame = np.full((48, 720, 3), 40, np.uint8)
    frame[:, 360] = (250, 120, 30)  # one bright, coloured column
    night = Camera(get_camera("night"), seed=2).apply(frame, 4)
    assert np.array_equal(night[..., 0], night[..., 1]) and np.array_equal(night[..., 1], night[..., 2])
    plain = Camera(CameraModel(grey=True), 2).apply(frame, 4)
    assert plain[0, 360, 0] == round(0.299 * 250 + 0.587 * 120 + 0.114 * 30)  # luminance
    smear = Camera(CameraModel(blur=6.0), 2).apply(frame, 4).astype(int)
    assert smear[:, 358:364, 0].min() > 40 and smear[:, 350, 0].max() == smear[:, 370, 0].max() == 40  # 6 pixels wide
    flat = np.full((48, 64, 3), 90, np.uint8)
    spread = lambda cam: Camera(get_camera(cam), 1).apply(flat, 0).astype(float).std()  # noqa: E731
    assert spread("night") > 1.5 * spread("robot")
    with pytest.raises(ValueError, match="grey must be True or False"):
        CameraModel(grey=1)


def test_the_camera_kernel_matches_numpy_byte_for_byte():
    """``develop`` (one pass of numba) gives the bytes of numpy's float32 array expressions: dark,
    bright and clipped levels, gains above and below 1, with and without noise."""
    from naive import camera_develop

    from sim_worlds.render.camera_kernels import develop

    rng = np.random.default_rng(3)
    frame = rng.integers(0, 256, (37, 53, 3), dtype=np.uint8)
    frame[0, :, :] = 0
    frame[1, :, :] = 255
    for gains in (np.ones((2, 3)), [[1.06, 0.97, 0.98], [1.7, 1.7, 1.7]], [[0.9, 1.1, 1.0], [0.4, 0.4, 0.4]]):
        gains = np.asarray(gains, np.float32)
        for noise, sigma in ((None, 0.0), (rng.standard_normal(frame.size, dtype=np.float32), 3.0)):
            out = np.empty_like(frame)
            develop(frame, gains, np.zeros(0, np.float32) if noise is None else noise, np.float32(sigma), out)
            assert np.array_equal(out, camera_develop(frame, gains, noise, sigma))


def test_frames_and_segmentation_are_mujocos_own_renderers():
    """The renderers share one GL context per thread; each draws what a ``mujoco.Renderer`` of its
    own (its own context) draws — frames and segmentation — with two worlds drawn in turn."""
    import mujoco

    gens = [
        TourGenerator(TourSpec(frames=60, objects=(ObjectPlacement("bin", 3.0, 0.0),), **SMALL)),
        TourGenerator(TourSpec(world="other_building", frames=60, seed=3, width=80, height=48)),
    ]
    refs = [mujoco.Renderer(g.world.model, g.spec.height, g.spec.width) for g in gens]
    try:
        for i in (0, 20, 40):
            for g, mj in zip(gens, refs):
                g.render(i, False)
                frame, mine = g.renderer.rgb(), g.renderer.segmentation()
                mj.update_scene(g.world.data, camera=g.world.cam_id)
                assert np.array_equal(frame, mj.render())
                mj.enable_segmentation_rendering()
                try:
                    seg = mj.render()
                finally:
                    mj.disable_segmentation_rendering()
                want = np.where(seg[..., 1] == 5, seg[..., 0], -1)  # mjOBJ_GEOM
                assert np.array_equal(mine, want) and len(np.unique(mine)) > 5
    finally:
        for mj in refs:
            mj.close()


def test_sight_kernels_match_numpy_references():
    import naive

    from sim_worlds.plan.sight import any_seen, sight

    lay = sim_worlds.build_world(sim_worlds.world_floor("thesis_floor3")).layout
    rng = np.random.default_rng(3)
    free = np.argwhere(lay.free)
    seen = np.zeros(lay.free.shape, bool)
    for i, j in free[rng.choice(len(free), 12, replace=False)]:
        x, y = lay.origin[0] + (j + 0.5) * 0.25, lay.origin[1] + (i + 0.5) * 0.25
        yaw = rng.uniform(-np.pi, np.pi)
        args = (lay.free, lay.origin[0], lay.origin[1], 0.25, x, y, yaw, 1.0, np.deg2rad(1.0), 60.0)
        box = sight(*args, seen)
        ref_box, ref_seen = naive.sight(*args)
        np.testing.assert_allclose(box, ref_box, atol=1e-9)
        assert np.array_equal(seen, ref_seen) and 0 < seen.sum() < seen.size
        marked = np.argwhere(seen)
        centre = np.where(np.arange(50)[:, None] % 2, marked[rng.integers(0, len(marked), 50)], free[:50])
        reach = rng.integers(0, 4, (50, 2))
        lo, hi = centre - reach, centre + reach
        rects = np.stack([lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1]], 1)
        rects = np.clip(rects, 0, np.repeat(np.array(seen.shape) - 1, 2))
        out = np.zeros(50, bool)
        any_seen(seen, rects, np.arange(50), out)
        want = [seen[r[0] : r[1] + 1, r[2] : r[3] + 1].any() for r in rects]
        assert out.tolist() == want and 0 < out.sum() < 50
        some = np.zeros(50, bool)
        any_seen(seen, rects, np.arange(0, 50, 2), some)
        assert some.tolist() == [w and k % 2 == 0 for k, w in enumerate(want)]  # only those asked
    assert np.isnan(sight(lay.free, *lay.origin, 0.25, lay.origin[0], lay.origin[1], 0.0, 1.0, 0.1, 10.0, seen)).all()
    assert not seen.any()


def test_no_mujoco_warnings_while_driving():
    g = TourGenerator(TourSpec(world="thesis_floor2", frames=40, **SMALL))
    for i in range(0, 40, 5):
        g.render(i)
    assert int(g.world.data.warning.number.sum()) == 0
    kinds = g.world.geom_kind
    from sim_worlds.build.world import GEOM_KINDS

    assert (kinds == GEOM_KINDS.index("fixture")).sum() >= 3  # the recycling bins of floor 2


def test_night_has_no_daylight_and_lamps_off_or_flickering():
    """The night: the same pose darker than by day, a lamp switched off darker still (real frames);
    which lamps are off is seeded and fixed for a tour, the flickering ones change from frame to frame."""
    from sim_worlds import TourGenerator, TourSpec, get_day
    from sim_worlds.tours.generator import lamps_on

    night = get_day("night")
    a, b = lamps_on(night, 50, 3, None, 0), lamps_on(night, 50, 3, None, 1)
    assert np.array_equal(a, lamps_on(night, 50, 3, None, 0)) and not np.array_equal(a, lamps_on(night, 50, 4, None, 0))
    always = ~np.array([lamps_on(night, 50, 3, None, i) for i in range(60)]).any(0)
    assert always.sum() == round(0.2 * 50)  # a fifth off all tour
    assert not np.array_equal(a, b) and (a != b).sum() <= round(0.1 * 50)  # only the flickering ones change
    spec = dict(width=96, height=64, frames=3, masks=False)
    day = TourGenerator(TourSpec(day="sunny", **spec))
    dark = TourGenerator(TourSpec(day="night", **spec))
    f_day, f_night = day.render(0, False)[0], dark.render(0, False)[0]
    assert f_night.mean() < 0.75 * f_day.mean()
    w = dark.storeys[None]
    w.set_lamps(np.zeros(w.n_lamps, bool))
    f_off = dark._renderers_of(None)[0].rgb()
    assert f_off.mean() < f_night.mean()
    w.set_lamps(np.ones(w.n_lamps, bool))  # a lamp back on is the lamp it was
    w.set_day(w.day)
    lit = dark._renderers_of(None)[0].rgb()
    w.set_lamps(np.zeros(w.n_lamps, bool))
    w.set_lamps(np.ones(w.n_lamps, bool))
    assert np.array_equal(dark._renderers_of(None)[0].rgb(), lit)
    with pytest.raises(ValueError, match="one bool per lamp"):
        w.set_lamps(np.ones(3, bool))
    day.close()
    dark.close()
