"""People walking the hallways and clutter placed anew by each tour (``TourSpec.people``, ``clutter``):
where they are, that they are drawn, and that the truth shows them."""

from __future__ import annotations

import json

import numpy as np
import pytest

import sim_worlds
from sim_worlds import TourGenerator, TourSpec, read_tour
from sim_worlds.__main__ import main as sim_main
from sim_worlds.plan.layout import Layout
from sim_worlds.plan.people import (
    CLUTTER_ID0,
    MIN_GAP,
    WALL_GAP,
    clutter_placements,
    walker_positions,
    walkers,
)
from sim_worlds.tours.masks import grid_mask

SMALL = dict(width=96, height=64)


@pytest.fixture(scope="module")
def plan():
    return sim_worlds.world_floor("thesis_floor3")


def test_walkers_keep_to_their_hallways_and_clear_of_the_robot(plan):
    """A walker is a function of the seed and the time: inside its hallway's free space, moving, the
    same for the same seed and another for another; within reach of the camera it steps aside or is
    not drawn."""
    lay = Layout(plan)
    people = walkers(plan, 20, seed=4)
    assert len(people) == 20 and len({p.hallway for p in people}) > 2
    assert [p.start for p in walkers(plan, 20, seed=4)] == [p.start for p in people]
    assert [p.start for p in walkers(plan, 20, seed=5)] != [p.start for p in people]
    far = (1e6, 1e6)
    tracks = np.stack([walker_positions(plan, people, t, far)[0] for t in np.arange(0, 120, 0.6)])
    assert all(lay.is_free(float(x), float(y), radius=WALL_GAP - 0.05) for x, y in tracks.reshape(-1, 2))
    moved = np.hypot(*(tracks[1:] - tracks[:-1]).transpose(2, 0, 1))
    speeds = np.array([p.speed for p in people])
    assert np.all(moved <= speeds * 0.6 + 1e-9)  # never faster than its pace
    assert np.all(np.median(moved, axis=0) > 0.3)  # and walking
    for p, start in zip(people, tracks[0]):  # the camera on a walker: it steps aside or is not drawn
        xy, shown = walker_positions(plan, [p], 0.0, tuple(start))
        assert not shown[0] or np.hypot(*(xy[0] - start)) >= MIN_GAP - 1e-6 or lay.is_free(*xy[0])
        assert not shown[0] or np.hypot(*(xy[0] - start)) >= 0.45


def test_clutter_stands_against_the_walls_placed_anew_by_each_seed(plan):
    lay = Layout(plan)
    a = clutter_placements(plan, 1, lay.is_free)
    assert a == clutter_placements(plan, 1, lay.is_free)
    b = clutter_placements(plan, 2, lay.is_free)
    assert {(o.x, o.y) for o in a}.isdisjoint({(o.x, o.y) for o in b})
    assert len(a) >= 5 and len({o.kind for o in a}) >= 3
    assert [o.object_id for o in a] == list(range(CLUTTER_ID0, CLUTTER_ID0 + len(a)))
    for o in a:
        assert lay.is_free(o.x, o.y, radius=0.3)
        assert not lay.is_free(o.x, o.y, radius=0.6)  # against a wall, out of the middle of the hallway


def test_people_are_drawn_and_in_the_masks_as_their_own_class():
    """With people the frames change where the person mask says and only a little elsewhere; the
    same spec gives the same frames; the plain tour shows no person."""
    spec = TourSpec(**SMALL, people=30, seed=2, frames=40)
    g, plain = TourGenerator(spec), TourGenerator(TourSpec(**SMALL, seed=2, frames=40))
    seen = 0
    for i in range(0, 40, 3):
        frame, _, masks = g.render(i)
        base, _, base_masks = plain.render(i)
        assert not base_masks["person_pixels"].any() and not base_masks["person_grid"].any()
        person = masks["person_pixels"]
        if person.sum() < 50:
            continue
        seen += 1
        changed = np.abs(frame.astype(int) - base.astype(int)).max(axis=2) > 30
        assert changed[person].mean() > 0.5  # a person is drawn where the mask says
        np.testing.assert_array_equal(masks["person_grid"], grid_mask(person))  # most of a patch
    assert seen >= 2
    again = TourGenerator(spec)
    np.testing.assert_array_equal(again.render(9)[0], g.render(9)[0])


def test_tour_command_with_people_and_clutter(tmp_path):
    out = tmp_path / "crowd"
    args = ["tour", "--width", "96", "--height", "64", "--frames", "30", "--people", "30", "--clutter"]
    assert sim_main([*args, "--seed", "2", "--out", str(out), "--no-progress"]) == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["people"] == 30 and meta["clutter"] is True
    assert meta["clutter_objects"] and all(c["object_id"] >= CLUTTER_ID0 for c in meta["clutter_objects"])
    assert isinstance(meta["doors_open"], list) and all(isinstance(k, int) for k in meta["doors_open"])
    t = read_tour(out)
    grid = t.masks()["person_grid"]
    assert grid.shape[0] == 30 and grid.any()
    shown = [i for i in range(30) if t.pixel_masks(i)["person_pixels"].any()]
    assert shown and grid[shown].any()
    clutter_seen = {o for r in t.truth for o in (r["objects"] or [])}
    assert clutter_seen and min(clutter_seen) >= CLUTTER_ID0  # visible clutter is in the object masks
    assert sim_main([*args[:-3], "--people", "-1", "--out", str(tmp_path / "bad"), "--no-progress"]) == 2
    assert not (tmp_path / "bad").exists()


