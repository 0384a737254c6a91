"""The floor plan from above as a picture: hallways coloured by wall palette, labels, route; a
building of several floors as one panel per floor, lifts marked."""

from __future__ import annotations

import cv2
import numpy as np

from ..plan.floorplan import Building, FloorPlan
from ..plan.layout import CELL, Layout
from .route import route_points


def draw_map(
    plan: FloorPlan,
    route: str | None = "loop",
    px_per_m: float = 10.0,
    colours: dict | None = None,
    path_xy: np.ndarray | None = None,
    points: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """RGB picture of ``plan``; ``colours`` maps a hallway or stretch name to an RGB colour
    (defaults to its wall colour); ``path_xy`` (N, 2) overrides the route line; ``points``
    ``(xy (N, 2), rgb (N, 3))`` draws coloured dots (e.g. frames coloured by recognised region)."""
    lay = Layout(plan)
    ny, nx = lay.owner.shape
    scale = px_per_m * CELL
    H, W = int(ny * scale), int(nx * scale)
    img = np.full((H, W, 3), 40, np.uint8)
    for i in range(ny):
        for j in range(nx):
            k = lay.owner[i, j]
            if k < 0:
                continue
            lay.names[k]
            x = lay.origin[0] + (j + 0.5) * CELL
            y = lay.origin[1] + (i + 0.5) * CELL
            label, stretch = lay.place_at(x, y)
            if colours and (stretch in colours or label in colours):
                col = colours.get(stretch, colours.get(label))
            elif k < len(plan.hallways):
                col = tuple(int(c * 255) for c in plan.hallways[k].stretch_at(_along(plan, k, x, y)).wall.base)
            else:
                col = tuple(int(c * 255) for c in plan.rooms[k - len(plan.hallways)].wall.base)
            r0, c0 = int((ny - 1 - i) * scale), int(j * scale)
            img[r0 : r0 + int(np.ceil(scale)), c0 : c0 + int(np.ceil(scale))] = col

    def to_px(x, y):
        return int((x - lay.origin[0]) / CELL * scale), int(H - (y - lay.origin[1]) / CELL * scale)

    pts = path_xy if path_xy is not None else (route_points(plan, route) if route else None)
    if pts is not None:
        poly = np.array([to_px(x, y) for x, y in pts], np.int32)
        cv2.polylines(img, [poly], False, (255, 40, 40), 2, cv2.LINE_AA)
        cv2.circle(img, tuple(int(v) for v in poly[0]), 5, (255, 255, 0), -1)
    if points is not None:
        for (x, y), c in zip(np.asarray(points[0]), np.asarray(points[1])):
            cv2.circle(img, to_px(x, y), max(2, int(px_per_m * 0.25)), tuple(int(v) for v in c), -1, cv2.LINE_AA)
    for h in plan.hallways:
        mx, my = (h.a[0] + h.b[0]) / 2, (h.a[1] + h.b[1]) / 2
        p = to_px(mx, my)
        cv2.putText(img, h.name, (p[0] - 12, p[1] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    for r in plan.rooms:
        p = to_px((r.rect[0] + r.rect[2]) / 2, (r.rect[1] + r.rect[3]) / 2)
        _mark(img, r, to_px)
        cv2.putText(img, r.name, (p[0] - 10, p[1]), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    cv2.putText(img, plan.name, (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def _mark(img: np.ndarray, r, to_px) -> None:
    """A lift outlined in cyan with its doors a bar; a stairwell in magenta with its treads."""
    if r.kind == "elevator":
        cv2.rectangle(img, to_px(r.rect[0], r.rect[1]), to_px(r.rect[2], r.rect[3]), (0, 230, 255), 2)
        d = np.array(r.door)
        along_x = abs(r.rect[1] - r.door[1]) < 1e-6 or abs(r.rect[3] - r.door[1]) < 1e-6
        t = np.array([1.0, 0.0]) if along_x else np.array([0.0, 1.0])
        cv2.line(img, to_px(*(d - t * r.door_width / 2)), to_px(*(d + t * r.door_width / 2)), (0, 230, 255), 3)
    elif r.kind == "stairs":
        a, b = to_px(r.rect[0], r.rect[1]), to_px(r.rect[2], r.rect[3])
        cv2.rectangle(img, a, b, (255, 60, 255), 2)
        x0, x1, y0, y1 = min(a[0], b[0]), max(a[0], b[0]), min(a[1], b[1]), max(a[1], b[1])
        if y1 - y0 >= x1 - x0:
            for yy in range(y0 + 6, y1 - 4, 6):
                cv2.line(img, (x0 + 2, yy), (x1 - 2, yy), (255, 60, 255), 1)
        else:
            for xx in range(x0 + 6, x1 - 4, 6):
                cv2.line(img, (xx, y0 + 2), (xx, y1 - 2), (255, 60, 255), 1)


def draw_building_map(building: Building, route: str | None = None, px_per_m: float = 10.0) -> np.ndarray:
    """One panel per floor of ``building`` side by side, lowest floor first, each with its lifts
    (cyan) and stairwells (magenta) and the legs of ``route`` on that floor (started from a yellow dot)."""
    panels = []
    legs = building.routes[route] if route else ()
    for fp in building.storeys():
        pts = [np.asarray(p, float) for lv, p in legs if lv == fp.level]
        img = draw_map(fp, None, px_per_m, path_xy=pts[0] if len(pts) == 1 else None)
        if len(pts) > 1:  # several legs on this floor: draw each
            for p in pts:
                img = _overlay_path(img, fp, p, px_per_m)
        cv2.putText(
            img,
            f"floor {fp.level}",
            (8, img.shape[0] - 10),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.6,
            (255, 255, 255),
            1,
            cv2.LINE_AA,
        )
        panels.append(img)
    h = max(p.shape[0] for p in panels)
    gap = np.full((h, 8, 3), 255, np.uint8)
    row = []
    for p in panels:
        pad = np.full((h, p.shape[1], 3), 40, np.uint8)
        pad[h - p.shape[0] :] = p
        row += [pad, gap]
    return np.hstack(row[:-1])


def _overlay_path(img: np.ndarray, plan: FloorPlan, pts: np.ndarray, px_per_m: float) -> np.ndarray:
    lay = Layout(plan)
    scale = px_per_m * CELL
    H = img.shape[0]
    poly = np.array(
        [(int((x - lay.origin[0]) / CELL * scale), int(H - (y - lay.origin[1]) / CELL * scale)) for x, y in pts],
        np.int32,
    )
    cv2.polylines(img, [poly], False, (255, 40, 40), 2, cv2.LINE_AA)
    cv2.circle(img, tuple(int(v) for v in poly[0]), 5, (255, 255, 0), -1)
    return img


def _along(plan, k, x, y):
    from ..plan.layout import along

    return along(plan.hallways[k], x, y)
