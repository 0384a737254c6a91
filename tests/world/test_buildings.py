"""Buildings of several floors as one world: the lift, routes across floors, the truth of them."""

import csv
from dataclasses import replace

import numpy as np
import pytest

from sim_worlds import SpecError, TourGenerator, TourSpec, read_tour, write_tour
from sim_worlds.build.world import build_world
from sim_worlds.drive.building import DOOR_FRAMES, RIDE_FRAMES, drive_building
from sim_worlds.plan.presets import world_building
from sim_worlds.render.renderer import FrameRenderer

SMALL = dict(width=96, height=64)


def _rendered(route: str):
    """The generator of a thesis building route and every frame of it with its truth."""
    g = TourGenerator(TourSpec(world="thesis_building", route=route, **SMALL))
    out = [g.render(i) for i in range(len(g))]
    yield g, out
    g.close()


@pytest.fixture(scope="module")
def ride():
    """The lift_up route: floor 2, the lift, floor 3."""
    yield from _rendered("lift_up")


def _one_change(out) -> int:
    """The one frame where the truth's floor changes (from 2 to 3)."""
    floors = [t["floor"] for _, t, _ in out]
    changes = [i for i in range(1, len(floors)) if floors[i] != floors[i - 1]]
    assert floors[0] == 2 and floors[-1] == 3 and len(changes) == 1
    return changes[0]


