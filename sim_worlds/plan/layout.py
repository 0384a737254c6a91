"""The geometry of a floor plan: free space on a grid, wall pieces on its boundary, and
which hallway / stretch / room a point belongs to."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .floorplan import FloorPlan, Hallway, WallStyle

CELL = 0.25  # metres per occupancy cell
MAX_WALL = 8.0  # longest wall piece, metres (wall planes are tessellated every 0.5 m regardless)


@dataclass(frozen=True)
class WallPiece:
    """A wall face from ``p0`` to ``p1`` (on the boundary), facing ``normal`` (into free space)."""

    p0: tuple[float, float]
    p1: tuple[float, float]
    normal: tuple[float, float]
    owner: str  # hallway or room name
    stretch: str
    style: WallStyle


class Layout:
    """Rasterised free space of one floor with ownership labels.

    ``owner[i, j]`` indexes ``self.names`` (−1 = solid) for the cell whose lower-left corner
    is ``origin + (j, i) * CELL``.
    """

    def __init__(self, plan: FloorPlan, margin: float = 2.0) -> None:
        self.plan = plan
        rects = []
        for h in plan.hallways:
            rects.append(self._hall_rect(h))
        for r in plan.rooms:
            rects.append(r.rect)
        xs = [v for r in rects for v in (r[0], r[2])]
        ys = [v for r in rects for v in (r[1], r[3])]
        self.origin = (min(xs) - margin, min(ys) - margin)
        nx = int(np.ceil((max(xs) - self.origin[0] + margin) / CELL))
        ny = int(np.ceil((max(ys) - self.origin[1] + margin) / CELL))
        self.names: list[str] = [h.name for h in plan.hallways] + [r.name for r in plan.rooms]
        owner = np.full((ny, nx), -1, np.int16)
        cx = self.origin[0] + (np.arange(nx) + 0.5) * CELL
        cy = self.origin[1] + (np.arange(ny) + 0.5) * CELL
        X, Y = np.meshgrid(cx, cy)
        # hallways: a cell in the band of a hallway (its segment's extent, within half its
        # width) belongs to the first such hallway in plan order (loop hallways come before
        # branches); the remaining free cells (corner and end caps) to the nearest segment.
        free_h = np.zeros((ny, nx), bool)
        for h in plan.hallways:
            x0, y0, x1, y1 = self._hall_rect(h)
            free_h |= (x0 <= X) & (x1 >= X) & (y0 <= Y) & (y1 >= Y)
        bestp = np.full((ny, nx), np.inf)
        for k, h in enumerate(plan.hallways):
            band, perp = _band(X, Y, h)
            take = band & (perp < bestp)
            owner[take] = k
            bestp[take] = perp[take]
        best = np.full((ny, nx), np.inf)
        rest = free_h & (owner == -1)
        for k, h in enumerate(plan.hallways):
            x0, y0, x1, y1 = self._hall_rect(h)
            inside = rest & (x0 <= X) & (x1 >= X) & (y0 <= Y) & (y1 >= Y)
            d = _seg_dist(X, Y, h.a, h.b)
            take = inside & (d < best)
            owner[take] = k
            best[take] = d[take]
        for k, r in enumerate(plan.rooms, start=len(plan.hallways)):
            x0, y0, x1, y1 = r.rect
            owner[(x0 <= X) & (x1 >= X) & (y0 <= Y) & (y1 >= Y)] = k
            # the door: a gap through the wall line at r.door
            dx, dy = r.door
            hw = r.door_width / 2
            if abs(dy - y0) < 1e-6 or abs(dy - y1) < 1e-6:
                door = (np.abs(X - dx) <= hw) & (np.abs(Y - dy) <= 0.3)
            else:
                door = (np.abs(Y - dy) <= hw) & (np.abs(X - dx) <= 0.3)
            owner[door & (owner == -1)] = k
        self.owner = owner
        self.free = owner >= 0

    @staticmethod
    def _hall_rect(h: Hallway) -> tuple[float, float, float, float]:
        hw = h.width / 2
        x0, x1 = sorted((h.a[0], h.b[0]))
        y0, y1 = sorted((h.a[1], h.b[1]))
        return (x0 - hw, y0 - hw, x1 + hw, y1 + hw)

    # ------------------------------------------------------------------ queries
    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        return int(np.floor((y - self.origin[1]) / CELL)), int(np.floor((x - self.origin[0]) / CELL))

    def is_free(self, x: float, y: float, radius: float = 0.0) -> bool:
        pts = (
            [(x, y)]
            if radius <= 0
            else [(x + dx, y + dy) for dx in (-radius, 0, radius) for dy in (-radius, 0, radius)]
        )
        for px, py in pts:
            i, j = self.cell_of(px, py)
            if not (0 <= i < self.owner.shape[0] and 0 <= j < self.owner.shape[1]) or not self.free[i, j]:
                return False
        return True

    def place(self, x: float, y: float) -> tuple[str, str, str]:
        """``(hallway or room, stretch label, kind)`` of a point, kind ``hallway``, ``room``,
        ``elevator`` (a lift's car) or ``stairs``; ``("", "", "")`` if it is in a wall."""
        k = self.owner_at(x, y)
        if k < 0:
            return "", "", ""
        name = self.names[k]
        if k >= len(self.plan.hallways):
            return name, name, self.plan.rooms[k - len(self.plan.hallways)].kind
        h = self.plan.hallways[k]
        return name, h.stretch_at(along(h, x, y)).label, "hallway"

    def place_at(self, x: float, y: float) -> tuple[str, str]:
        """``(hallway or room, stretch label)`` of a point; ``("", "")`` if it is in a wall."""
        return self.place(x, y)[:2]

    def place_kind(self, x: float, y: float) -> str:
        """What the point is in (:meth:`place`'s kind)."""
        return self.place(x, y)[2]

    def owner_at(self, x: float, y: float) -> int:
        """Index into ``names`` of the hallway or room at the exact point (−1: solid).

        The same rule as the grid, evaluated at the point: among the hallways whose band holds
        it, the one nearest its centre line (ties: plan order); else the nearest segment of the
        hallway caps; else a room."""
        x, y = float(x), float(y)  # scalars: _band's arithmetic without arrays (called every step)
        best, k_best = np.inf, -1
        for k, h in enumerate(self.plan.hallways):
            band, perp = _band(x, y, h)
            if band and perp < best:
                best, k_best = float(perp), k
        if k_best >= 0:
            return k_best
        i, j = self.cell_of(x, y)
        if not (0 <= i < self.owner.shape[0] and 0 <= j < self.owner.shape[1]):
            return -1
        return int(self.owner[i, j])

    def line_of_sight(self, p: tuple[float, float], q: tuple[float, float]) -> bool:
        """True when the straight segment ``p → q`` stays in free space (ends excluded by 0.3 m)."""
        return bool(self.lines_of_sight(p, np.asarray([q], float))[0])

    def lines_of_sight(self, p: tuple[float, float], qs: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`line_of_sight` from ``p`` to each row of ``qs`` (N, 2)."""
        from .sight import lines_of_sight  # numba only where it is used

        qs = np.ascontiguousarray(np.asarray(qs, float).reshape(-1, 2))
        out = np.zeros(qs.shape[0], bool)
        if qs.shape[0]:
            ox, oy = float(self.origin[0]), float(self.origin[1])
            lines_of_sight(self.free, ox, oy, CELL, float(p[0]), float(p[1]), qs, out)
        return out

    # ------------------------------------------------------------------ walls
    def wall_pieces(self) -> list[WallPiece]:
        """Boundary of free space, merged into straight runs of one owner and stretch, cut at MAX_WALL."""
        free = self.free
        ny, nx = free.shape
        pieces: list[WallPiece] = []
        ox, oy = self.origin
        # horizontal boundaries: between row i-1 and row i
        for i in range(1, ny):
            for side in (+1, -1):  # +1: free above (row i), wall below → normal +y
                a = free[i] if side > 0 else free[i - 1]
                b = free[i - 1] if side > 0 else free[i]
                edge = a & ~b
                src = i if side > 0 else i - 1
                pieces += self._runs(
                    edge,
                    lambda j: (ox + j * CELL, oy + i * CELL),
                    (1.0, 0.0),
                    (0.0, float(side)),
                    self.owner[src],
                    axis_y=False,
                )
        for j in range(1, nx):
            for side in (+1, -1):  # +1: free to the right (col j) → normal +x
                a = free[:, j] if side > 0 else free[:, j - 1]
                b = free[:, j - 1] if side > 0 else free[:, j]
                edge = a & ~b
                src = j if side > 0 else j - 1
                pieces += self._runs(
                    edge,
                    lambda i: (ox + j * CELL, oy + i * CELL),
                    (0.0, 1.0),
                    (float(side), 0.0),
                    self.owner[:, src],
                    axis_y=True,
                )
        return pieces

    def _runs(self, edge, pos, direction, normal, owners, axis_y) -> list[WallPiece]:
        out = []
        n = edge.shape[0]
        k = 0
        while k < n:
            if not edge[k]:
                k += 1
                continue
            start = k
            key = self._key(pos(k), direction, normal, owners[k])
            k += 1
            while (
                k < n
                and edge[k]
                and self._key(pos(k), direction, normal, owners[k]) == key
                and (k - start) * CELL < MAX_WALL
            ):
                k += 1
            p0 = pos(start)
            p1 = (p0[0] + direction[0] * (k - start) * CELL, p0[1] + direction[1] * (k - start) * CELL)
            owner_name, stretch, style = key
            out.append(WallPiece(p0, p1, normal, owner_name, stretch, style))
        return out

    def _key(self, p, direction, normal, owner_idx) -> tuple[str, str, WallStyle]:
        # the stretch is read half a cell into free space, at the middle of the edge cell
        x = p[0] + direction[0] * CELL / 2 + normal[0] * CELL / 2
        y = p[1] + direction[1] * CELL / 2 + normal[1] * CELL / 2
        k = int(owner_idx)
        if k >= len(self.plan.hallways):
            room = self.plan.rooms[k - len(self.plan.hallways)]
            return room.name, room.name, room.wall
        h = self.plan.hallways[k]
        st = h.stretch_at(along(h, x, y))
        return h.name, st.label, st.wall


def along(h: Hallway, x: float, y: float) -> float:
    """Distance of the projection of (x, y) along hallway ``h`` from its end ``a``, clipped."""
    ax, ay = h.a
    bx, by = h.b
    L = max(h.length, 1e-9)
    t = ((x - ax) * (bx - ax) + (y - ay) * (by - ay)) / (L * L)
    return float(np.clip(t, 0.0, 1.0) * L)


def _seg_dist(X, Y, a, b):
    ax, ay = a
    bx, by = b
    vx, vy = bx - ax, by - ay
    L2 = max(vx * vx + vy * vy, 1e-12)
    t = np.clip(((X - ax) * vx + (Y - ay) * vy) / L2, 0, 1)
    return np.hypot(X - (ax + t * vx), Y - (ay + t * vy))


def _band(X, Y, h: Hallway):
    """Whether points lie in the hallway's band (its segment's extent, within half its width),
    and their perpendicular distance to its centre line."""
    hw = h.width / 2
    x0, x1 = sorted((h.a[0], h.b[0]))
    y0, y1 = sorted((h.a[1], h.b[1]))
    if y0 == y1:  # east-west; abs(): numpy's on arrays, Python's (faster) on the scalars of owner_at
        perp = abs(Y - y0)
        return (x0 <= X) & (x1 >= X) & (perp <= hw), perp
    perp = abs(X - x0)
    return (y0 <= Y) & (y1 >= Y) & (perp <= hw), perp
