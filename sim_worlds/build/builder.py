"""The compiler of a floor plan into a ``mujoco.MjSpec``: materials, walls, floor and ceiling, lamps,
skylights, windows, fixtures and placed objects, and the lights beside them. :mod:`.world` owns the result."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SpecError
from ..plan.fittings import FIXTURE_CLASSES, Part, plan_details
from ..plan.floorplan import CONCRETE, STEEL, FloorPlan, WallStyle
from ..plan.layout import CELL, Layout
from ..plan.objects import OBJECT_KINDS, POSTERS, ObjectPlacement
from ..render.backend import check_gl_variable
from .fitting_materials import add_materials, proud
from .geometry import quat_from_axes, wall_quat
from .lift import build_lift
from .planes import WholePlane, add_copies
from .stairs import build_stairs, shaft_base
from .textures import (
    add_grain,
    add_wear,
    ceiling_texture,
    poster_texture,
    tile_texture,
    troffer_texture,
    wall_texture,
)

check_gl_variable()  # a clear error, before mujoco's own on a bad MUJOCO_GL
import mujoco  # noqa: E402

_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
}  # the geom kinds OBJECT_KINDS uses


@dataclass(frozen=True)
class CameraSpec:
    """A camera on a Pioneer-class robot: height (m), pitch (deg, negative looks down), vertical fov (deg)."""

    height: float = 0.75
    pitch: float = -6.0
    fovy: float = 42.0


@dataclass(frozen=True)
class LightSource:
    kind: str  # lamp, skylight, window
    pos: tuple[float, float, float]
    base: tuple[float, float, float]


WEAR = {"wall": (24, 4), "floor": (40, 8), "ceiling": (0, 3)}
"""Scuffs and stains per texture repeat with the fittings: walls are marked by shoes, carts and
hands, floors by heels and spills, ceilings only by water stains."""


class Builder:
    def __init__(
        self, plan: FloorPlan, rng: np.random.Generator, quality: str, details_ss: np.random.SeedSequence | None = None
    ) -> None:
        self.plan = plan
        self.rng = rng
        # the fittings' placement and the finer grain of the surfaces draw from streams of their
        # own, so that without them (plan.details False) every other texture is as before
        place_ss, grain_ss = (details_ss or np.random.SeedSequence(0)).spawn(2)
        self.details_rng = np.random.default_rng(place_ss)
        self.grain_rng = np.random.default_rng(grain_ss)
        self.detail_parts: list[Part] = []
        self.geom_fixture: list[int] = []
        self.quality = quality
        self.spec = mujoco.MjSpec()
        self.spec.modelname = plan.name
        self.spec.compiler.degree = True
        self.materials: dict[str, str] = {}
        self.geom_kind: list[str] = []
        self.geom_owner: list[str] = []
        self.geom_object: list[int] = []
        self.geom_names: list[str] = []
        self.lights: list[LightSource] = []
        self.panels: list[tuple[str, np.ndarray, str, str]] = []  # kind, corners, owner, material
        self.n = 0
        self.lift_doors: list[tuple[int, np.ndarray, np.ndarray]] = []  # geom, closed position, slide when open
        self.doors: list[list[int]] = []  # the fittings' doors: [leaf geom, handle geom] (World.set_doors)
        self.stair_doors: list[tuple[int, np.ndarray, np.ndarray]] = []  # this floor's stairwell doors
        self.planes: dict[str, WholePlane] = {}  # the floor and the ceiling
        vis = self.spec.visual
        vis.global_.offwidth = 720
        vis.global_.offheight = 480
        vis.quality.offsamples = 4 if quality == "quality" else 0
        vis.quality.shadowsize = 2048 if quality == "quality" else 0
        vis.quality.numquads = 1  # boxes are lit per vertex: small ones need no more, and each quad costs
        vis.headlight.active = 1
        vis.headlight.ambient = [0.22, 0.22, 0.22]
        vis.headlight.diffuse = [0.12, 0.12, 0.12]
        vis.headlight.specular = [0.0, 0.0, 0.0]

    # -------------------------------------------------------------- materials
    def _textured(self, key: str, img: np.ndarray):
        """A new material ``mat_<key>`` coloured by the RGB texture ``tex_<key>`` of ``img``."""
        tex = self.spec.add_texture(
            name=f"tex_{key}", type=mujoco.mjtTexture.mjTEXTURE_2D, width=img.shape[1], height=img.shape[0], nchannel=3
        )
        tex.data = np.ascontiguousarray(img).tobytes()
        mat = self.spec.add_material(name=f"mat_{key}")
        textures = [""] * int(mujoco.mjtTextureRole.mjNTEXROLE)
        textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = f"tex_{key}"
        mat.textures = textures
        self.materials[key] = f"mat_{key}"
        return mat

    def texture_material(
        self,
        key: str,
        img: np.ndarray,
        metres: float,
        reflectance: float = 0.0,
        emission: float = 0.0,
        grain: bool = False,
        wear: tuple[int, int] = (0, 0),
    ) -> str:
        """A material tiling ``img`` every ``metres``; ``grain``: with the plan's details, add
        paint roughness and flecks (:func:`.textures.add_grain`) first, then ``wear`` = (scuffs,
        stains) per repeat (:func:`.textures.add_wear`)."""
        if key in self.materials:
            return self.materials[key]
        if grain and self.plan.details:
            img = add_grain(img, self.grain_rng)
            if any(wear):
                img = add_wear(img, self.grain_rng, *wear)
        mat = self._textured(key, img)
        mat.texuniform = True
        mat.texrepeat = [2.0 / metres, 2.0 / metres]
        mat.reflectance = reflectance
        mat.emission = emission
        mat.specular = 0.1
        mat.shininess = 0.2
        return self.materials[key]

    def fitted_material(self, key: str, img: np.ndarray, specular: float = 0.2, shininess: float = 0.3) -> str:
        """A material showing ``img`` once on each face of a box (a door leaf, a sign)."""
        if key in self.materials:
            return self.materials[key]
        mat = self._textured(key, img)
        mat.texuniform = False
        mat.texrepeat = [1.0, 1.0]
        mat.specular = specular
        mat.shininess = shininess
        return self.materials[key]

    def flat_material(
        self, key: str, rgba, emission: float = 0.0, specular: float = 0.1, shininess: float = 0.5
    ) -> str:
        if key not in self.materials:
            mat = self.spec.add_material(name=f"mat_{key}")
            mat.rgba = list(rgba)
            mat.emission = emission
            mat.specular = specular
            mat.shininess = shininess
            self.materials[key] = f"mat_{key}"
        return self.materials[key]

    def wall_material(self, style: WallStyle) -> str:
        if style in (STEEL, CONCRETE):  # a lift's car, a stairwell: the same on every floor, no wear
            img, metres = wall_texture(style, np.random.default_rng(0x11F7))
            return self.texture_material(f"wall_{style.name}", img, metres)
        img, metres = wall_texture(style, self.rng)
        return self.texture_material(f"wall_{style.name}", img, metres, grain=True, wear=WEAR["wall"])

    # -------------------------------------------------------------- geoms
    def geom(
        self,
        kind: str,
        owner: str,
        gtype,
        size,
        pos,
        quat=None,
        material=None,
        rgba=None,
        obj: int = -1,
        tag: str = "",
        fixture: str = "none",
    ) -> None:
        name = f"{self.plan.name}_{owner}_{kind}{self.n}{tag}"
        g = self.spec.worldbody.add_geom(
            name=name, type=gtype, size=list(size) + [0.0] * (3 - len(size)), pos=list(pos)
        )
        if quat is not None:
            g.quat = list(quat)
        if material is not None:
            g.material = material
        if rgba is not None:
            g.rgba = list(rgba)
        g.contype = 0
        g.conaffinity = 0
        self.geom_kind.append(kind)
        self.geom_owner.append(owner)
        self.geom_object.append(obj)
        self.geom_fixture.append(FIXTURE_CLASSES.index(fixture))
        self.geom_names.append(name)
        self.n += 1

    def wall_face(
        self,
        kind: str,
        piece,
        length: float,
        z0: float,
        z1: float,
        material: str,
        lift: float = 0.0,
        fixture: str = "none",
    ) -> None:
        """A wall as a one-sided plane facing into free space, tessellated every 0.5 m for per-vertex light."""
        (x0, y0), (x1, y1) = piece.p0, piece.p1
        nx, ny = piece.normal
        mx, my = (x0 + x1) / 2 + nx * lift, (y0 + y1) / 2 + ny * lift
        self.geom(
            kind,
            piece.owner,
            mujoco.mjtGeom.mjGEOM_PLANE,
            (length / 2, (z1 - z0) / 2, 0.5),
            (mx, my, (z0 + z1) / 2),
            wall_quat(piece.normal),
            material,
            fixture=fixture,
        )

    def light(self, kind: str, pos, direction, diffuse, cutoff: float, exponent: float, attenuation) -> None:
        li = self.spec.worldbody.add_light(
            name=f"{self.plan.name}_{kind}{len(self.lights)}", pos=list(pos), dir=list(direction)
        )
        li.type = mujoco.mjtLightType.mjLIGHT_SPOT
        li.diffuse = list(diffuse)
        li.specular = [0.05, 0.05, 0.05]
        li.ambient = [0.0, 0.0, 0.0]
        li.cutoff = cutoff
        li.exponent = exponent
        li.attenuation = list(attenuation)
        li.castshadow = False
        self.lights.append(LightSource(kind, tuple(pos), tuple(diffuse)))

    # -------------------------------------------------------------- the floor plan
    def build(self, layout: Layout, objects: list[ObjectPlacement]) -> None:
        """The whole floor, in a fixed order (the random textures and the geom ids depend on it)."""
        self.floor_and_ceiling(layout)
        self.walls(layout)
        if self.plan.details:  # a troffer: a diffuser in a frame, crossed by louvres
            lamp_mat = self.fitted_material("lamp", troffer_texture(), specular=0.0)
            self.spec.material(lamp_mat).rgba = [1.0, 1.0, 0.97, 1]
            self.spec.material(lamp_mat).emission = 1.0
        else:
            lamp_mat = self.flat_material("lamp", (1.0, 1.0, 0.97, 1), emission=1.0)
        sky_mat = self.flat_material("skylight", (0.85, 0.92, 1.0, 1), emission=1.0)
        win_mat = self.flat_material("window", (0.85, 0.92, 1.0, 1), emission=1.0)
        for h in self.plan.hallways:
            self.hallway_lights(h, {"lamp": lamp_mat, "skylight": sky_mat})
            if h.window_at:
                self.window(h, win_mat)
        self.rooms(layout, lamp_mat)
        self.fixtures(layout)
        if self.plan.details:
            self.details(layout)
        self.add_objects(layout, objects)
        for kind, p in self.planes.items():  # the floor's and the ceiling's smaller copies
            add_copies(self, kind, p)
        cam = self.spec.worldbody.add_camera(name="robot_cam", pos=[0, 0, 1.0])
        cam.fovy = CameraSpec().fovy

    def floor_and_ceiling(self, layout: Layout) -> None:
        """The tiled floor (the model's one mirror: its first geom) and the ceiling, over the layout."""
        plan = self.plan
        H = plan.ceiling_height
        ny, nx = layout.owner.shape
        ox, oy = layout.origin
        cx, cy = ox + nx * CELL / 2, oy + ny * CELL / 2
        sx, sy = nx * CELL / 2, ny * CELL / 2
        if plan.stairs:  # stairwells lie outside the floor and ceiling: they span two storeys
            shafts = [k for k, n in enumerate(layout.names) if n in {s.name for s in plan.stairs}]
            rows, cols = np.nonzero(layout.free & ~np.isin(layout.owner, shafts))
            x0, x1 = ox + cols.min() * CELL, ox + (cols.max() + 1) * CELL
            y0, y1 = oy + rows.min() * CELL, oy + (rows.max() + 1) * CELL
            cx, cy, sx, sy = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
        img, metres = tile_texture(plan.tiles, self.rng, variation=0.06 if plan.details else 0.03)
        floor_mat = self.texture_material(
            f"tiles_{plan.tiles.name}", img, metres, reflectance=plan.tiles.reflectance, grain=True, wear=WEAR["floor"]
        )
        # the one reflective geom of this model: first in the model
        self.planes["floor"] = WholePlane(self.n, (cx, cy, sx, sy), 0.0, None, floor_mat, metres)
        self.geom("floor", "building", mujoco.mjtGeom.mjGEOM_PLANE, (sx, sy, 0.5), (cx, cy, 0.0), material=floor_mat)
        cimg, cm = ceiling_texture(plan.ceiling_rgb, self.rng, fissured=plan.details)
        ceil_mat = self.texture_material("ceiling", cimg, cm, grain=True, wear=WEAR["ceiling"])
        self.planes["ceiling"] = WholePlane(self.n, (cx, cy, sx, sy), H, (0, 1, 0, 0), ceil_mat, cm)
        self.geom(
            "ceiling", "building", mujoco.mjtGeom.mjGEOM_PLANE, (sx, sy, 0.5), (cx, cy, H), (0, 1, 0, 0), ceil_mat
        )

    def walls(self, layout: Layout) -> None:
        """Every wall piece: a baseboard band, then the paint (with its stripe band when it has one)."""
        H = self.plan.ceiling_height
        base_mat = self.flat_material("baseboard", (0.18, 0.16, 0.14, 1))
        S, H = self.plan.storey_height, self.plan.ceiling_height
        shafts = {s.name: shaft_base(self.plan, s) for s in self.plan.stairs}
        for piece in layout.wall_pieces():
            if piece.owner in shafts:  # a stairwell's wall: from its lower landing to its top
                z0 = shafts[piece.owner]
                length = float(np.hypot(piece.p1[0] - piece.p0[0], piece.p1[1] - piece.p0[1]))
                self.wall_face("wall", piece, length, z0, z0 + S + H, self.wall_material(piece.style))
                continue
            length = float(np.hypot(piece.p1[0] - piece.p0[0], piece.p1[1] - piece.p0[1]))
            mat = self.wall_material(piece.style)
            self.wall_face("band", piece, length, 0.0, 0.12, base_mat, 0.004, fixture="baseboard")
            if piece.style.pattern == "stripe":
                acc = self.flat_material(f"stripe_{piece.style.name}", (*piece.style.accent, 1))
                self.wall_face("wall", piece, length, 0.12, 0.9, mat)
                self.wall_face("band", piece, length, 0.9, 1.2, acc)
                self.wall_face("wall", piece, length, 1.2, H, mat)
            else:
                self.wall_face("wall", piece, length, 0.12, H, mat)

    def hallway_lights(self, h, mats: dict) -> None:
        """Skylights (and outdoor stretches' open roof) and lamps along one hallway's stretches."""
        plan, H = self.plan, self.plan.ceiling_height
        sky_mat, lamp_mat = mats["skylight"], mats["lamp"]
        d = np.array([h.b[0] - h.a[0], h.b[1] - h.a[1]], float) / max(h.length, 1e-9)
        horiz = abs(d[0]) > 0.5
        for st in h.stretches:
            outdoor = st.label in plan.outdoor
            if st.skylight or outdoor:
                step = 3.0
                for s in np.arange(st.start + step / 2, st.end, step):
                    px, py = h.a[0] + d[0] * s, h.a[1] + d[1] * s
                    half = (1.4, 0.9) if horiz else (0.9, 1.4)
                    if outdoor:
                        half = (1.5, h.width / 2) if horiz else (h.width / 2, 1.5)
                    self.geom(
                        "skylight",
                        h.name,
                        mujoco.mjtGeom.mjGEOM_BOX,
                        (half[0], half[1], 0.02),
                        (px, py, H - 0.02),
                        material=sky_mat,
                    )
                    cs = np.array(
                        [
                            [px - half[0], py - half[1], H - 0.04],
                            [px + half[0], py - half[1], H - 0.04],
                            [px + half[0], py + half[1], H - 0.04],
                            [px - half[0], py + half[1], H - 0.04],
                        ]
                    )
                    self.panels.append(("skylight", cs, h.name, sky_mat))
                    self.light("skylight", (px, py, H - 0.1), (0, 0, -1), (1.0, 1.0, 0.95), 75.0, 1.0, (1.0, 0.0, 0.03))
            elif st.lamps:
                start = st.start + h.lamp_spacing / 2
                for s in np.arange(start, st.end, h.lamp_spacing):
                    px, py = h.a[0] + d[0] * s, h.a[1] + d[1] * s
                    half = (0.6, 0.2) if horiz else (0.2, 0.6)
                    self.geom(
                        "lamp",
                        h.name,
                        mujoco.mjtGeom.mjGEOM_BOX,
                        (half[0], half[1], 0.02),
                        (px, py, H - 0.02),
                        material=lamp_mat,
                    )
                    self.light("lamp", (px, py, H - 0.1), (0, 0, -1), (0.55, 0.55, 0.53), 80.0, 1.5, (1.0, 0.0, 0.06))

    def window(self, h, win_mat: str) -> None:
        """The window at one end of a hallway (``window_at``), its panel and the light through it."""
        d = np.array([h.b[0] - h.a[0], h.b[1] - h.a[1]], float) / max(h.length, 1e-9)
        end = np.array(h.b if h.window_at == "b" else h.a, float)
        out = d if h.window_at == "b" else -d
        wall = end + out * (h.width / 2)
        face = wall - out * 0.015
        n_in = -out
        q = quat_from_axes((-n_in[1], n_in[0], 0.0), (0, 0, 1), (n_in[0], n_in[1], 0.0))
        self.geom("window", h.name, mujoco.mjtGeom.mjGEOM_BOX, (0.8, 0.65, 0.01), (face[0], face[1], 1.55), q, win_mat)
        t = np.array([-n_in[1], n_in[0], 0.0])
        c = np.array([face[0], face[1], 1.55])
        cs = np.array(
            [
                c - 0.8 * t - [0, 0, 0.65],
                c + 0.8 * t - [0, 0, 0.65],
                c + 0.8 * t + [0, 0, 0.65],
                c - 0.8 * t + [0, 0, 0.65],
            ]
        )
        self.panels.append(("window", cs, h.name, win_mat))
        lp = wall - out * 0.4
        self.light(
            "window",
            (lp[0], lp[1], 1.6),
            (n_in[0], n_in[1], -0.35),
            (1.0, 1.0, 0.95),
            60.0,
            2.0,
            (1.0, 0.0, 0.01),
        )

    def rooms(self, layout: Layout, lamp_mat: str) -> None:
        """A lamp in the middle of each room; a lift's car and doors (:mod:`.lift`) for an elevator."""
        plan, H = self.plan, self.plan.ceiling_height
        for r in plan.rooms:
            if r.kind == "elevator":
                build_lift(self, layout, r, lamp_mat, plan.level)
                continue
            if r.kind == "stairs":
                build_stairs(self, layout, r, lamp_mat)
                continue
            x0, y0, x1, y1 = r.rect
            px, py = (x0 + x1) / 2, (y0 + y1) / 2
            self.geom(
                "lamp", r.name, mujoco.mjtGeom.mjGEOM_BOX, (0.6, 0.2, 0.02), (px, py, H - 0.02), material=lamp_mat
            )
            self.light("lamp", (px, py, H - 0.1), (0, 0, -1), (0.55, 0.55, 0.53), 80.0, 1.5, (1.0, 0.0, 0.06))

    def fixtures(self, layout: Layout) -> None:
        """The plan's fixed furniture (its geoms from ``OBJECT_KINDS``)."""
        plan = self.plan
        for k, (kind, fx, fy) in enumerate(plan.fixtures):
            if not layout.is_free(fx, fy):
                raise SpecError(f"fixture {k} ({kind}) of {plan.name!r} at ({fx}, {fy}) is not in free space")
            for gtype, size, off, rgba in OBJECT_KINDS[kind]:
                t = _GEOM_TYPES[gtype]
                self.geom("fixture", f"fixture{k}", t, size, (fx + off[0], fy + off[1], off[2]), rgba=rgba)

    def details(self, layout: Layout) -> None:
        """The plan's fittings (:func:`sim_worlds.plan.fittings.plan_details`): their materials, one box
        geom per part."""
        parts, info = plan_details(layout, self.details_rng)
        add_materials(self, info)
        if any(p.fixture == "door" for p in parts):
            self.flat_material("doorway", (0.07, 0.07, 0.08, 1.0), specular=0.0, shininess=0.0)  # an open door
        for k, p in enumerate(parts):
            quat = wall_quat(p.normal) if p.normal is not None else None
            box = mujoco.mjtGeom.mjGEOM_BOX
            if p.fixture == "door" and p.material.startswith("door_"):  # a leaf; its handle follows it
                self.doors.append([self.n, -1])
            elif p.fixture == "door" and self.doors and self.doors[-1][1] < 0:
                self.doors[-1][1] = self.n
            self.geom("detail", f"detail{k}", box, p.half, p.pos, quat, self.materials[p.material], fixture=p.fixture)
        self.detail_parts = parts

    def add_objects(self, layout: Layout, objects: list[ObjectPlacement]) -> None:
        walls = None
        for k, ob in enumerate(objects):
            oid = ob.object_id if ob.object_id is not None else k
            if not layout.is_free(ob.x, ob.y):
                raise SpecError(
                    f"object {k} ({ob.kind}) at ({ob.x:.2f}, {ob.y:.2f}) is not inside the free space of "
                    f"{self.plan.name!r}"
                )
            if ob.kind in POSTERS:
                if walls is None:
                    walls = layout.wall_pieces()
                best = None
                for w in walls:
                    p = _closest_on_segment(np.array([ob.x, ob.y]), np.array(w.p0), np.array(w.p1))
                    dist = float(np.hypot(*(p - [ob.x, ob.y])))
                    if best is None or dist < best[0]:
                        best = (dist, p, w)
                if best is None or best[0] > 1.5:
                    raise SpecError(f"poster {k} at ({ob.x:.2f}, {ob.y:.2f}) is more than 1.5 m from any wall")
                _, p, w = best
                mat = self.texture_material(f"poster{oid}", poster_texture(self.rng, bold=ob.kind == "poster"), 1.0)
                n = np.array(w.normal)
                c = p + n * (0.012 + proud(self.detail_parts, p, w.normal))  # in front of a door or board it covers
                self.geom(
                    "object",
                    f"obj{oid}",
                    mujoco.mjtGeom.mjGEOM_BOX,
                    (0.40, 0.50, 0.01),
                    (c[0], c[1], 1.5),
                    wall_quat(w.normal),
                    mat,
                    obj=oid,
                )
                continue
            cy, sy = np.cos(ob.yaw), np.sin(ob.yaw)
            q = np.array([np.cos(ob.yaw / 2), 0, 0, np.sin(ob.yaw / 2)])
            for gtype, size, off, rgba in OBJECT_KINDS[ob.kind]:
                gx = ob.x + cy * off[0] - sy * off[1]
                gy = ob.y + sy * off[0] + cy * off[1]
                t = _GEOM_TYPES[gtype]
                self.geom("object", f"obj{oid}", t, size, (gx, gy, off[2]), q, rgba=rgba, obj=oid)


def _closest_on_segment(p, a, b):
    v = b - a
    t = np.clip(np.dot(p - a, v) / max(np.dot(v, v), 1e-12), 0, 1)
    return a + t * v