def test_the_floor_changes_exactly_in_the_lift(ride):
    g, out = ride
    truth = [t for _, t, _ in out]
    k = _one_change(out)
    assert truth[k - 1]["place"] == truth[k]["place"] == "elevator"
    assert truth[k]["hallway"] == "lift"
    # the doors are shut for the whole ride: the change is inside a sealed car
    assert g.poses.lift[k - RIDE_FRAMES // 2 : k + RIDE_FRAMES // 2].max() == 0.0
    kinds = {t["place"] for t in truth}
    assert kinds == {"hallway", "elevator"}
    assert truth[0]["hallway"] == "F2H1" and truth[-1]["hallway"] == "H1"


def test_a_sealed_car_looks_the_same_on_both_floors_and_shows_nothing_else(ride):
    g, out = ride
    floors = np.array([t["floor"] for _, t, _ in out])
    k = int(np.flatnonzero(np.diff(floors))[0]) + 1
    before, after = out[k - 1][0], out[k][0]
    assert np.abs(before.astype(int) - after.astype(int)).mean() < 0.5  # the ride is seamless
    # and nothing outside the car is drawn: every visible geom belongs to the lift (or is the
    # storey's floor or ceiling plane, hidden under the car's own)
    w = g.storeys[3]
    w.set_lift(0.0)
    w.set_camera(float(g.poses.x[k]), float(g.poses.y[k]), float(g.poses.yaw[k]))
    seg = FrameRenderer(w, 96, 64).segmentation()
    owners = {w.geom_owner[i] for i in np.unique(seg[seg >= 0])}
    assert owners == {"lift"}
    # with the doors open, the hallway is seen again
    w.set_lift(1.0)
    w.set_camera(float(g.poses.x[k]), float(g.poses.y[k]), float(g.poses.yaw[k]))
    seg = FrameRenderer(w, 96, 64).segmentation()
    assert "H1" in {w.geom_owner[i] for i in np.unique(seg[seg >= 0])}


def test_frames_on_one_floor_are_that_floor_alone(ride):
    """A frame on floor 2 is exactly the frame of floor 2's storey compiled on its own: nothing of
    floor 3 can be in it."""
    g, out = ride
    storey2 = world_building("thesis_building").storeys()[0]
    alone = build_world(replace(storey2, details=g.spec.details), 0)  # as the tour's spec builds it
    alone.set_day(g.day)  # the tour's day, jittered by its seed
    r = FrameRenderer(alone, 96, 64)
    checked = 0
    for i in range(0, len(out), 9):
        if out[i][1]["floor"] != 2:
            continue
        alone.set_lift(float(g.poses.lift[i]))
        alone.set_camera(float(g.poses.x[i]), float(g.poses.y[i]), float(g.poses.yaw[i]))
        assert np.array_equal(r.rgb(), out[i][0]), i
        checked += 1
    r.close()
    assert checked >= 4
    # and floor 3's storey differs from floor 2's where their hallways do (not the same model twice)
    assert g.storeys[2].model.ngeom != g.storeys[3].model.ngeom


def test_lift_doors_open_and_shut_in_the_frames(ride):
    g, out = ride
    lift = g.poses.lift
    ramps = np.flatnonzero((lift > 0) & (lift < 1))
    assert len(ramps) >= 3 * (DOOR_FRAMES - 1)
    # standing in the car facing out: the open doors show the hallway, the shut doors are grey steel
    shut = [f for (f, t, _), v in zip(out, lift) if t["place"] == "elevator" and v == 0.0]
    assert shut and max(float(f.std()) for f in shut) < max(float(f.std()) for f, _, _ in out)


def test_building_tours_are_reproducible_and_written_with_every_floor(tmp_path):
    spec = TourSpec(world="thesis_building", route="lift_down", frames=90, **SMALL)
    a, b = TourGenerator(spec), TourGenerator(spec)
    for i in (0, 45, 70, 89):
        fa, ta, _ = a.render(i)
        fb, tb, _ = b.render(i)
        assert np.array_equal(fa, fb) and ta == tb
    a.close()
    b.close()
    out = write_tour(spec, tmp_path / "t", progress=False)
    tour = read_tour(out)
    assert tour.meta["building"] == "thesis_building" and tour.meta["floors"] == [2, 3]
    assert {"F2H1", "H1"} <= set(tour.meta["hallways"]) and "lift" in tour.column("hallway")
    assert set(tour.meta["materials_by_floor"]) == {"2", "3"}
    assert tour.column("floor")[0] == 3 and "elevator" in tour.column("place")


def test_a_tour_written_before_the_place_column_reads_as_hallways(tmp_path):
    out = write_tour(TourSpec(world="thesis_floor3", frames=3, **SMALL), tmp_path / "t", progress=False)
    p = out / "truth.csv"
    with open(p, newline="") as f:
        rows = list(csv.DictReader(f))
    with open(p, "w", newline="") as f:
        cols = [c for c in rows[0] if c != "place"]
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    assert read_tour(out).column("place") == ["hallway"] * 3


def test_procedural_buildings_ride_through_every_floor():
    for name, n in (("procedural-4-building", 2), ("procedural-9-building3", 3), ("procedural-2-building4-neutral", 4)):
        b = world_building(name)
        assert len(b.floors) == n
        for route, order in (("up", list(range(1, n + 1))), ("down", list(range(n, 0, -1)))):
            p = drive_building(b, route, np.random.default_rng(0))
            visited = [int(v) for k, v in enumerate(p.level) if k == 0 or v != p.level[k - 1]]
            assert visited == order
            # the tour's own random stream drives at a slightly different pace: the same route
            assert abs(TourSpec(world=name, route=route).route_frames() - len(p)) < 0.02 * len(p)
    # the same seed, the same building; its floors are the one-floor worlds' layouts (plus a lift,
    # and the daylight below)
    assert world_building("procedural-9-building3") == world_building("procedural-9-building3")
    from sim_worlds import world_floor

    for k, fp in enumerate(world_building("procedural-9-building3").floors):
        one = world_floor(f"procedural-9-floor{k + 1}")
        assert [(h.name, h.a, h.b) for h in fp.hallways] == [(h.name, h.a, h.b) for h in one.hallways]


@pytest.mark.parametrize("name", ["thesis_building", "procedural-9-building3"])
def test_a_window_on_every_floor_and_skylights_on_the_top(name):
    b = world_building(name)
    for k, fp in enumerate(b.storeys()):
        assert any(h.window_at for h in fp.hallways), fp.name
        sky = any(st.skylight for h in fp.hallways for st in h.stretches)
        assert sky == (k == len(b.floors) - 1)
    assert any(st.skylight for h in b.storeys()[-1].hallways for st in h.stretches)


def test_a_two_floor_procedural_building_renders():
    g = TourGenerator(TourSpec(world="procedural-4-building", route="up", **SMALL))
    levels = g.poses.level
    k = int(np.flatnonzero(np.diff(levels))[0]) + 1
    for i in (0, k - 1, k, len(g) - 1):
        f, t, _ = g.render(i)
        assert f.std() > 3 and t["floor"] == levels[i]
    g.close()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(world="thesis_building", route="loop"), "routes are"),
        (dict(world="procedural-1-building5", route="up"), "2 to 4 floors"),
        (dict(world="procedural-x-building", route="up"), "unknown world"),
    ],
)
def test_bad_building_specs(kwargs, match):
    with pytest.raises(SpecError, match=match):
        TourSpec(**kwargs)