def test_clutter_opens_a_share_of_the_doors_anew_each_tour():
    """With clutter about a third of the fittings' doors stand open (a dark doorway in the frame,
    no handle), drawn from the tour's seed; without it every door is shut — also on a world whose
    doors something opened before (storeys are shared by the tours of a process)."""
    from sim_worlds.plan.people import open_doors

    spec = dict(SMALL, frames=180, seed=3)
    plain = TourGenerator(TourSpec(**spec))
    cluttered = TourGenerator(TourSpec(**spec, clutter=True))
    n, opened = cluttered.world.n_doors, cluttered.doors_open[None]
    assert n > 20 and 0.15 < opened.mean() < 0.45
    assert np.array_equal(opened, open_doors(n, 3)) and not np.array_equal(opened, open_doors(n, 4))
    w, k = plain.world, 172  # a frame with doors on both sides
    assert not plain.doors_open[None].any()
    before = plain.render(k, False)[0]
    w.set_doors(np.ones(w.n_doors, bool))  # as another tour of this world might leave it
    assert np.array_equal(plain.render(k, False)[0], before)  # the plain tour shuts its doors again
    plain.doors_open[None] = np.ones(w.n_doors, bool)  # as a tour with every door open
    opened_frame = plain.render(k, False)[0]
    changed = np.abs(opened_frame.astype(int) - before.astype(int)).sum(2) > 30
    assert changed.mean() > 0.05 and opened_frame[changed].mean() < before[changed].mean()  # dark doorways
    assert (w.model.geom_group[w.doors[:, 1]] == 5).all()  # no handle drawn
    assert (cluttered.render(k, False)[0] != before).any()


def test_each_floor_of_a_building_has_its_own_people():
    """People on a building: every floor walks its own (drawn from the tour's seed and the floor), and
    the frames on each floor show that floor's people, in the truth as their own class."""
    spec = TourSpec(world="thesis_building", route="lift_up", people=8, **SMALL)
    gen = TourGenerator(spec)
    try:
        assert set(gen.crowds) == set(gen.storeys) and len(gen.storeys) == 2
        starts = [tuple(c.start) for c in gen.crowds.values()]
        assert all(len(c) == 8 for c in gen.crowds.values()) and starts[0] != starts[1]
        again = TourGenerator(spec)
        assert [tuple(c.start) for c in again.crowds.values()] == starts  # the same seed: the same people
        again.close()
        level = np.asarray(gen.poses.level)
        for lv in gen.storeys:
            seen = [gen.render(int(i))[2]["person_pixels"].any() for i in np.flatnonzero(level == lv)[::6][:40]]
            assert any(seen), f"no person seen on floor {lv}"
    finally:
        gen.close()


def test_each_floor_of_a_building_has_its_own_clutter():
    """Clutter on a building: every floor stands its own things (drawn from the tour's seed and the
    floor, ids running on across floors) and opens its own doors; the frames on each floor show that
    floor's clutter, in the object masks by those ids, and meta.json says which floor each stood on."""
    spec = TourSpec(world="thesis_building", route="floor2_then_floor3", clutter=True, **SMALL)
    gen = TourGenerator(spec)
    try:
        by_floor = gen.clutter_by_floor
        assert set(by_floor) == set(gen.storeys) and all(by_floor.values())
        ids = [o.object_id for placed in by_floor.values() for o in placed]
        assert ids == list(range(CLUTTER_ID0, CLUTTER_ID0 + len(ids)))  # unique over the building
        first, second = (tuple((o.x, o.y) for o in placed) for placed in by_floor.values())
        assert first != second
        again = TourGenerator(spec)
        assert again.clutter_by_floor == by_floor  # the same seed: the same things
        assert {lv: d.tolist() for lv, d in again.doors_open.items()} == {
            lv: d.tolist() for lv, d in gen.doors_open.items()
        }
        again.close()
        doors = list(gen.doors_open.values())
        assert all(d.any() for d in doors) and doors[0].tolist() != doors[1][: doors[0].size].tolist()
        level = np.asarray(gen.poses.level)
        for lv, placed in by_floor.items():
            mine = {o.object_id for o in placed}
            seen = set()
            for i in np.flatnonzero(level == lv)[::5]:
                seen |= set(gen.render(int(i))[1]["objects"] or [])
            assert seen & mine and not seen & (set(ids) - mine), f"floor {lv} shows another floor's clutter"
    finally:
        gen.close()
    assert TourSpec(world="thesis_building", route="lift_up", clutter=True).clutter_objects() == tuple(
        o for placed in by_floor.values() for o in placed
    )


def test_people_and_clutter_are_checked():
    with pytest.raises(sim_worlds.SpecError, match="people must be an int"):
        TourSpec(people=2.5)
    with pytest.raises(sim_worlds.SpecError, match="people must be an int"):
        TourSpec(people=1000)
    with pytest.raises(sim_worlds.SpecError, match="clutter must be True or False"):
        TourSpec(clutter=1)
    with pytest.raises(sim_worlds.SpecError, match="object ids from 1000 are the clutter's"):
        TourSpec(clutter=True, objects=(sim_worlds.ObjectPlacement("cone", 1.0, 1.0, object_id=1000),))
    assert "people" not in TourSpec().to_json() and "clutter" not in TourSpec().to_json()
    from hdloc.studies.sweep.conditions import condition_changes

    assert condition_changes("people+clutter") == {"people": 12, "clutter": True}
