"""sim_worlds on real rendered frames (small sizes, short tours)."""

import json
import warnings

import numpy as np
import pytest

import sim_worlds
from sim_worlds import ObjectPlacement, TourGenerator, TourSpec, read_tour, write_tour
from sim_worlds.__main__ import main as sim_main

SMALL = dict(width=96, height=64)


@pytest.mark.parametrize("world", ["thesis_floor3", "thesis_floor2", "other_building", "procedural-7"])
def test_every_preset_compiles_and_drives_without_warnings(world):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        g = TourGenerator(TourSpec(world=world, frames=3, **SMALL))
        for i in range(3):
            f, t, m = g.render(i)
            assert f.shape == (64, 96, 3) and f.dtype == np.uint8
            assert f.std() > 5  # not a blank frame
            assert t["hallway"]
    w = g.world
    assert w.model.nlight >= 4
    assert int(w.model.light_active.sum()) <= 7  # + the headlight = 8
    refl = np.flatnonzero(w.model.mat_reflectance[w.model.geom_matid] > 0)
    assert refl.tolist() == sorted(w.floor_geoms.tolist())  # only the floor mirrors: the whole plane and its copies
    drawn = refl[w.model.geom_group[refl] == 0]
    assert drawn.tolist() == [w.floor_geom]  # one of them is drawn: the model's one mirror


def test_neutral_palette_repaints_the_same_layout():
    import colorsys

    for seed in (1, 7):
        for floor in (1, 2):
            name = f"procedural-{seed}" + (f"-floor{floor}" if floor > 1 else "")
            plain, neutral = sim_worlds.world_floor(name), sim_worlds.world_floor(name + "-neutral")
            assert [(h.a, h.b, h.window_at) for h in plain.hallways] == [
                (h.a, h.b, h.window_at) for h in neutral.hallways
            ]
            assert [h.stretches[0].wall.pattern for h in plain.hallways] == [
                h.stretches[0].wall.pattern for h in neutral.hallways
            ]
            assert plain.name != neutral.name  # another building: its own world cache entry and textures
            sat = [colorsys.rgb_to_hsv(*h.stretches[0].wall.base)[1] for h in neutral.hallways]
            assert max(sat) <= 0.5 and colorsys.rgb_to_hsv(*neutral.tiles.base)[1] <= 0.3
    assert sim_worlds.procedural_building(3, 2, "neutral") == sim_worlds.procedural_building(3, 2, "neutral")
    with pytest.raises(sim_worlds.SpecError, match="palette"):
        sim_worlds.procedural_building(3, 2, "loud")
    with pytest.raises(sim_worlds.SpecError, match="unknown world"):
        sim_worlds.world_floor("procedural-3-neutral-floor2")  # the palette comes last


def test_procedural_any_seed_any_floors():
    b = sim_worlds.procedural_building(123, n_floors=3)
    assert len(b.floors) == 3
    assert b.floors[0] != sim_worlds.procedural_building(124, 3).floors[0]
    assert b == sim_worlds.procedural_building(123, 3)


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