def test_a_leg_that_does_not_end_at_a_lift_is_refused():
    from dataclasses import replace

    b = world_building("thesis_building")
    bad = replace(b, routes={"bad": ((2, ((0.0, 0.0), (30.0, 0.0))), (3, ((30.0, 0.0), (40.0, 0.0))))})
    with pytest.raises(SpecError, match="not in front of a lift"):
        drive_building(bad, "bad", np.random.default_rng(0))
    with pytest.raises(SpecError, match="unknown route"):
        drive_building(b, "loop", np.random.default_rng(0))


def test_single_floor_worlds_are_unchanged_by_the_buildings():
    """The one-floor worlds have no lift (their goldens hold); a building's storeys do."""
    from sim_worlds import world_floor

    assert all(r.kind == "room" for r in world_floor("thesis_floor3").rooms)
    storeys = world_building("thesis_building").storeys()
    assert [sum(r.kind == "elevator" for r in s.rooms) for s in storeys] == [1, 1]
    assert [sum(r.kind == "stairs" for r in s.rooms) for s in storeys] == [1, 1]
    assert not world_floor("thesis_floor3").stairs


def test_map_draws_every_floor_with_its_lift(tmp_path):
    import cv2

    from sim_worlds.__main__ import main as sim_main

    one, both = tmp_path / "one.png", tmp_path / "both.png"
    assert sim_main(["map", "--world", "thesis_floor3", "--out", str(one)]) == 0
    assert sim_main(["map", "--world", "thesis_building", "--route", "floor3_then_floor2", "--out", str(both)]) == 0
    a, b = cv2.imread(str(one)), cv2.imread(str(both))
    assert b.shape[1] > a.shape[1] + 300  # floor 3's panel and floor 2's beside it
    lift_cyan = (b[..., 0] > 200) & (b[..., 1] > 200) & (b[..., 2] < 40)  # BGR (255, 230, 0)
    assert lift_cyan.sum() > 40
    stairs_magenta = (b[..., 0] > 200) & (b[..., 1] < 100) & (b[..., 2] > 200)
    assert stairs_magenta.sum() > 40 and not ((a[..., 0] > 200) & (a[..., 1] < 100) & (a[..., 2] > 200)).any()
    assert sim_main(["map", "--world", "thesis_building", "--route", "nope", "--out", str(tmp_path / "x.png")]) == 2


def test_environments_on_a_building_pass_check_env_and_change_floor():
    from gymnasium.utils.env_checker import check_env

    from envs import CorridorNavEnv, CorridorTourEnv

    tour = CorridorTourEnv(world="thesis_building", route="lift_up", width=48, height=32, truth_in_obs=True)
    check_env(tour, skip_render_check=False)
    tour.reset(seed=0)
    floors, done = [], False
    while not done:
        obs, _, done, _, info = tour.step(0)
        floors.append(info["floor"])
    assert floors[0] == 2 and floors[-1] == 3
    tour.close()

    nav = CorridorNavEnv(world="thesis_building", width=48, height=32, max_steps=50)
    assert nav.action_space.n == 4 and {"H1", "F2H1"} <= set(nav.hallways)
    check_env(nav, skip_render_check=False)
    _, info = nav.reset(seed=3)
    start = info["floor"]
    obs, _, _, _, info = nav.step(3)  # the lift action away from the car does nothing
    assert info["floor"] == start
    # in the car: the ride goes to the next floor up, and from the top to the lowest
    nav._pose = (10.0, -2.4, np.pi / 2)
    seen = [start]
    for _ in range(2):
        obs, _, _, _, info = nav.step(3)
        seen.append(info["floor"])
        assert info["hallway"] == "lift" and info["place"] == "elevator" and obs["frame"].std() > 3
    assert sorted(seen[:2]) == [2, 3] and seen[2] == start
    # drive out of the car onto the new floor's hallway
    for _ in range(6):
        obs, _, term, _, info = nav.step(0)
    assert info["hallway"] in ("H1", "F2H1")
    nav.close()
    cont = CorridorNavEnv(world="thesis_building", width=48, height=32, continuous=True)
    assert cont.action_space.shape == (3,)
    check_env(cont, skip_render_check=True)
    cont.close()


