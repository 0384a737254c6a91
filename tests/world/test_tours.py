"""Tours on disk and their truth: writing, resuming, reading folders and videos, masks and grids
(``sim_worlds.tours``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import sim_worlds
from sim_worlds import ObjectPlacement, TourGenerator, TourSpec, read_tour, write_tour
from sim_worlds.__main__ import main as sim_main

SMALL = dict(width=96, height=64)


def _write_noise_tour(out, seed: int) -> None:
    from sim_worlds import TourWriter
    from sim_worlds.tours.truth import truth_row

    rng = np.random.default_rng(seed)
    w = TourWriter(out, {"test": seed}, (3, 5))
    for i in range(3):
        row = dict(floor=3, x=float(i), y=0.0, yaw=0.0, distance=0.0, turning=0)
        w.add(
            rng.integers(0, 256, (40, 60, 3), dtype=np.uint8),
            truth_row(**row, world="w", hallway="H1", stretch="H1", day="d", objects=(), masks=None),
        )
    w.close({"world": "w", "width": 60, "height": 40})


def _progress_rows(tour_dir):
    t = read_tour(tour_dir)
    m = t.masks()
    out = []
    for r in t.truth:
        row = dict(r)
        og = m["object_grid"][r["frame"]]
        cells = np.flatnonzero(og >= 0)
        row["_object_grid"] = [cells.tolist(), og.flat[cells].tolist()]
        row["_reflection_grid"] = np.flatnonzero(m["reflection_grid"][r["frame"]]).tolist()
        out.append(row)
    return out


def _naive_majority(labels, patch=15, hop=10):
    rows, cols = (labels.shape[0] - patch) // hop + 1, (labels.shape[1] - patch) // hop + 1
    out = np.full((rows, cols), -1)
    for r in range(rows):
        for c in range(cols):
            b = labels[r * hop : r * hop + patch, c * hop : c * hop + patch].ravel()
            b = b[b >= 0]
            if b.size:
                out[r, c] = np.bincount(b).argmax()
    return out


def test_object_masks_agree_with_segmentation():
    g = TourGenerator(
        TourSpec(
            frames=2,
            objects=(ObjectPlacement("cone", 3.5, 0.3), ObjectPlacement("ball", 5, -0.5)),
            width=240,
            height=160,
        )
    )
    f, t, m = g.render(1)
    seg = g.renderer.segmentation()
    ids = m["object_pixels"]
    assert set(t["objects"]) == {0, 1}
    for oid in (0, 1):
        geoms = np.flatnonzero(g.world.geom_object == oid)
        np.testing.assert_array_equal(ids == oid, np.isin(seg, geoms))
    assert (m["object_grid"] >= 0).any()


def test_tour_round_trip_and_existing_directory(tmp_path):
    spec = TourSpec(frames=4, objects=(ObjectPlacement("cone", 3, 0.2),), **SMALL)
    out = write_tour(spec, tmp_path / "t", progress=False)
    tour = read_tour(out)
    assert len(tour) == 4 and tour.has_truth
    assert tour.meta["world"] == "thesis_floor3" and tour.meta["format_version"] == 1
    frames = list(tour)
    g = TourGenerator(spec)
    for i, (frame, truth) in enumerate(frames):
        np.testing.assert_array_equal(frame, g.render(i, False)[0])  # lossless
        assert {"floor", "hallway", "x", "y", "yaw"} <= set(truth)
    assert tour.masks()["object_grid"].shape[0] == 4
    header = (out / "truth.csv").read_text().splitlines()[0].split(",")
    assert "hallway" in header
    with pytest.raises(FileExistsError, match="complete tour"):
        write_tour(spec, out, progress=False)


def test_interrupted_tour_resumes(tmp_path):
    spec = TourSpec(frames=6, **SMALL)
    out = tmp_path / "t"
    full = write_tour(spec, tmp_path / "ref", progress=False)
    write_tour(spec, out, progress=False)
    # simulate an interrupt after 3 frames: no meta.json yet, a progress log of 3 frames
    # and a line cut in the middle
    rows = [json.dumps(r) for r in _progress_rows(full)]
    (out / "meta.json").unlink()
    (out / "truth.csv").unlink()
    for i in range(3, 6):
        (out / "frames" / f"{i:06d}.png").unlink()
    (out / "progress.jsonl").write_text("\n".join(rows[:3]) + "\n" + rows[3][:20])
    with pytest.raises(FileExistsError, match="--resume"):
        write_tour(spec, out, progress=False)
    with pytest.raises(ValueError, match="interrupted tour"):
        read_tour(out)
    write_tour(spec, out, resume=True, progress=False)
    a, b = read_tour(out), read_tour(full)
    assert len(a) == 6
    for (fa, ta), (fb, tb) in zip(a, b):
        np.testing.assert_array_equal(fa, fb)
        assert ta == tb


def test_a_failed_frame_write_stops_the_tour_where_it_can_resume(tmp_path, monkeypatch):
    """Frames are encoded and written in a background thread: a write that fails there (a full
    disk) raises from write_tour, leaves the frames before it recorded without a gap, and a resume
    then gives the same tour as one written in one go."""
    import sim_worlds.tours.files as tf

    spec = TourSpec(frames=6, **SMALL)
    full = write_tour(spec, tmp_path / "ref", progress=False)
    real, calls = tf._png, []

    def full_disk(img):
        calls.append(1)
        if len(calls) == 4:
            raise OSError(28, "No space left on device")
        return real(img)

    monkeypatch.setattr(tf, "_png", full_disk)
    out = tmp_path / "t"
    with pytest.raises(OSError, match="No space"):
        write_tour(spec, out, progress=False)
    rows = [json.loads(line) for line in (out / "progress.jsonl").read_text().splitlines()]
    assert [r["frame"] for r in rows] == [0, 1, 2]  # nothing after the failed frame 3
    assert not (out / "meta.json").exists()
    monkeypatch.setattr(tf, "_png", real)
    write_tour(spec, out, resume=True, progress=False)
    for (fa, ta), (fb, tb) in zip(read_tour(out), read_tour(full)):
        np.testing.assert_array_equal(fa, fb)
        assert ta == tb


def test_the_writer_copies_what_it_is_given(tmp_path):
    """add() returns before the frame is written: the caller may overwrite its array at once."""
    from sim_worlds import TourWriter
    from sim_worlds.tours.truth import truth_row

    rng = np.random.default_rng(0)
    shown = [rng.integers(0, 256, (40, 60, 3), dtype=np.uint8) for _ in range(3)]
    buffer = np.empty_like(shown[0])
    w = TourWriter(tmp_path / "t", {"test": 1}, (3, 5))
    for i, f in enumerate(shown):
        buffer[:] = f  # one buffer for every frame, as a camera driver might hand it over
        row = dict(floor=3, x=float(i), y=0.0, yaw=0.0, distance=0.0, turning=0)
        w.add(buffer, truth_row(**row, world="w", hallway="H1", stretch="H1", day="d", objects=(), masks=None))
    w.close({"world": "w", "width": 60, "height": 40})
    for (got, _), f in zip(read_tour(tmp_path / "t"), shown):
        np.testing.assert_array_equal(got, f)


def test_a_forked_child_writes_tours_too(tmp_path):
    """The writer's background thread is the process's own: a child forked after the parent wrote
    a tour makes its own (a forked child has the thread's object, not the thread)."""
    import multiprocessing

    _write_noise_tour(tmp_path / "parent", 0)
    child = multiprocessing.get_context("fork").Process(target=_write_noise_tour, args=(tmp_path / "child", 1))
    child.start()
    child.join(60)
    assert child.exitcode == 0
    assert len(read_tour(tmp_path / "child")) == 3 and len(read_tour(tmp_path / "parent")) == 3


def test_reads_plain_image_folder(tmp_path):
    import cv2

    for i in range(3):
        cv2.imwrite(str(tmp_path / f"img{i}.png"), np.full((20, 30, 3), 40 * i, np.uint8))
    tour = read_tour(tmp_path)
    assert len(tour) == 3 and not tour.has_truth
    frames = [f for f, _ in tour]
    assert frames[2].shape == (20, 30, 3) and frames[2][0, 0, 0] == 80
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no meta.json and no images"):
        read_tour(tmp_path / "empty")
    with pytest.raises(FileNotFoundError, match="no tour"):
        read_tour(tmp_path / "missing")


def test_cli_tour_and_map(tmp_path, capsys):
    assert (
        sim_main(
            ["tour", "--frames", "2", "--width", "64", "--height", "48", "--out", str(tmp_path / "t"), "--no-progress"]
        )
        == 0
    )
    assert len(read_tour(tmp_path / "t")) == 2
    assert read_tour(tmp_path / "t").meta["details"] is True  # the fittings by default
    small = ["--frames", "2", "--width", "64", "--height", "48", "--no-progress"]
    assert sim_main(["tour", *small, "--details", "--out", str(tmp_path / "d")]) == 0
    assert sim_main(["tour", *small, "--no-details", "--out", str(tmp_path / "p")]) == 0
    detailed, plain = read_tour(tmp_path / "d"), read_tour(tmp_path / "p")
    assert np.array_equal(detailed.frame(1), read_tour(tmp_path / "t").frame(1))
    assert "details" not in plain.meta and not np.array_equal(detailed.frame(1), plain.frame(1))
    assert sim_main(["tour", "--frames", "2", "--out", str(tmp_path / "t"), "--no-progress"]) == 2
    assert "already holds" in capsys.readouterr().err
    assert sim_main(["map", "--out", str(tmp_path / "map.png")]) == 0
    import cv2

    img = cv2.imread(str(tmp_path / "map.png"))
    assert img is not None and img.shape[0] > 100
    assert sim_main(["tour", "--world", "nowhere", "--out", str(tmp_path / "x")]) == 2
    assert sorted(sim_worlds.list_days()) == ["cloudy", "evening", "night", "overcast", "sunny"]
    assert "night" not in sim_worlds.list_days(daylight=True)
    assert "thesis_floor3" in sim_worlds.list_worlds()
    # the names tours written before the rename carry are read as the new ones
    assert sim_worlds.world_floor("seed_floor3") == sim_worlds.world_floor("thesis_floor3")
    assert sim_worlds.world_floor("seed_floor3_polished") == sim_worlds.world_floor("thesis_floor3_polished")


def test_reads_video_file(tmp_path):
    import cv2

    p = tmp_path / "v.avi"
    vw = cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*"MJPG"), 10, (32, 24))
    for i in range(5):
        vw.write(np.full((24, 32, 3), 50 * i, np.uint8))
    vw.release()
    tour = read_tour(p)
    frames = [f for f, _ in tour]
    assert len(frames) == 5 and frames[0].shape == (24, 32, 3)
    assert abs(int(frames[3].mean()) - 150) < 10
    (tmp_path / "x.txt").write_text("x")
    with pytest.raises(ValueError, match="neither a tour directory"):
        read_tour(tmp_path / "x.txt")