def test_hallway_labels_change_where_the_route_crosses():
    g = TourGenerator(TourSpec(**SMALL))
    p = g.poses
    labels = [g.world.layout.place_at(float(x), float(y))[0] for x, y in zip(p.route_x, p.route_y)]
    changes = [
        (labels[i - 1], labels[i], p.route_x[i], p.route_y[i])
        for i in range(1, len(labels))
        if labels[i] != labels[i - 1]
    ]
    assert [c[:2] for c in changes] == [("H1", "H2"), ("H2", "H3"), ("H3", "H4"), ("H4", "H5"), ("H5", "H6")]
    boundaries = [(30, 0), (60, 0), (60, 30), (30, 30), (0, 30)]
    for (_, _, x, y), (bx, by) in zip(changes, boundaries):
        assert abs(x - bx) + abs(y - by) <= 0.35  # within one frame (1 ft) of the boundary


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


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(world="atlantis"), ValueError, "unknown world"),
        (dict(day="monsoon"), ValueError, "unknown day"),
        (dict(route="nowhere"), ValueError, "unknown route"),
        (dict(frames=0), ValueError, "frames"),
    ],
)
def test_bad_arguments(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        TourGenerator(TourSpec(**{**SMALL, **kwargs}))


def test_bad_objects():
    with pytest.raises(ValueError, match="unknown object kind"):
        ObjectPlacement("dragon", 1, 1)
    with pytest.raises(ValueError, match="not inside the free space"):
        TourGenerator(TourSpec(objects=(ObjectPlacement("cone", 10, 40),), frames=1, **SMALL))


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
    assert sorted(sim_worlds.list_days()) == ["cloudy", "evening", "overcast", "sunny"]
    assert "thesis_floor3" in sim_worlds.list_worlds()
    # the names tours written before the rename carry are read as the new ones
    assert sim_worlds.world_floor("seed_floor3") == sim_worlds.world_floor("thesis_floor3")
    assert sim_worlds.world_floor("seed_floor3_polished") == sim_worlds.world_floor("thesis_floor3_polished")


@pytest.mark.parametrize("world", ["thesis_floor3", "thesis_floor2", "other_building"])
def test_floor_mirrors_on_every_storey(world):
    """The floor is a mirror on every storey: turning its reflectance off changes floor pixels."""
    g = TourGenerator(TourSpec(world=world, frames=12, width=160, height=120))
    f1 = g.render(10, False)[0]
    m = g.world.model
    mat = m.geom_matid[g.world.floor_geom]
    old = float(m.mat_reflectance[mat])
    m.mat_reflectance[mat] = 0.0
    try:
        f0 = g.renderer.rgb()
    finally:
        m.mat_reflectance[mat] = old
    floor = g.renderer.segmentation() == g.world.floor_geom
    diff = np.abs(f1.astype(int) - f0.astype(int)).sum(2)
    assert diff[floor].mean() > 3 and diff[~floor].mean() < 0.5


def test_no_mujoco_warnings_while_driving():
    g = TourGenerator(TourSpec(world="thesis_floor2", frames=40, **SMALL))
    for i in range(0, 40, 5):
        g.render(i)
    assert int(g.world.data.warning.number.sum()) == 0
    kinds = g.world.geom_kind
    from sim_worlds.build.world import GEOM_KINDS

    assert (kinds == GEOM_KINDS.index("fixture")).sum() >= 3  # the recycling bins of floor 2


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


GOLDEN = __import__("pathlib").Path(__file__).parent / "golden"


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


def test_fittings_are_seeded_and_stay_off_the_routes():
    from dataclasses import replace

    from sim_worlds import build_world, world_floor

    plan = replace(world_floor("thesis_floor3"), details=True)
    a, b, c = build_world(plan, 0), build_world(plan, 0), build_world(plan, 1)
    kind = sim_worlds.build.world.GEOM_KINDS.index("detail")
    assert np.array_equal(a.model.geom_pos, b.model.geom_pos)
    pa, pc = (w.model.geom_pos[w.geom_kind == kind] for w in (a, c))
    assert pa.shape != pc.shape or not np.allclose(pa, pc)  # another building seed, other fittings
    # nothing stands more than 0.45 m out of a wall: a hallway's centre line stays clear
    for w in (a, c):
        det = w.geom_kind == kind
        for h in w.plan.hallways:
            for s in np.arange(0.5, h.length - 0.5, 0.5):
                d = (np.array(h.b) - np.array(h.a)) / h.length
                x, y = np.array(h.a) + d * s
                near = np.abs(w.model.geom_pos[det][:, :2] - (x, y)).max(1) < h.width / 2 - 0.45
                assert not near.any() or (w.model.geom_pos[det][near][:, 2] > 2.3).all()  # signs, vents overhead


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


def test_lookalikes_by_the_plans_materials_on_a_small_plan():
    from dataclasses import replace

    from sim_worlds import FloorPlan, Hallway, Stretch, TileStyle, WallStyle
    from sim_worlds.plan.lookalikes import lookalike_of, stretch_lookalikes

    blue = WallStyle("blue", (0.2, 0.4, 0.7))
    panels = WallStyle("blue_panels", (0.2, 0.4, 0.7), "panels", (0.1, 0.2, 0.4))  # another pattern, same paint
    near = WallStyle("nearly_blue", (0.23, 0.42, 0.68))  # within LOOKALIKE_RGB of blue
    green = WallStyle("green", (0.3, 0.6, 0.3))
    tiles = TileStyle("tiles")
    a = FloorPlan("a", 1, (Hallway("A1", (0, 0), (10, 0), 2.5, (Stretch("A1", 0, 10, blue),)),), tiles)
    b = FloorPlan(
        "b",
        2,
        (
            Hallway("B1", (0, 0), (10, 0), 2.5, (Stretch("B1", 0, 5, panels), Stretch("B1-green", 5, 10, green))),
            Hallway("B2", (10, 0), (10, 10), 2.5, (Stretch("B2", 0, 10, near),)),
        ),
        tiles,
    )
    trained = {"a": (a, {"A1"})}
    assert stretch_lookalikes(b, trained) == {"B1": "A1", "B1-green": None, "B2": "A1"}
    carpet = replace(b, tiles=TileStyle("carpet", (0.3, 0.3, 0.35)))  # another floor: nothing is a copy
    assert set(stretch_lookalikes(carpet, trained).values()) == {None}
    assert stretch_lookalikes(replace(b, ceiling_rgb=(0.5, 0.4, 0.3)), trained)["B1"] is None
    assert stretch_lookalikes(replace(b, outdoor=("B1",)), trained)["B1"] is None  # open to the sky
    assert stretch_lookalikes(a, trained) == {"A1": "A1"}  # a trained stretch copies itself
    assert stretch_lookalikes(b, {"a": (a, set())}) == {"B1": None, "B1-green": None, "B2": None}  # nothing trained
    # the presets: floor 2 copies floor 3's palette except F2H4; X2's blue panels copy H1; other_building copies none
    loop = ["H1", "H2", "H2-skylight", "H3", "H4", "H4-brick", "H5", "H6"]
    assert lookalike_of("thesis_floor2", ["F2H1", "F2H2", "F2H2-bluepanel", "F2H3", "F2H4"], "thesis_floor3", loop) == [
        "H1",
        "H2",
        "H1",
        "H3",
        None,
    ]
    assert lookalike_of("thesis_floor3", ["X1", "X2", "H5"], "thesis_floor3", loop) == [None, "H1", "H5"]
    assert lookalike_of("other_building", ["B1", "B3-outdoor"], "thesis_floor3", loop) == [None, None]


def test_posters_bold_and_pale():
    import cv2

    from sim_worlds.build.textures import poster_texture

    for seed in range(3):
        bold = cv2.cvtColor(poster_texture(np.random.default_rng(seed)), cv2.COLOR_RGB2HSV)
        pale = cv2.cvtColor(poster_texture(np.random.default_rng(seed), bold=False), cv2.COLOR_RGB2HSV)
        assert (bold[..., 1] > 150).mean() > 0.7  # saturated blocks cover most of it
        assert (pale[..., 1] > 150).mean() < 0.45  # mostly white (its few blocks are random colours)
    g = TourGenerator(
        TourSpec(
            frames=2, objects=(ObjectPlacement("poster", 5, 1.2), ObjectPlacement("pale_poster", 8, -1.2)), **SMALL
        )
    )
    _, truth, masks = g.render(1)
    assert set(truth["objects"]) == {0, 1}  # both on the walls, both in view


def test_world_cache_can_be_cleared():
    from sim_worlds import clear_world_cache, get_world

    clear_world_cache()
    w = get_world("procedural-3")
    assert get_world("procedural-3") is w  # built once per process
    assert clear_world_cache() == 1
    assert get_world("procedural-3") is not w


def test_a_poster_on_a_door_hangs_in_front_of_it():
    from dataclasses import replace

    from sim_worlds import build_world, world_floor
    from sim_worlds.plan.fittings import FIXTURE_CLASSES

    plan = replace(world_floor("thesis_floor3"), details=True)
    w = build_world(plan)
    door = np.flatnonzero(w.geom_fixture == FIXTURE_CLASSES.index("door"))[0]
    m = w.model
    import mujoco

    mujoco.mj_kinematics(m, w.data)
    normal = w.data.geom_xmat[door].reshape(3, 3)[:, 2][:2]  # the box's z axis: out of the wall
    front = w.data.geom_xpos[door][:2] + normal * m.geom_size[door][2]
    spot = w.data.geom_xpos[door][:2] + normal * 0.3
    w2 = build_world(plan, objects=[ObjectPlacement("poster", float(spot[0]), float(spot[1]))])
    mujoco.mj_kinematics(w2.model, w2.data)
    poster = np.flatnonzero(w2.geom_object >= 0)[0]
    back = w2.data.geom_xpos[poster][:2] - normal * w2.model.geom_size[poster][2]
    assert float((back - front) @ normal) > 0  # its back is in front of the door's face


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


def test_wear_darkens_marks_and_still_tiles():
    """Scuffs and stains only darken, mark a few per cent of texels, repeat with the seed, and a
    mark that crosses an edge continues on the far side (the texture still tiles)."""
    from sim_worlds.build.textures import add_wear

    img = np.full((64, 64, 3), 200, np.uint8)
    out = add_wear(img, np.random.default_rng(3), scuffs=8, stains=2)
    assert (out <= img).all()
    marked = (out < 198).any(axis=2).mean()
    assert 0.01 < marked < 0.5
    assert np.array_equal(out, add_wear(img, np.random.default_rng(3), scuffs=8, stains=2))
    assert not np.array_equal(out, add_wear(img, np.random.default_rng(4), scuffs=8, stains=2))
    # a wide texture is marked on both of its vertical edges at the same rows when a stroke wraps:
    # over many seeds, some texel on the left edge is dark exactly where its right neighbour is
    wraps = 0
    for s in range(20):
        o = add_wear(img, np.random.default_rng(s), scuffs=30, stains=0)
        dark = (o < 190).any(axis=2)
        wraps += int((dark[:, 0] & dark[:, -1]).any())
    assert wraps > 0
    assert add_wear(img, np.random.default_rng(0), scuffs=0, stains=0).tolist() == img.tolist()


def test_lines_of_sight_and_owners_match_numpy_references():
    """The line-of-sight kernel (every frame, for the lights) against the vectorised numpy test it
    replaced, and owner_at (scalar arithmetic) against the hallway bands evaluated on arrays."""
    import naive

    from sim_worlds.plan.layout import _band

    lay = sim_worlds.build_world(sim_worlds.world_floor("thesis_floor3")).layout
    rng = np.random.default_rng(5)
    lo = np.array(lay.origin) - 2.0
    hi = lo + np.array(lay.free.shape[::-1]) * 0.25 + 4.0  # points off the grid too
    blocked = seen = 0
    for _ in range(40):
        p = rng.uniform(lo, hi)
        qs = np.vstack([rng.uniform(lo, hi, (20, 2)), p + rng.normal(0, 0.2, (5, 2))])  # and short segments
        got = lay.lines_of_sight(tuple(p), qs)
        np.testing.assert_array_equal(got, naive.lines_of_sight(lay.free, lay.origin, 0.25, p, qs))
        blocked, seen = blocked + (~got).sum(), seen + got.sum()
        assert lay.line_of_sight(tuple(p), tuple(qs[0])) == got[0]
    assert blocked > 50 and seen > 50  # both answers are exercised
    assert lay.lines_of_sight((0.0, 0.0), np.zeros((0, 2))).shape == (0,)
    in_halls = 0
    for x, y in rng.uniform(lo, hi, (1000, 2)):
        best, want = np.inf, -1
        for k, h in enumerate(lay.plan.hallways):
            band, perp = _band(np.array([[x]]), np.array([[y]]), h)
            if band[0, 0] and perp[0, 0] < best:
                best, want = float(perp[0, 0]), k
        if want < 0:
            continue
        assert lay.owner_at(x, y) == want
        in_halls += 1
    assert in_halls >= 30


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


def test_segmentation_is_mujocos_segmentation_rendering():
    g = TourGenerator(TourSpec(frames=60, objects=(ObjectPlacement("bin", 3.0, 0.0),), **SMALL))
    r = g.renderer
    for i in (0, 20, 40):
        g.render(i, False)
        mine = r.segmentation()
        mj = r._renderer()
        mj.enable_segmentation_rendering()
        try:
            mj.update_scene(g.world.data, camera=g.world.cam_id)
            seg = mj.render()
        finally:
            mj.disable_segmentation_rendering()
        want = np.where(seg[..., 1] == 5, seg[..., 0], -1)  # mjOBJ_GEOM
        assert np.array_equal(mine, want) and len(np.unique(mine)) > 5


def test_plane_step_keeps_cells_and_texture():
    from sim_worlds.build.planes import plane_step

    assert plane_step(2.4) == pytest.approx(12.0) and plane_step(1.2) == pytest.approx(6.0)
    assert plane_step(4.0) == 4.0 and plane_step(0.5) == 1.0
    assert plane_step(0.37) is None  # 37 m: longer than any view saves


@pytest.mark.parametrize(
    "world,route", [("thesis_floor3", "loop"), ("other_building", "loop"), ("thesis_building", "lift_up")]
)
def test_floor_and_ceiling_copies_keep_the_whole_planes_picture(world, route):
    """cull hides what the camera cannot see and draws the floor and the ceiling with copies the
    size of the view: the picture is everything's but for pixels at seams (a crack between two
    walls shows what lies behind)."""
    g = TourGenerator(TourSpec(world=world, route=route, width=96, height=64))
    copies, drawn = 0, []
    frames = range(0, len(g), max(1, len(g) // 15))

    def cull(on):
        for s in g.storeys.values():
            s.culling = on

    try:
        for i in frames:
            cull(True)
            a = g.render(i, False)[0].astype(int)
            level = None if g.poses.level is None else int(g.poses.level[i])
            w = g.storeys[level]
            copies += w.floor_geom != w.floor_geoms[0]
            drawn.append((w.model.geom_group == 0).mean())
            seg = g._renderers_of(level)[0].segmentation()
            assert np.isin(seg, w.floor_geoms).sum() == (seg == w.floor_geom).sum()  # one floor drawn
            cull(False)
            b = g.render(i, False)[0].astype(int)
            assert w.floor_geom == w.floor_geoms[0]
            d = np.abs(a - b)
            assert d.mean() < 0.05 and (d.max(2) > 8).mean() < 0.005, i
    finally:
        cull(True)  # the worlds are cached: shared with later tests
    assert copies >= len(frames) / 3  # a copy is drawn often (not over a stairwell's shaft)
    assert np.mean(drawn) < 0.5  # of all geoms, most are hidden
