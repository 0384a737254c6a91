"""Floor plans, presets, layouts and look-alikes (``sim_worlds.plan``)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import sim_worlds
from sim_worlds import ObjectPlacement, TourGenerator, TourSpec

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