def test_segmentation_kernels_match_numpy():
    """The id-colour decode and the object-id image: the numpy expressions they replaced."""
    from sim_worlds.render.segmentation_kernels import decode_ids, object_ids

    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (30, 40, 3), dtype=np.uint8)
    rgb[:10, :, 2] = 0  # most pictures: fewer than 65,536 scene geoms
    lut = rng.integers(-1, 500, 3000).astype(np.int32)
    code = rgb[..., 0].astype(np.int64) | rgb[..., 1].astype(np.int64) << 8 | rgb[..., 2].astype(np.int64) << 16
    np.testing.assert_array_equal(decode_ids(rgb, lut), lut[np.minimum(code, lut.size - 1)])
    geom_object = np.where(rng.random(50) < 0.2, rng.integers(0, 7, 50), -1).astype(np.int64)
    seg = rng.integers(-1, 50, (30, 40)).astype(np.int32)
    ids, seen = object_ids(seg, geom_object)
    want = np.append(geom_object, -1).astype(np.int16)[seg]
    np.testing.assert_array_equal(ids, want)
    assert ids.dtype == np.int16 and seen.tolist() == np.flatnonzero(np.bincount(want.ravel() + 1)[1:]).tolist()
    assert object_ids(np.full((3, 3), -1, np.int32), geom_object)[1].size == 0


