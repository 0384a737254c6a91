"""The MuJoCo world built from a plan: fittings, posters, wear, the floor and ceiling copies (``sim_worlds.build``)."""

from __future__ import annotations

import numpy as np
import pytest

import sim_worlds
from sim_worlds import ObjectPlacement, TourGenerator, TourSpec

SMALL = dict(width=96, height=64)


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


def test_world_cache_can_be_cleared():
    from sim_worlds import clear_world_cache, get_world

    clear_world_cache()
    w = get_world("procedural-3")
    assert get_world("procedural-3") is w  # built once per process
    assert clear_world_cache() == 1
    assert get_world("procedural-3") is not w


def test_a_texture_made_again_is_a_copy_and_leaves_the_generator_as_making_it_would(monkeypatch):
    """Textures are kept per process (a world built again draws none): a later call with the same
    arguments and generator state gets the first call's texture, and its generator ends where the
    first call's did, so everything drawn after it is the same too."""
    from sim_worlds.build import textures as T
    from sim_worlds.plan.presets import BLUE

    T.forget_textures()
    first_rng, again_rng = np.random.default_rng(5), np.random.default_rng(5)
    first, metres = T.wall_texture(BLUE, first_rng)
    ref = T.wall_texture.__wrapped__(BLUE, np.random.default_rng(5))[0]  # drawn afresh
    first[:] = 0  # the caller's copy: the kept texture is not touched
    again, again_metres = T.wall_texture(BLUE, again_rng)
    assert np.array_equal(again, ref) and again_metres == metres
    assert first_rng.random() == again_rng.random()  # the generators stand at the same state
    other = T.wall_texture(BLUE, np.random.default_rng(6))[0]  # another state: another texture
    assert not np.array_equal(other, ref)
    worn = T.add_wear(again, np.random.default_rng(1))
    assert np.array_equal(worn, T.add_wear.__wrapped__(again, np.random.default_rng(1)))
    monkeypatch.setattr(T, "CACHE_BYTES", 2 * ref.nbytes)  # bounded: the least recently used go
    for seed in range(5):
        T.wall_texture(BLUE, np.random.default_rng(100 + seed))
    assert len(T._CACHE) == 2 and T.forget_textures() == 2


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
