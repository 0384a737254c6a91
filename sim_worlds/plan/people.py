"""People walking the hallways and things moved between tours: where they are, as functions of a
tour's seed and its frame index alone (so a resumed tour shows them where a whole one would).

A walker keeps to a lane of one hallway and walks it end to end and back at its own pace; one who
would come within :data:`MIN_GAP` of the robot's camera steps aside towards the nearer wall, and
one who still cannot keep clear is not drawn in that frame. Clothes are drawn from many colours.
Clutter — carts, chairs, boxes, bins — stands against the hallways' walls, placed anew by each tour's
seed: the same building, its movable things elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .floorplan import FloorPlan
from .objects import ObjectPlacement

__all__ = [
    "Walker",
    "Crowd",
    "walkers",
    "walker_positions",
    "PERSON_PARTS",
    "MAX_PEOPLE",
    "ROBOT_SPEED",
    "clutter_placements",
    "CLUTTER_KINDS",
    "CLUTTER_ID0",
    "CLUTTER_PER_100M",
    "DOORS_OPEN",
    "open_doors",
]

MAX_PEOPLE = 50
ROBOT_SPEED = 0.5  # m/s: a frame lasts 1 / (frames_per_metre * ROBOT_SPEED) seconds
MIN_GAP = 0.9  # metres a walker keeps from the camera when the hallway lets it
WALL_GAP = 0.35  # metres from a walker's centre to the wall, at the closest
CLUTTER_KINDS = ("cart", "chair", "box", "bin")
CLUTTER_ID0 = 1000  # clutter's object ids start here (novel objects a user places keep theirs)
CLUTTER_PER_100M = 6.0  # things per 100 m of hallway
DOORS_OPEN = 0.3  # the share of the fittings' doors a tour with clutter finds open

#: a person's parts: (geom, half-sizes, height of its centre, which colour) — legs, body, head
PERSON_PARTS = (
    ("capsule", (0.13, 0.30), 0.45, "trousers"),
    ("capsule", (0.19, 0.25), 1.12, "shirt"),
    ("sphere", (0.11,), 1.62, "skin"),
)

_SKIN = np.array([[0.95, 0.80, 0.67], [0.87, 0.66, 0.50], [0.63, 0.45, 0.32], [0.42, 0.28, 0.19], [0.30, 0.20, 0.14]])
_TROUSERS = np.array(
    [[0.12, 0.16, 0.32], [0.08, 0.08, 0.09], [0.35, 0.30, 0.24], [0.22, 0.25, 0.30], [0.55, 0.50, 0.42]]
)


@dataclass(frozen=True)
class Walker:
    """One person: walks hallway ``hallway`` (an index of the plan's) ``offset`` metres left of its
    centre line, at ``speed`` m/s, starting ``start`` metres from its end ``a`` heading to ``b``
    (``forward``) or back; ``rgba``: trousers, shirt, skin."""

    hallway: int
    offset: float
    speed: float
    start: float
    forward: bool
    rgba: np.ndarray  # (3, 4)


def _shirt(rng: np.random.Generator) -> np.ndarray:
    """A shirt of any hue, often bright, sometimes white, grey or black."""
    import colorsys

    if rng.random() < 0.25:
        v = rng.choice([0.92, 0.55, 0.12])
        return np.array([v, v, v])
    return np.array(colorsys.hsv_to_rgb(rng.random(), rng.uniform(0.45, 0.95), rng.uniform(0.45, 0.95)))


def walkers(plan: FloorPlan, n: int, seed: int, storey: int | None = None) -> list[Walker]:
    """``n`` walkers on ``plan``'s hallways (each hallway as likely as its length), from ``seed``;
    ``storey``: the floor of a building they walk (each floor its own people)."""
    rng = np.random.default_rng([int(seed), 0x9E09] if storey is None else [int(seed), 0x9E09, int(storey) + 1000])
    lengths = np.array([h.length for h in plan.hallways], float)
    out = []
    for _ in range(int(n)):
        k = int(rng.choice(len(lengths), p=lengths / lengths.sum()))
        room = max(plan.hallways[k].width / 2 - WALL_GAP, 0.0)
        rgba = np.ones((3, 4))
        rgba[0, :3] = _TROUSERS[rng.integers(len(_TROUSERS))]
        rgba[1, :3] = _shirt(rng)
        rgba[2, :3] = _SKIN[rng.integers(len(_SKIN))]
        out.append(
            Walker(
                hallway=k,
                offset=float(rng.uniform(-room, room)),
                speed=float(rng.uniform(0.8, 1.5)),
                start=float(rng.uniform(0, lengths[k])),
                forward=bool(rng.random() < 0.5),
                rgba=rgba,
            )
        )
    return out


@dataclass(frozen=True)
class Crowd:
    """Walkers as arrays, made once (:meth:`of`) and placed each frame (:meth:`at`): their hallway's end
    ``a``, direction ``u`` and left ``left``, the stretch ``lo`` .. ``lo + span`` they walk, the ``room``
    either side of the centre line, their lane ``offset``, ``speed``, ``start`` and ``sign`` (1 towards
    ``b``), and their clothes ``rgba`` (n, parts, 4)."""

    a: np.ndarray
    u: np.ndarray
    left: np.ndarray
    lo: np.ndarray
    span: np.ndarray
    room: np.ndarray
    offset: np.ndarray
    speed: np.ndarray
    start: np.ndarray
    sign: np.ndarray
    rgba: np.ndarray

    @classmethod
    def of(cls, plan: FloorPlan, people: list[Walker]) -> Crowd:
        halls = [plan.hallways[w.hallway] for w in people]
        a = np.array([h.a for h in halls], float).reshape(-1, 2)
        b = np.array([h.b for h in halls], float).reshape(-1, 2)
        length = np.maximum(np.hypot(*(b - a).T), 1e-9)
        u = (b - a) / length[:, None]
        lo = np.minimum(0.5, length / 2)
        return cls(
            a=a,
            u=u,
            left=np.stack([-u[:, 1], u[:, 0]], 1),
            lo=lo,
            span=np.maximum(length - 0.5, length / 2) - lo,
            room=np.maximum(np.array([h.width for h in halls], float) / 2 - WALL_GAP, 0.0),
            offset=np.array([w.offset for w in people], float),
            speed=np.array([w.speed for w in people], float),
            start=np.array([w.start for w in people], float),
            sign=np.array([1.0 if w.forward else -1.0 for w in people]),
            rgba=np.array([w.rgba for w in people], float).reshape(-1, len(PERSON_PARTS), 4),
        )

    def __len__(self) -> int:
        return len(self.a)

    def at(self, t: float, camera: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
        """Where each walker is ``t`` seconds into the tour, with the robot's camera at ``camera``:
        ``(n, 2)`` metres and whether each is drawn (one the camera would be inside of is not)."""
        span = self.span
        s = np.mod(self.start - self.lo + self.sign * self.speed * t, np.maximum(2 * span, 1e-9))
        s = self.lo + np.where(s <= span, s, 2 * span - s)  # end to end and back
        rel = np.asarray(camera, float) - self.a
        cam_along, cam_side = (rel * self.u).sum(1), (rel * self.left).sum(1)
        off = self.offset
        close = np.hypot(s - cam_along, off - cam_side) < MIN_GAP
        # step aside, towards the wall farther from the camera's side of the walker
        need = np.sqrt(np.maximum(MIN_GAP**2 - (s - cam_along) ** 2, 0.0))
        side = np.where(off >= cam_side, 1.0, -1.0)
        off = np.where(close, np.clip(cam_side + side * need, -self.room, self.room), off)
        shown = ~close | (np.hypot(s - cam_along, off - cam_side) >= 0.45)
        return self.a + self.u * s[:, None] + self.left * off[:, None], shown


def walker_positions(
    plan: FloorPlan, people: list[Walker], t: float, camera: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`Crowd.at` of ``people`` on ``plan`` (a tour keeps its :class:`Crowd` and places it each frame)."""
    return Crowd.of(plan, people).at(t, camera)


def clutter_placements(
    plan: FloorPlan, seed: int, is_free, storey: int | None = None, first_id: int = CLUTTER_ID0
) -> tuple[ObjectPlacement, ...]:
    """Things that stand about and move between tours, placed anew from ``seed``: about
    :data:`CLUTTER_PER_100M` per 100 m of hallway, each against a wall (either side), away from the
    hallways' ends; ``is_free(x, y, radius)`` says where there is room. ``storey``: the floor of a
    building they stand on (each floor its own things); ids from ``first_id``."""
    rng = np.random.default_rng(_floor_key(seed, 0xC1A7, storey))
    out: list[ObjectPlacement] = []
    for h in plan.hallways:
        a, b = np.asarray(h.a, float), np.asarray(h.b, float)
        length = float(np.hypot(*(b - a)))
        if length < 6.0:
            continue
        u = (b - a) / length
        left = np.array([-u[1], u[0]])
        for _ in range(int(rng.poisson(CLUTTER_PER_100M * length / 100.0))):
            kind = CLUTTER_KINDS[int(rng.integers(len(CLUTTER_KINDS)))]
            side = 1.0 if rng.random() < 0.5 else -1.0
            p = a + u * rng.uniform(3.0, length - 3.0) + left * side * (h.width / 2 - 0.31)
            yaw = float(np.arctan2(u[1], u[0]) + rng.uniform(-0.1, 0.1) + (np.pi if rng.random() < 0.5 else 0.0))
            if is_free(float(p[0]), float(p[1]), 0.3):
                out.append(ObjectPlacement(kind, float(p[0]), float(p[1]), yaw, object_id=first_id + len(out)))
    return tuple(out)


def open_doors(n_doors: int, seed: int, storey: int | None = None) -> np.ndarray:
    """Which of a floor's ``n_doors`` doors a tour with clutter finds open (about :data:`DOORS_OPEN`
    of them), drawn anew from ``seed`` (and ``storey``, a building's floor): one bool per door."""
    return np.random.default_rng(_floor_key(seed, 0xD002, storey)).random(int(n_doors)) < DOORS_OPEN


def _floor_key(seed: int, tag: int, storey: int | None) -> list[int]:
    """The random key of ``tag``'s draw for a tour's ``seed`` on a building's ``storey`` (None: a
    world of one floor, its key as before floors had their own)."""
    return [int(seed), tag] if storey is None else [int(seed), tag, int(storey) + 1000]