def test_label_grid_is_the_patch_majority():
    from sim_worlds.tours.masks import label_grid

    rng = np.random.default_rng(0)
    for shape, k in (((64, 96), 3), ((75, 50), 9), ((15, 15), 2), ((14, 40), 2)):
        lab = rng.integers(-1, k, shape)
        lab[: shape[0] // 2] = rng.integers(-1, 1)  # whole patches of background, and ties
        assert np.array_equal(label_grid(lab), _naive_majority(lab)), shape
    assert (label_grid(np.full((40, 40), -1)) == -1).all()
    big = rng.integers(0, 120, (480, 720))
    assert np.array_equal(label_grid(big)[::7, ::9], _naive_majority(big)[::7, ::9])
    for k in (2, 40):  # the grid truth's 3×3 samples every 2, few labels and many
        lab = rng.integers(-1, k, (96, 144))
        assert np.array_equal(label_grid(lab, 3, 2), _naive_majority(lab, 3, 2)), k


def test_fixture_truth_on_rendered_frames(tmp_path):
    """Every patch's fixture class is the majority class of its pixels in the segmentation, doors
    and frames are seen along a corridor, and a written tour carries the grid and the class names."""
    from sim_worlds.plan.fittings import FIXTURE_CLASSES
    from sim_worlds.tours.masks import fixture_grid, material_grid

    g = TourGenerator(TourSpec(world="thesis_floor3", frames=60, width=160, height=120, details=True))
    seen = set()
    for i in (5, 30, 55):
        g.render(i, False)
        seg = g.renderer.segmentation()
        fix = np.where(seg >= 0, g.world.geom_fixture[np.maximum(seg, 0)], 0)
        grid = fixture_grid(g.world, seg)
        assert np.array_equal(grid, np.maximum(_naive_majority(fix), 0))
        seen |= {FIXTURE_CLASSES[c] for c in np.unique(grid)}
        mat = material_grid(g.world, seg)
        names = [g.world.model.material(m).name for m in np.unique(mat[grid == FIXTURE_CLASSES.index("door")])]
        assert all(n.startswith(("mat_door_", "mat_metal")) for n in names)  # a door is of a door's material
        assert (fix == FIXTURE_CLASSES.index("baseboard")).any()  # in pixels: too thin for a patch here
    assert {"door", "frame", "none"} <= seen
    spec = TourSpec(world="thesis_floor3", frames=6, width=96, height=64, details=True)
    tour = read_tour(write_tour(spec, tmp_path / "t", progress=False))
    assert tour.meta["details"] is True
    fg = tour.masks()["fixture_grid"]
    assert fg.shape == (6, *tour.meta["grid"]["shape"]) and fg.dtype == np.int8
    assert tour.meta["fixture_classes"] == list(FIXTURE_CLASSES)
    mg = tour.masks()["material_grid"]
    names = tour.meta["materials"]
    assert mg.shape == fg.shape and mg.min() >= 0 and mg.max() < len(names)
    assert np.array_equal(mg[3], TourGenerator(spec).render(3)[2]["material_grid"])
    assert np.array_equal(fg[3], TourGenerator(spec).render(3)[2]["fixture_grid"])
    assert TourSpec().details and TourSpec().to_json()["details"] is True  # the fittings are the default
    assert "details" not in TourSpec(details=False).to_json()  # the plain world's specs (and tour hashes) are as before


def test_a_tour_with_the_robot_camera(tmp_path):
    spec = TourSpec(width=64, height=48, frames=3, masks=False, camera="robot", seed=2)
    out = write_tour(spec, tmp_path / "t", progress=False)
    t = read_tour(out)
    ideal = read_tour(
        write_tour(TourSpec(width=64, height=48, frames=3, masks=False, seed=2), tmp_path / "i", progress=False)
    )
    assert json.loads((out / "spec.json").read_text())["camera"] == "robot"
    assert t.meta["camera_model"] == "robot" and ideal.meta["camera_model"] == "ideal"
    assert t.meta["camera"]["fy"] > 0  # the intrinsics
    assert all(not np.array_equal(a, b) for a, b in zip(t.frames(), ideal.frames()))
    with pytest.raises(ValueError, match="unknown camera"):
        TourSpec(camera="phone")


def test_grid_truth_is_the_pixel_truth_reduced(tmp_path):
    """``truth="grid"``: the segmentation at a fifth of the size samples each 5×5 block at its middle
    pixel, so it equals the full segmentation's every fifth pixel; the patch-grid masks made from
    3×3 samples a patch agree with those made from every pixel on almost every cell."""
    objs = (ObjectPlacement("chair", 12, 0.3), ObjectPlacement("bin", 20, -0.6))
    kw = dict(route="window", frames=79, width=160, height=120, objects=objs, details=True)
    full, grid = TourGenerator(TourSpec(**kw)), TourGenerator(TourSpec(**kw, truth="grid"))
    agree = {k: [] for k in ("object_grid", "reflection_grid", "fixture_grid", "material_grid")}
    samples, refl = [], 0
    for i in range(0, 79, 6):
        _, tf, mf = full.render(i)
        _, tg, mg = grid.render(i)
        samples.append(np.mean(full.renderer.segmentation()[2::5, 2::5] == grid.truth_renderer.segmentation()))
        for k in agree:
            assert mg[k].shape == mf[k].shape
            agree[k].append(np.mean(mg[k] == mf[k]))
        assert set(tg["objects"]) <= set(tf["objects"]) and "object_pixels" not in mg
        refl += tf["reflection_cells"]
    assert np.mean(samples) > 0.999 and refl > 0
    assert np.mean(agree["object_grid"]) > 0.995 and np.mean(agree["reflection_grid"]) > 0.99
    assert np.mean(agree["fixture_grid"]) > 0.93 and np.mean(agree["material_grid"]) > 0.92  # thin fittings
    spec = TourSpec(frames=3, width=160, height=120, truth="grid")
    assert spec.to_json()["truth"] == "grid" and "truth" not in TourSpec().to_json()
    tour = read_tour(write_tour(spec, tmp_path / "g", progress=False))
    assert tour.masks()["object_grid"].shape == (3, 11, 15) and not any((tmp_path / "g" / "pixel_masks").iterdir())
    odd = TourGenerator(TourSpec(frames=2, width=96, height=64, truth="grid"))
    assert odd.truth_renderer is None  # not a multiple of the grid's pitch: every pixel, as before
    with pytest.raises(sim_worlds.SpecError, match="truth"):
        TourSpec(truth="coarse")


def test_reading_a_tour_needs_neither_mujoco_nor_numba(tmp_path):
    """A tour is read by anyone with numpy and OpenCV: no MuJoCo, no numba (the truth's grid kernel)."""
    import subprocess
    import sys

    out = write_tour(TourSpec(frames=2, width=64, height=48), tmp_path / "t", progress=False)
    code = (
        "import sys; from sim_worlds import read_tour; t = read_tour(sys.argv[1]); t.masks(); t.frame(1); "
        "print(sorted(m for m in ('mujoco', 'numba') if m in sys.modules))"
    )
    got = subprocess.run([sys.executable, "-c", code, str(out)], capture_output=True, text=True, check=True)
    assert got.stdout.strip() == "[]"


def _runs(labels) -> list:
    """The labels in the order their runs come (each run once)."""
    return [v for k, v in enumerate(labels) if k == 0 or labels[k - 1] != v]


def test_a_lane_and_the_reverse_drive_keep_the_truth():
    """--lane keeps to one side, clear of the walls, the hallways in the same order; --reverse drives
    the hallways in the opposite order; both are in the spec's JSON (meta.json)."""
    from sim_worlds.drive.route import WALL_CLEARANCE
    from sim_worlds.plan.layout import Layout
    from sim_worlds.tours.generator import _drive, _streams

    base = TourSpec(**SMALL)
    plan = sim_worlds.world_floor(base.world)
    lay = Layout(plan)

    def hallways(spec):
        p = _drive(spec, _streams(spec)[0])
        return p, [lay.place_at(float(x), float(y))[0] for x, y in zip(p.route_x, p.route_y)]

    p0, h0 = hallways(base)
    for lane in (0.6, -0.6):
        spec = TourSpec(**SMALL, lane=lane)
        p, h = hallways(spec)
        assert h == h0
        assert all(lay.is_free(float(x), float(y), radius=WALL_CLEARANCE - 0.05) for x, y in zip(p.x, p.y))
        np.testing.assert_array_equal(p.route_x, p0.route_x)  # the truth's nominal position: the centre line's
        lateral = -np.sin(p0.yaw) * (p.x - p0.x) + np.cos(p0.yaw) * (p.y - p0.y)  # the same wobble, one lane over
        assert np.median(lateral[~p.turning]) == pytest.approx(lane, abs=0.05)
        assert spec.to_json()["lane"] == lane
    _, hr = hallways(TourSpec(**SMALL, reverse=True))
    start = h0[0]  # the loop starts and ends in its corner hallway; between, the others come the other way round
    assert [v for v in _runs(hr) if v != start] == [v for v in _runs(h0) if v != start][::-1]
    assert TourSpec(reverse=True).to_json()["reverse"] is True
    assert "lane" not in base.to_json() and "reverse" not in base.to_json()  # tours without them keep their spec
    with pytest.raises(sim_worlds.SpecError, match="within 0.6 m of a wall"):
        TourSpec(lane=0.9)
    with pytest.raises(sim_worlds.SpecError, match="must be True or False"):
        TourSpec(reverse="yes")
    # --heading: the same path and truth, the camera turned (an agent facing off the route)
    for deg in (90.0, -150.0):
        turned = TourSpec(**SMALL, heading=deg)
        p, h = hallways(turned)
        assert h == h0
        np.testing.assert_array_equal(p.x, p0.x)
        np.testing.assert_allclose(np.angle(np.exp(1j * (p.yaw - p0.yaw))), np.deg2rad(deg), atol=1e-9)
        assert turned.to_json()["heading"] == deg
    assert "heading" not in base.to_json()
    for bad in (181, float("nan"), True, "90"):
        with pytest.raises(sim_worlds.SpecError, match="heading must be a number of degrees"):
            TourSpec(heading=bad)


def test_tour_command_drives_a_lane_the_other_way(tmp_path):
    out = tmp_path / "lane"
    args = ["tour", "--width", "96", "--height", "64", "--frames", "3", "--lane", "-0.5", "--reverse"]
    args += ["--heading", "30"]
    assert sim_main([*args, "--out", str(out), "--no-progress"]) == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["lane"] == -0.5 and meta["reverse"] is True and meta["heading"] == 30.0
    t = read_tour(out)
    frames = list(t.frames())
    assert len(frames) == 3 and all(f.std() > 5 for f in frames)  # a corridor, not a wall at the lens
    assert sim_main(["tour", "--lane", "2", "--out", str(tmp_path / "bad"), "--no-progress"]) == 2
    assert sim_main(["tour", "--heading", "200", "--out", str(tmp_path / "bad"), "--no-progress"]) == 2
    assert not (tmp_path / "bad").exists()


def test_another_robots_camera_and_the_default_after_it(tmp_path):
    """--rig: the low and the tall robot's cameras see other pictures and say so in meta.json; a tour
    of the default camera after them (the same cached world) is the default's, byte for byte."""
    from sim_worlds.build.world import RIGS

    spec = dict(**SMALL, frames=2, masks=False)
    before = TourGenerator(TourSpec(**spec)).render(1, False)[0]
    for rig in ("low", "tall"):
        out = write_tour(TourSpec(**spec, rig=rig), tmp_path / rig, progress=False)
        meta = json.loads((out / "meta.json").read_text())
        assert meta["rig"] == rig and meta["camera"]["height_m"] == RIGS[rig].height
        assert meta["camera"]["fovy"] == RIGS[rig].fovy
        first = next(iter(read_tour(out).frames()))
        assert not np.array_equal(first, TourGenerator(TourSpec(**spec)).render(0, False)[0])
    assert np.array_equal(TourGenerator(TourSpec(**spec)).render(1, False)[0], before)
    with pytest.raises(sim_worlds.SpecError, match="unknown rig"):
        TourSpec(rig="drone")