def test_the_thesis_case_in_one_tour_is_judged_by_floor(tmp_path):
    """Trained on floor 3, toured down to floor 2: floor 2's frames are untrained (and its blue
    F2H1 copies floor 3's H1), floor 3's frames near the training drive are not."""
    from hdloc.evaluation.novelty import _untrained, frame_worlds
    from hdloc.studies.tours import lookalike_column

    tiny = dict(width=48, height=32, masks=False)
    train = read_tour(write_tour(TourSpec(world="thesis_floor3", route="partial", frames=60, **tiny), tmp_path / "a",
                                 progress=False))  # fmt: skip
    tour = read_tour(write_tour(TourSpec(world="thesis_building", route="lift_down", **tiny), tmp_path / "b",
                                progress=False))  # fmt: skip
    floors = np.array(tour.column("floor"))
    assert tour.meta["floor_worlds"] == {"2": "thesis_floor2", "3": "thesis_floor3"}
    assert set(frame_worlds(tour)) == {"thesis_floor2", "thesis_floor3"}
    novel = _untrained(tour, train, len(tour), 3.0)
    assert novel[floors == 2].all()
    on_h1 = (floors == 3) & (np.array(tour.column("hallway")) == "H1")
    assert on_h1.any() and not novel[on_h1].any()
    like = np.array(lookalike_column(tour, train), object)
    f2h1 = (floors == 2) & (np.array(tour.column("hallway")) == "F2H1")
    assert f2h1.any() and set(like[f2h1]) == {"H1"}
    assert set(like[np.array(tour.column("place")) == "elevator"]) == {None}


@pytest.fixture(scope="module")
def climb():
    """The stairs_up route: floor 2, the stairwell, floor 3."""
    yield from _rendered("stairs_up")


def test_the_floor_changes_exactly_on_the_stairs_and_the_camera_climbs(climb):
    g, out = climb
    truth = [t for _, t, _ in out]
    k = _one_change(out)
    assert truth[k - 1]["place"] == truth[k]["place"] == "stairs" and truth[k]["hallway"] == "stairs"
    # the camera's height over the lower floor rises steadily up the flight, to a storey
    S = world_building("thesis_building").storey_height
    rise = np.where(g.poses.level == 2, g.poses.z, g.poses.z + S)
    flight = np.flatnonzero((rise > 0) & (rise < S))
    assert len(flight) > 10 and (np.diff(rise[flight]) > 0).all()
    assert rise.max() == pytest.approx(S) and rise[0] == 0.0 and rise[-1] == pytest.approx(S)
    assert {t["place"] for t in truth} == {"hallway", "stairs"}


def test_a_stairwell_is_the_same_in_both_floors_models(climb):
    """Where the camera changes model on the flight, each floor's model draws the same picture:
    the stairwell is in both, at their heights."""
    g, out = climb
    S = world_building("thesis_building").storey_height
    k = int(np.flatnonzero(np.diff(g.poses.level))[0]) + 1
    x, y, yaw, z = (float(v[k]) for v in (g.poses.x, g.poses.y, g.poses.yaw, g.poses.z))
    lower, upper = g.storeys[2], g.storeys[3]
    frames = []
    for w, zz in ((lower, z + S), (upper, z)):
        w.set_day(g.day)
        w.set_stairs(0.0)
        w.set_camera(x, y, yaw, zz)
        r = FrameRenderer(w, 96, 64)
        frames.append(r.rgb())
        seg = r.segmentation()
        assert {w.geom_owner[i] for i in np.unique(seg[seg >= 0])} == {"stairs"}
        r.close()
    assert np.abs(frames[0].astype(int) - frames[1].astype(int)).mean() < 1.0
    assert np.array_equal(frames[1], out[k][0])


def test_stairwell_doors_open_for_the_robot(climb):
    g, out = climb
    opening = g.poses.stairs
    assert ((opening > 0) & (opening < 1)).sum() >= 3 * (DOOR_FRAMES - 1)  # opens, shuts behind, opens above
    # facing the shut door from the hallway, then the same pose with it open: the shaft is seen
    i = int(np.flatnonzero(opening > 0)[0]) - 1  # the last frame before the door starts to open
    w = g.storeys[2]
    r = FrameRenderer(w, 96, 64)
    seen = []
    for v in (0.0, 1.0):
        w.set_stairs(v)
        w.set_camera(float(g.poses.x[i + 1]), float(g.poses.y[i + 1]), float(g.poses.yaw[i + 1]))
        seg = r.segmentation()
        seen.append({w.geom_owner[j] for j in np.unique(seg[seg >= 0])})
    r.close()
    assert "F2H4" in seen[0] and len(seen[1] - seen[0]) >= 0 and "stairs" in seen[1]
