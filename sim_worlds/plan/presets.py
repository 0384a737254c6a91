"""Built-in buildings modelled on the thesis's (Costello, 2011, Ch. IV and V), and a procedural generator."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import SpecError
from .floorplan import Building, FloorPlan, Hallway, Lift, Room, Stair, Stretch, TileStyle, WallStyle

__all__ = [
    "thesis_building",
    "other_building",
    "procedural_building",
    "WORLDS",
    "BUILDINGS",
    "list_worlds",
    "world_floor",
    "world_building",
]

W = 2.5  # hallway width, metres

BLUE = WallStyle("blue_paint", (0.22, 0.38, 0.72))
WHITE = WallStyle("white_paint", (0.86, 0.86, 0.83))
ORANGE = WallStyle("orange_panels", (0.90, 0.50, 0.16), "panels", (0.55, 0.30, 0.10))
WHITE_BLUE_STRIPE = WallStyle("white_blue_stripe", (0.86, 0.86, 0.83), "stripe", (0.22, 0.38, 0.72))
WHITE_ORANGE_STRIPE = WallStyle("white_orange_stripe", (0.86, 0.86, 0.83), "stripe", (0.90, 0.50, 0.16))
BRICK_TAN = WallStyle("tan_brick", (0.68, 0.55, 0.40), "brick", (0.45, 0.40, 0.35))
BLUE_PANELS = WallStyle("blue_panels", (0.22, 0.38, 0.72), "panels", (0.12, 0.22, 0.45))
SAGE_WOOD = WallStyle("sage_wood", (0.52, 0.62, 0.46), "panels", (0.45, 0.30, 0.18))
LAB = WallStyle("lab_green", (0.55, 0.75, 0.62))
YELLOW_TILES = TileStyle("yellow_tiles_black_stripes")


def _h(name, a, b, stretches, **kw) -> Hallway:
    length = abs(b[0] - a[0]) + abs(b[1] - a[1])
    out = []
    for label, s0, s1, wall, *rest in stretches:
        out.append(Stretch(label, float(s0), float(min(s1, length)), wall, *rest))
    return Hallway(name, a, b, W, tuple(out), **kw)


def _floor3() -> FloorPlan:
    L = 1e9
    halls = (
        _h("H1", (0.0, 0.0), (30.0, 0.0), [("H1", 0, L, BLUE)]),
        _h(
            "H2",
            (30.0, 0.0),
            (60.0, 0.0),
            [("H2", 0, 9, WHITE), ("H2-skylight", 9, 21, WHITE, True, False), ("H2", 21, L, WHITE)],
        ),
        _h("H3", (60.0, 0.0), (60.0, 30.0), [("H3", 0, L, ORANGE)], window_at="b"),
        _h(
            "H4",
            (60.0, 30.0),
            (30.0, 30.0),
            [("H4", 0, 10, WHITE), ("H4-brick", 10, 20, BRICK_TAN), ("H4", 20, L, WHITE)],
        ),
        _h("H5", (30.0, 30.0), (0.0, 30.0), [("H5", 0, L, WHITE_BLUE_STRIPE)]),
        _h("H6", (0.0, 30.0), (0.0, 0.0), [("H6", 0, L, WHITE_ORANGE_STRIPE)]),
        # untrained extensions, off the default loop
        _h("X1", (30.0, 0.0), (30.0, -20.0), [("X1", 0, L, SAGE_WOOD)], window_at="b"),
        _h("X2", (60.0, 15.0), (85.0, 15.0), [("X2", 0, L, BLUE_PANELS)]),
    )
    loop = ((0.0, 0.0), (60.0, 0.0), (60.0, 30.0), (0.0, 30.0), (0.0, 0.0))
    routes = {
        "loop": loop,
        "reverse": tuple(reversed(loop)),
        "partial": ((0.0, 0.0), (60.0, 0.0), (60.0, 30.0)),
        "skylight": ((26.0, 0.0), (55.0, 0.0)),
        "window": ((60.0, 3.0), (60.0, 27.0)),
        "window_both": ((60.0, 3.0), (60.0, 27.0), (60.0, 3.0)),
        "extensions": (
            (0.0, 0.0),
            (30.0, 0.0),
            (30.0, -18.0),
            (30.0, 0.0),
            (60.0, 0.0),
            (60.0, 15.0),
            (83.0, 15.0),
            (60.0, 15.0),
            (60.0, 30.0),
            (0.0, 30.0),
            (0.0, 0.0),
        ),
        "room": ((0.0, 30.0), (16.0, 30.0), (16.0, 34.0), (16.0, 30.0), (30.0, 30.0)),
    }
    rooms = (Room("lab", (12.0, 31.25, 20.0, 37.0), "H5", (16.0, 31.25), 1.5, LAB),)
    return FloorPlan("thesis_floor3", 3, halls, YELLOW_TILES, rooms, routes=routes)


def _floor2() -> FloorPlan:
    L = 1e9
    halls = (
        _h("F2H1", (0.0, 0.0), (40.0, 0.0), [("F2H1", 0, L, BLUE)]),  # matches floor 3's H1
        _h(
            "F2H2",
            (40.0, 0.0),
            (40.0, 40.0),
            [("F2H2", 0, 15, WHITE), ("F2H2-bluepanel", 15, 25, BLUE_PANELS), ("F2H2", 25, L, WHITE)],
        ),
        _h("F2H3", (40.0, 40.0), (0.0, 40.0), [("F2H3", 0, L, ORANGE)]),
        _h("F2H4", (0.0, 40.0), (0.0, 0.0), [("F2H4", 0, L, SAGE_WOOD)]),  # no counterpart on floor 3
    )
    loop = ((0.0, 0.0), (40.0, 0.0), (40.0, 40.0), (0.0, 40.0), (0.0, 0.0))
    routes = {"loop": loop, "reverse": tuple(reversed(loop)), "partial": loop[:3]}
    bins = (("bin", 41.0, 8.0), ("bin", 41.0, 8.8), ("bin", 41.0, 9.6))  # recycling bins along F2H2's east wall
    return FloorPlan("thesis_floor2", 2, halls, YELLOW_TILES, routes=routes, fixtures=bins)


def _lift_at(x: float, hallways: tuple[str, ...]) -> Lift:
    """A lift on the south side of an east-west hallway along y = 0: a 2 × 1.75 m car behind a
    1 m door, a wall's thickness (one layout cell) behind the hallway's wall."""
    return Lift("lift", (x - 1.0, -3.25, x + 1.0, -1.5), (x, -1.5), hallways, door_width=1.0)


def thesis_building() -> Building:
    """The thesis's building: floors 2 and 3 share a palette on different layouts, joined by a
    lift off H1 (floor 3) and F2H1 (floor 2), which run along the same line."""
    f2, f3 = _floor2(), _floor3()
    # a window on every floor: floor 2 of the building has one at the north end of F2H2 (the
    # one-floor world thesis_floor2 keeps none); floor 3, the top, keeps H2's skylights
    f2 = replace(f2, hallways=tuple(replace(h, window_at="b") if h.name == "F2H2" else h for h in f2.hallways))
    lobby = (10.0, 0.0)
    tour3 = ((0.0, 0.0), (60.0, 0.0), (60.0, 30.0), (0.0, 30.0), (0.0, 0.0))
    tour2 = ((0.0, 0.0), (40.0, 0.0), (40.0, 40.0), (0.0, 40.0), (0.0, 0.0))
    routes = {
        # the thesis's case: the trained floor, then the other floor of the same building
        "floor3_then_floor2": ((3, tour3 + (lobby,)), (2, (lobby,) + tour2[1:])),
        "floor2_then_floor3": ((2, tour2 + (lobby,)), (3, (lobby,) + tour3[1:])),
        "lift_up": ((2, ((4.0, 0.0), lobby)), (3, (lobby, (16.0, 0.0)))),
        "lift_down": ((3, ((4.0, 0.0), lobby)), (2, (lobby, (16.0, 0.0)))),
        "stairs_up": ((2, ((0.0, 4.0), (0.0, 10.0))), (3, ((0.0, 18.5), (0.0, 25.0)))),
        "stairs_down": ((3, ((0.0, 25.0), (0.0, 18.5))), (2, ((0.0, 10.0), (0.0, 4.0)))),
    }
    lift = _lift_at(lobby[0], ("F2H1", "H1"))
    # a stairwell west of F2H4 (floor 2) and H6 (floor 3): in at its south end on floor 2, out at
    # its north end on floor 3 (7.5 m of flight for 4 m of rise: 28 degrees)
    stairs = Stair("stairs", (-3.75, 9.0, -1.5, 19.5), (2, 3), ((-1.5, 10.0), (-1.5, 18.5)), ("F2H4", "H6"))
    return Building(
        "thesis_building",
        (f2, f3),
        storey_height=4.0,
        lifts=(lift,),
        stairs=(stairs,),
        routes=routes,
        floor_worlds=("thesis_floor2", "thesis_floor3"),
    )


def other_building() -> Building:
    """A building whose palettes never appear in the thesis building, with an open stretch."""
    L = 1e9
    red_brick = WallStyle("red_brick", (0.62, 0.20, 0.14), "brick", (0.75, 0.72, 0.68))
    purple = WallStyle("purple_paint", (0.45, 0.25, 0.55))
    wood = WallStyle("dark_wood", (0.35, 0.22, 0.12), "panels", (0.20, 0.12, 0.06))
    hedge = WallStyle("hedge", (0.20, 0.45, 0.15), "brick", (0.12, 0.30, 0.10))
    concrete = WallStyle("concrete", (0.55, 0.56, 0.58), "panels", (0.40, 0.40, 0.42))
    carpet = TileStyle("grey_carpet", (0.35, 0.36, 0.40), (0.30, 0.31, 0.35), 0.5, 1000, 0.05)
    halls = (
        _h("B1", (0.0, 0.0), (40.0, 0.0), [("B1", 0, L, red_brick)]),
        _h("B2", (40.0, 0.0), (40.0, 20.0), [("B2", 0, L, purple)]),
        _h("B3", (40.0, 20.0), (0.0, 20.0), [("B3", 0, 20, wood), ("B3-outdoor", 20, L, hedge, False, False)]),
        _h("B4", (0.0, 20.0), (0.0, 0.0), [("B4", 0, L, concrete)]),
    )
    loop = ((0.0, 0.0), (40.0, 0.0), (40.0, 20.0), (0.0, 20.0), (0.0, 0.0))
    routes = {"loop": loop, "reverse": tuple(reversed(loop)), "partial": loop[:3]}
    return Building(
        "other_building",
        (
            FloorPlan(
                "other_building", 1, halls, carpet, routes=routes, ceiling_rgb=(0.7, 0.7, 0.72), outdoor=("B3-outdoor",)
            ),
        ),
    )


PALETTES = ("random", "neutral")
"""How procedural buildings are painted: ``random`` draws every wall and floor colour uniformly
from [0.15, 0.9]³ (saturated, as no real corridor is); ``neutral`` paints them as institutional
buildings are: off-whites, light greys, beiges and pale tints, an accent wall now and then, grey or
beige floors. Both give the same layout for a seed."""


def _neutral_colours(rng: np.random.Generator) -> tuple[tuple, tuple]:
    """A wall colour and its accent (stripe, seams) from the ``neutral`` palette."""
    import colorsys

    r = rng.random()
    if r < 0.35:  # off-white, slightly warm or cool
        v = rng.uniform(0.84, 0.92)
        base = tuple(float(np.clip(v + t, 0, 1)) for t in rng.normal(0, 0.012, 3))
    elif r < 0.55:  # light grey
        v = rng.uniform(0.62, 0.8)
        base = (v, v, v * rng.uniform(0.97, 1.03))
    elif r < 0.75:  # beige, greige
        base = colorsys.hsv_to_rgb(rng.uniform(0.07, 0.13), rng.uniform(0.1, 0.22), rng.uniform(0.7, 0.86))
    elif r < 0.9:  # a pale tint
        base = colorsys.hsv_to_rgb(rng.random(), rng.uniform(0.08, 0.2), rng.uniform(0.72, 0.88))
    else:  # an accent wall
        base = colorsys.hsv_to_rgb(rng.random(), rng.uniform(0.3, 0.5), rng.uniform(0.45, 0.72))
    acc = tuple(float(c) * rng.uniform(0.45, 0.7) for c in base)
    return tuple(float(c) for c in base), acc


def _neutral_floor(rng: np.random.Generator) -> tuple:
    import colorsys

    r = rng.random()
    if r < 0.45:  # grey vinyl or terrazzo
        v = rng.uniform(0.45, 0.68)
        return (v, v, v * rng.uniform(0.96, 1.04))
    if r < 0.85:  # beige
        return tuple(colorsys.hsv_to_rgb(rng.uniform(0.07, 0.12), rng.uniform(0.15, 0.3), rng.uniform(0.55, 0.75)))
    return tuple(colorsys.hsv_to_rgb(rng.random(), rng.uniform(0.15, 0.3), rng.uniform(0.35, 0.5)))  # dark


def procedural_building(seed: int, n_floors: int = 2, palette: str = "random") -> Building:
    """A valid building of ``n_floors`` rectangular loops, each of 4–6 hallways, from ``seed``,
    painted from ``palette`` (:data:`PALETTES`; the layout does not depend on it)."""
    if n_floors < 1:
        raise SpecError(f"procedural_building: n_floors must be >= 1; got {n_floors}")
    if palette not in PALETTES:
        raise SpecError(f"procedural_building: palette must be one of {PALETTES}; got {palette!r}")
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EED]))
    paint = np.random.default_rng(np.random.SeedSequence([seed, 0xC0105]))  # the neutral palette's own stream
    patterns = ("paint", "panels", "stripe", "brick")
    floors = []
    for f in range(n_floors):
        wx = float(rng.integers(8, 16) * 2.5)
        wy = float(rng.integers(6, 12) * 2.5)
        corners = [(0.0, 0.0), (wx, 0.0), (wx, wy), (0.0, wy)]
        pts: list[tuple[float, float]] = []
        for i in range(4):
            a, b = corners[i], corners[(i + 1) % 4]
            pts.append(a)
            if rng.random() < 0.5:  # split a side into two hallways
                t = float(rng.integers(2, 4)) / 5.0
                pts.append(
                    (round((a[0] + (b[0] - a[0]) * t) / 2.5) * 2.5, round((a[1] + (b[1] - a[1]) * t) / 2.5) * 2.5)
                )
        halls = []
        for i in range(len(pts)):
            a, b = pts[i], pts[(i + 1) % len(pts)]
            col = tuple(float(c) for c in rng.uniform(0.15, 0.9, 3))
            acc = tuple(float(c) for c in rng.uniform(0.05, 0.6, 3))
            if palette == "neutral":  # the random draws above still happen: the layout stays the same
                col, acc = _neutral_colours(paint)
            style = WallStyle(
                f"proc{seed}{'n' if palette == 'neutral' else ''}_{f}_{i}", col, str(rng.choice(patterns)), acc
            )
            name = f"P{f}H{i + 1}"
            halls.append(_h(name, a, b, [(name, 0, 1e9, style)], window_at="b" if rng.random() < 0.2 else None))
        loop = tuple(pts) + (pts[0],)
        tile_rgb = tuple(float(c) for c in rng.uniform(0.3, 0.9, 3))
        if palette == "neutral":
            tile_rgb = tuple(float(c) for c in _neutral_floor(paint))
        tiles = TileStyle(f"proc{seed}{'n' if palette == 'neutral' else ''}_{f}_tiles", tile_rgb)
        routes = {"loop": loop, "reverse": tuple(reversed(loop)), "partial": loop[: max(2, len(loop) // 2)]}
        tag = "" if palette == "random" else f"_{palette}"
        floors.append(FloorPlan(f"procedural{seed}{tag}_floor{f + 1}", f + 1, tuple(halls), tiles, routes=routes))
    # a lift off every floor's first hallway (along y = 0 from the origin: at least 8 m long)
    lobby = (5.0, 0.0)

    def tour(order: list[int]) -> tuple:
        """Each floor's loop in ``order``, from the origin on the first, from the lobby on the
        others, riding the lift between them."""
        legs = []
        for k, f in enumerate(order):
            pts = ((0.0, 0.0) if k == 0 else lobby,) + floors[f].routes["loop"][1:]
            legs.append((floors[f].level, pts + ((lobby,) if k < len(order) - 1 else ())))
        return tuple(legs)

    routes = {"up": tour(list(range(n_floors))), "down": tour(list(range(n_floors))[::-1])} if n_floors > 1 else {}
    lift = _lift_at(lobby[0], tuple(f"P{f}H1" for f in range(n_floors)))
    name = f"procedural{seed}{'' if palette == 'random' else '_' + palette}"
    return Building(name, tuple(floors), storey_height=4.0, lifts=(lift,), routes=routes)


#: world name -> (building factory, floor name)
WORLDS = {
    "thesis_floor3": (thesis_building, "thesis_floor3"),
    "thesis_floor2": (thesis_building, "thesis_floor2"),
    "other_building": (other_building, "other_building"),
    "thesis_floor3_polished": (thesis_building, "thesis_floor3"),
}

#: the names these worlds had before (tours on disk carry them): still accepted, read as the new ones
WORLD_ALIASES = {
    "seed_floor3": "thesis_floor3",
    "seed_floor2": "thesis_floor2",
    "seed_floor3_polished": "thesis_floor3_polished",
}

POLISHED_REFLECTANCE = 0.5
"""Floor reflectance of the ``*_polished`` worlds: freshly waxed tiles, in which a window's
mirror image is near-white, as in the thesis's photographs of its reflection experiments (the
default 0.25 gives a pale cream image of a window, a colour the percepts do not have)."""


#: worlds that are whole buildings, floors joined by lifts: name -> building factory
BUILDINGS = {"thesis_building": thesis_building}


def list_worlds() -> list[str]:
    """Names accepted by ``--world``: the presets, and ``procedural-SEED[-floorN][-neutral]`` for any
    integer SEED (``-neutral``: the building painted from the neutral palette, see :data:`PALETTES`);
    the buildings of several floors (:data:`BUILDINGS`, ``procedural-SEED-buildingN[-neutral]``)."""
    return (
        sorted(WORLDS)
        + sorted(BUILDINGS)
        + ["procedural-<seed>", "procedural-<seed>-neutral"]
        + ["procedural-<seed>-building<2-4>"]
    )


def _daylight(b: Building) -> Building:
    """A building's daylight: a window on every floor (in the end wall at the start of its first
    hallway, when the floor has none) and skylights on the top floor (the middle of its first
    hallway). Only the building gets them: its floors as one-floor worlds stay as they are."""
    floors = []
    for k, fp in enumerate(b.floors):
        halls = list(fp.hallways)
        h = halls[0]
        if not any(x.window_at for x in halls):
            h = replace(h, window_at="a")
        if k == len(b.floors) - 1:
            (st,) = h.stretches
            a, z = 0.3 * h.length, 0.7 * h.length
            h = replace(
                h,
                stretches=(
                    replace(st, end=a),
                    replace(st, label=f"{st.label}-skylight", start=a, end=z, skylight=True, lamps=False),
                    replace(st, start=z),
                ),
            )
        halls[0] = h
        floors.append(replace(fp, hallways=tuple(halls)))
    return replace(b, floors=tuple(floors))


def _procedural(name: str, sep: str, default: int) -> tuple[int, int, str] | None:
    """``procedural-SEED[{sep}N][-neutral]`` as ``(seed, N, palette)``; None when it is not one."""
    rest = name[len("procedural-") :]
    palette = "random"
    if rest.endswith("-neutral"):
        rest, palette = rest[: -len("-neutral")], "neutral"
    seed_s, _, n_s = rest.partition(sep)
    try:
        return int(seed_s), int(n_s or default), palette
    except ValueError:
        return None


def world_building(name: str) -> Building | None:
    """The building a world name of several floors stands for; None for a one-floor world."""
    if not isinstance(name, str):
        raise SpecError(f"world must be a str; got {type(name).__name__}")
    if name in BUILDINGS:
        return BUILDINGS[name]()
    if name.startswith("procedural-") and "-building" in name:
        parsed = _procedural(name, "-building", 2)
        if parsed is None:
            raise SpecError(f"unknown world {name!r}; choose one of {list_worlds()}")
        seed, n, palette = parsed
        if not 2 <= n <= 4:
            raise SpecError(f"a procedural building has 2 to 4 floors; {name!r} asks for {n}")
        b = _daylight(procedural_building(seed, n, palette))
        tag = "-neutral" if palette == "neutral" else ""
        return replace(b, floor_worlds=tuple(f"procedural-{seed}-floor{k + 1}{tag}" for k in range(n)))
    return None


def world_floor(name: str) -> FloorPlan:
    """The floor plan a world name stands for; for a building of several floors, its first floor
    as the building compiles it (with its lifts)."""
    b = world_building(name)
    if b is not None:
        return b.storeys()[0]
    name = WORLD_ALIASES.get(name, name)
    if name in WORLDS:
        factory, floor = WORLDS[name]
        for fp in factory().floors:
            if fp.name == floor:
                if name.endswith("_polished"):
                    fp = replace(fp, tiles=replace(fp.tiles, reflectance=POLISHED_REFLECTANCE))
                return fp
    parsed = _procedural(name, "-floor", 1) if name.startswith("procedural-") else None
    if parsed is not None:
        seed, floor_i, palette = parsed
        if floor_i < 1:
            raise SpecError(f"a procedural building's floors are numbered from 1; {name!r} asks for floor {floor_i}")
        return procedural_building(seed, floor_i, palette).floors[floor_i - 1]
    raise SpecError(f"unknown world {name!r}; choose one of {list_worlds()}")
