"""The fittings of a corridor, placed along a floor plan with seeded variety: doors (with frames,
handles, room-number plates and light switches), corner guards, bulletin boards, extinguisher
cabinets, lockers, benches, water fountains, exit signs and ceiling vents.

Like a real building's, most of them repeat from hallway to hallway (a door looks like a door
everywhere: a building has two or three door finishes) and some are local (each bulletin board has
its own papers; lockers stand in a few hallways only). ``FloorPlan.details = False`` leaves them
out. The placement reads only the plan and a random stream of its own, so a plan's other random
textures, and every geom before the fittings, are the same with and without them.

Each fitting is a set of :class:`Part` boxes, each with its fixture class (:data:`FIXTURE_CLASSES`),
which the ground truth reports per patch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .layout import Layout

__all__ = ["FIXTURE_CLASSES", "Part", "plan_details"]

#: what a patch of a frame shows, beyond its material: ``none`` is bare wall, floor, ceiling, lamps
#: and objects; the baseboard band along every wall is ``baseboard``
FIXTURE_CLASSES = (
    "none",
    "baseboard",
    "door",
    "frame",
    "plate",
    "switch",
    "guard",
    "board",
    "cabinet",
    "locker",
    "bench",
    "fountain",
    "sign",
    "vent",
    "lift",  # a lift's doors, car and call button (sim_worlds.build.lift)
    "stairs",  # a stairwell's steps, landings, rail and doors (sim_worlds.build.stairs)
)

MIN_PIECE = 3.0  # metres: shorter wall pieces (end walls, the sides of openings) get no fittings
END_MARGIN = 0.5  # metres kept clear at each end of a wall piece


@dataclass(frozen=True)
class Part:
    """One box of a fitting.

    ``normal`` (x, y) is the wall it stands against: the box's axes are then (along the wall, up,
    out of the wall) and ``half`` its half-sizes on them; ``None``: a box on the world's axes
    (ceiling parts). ``material`` names a texture or flat material the builder knows (see
    :func:`sim_worlds.build.builder.Builder.details`).
    """

    fixture: str
    pos: tuple[float, float, float]
    half: tuple[float, float, float]
    normal: tuple[float, float] | None
    material: str


@dataclass
class _Wall:
    """A wall piece in its own frame: ``origin + t * tangent + u * up + d * normal``."""

    p0: np.ndarray
    tangent: np.ndarray
    normal: np.ndarray
    length: float

    def box(
        self, fixture: str, t: float, width: float, z0: float, z1: float, depth: float, material: str, d0: float = 0.0
    ) -> Part:
        """A box ``width`` wide centred ``t`` metres along the wall, from height z0 to z1, ``depth``
        out from ``d0`` metres in front of the wall."""
        c = self.p0 + self.tangent * t + self.normal * (d0 + depth / 2)
        return Part(
            fixture,
            (float(c[0]), float(c[1]), (z0 + z1) / 2),
            (width / 2, (z1 - z0) / 2, depth / 2),
            (float(self.normal[0]), float(self.normal[1])),
            material,
        )


def _walls(layout: Layout) -> list[tuple[object, _Wall]]:
    out = []
    hallways = {h.name for h in layout.plan.hallways}
    for piece in layout.wall_pieces():
        p0, p1 = np.array(piece.p0, float), np.array(piece.p1, float)
        length = float(np.hypot(*(p1 - p0)))
        if piece.owner not in hallways or length < MIN_PIECE:
            continue
        n = np.array(piece.normal, float)
        tangent = np.array([-n[1], n[0]])  # the builder's wall frame: x along the wall, z out of it
        if np.dot(p1 - p0, tangent) < 0:
            p0 = p1
        out.append((piece, _Wall(p0, tangent, n, length)))
    return out


def _door(w: _Wall, t: float, finish: str, number: int, hinge: int) -> list[Part]:
    """A 0.9 × 2.1 m door leaf in a metal frame, its handle, a number plate and a light switch."""
    leaf, fw = 0.9, 0.06
    parts = [
        w.box("door", t, leaf, 0.0, 2.1, 0.03, f"door_{finish}"),
        w.box("frame", t - leaf / 2 - fw / 2, fw, 0.0, 2.16, 0.05, "door_frame"),
        w.box("frame", t + leaf / 2 + fw / 2, fw, 0.0, 2.16, 0.05, "door_frame"),
        w.box("frame", t, leaf, 2.1, 2.16, 0.05, "door_frame"),
        w.box("door", t + hinge * (leaf / 2 - 0.1), 0.14, 1.0, 1.06, 0.07, "metal"),
    ]
    side = -hinge  # plate and switch on the latch side's wall
    parts.append(w.box("plate", t + side * (leaf / 2 + 0.25), 0.16, 1.5, 1.62, 0.01, f"plate{number}"))
    parts.append(w.box("switch", t + side * (leaf / 2 + 0.22), 0.08, 1.15, 1.27, 0.012, "switch"))
    return parts


# what a slot along a wall holds: (upper bound of the draw, kind, width in metres); "locker" only in a
# hallway with lockers, a draw past the last bound is a gap
_SLOTS = ((0.42, "door", 1.2), (0.55, "board", 1.2), (0.64, "cabinet", 0.5), (0.72, "locker", None),
          (0.77, "bench", 1.3), (0.81, "fountain", 0.5))  # fmt: skip


def _slot(rng: np.random.Generator, lockers: bool) -> tuple[str, float]:
    r = float(rng.random())
    for bound, kind, width in _SLOTS:
        if r < bound and (kind != "locker" or lockers):
            return kind, (0.4 * int(rng.integers(3, 7)) if kind == "locker" else width)
    return "gap", float(rng.uniform(0.8, 2.5))


class _Fitter:
    """The fittings of one plan as they are placed, and the textures the builder must make for them."""

    def __init__(self, plan, rng: np.random.Generator) -> None:
        self.plan, self.rng = plan, rng
        self.parts: list[Part] = []
        # the building's door finishes: two or three, of which each hallway uses one
        self.finishes = [f"wood{k}" for k in rng.permutation(4)[: int(rng.integers(2, 4))]]
        self.hall_finish = {h.name: self.finishes[int(rng.integers(len(self.finishes)))] for h in plan.hallways}
        self.hall_lockers = {h.name: bool(rng.random() < 0.3) and h.width >= 2.4 for h in plan.hallways}
        self.locker_colours: list[int] = []
        self.numbers: list[int] = []
        self.boards = 0
        self.next_number = 100 * max(plan.level, 1) + 1

    def wall(self, piece, w: _Wall) -> None:
        """Corner guards at both ends of a wall piece, then slots from one end to the other."""
        rng = self.rng
        t = END_MARGIN + float(rng.uniform(0.0, 1.5))
        for te in (0.02, w.length - 0.02):
            self.parts.append(w.box("guard", te, 0.04, 0.12, 1.5, 0.012, "guard"))
        while True:
            kind, width = _slot(rng, self.hall_lockers[piece.owner])
            if t + width > w.length - END_MARGIN:
                return
            self.fit(kind, w, t, width, piece.owner)
            t += width + float(rng.uniform(0.3, 1.2))

    def fit(self, kind: str, w: _Wall, t: float, width: float, hallway: str) -> None:
        """The parts of one fitting in the slot ``[t, t + width)`` of wall ``w``."""
        c, add = t + width / 2, self.parts.append
        if kind == "door":
            self.parts += _door(w, c, self.hall_finish[hallway], self.next_number, int(self.rng.choice((-1, 1))))
            self.numbers.append(self.next_number)
            self.next_number += 1 + int(self.rng.integers(0, 2))
        elif kind == "board":
            add(w.box("frame", c, 1.2, 1.0, 1.9, 0.02, "board_frame"))
            add(w.box("board", c, 1.1, 1.05, 1.85, 0.01, f"board{self.boards}", d0=0.02))
            self.boards += 1
        elif kind == "cabinet":
            add(w.box("cabinet", c, 0.42, 0.85, 1.55, 0.12, "cabinet"))
        elif kind == "locker":
            colour = int(self.rng.integers(3))
            self.locker_colours.append(colour)
            for k in range(int(round(width / 0.4))):
                add(w.box("locker", t + 0.2 + 0.4 * k, 0.39, 0.05, 1.85, 0.3, f"locker{colour}"))
        elif kind == "bench":
            add(w.box("bench", c, 1.2, 0.40, 0.46, 0.38, "bench_wood"))
            for dx in (-0.5, 0.5):
                add(w.box("bench", c + dx, 0.05, 0.0, 0.40, 0.3, "metal_dark"))
        elif kind == "fountain":
            add(w.box("fountain", c, 0.45, 0.75, 0.95, 0.35, "steel"))
            add(w.box("fountain", c, 0.3, 0.2, 0.75, 0.08, "steel"))

    def overhead(self, h) -> None:
        """Exit signs hanging over a hallway's centre line near both ends, and vents between its lamps."""
        plan, H = self.plan, self.plan.ceiling_height
        d = np.array([h.b[0] - h.a[0], h.b[1] - h.a[1]], float) / max(h.length, 1e-9)
        half = (0.02, 0.32, 0.13) if abs(d[0]) > 0.5 else (0.32, 0.02, 0.13)
        for s in (min(3.0, h.length / 3), max(h.length - 3.0, 2 * h.length / 3)):
            px, py = h.a[0] + d[0] * s, h.a[1] + d[1] * s
            self.parts.append(Part("sign", (px, py, H - 0.4), half, None, "exit_sign"))
            self.parts.append(Part("sign", (px, py, H - 0.14), (0.01, 0.01, 0.13), None, "metal_dark"))
        side = 1.0 if self.rng.random() < 0.5 else -1.0
        off = np.array([-d[1], d[0]]) * side * h.width * 0.25
        for st in h.stretches:
            if st.skylight or st.label in plan.outdoor or not st.lamps:
                continue
            for s in np.arange(st.start + h.lamp_spacing, st.end - 0.5, 2 * h.lamp_spacing):
                px, py = h.a[0] + d[0] * s + off[0], h.a[1] + d[1] * s + off[1]
                self.parts.append(Part("vent", (float(px), float(py), H - 0.012), (0.3, 0.3, 0.012), None, "vent"))


def plan_details(layout: Layout, rng: np.random.Generator) -> tuple[list[Part], dict]:
    """The fittings of ``layout``'s plan, and what the builder needs to know about them:
    ``{"finishes": [...], "numbers": [...], "boards": n, "locker_colours": [...]}``."""
    f = _Fitter(layout.plan, rng)
    for piece, w in _walls(layout):
        f.wall(piece, w)
    for h in layout.plan.hallways:
        f.overhead(h)
    info = {
        "finishes": f.finishes,
        "numbers": f.numbers,
        "boards": f.boards,
        "locker_colours": sorted(set(f.locker_colours)),
    }
    return f.parts, info
