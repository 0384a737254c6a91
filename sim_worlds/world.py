"""Compilation of a floor plan to a MuJoCo model with ``mujoco.MjSpec``, and the world object
that owns it: the geom table, the lights (at most 8 active, chosen near the camera), the day.

One compiled model per storey: MuJoCo draws only the first reflective geom of a model as a
mirror, so each storey's single floor plane is its mirror.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .days import Day, get_day
from .errors import SpecError
from .layout import CELL, Layout
from .objects import OBJECT_KINDS, ObjectPlacement
from .plan import FloorPlan, WallStyle
from .render import check_gl_variable
from .textures import ceiling_texture, poster_texture, tile_texture, wall_texture

check_gl_variable()  # a clear error, before mujoco's own on a bad MUJOCO_GL
import mujoco  # noqa: E402

log = logging.getLogger(__name__)

__all__ = ["World", "build_world", "GEOM_KINDS", "CameraSpec"]

#: ``fast``: exact picture, no MSAA, no shadows (the default); ``quality``: MSAA 4 and a
#: 2048 shadow map; ``rl``: for agents at small sizes — no floor mirror, nothing drawn beyond
#: 20 m, at most 4 scene lights (not the thesis's picture; its mirror masks are empty).
QUALITIES = ("fast", "quality", "rl")

GEOM_KINDS = ("floor", "ceiling", "wall", "band", "lamp", "skylight", "window", "object", "fixture")
MAX_ACTIVE_LIGHTS = 8  # fixed-function GL; the headlight takes one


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


@dataclass(frozen=True)
class Panel:
    """An emissive panel (a distant light source when kind is window or skylight); corners in metres."""

    kind: str
    corners: np.ndarray  # (4, 3)
    owner: str
    material: int


def _quat_from_axes(x, y, z) -> np.ndarray:
    mat = np.column_stack([x, y, z]).astype(np.float64).ravel()
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, mat)
    return q


def _wall_quat(normal) -> np.ndarray:
    nx, ny = normal
    return _quat_from_axes((-ny, nx, 0.0), (0.0, 0.0, 1.0), (nx, ny, 0.0))


class _Builder:
    def __init__(self, plan: FloorPlan, rng: np.random.Generator, quality: str) -> None:
        self.plan = plan
        self.rng = rng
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
        vis = self.spec.visual
        vis.global_.offwidth = 720
        vis.global_.offheight = 480
        vis.quality.offsamples = 4 if quality == "quality" else 0
        vis.quality.shadowsize = 2048 if quality == "quality" else 0
        vis.quality.numquads = 8
        vis.headlight.active = 1
        vis.headlight.ambient = [0.22, 0.22, 0.22]
        vis.headlight.diffuse = [0.12, 0.12, 0.12]
        vis.headlight.specular = [0.0, 0.0, 0.0]

    # -------------------------------------------------------------- materials
    def texture_material(
        self, key: str, img: np.ndarray, metres: float, reflectance: float = 0.0, emission: float = 0.0
    ) -> str:
        if key in self.materials:
            return self.materials[key]
        tex = self.spec.add_texture(
            name=f"tex_{key}", type=mujoco.mjtTexture.mjTEXTURE_2D, width=img.shape[1], height=img.shape[0], nchannel=3
        )
        tex.data = np.ascontiguousarray(img).tobytes()
        mat = self.spec.add_material(name=f"mat_{key}")
        textures = [""] * int(mujoco.mjtTextureRole.mjNTEXROLE)
        textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = f"tex_{key}"
        mat.textures = textures
        mat.texuniform = True
        mat.texrepeat = [2.0 / metres, 2.0 / metres]
        mat.reflectance = reflectance
        mat.emission = emission
        mat.specular = 0.1
        mat.shininess = 0.2
        self.materials[key] = f"mat_{key}"
        return self.materials[key]

    def flat_material(self, key: str, rgba, emission: float = 0.0) -> str:
        if key not in self.materials:
            mat = self.spec.add_material(name=f"mat_{key}")
            mat.rgba = list(rgba)
            mat.emission = emission
            mat.specular = 0.1
            self.materials[key] = f"mat_{key}"
        return self.materials[key]

    def wall_material(self, style: WallStyle) -> str:
        img, metres = wall_texture(style, self.rng)
        return self.texture_material(f"wall_{style.name}", img, metres)

    # -------------------------------------------------------------- geoms
    def geom(
        self, kind: str, owner: str, gtype, size, pos, quat=None, material=None, rgba=None, obj: int = -1, tag: str = ""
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
        self.geom_names.append(name)
        self.n += 1

    def wall_face(
        self, kind: str, piece, length: float, z0: float, z1: float, material: str, lift: float = 0.0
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
            _wall_quat(piece.normal),
            material,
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
        plan = self.plan
        H = plan.ceiling_height
        ny, nx = layout.owner.shape
        ox, oy = layout.origin
        cx, cy = ox + nx * CELL / 2, oy + ny * CELL / 2
        sx, sy = nx * CELL / 2, ny * CELL / 2
        img, metres = tile_texture(plan.tiles, self.rng)
        floor_mat = self.texture_material(f"tiles_{plan.tiles.name}", img, metres, reflectance=plan.tiles.reflectance)
        # the one reflective geom of this model: first in the model
        self.geom("floor", "building", mujoco.mjtGeom.mjGEOM_PLANE, (sx, sy, 0.5), (cx, cy, 0.0), material=floor_mat)
        cimg, cm = ceiling_texture(plan.ceiling_rgb, self.rng)
        ceil_mat = self.texture_material("ceiling", cimg, cm)
        self.geom(
            "ceiling",
            "building",
            mujoco.mjtGeom.mjGEOM_PLANE,
            (sx, sy, 0.5),
            (cx, cy, H),
            quat=(0, 1, 0, 0),
            material=ceil_mat,
        )

        base_mat = self.flat_material("baseboard", (0.18, 0.16, 0.14, 1))
        for piece in layout.wall_pieces():
            length = float(np.hypot(piece.p1[0] - piece.p0[0], piece.p1[1] - piece.p0[1]))
            mat = self.wall_material(piece.style)
            self.wall_face("band", piece, length, 0.0, 0.12, base_mat, 0.004)
            if piece.style.pattern == "stripe":
                acc = self.flat_material(f"stripe_{piece.style.name}", (*piece.style.accent, 1))
                self.wall_face("wall", piece, length, 0.12, 0.9, mat)
                self.wall_face("band", piece, length, 0.9, 1.2, acc)
                self.wall_face("wall", piece, length, 1.2, H, mat)
            else:
                self.wall_face("wall", piece, length, 0.12, H, mat)

        lamp_mat = self.flat_material("lamp", (1.0, 1.0, 0.97, 1), emission=1.0)
        sky_mat = self.flat_material("skylight", (0.85, 0.92, 1.0, 1), emission=1.0)
        win_mat = self.flat_material("window", (0.85, 0.92, 1.0, 1), emission=1.0)
        for h in plan.hallways:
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
                        self.light(
                            "skylight", (px, py, H - 0.1), (0, 0, -1), (1.0, 1.0, 0.95), 75.0, 1.0, (1.0, 0.0, 0.03)
                        )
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
                        self.light(
                            "lamp", (px, py, H - 0.1), (0, 0, -1), (0.55, 0.55, 0.53), 80.0, 1.5, (1.0, 0.0, 0.06)
                        )
            if h.window_at:
                end = np.array(h.b if h.window_at == "b" else h.a, float)
                out = d if h.window_at == "b" else -d
                wall = end + out * (h.width / 2)
                face = wall - out * 0.015
                n_in = -out
                q = _quat_from_axes((-n_in[1], n_in[0], 0.0), (0, 0, 1), (n_in[0], n_in[1], 0.0))
                self.geom(
                    "window", h.name, mujoco.mjtGeom.mjGEOM_BOX, (0.8, 0.65, 0.01), (face[0], face[1], 1.55), q, win_mat
                )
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
        for r in plan.rooms:
            x0, y0, x1, y1 = r.rect
            px, py = (x0 + x1) / 2, (y0 + y1) / 2
            self.geom(
                "lamp", r.name, mujoco.mjtGeom.mjGEOM_BOX, (0.6, 0.2, 0.02), (px, py, H - 0.02), material=lamp_mat
            )
            self.light("lamp", (px, py, H - 0.1), (0, 0, -1), (0.55, 0.55, 0.53), 80.0, 1.5, (1.0, 0.0, 0.06))
        for k, (kind, fx, fy) in enumerate(plan.fixtures):
            if not layout.is_free(fx, fy):
                raise SpecError(f"fixture {k} ({kind}) of {plan.name!r} at ({fx}, {fy}) is not in free space")
            for gtype, size, off, rgba in OBJECT_KINDS[kind]:
                t = {
                    "box": mujoco.mjtGeom.mjGEOM_BOX,
                    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
                    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
                }[gtype]
                self.geom("fixture", f"fixture{k}", t, size, (fx + off[0], fy + off[1], off[2]), rgba=rgba)
        self.add_objects(layout, objects)
        cam = self.spec.worldbody.add_camera(name="robot_cam", pos=[0, 0, 1.0])
        cam.fovy = CameraSpec().fovy

    def add_objects(self, layout: Layout, objects: list[ObjectPlacement]) -> None:
        walls = None
        for k, ob in enumerate(objects):
            oid = ob.object_id if ob.object_id is not None else k
            if not layout.is_free(ob.x, ob.y):
                raise SpecError(
                    f"object {k} ({ob.kind}) at ({ob.x:.2f}, {ob.y:.2f}) is not inside the free space of "
                    f"{self.plan.name!r}"
                )
            if ob.kind == "poster":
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
                mat = self.texture_material(f"poster{oid}", poster_texture(self.rng), 1.0)
                n = np.array(w.normal)
                c = p + n * 0.012
                self.geom(
                    "object",
                    f"obj{oid}",
                    mujoco.mjtGeom.mjGEOM_BOX,
                    (0.40, 0.50, 0.01),
                    (c[0], c[1], 1.5),
                    _wall_quat(w.normal),
                    mat,
                    obj=oid,
                )
                continue
            cy, sy = np.cos(ob.yaw), np.sin(ob.yaw)
            q = np.array([np.cos(ob.yaw / 2), 0, 0, np.sin(ob.yaw / 2)])
            for gtype, size, off, rgba in OBJECT_KINDS[ob.kind]:
                gx = ob.x + cy * off[0] - sy * off[1]
                gy = ob.y + sy * off[0] + cy * off[1]
                t = {
                    "box": mujoco.mjtGeom.mjGEOM_BOX,
                    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
                    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
                }[gtype]
                self.geom("object", f"obj{oid}", t, size, (gx, gy, off[2]), q, rgba=rgba, obj=oid)


def _closest_on_segment(p, a, b):
    v = b - a
    t = np.clip(np.dot(p - a, v) / max(np.dot(v, v), 1e-12), 0, 1)
    return a + t * v


class World:
    """A compiled storey: model, data, geom table, lights and emissive panels.

    Use :func:`build_world`. ``set_day`` and ``set_camera`` change the scene without
    recompiling; ``update_lights`` switches on the lights nearest the camera.
    """

    def __init__(
        self,
        plan: FloorPlan,
        layout: Layout,
        builder: _Builder,
        seed: int,
        objects: tuple[ObjectPlacement, ...],
        camera: CameraSpec,
    ) -> None:
        self.plan = plan
        self.layout = layout
        self.seed = seed
        self.objects = objects
        self.camera = camera
        self.model = builder.spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        # znear/zfar are fractions of the model's extent: 10 cm and 80 m
        m.vis.map.znear = 0.1 / m.stat.extent
        m.vis.map.zfar = 80.0 / m.stat.extent
        self.geom_kind = np.array([GEOM_KINDS.index(k) for k in builder.geom_kind], np.int8)
        self.geom_owner = list(builder.geom_owner)
        self.geom_object = np.array(builder.geom_object, np.int32)
        ids = [m.geom(n).id for n in builder.geom_names]
        if ids != list(range(m.ngeom)):
            raise RuntimeError("geom table out of order")  # pragma: no cover
        self.lights = builder.lights
        self.light_pos = np.array([li.pos for li in self.lights], float).reshape(-1, 3)
        self.light_kind = np.array([li.kind for li in self.lights])
        self.light_base = np.array([li.base for li in self.lights], float).reshape(-1, 3)
        self.panels = [Panel(k, c, o, m.material(mat).id) for k, c, o, mat in builder.panels]
        self.floor_geom = 0
        # bounding circles for frustum culling (planes have no finite rbound in MuJoCo)
        size = m.geom_size
        rad = np.linalg.norm(size, axis=1)
        planes = m.geom_type == mujoco.mjtGeom.mjGEOM_PLANE
        rad[planes] = np.hypot(size[planes, 0], size[planes, 1])
        self._geom_xy = m.geom_pos[:, :2].copy()
        self._geom_r = rad + 0.05
        self._always = np.zeros(m.ngeom, bool)
        self._always[[0, 1]] = True  # floor and ceiling
        self.culling = True
        self.quality = builder.quality
        self.mirror = self.quality != "rl"
        self.draw_distance = 20.0 if self.quality == "rl" else None
        self.max_lights = 5 if self.quality == "rl" else MAX_ACTIVE_LIGHTS
        if not self.mirror:
            m.mat_reflectance[m.geom_matid[self.floor_geom]] = 0.0
        self.cam_id = m.camera("robot_cam").id
        m.cam_fovy[self.cam_id] = camera.fovy
        self._mat = {k: m.material(v).id for k, v in builder.materials.items()}
        self.day: Day | None = None
        self.set_day("sunny")

    @property
    def object_ids(self) -> list[int]:
        return sorted({int(i) for i in self.geom_object if i >= 0})

    def set_day(self, day: str | Day) -> None:
        """Apply a lighting condition: light strengths, panel brightness, colour casts."""
        day = get_day(day)
        m = self.model
        for i, kind in enumerate(self.light_kind):
            base = self.light_base[i]
            if kind == "lamp":
                m.light_diffuse[i] = base * day.lamp * np.array(day.lamp_tint)
            elif kind == "skylight":
                m.light_diffuse[i] = base * day.sky * np.array(day.sky_tint)
            else:
                m.light_diffuse[i] = base * day.window * np.array(day.sky_tint)
        for key, scale, tint in (
            ("skylight", day.sky, day.sky_tint),
            ("window", day.window, day.sky_tint),
            ("lamp", day.lamp, day.lamp_tint),
        ):
            mid = self._mat[key]
            m.mat_emission[mid] = float(np.clip(0.35 + 0.65 * scale, 0.0, 1.0))
            base = np.array((0.85, 0.92, 1.0) if key != "lamp" else (1.0, 1.0, 0.97))
            m.mat_rgba[mid, :3] = np.clip(base * np.array(tint) * (0.55 + 0.45 * min(scale, 1.0)), 0, 1)
        m.vis.headlight.ambient[:] = 0.22 * day.ambient
        self.day = day

    def set_camera(self, x: float, y: float, yaw: float) -> None:
        """Place the robot camera at ``(x, y)`` looking along ``yaw`` (radians, 0 = +x)."""
        m, cam = self.model, self.camera
        pitch = np.deg2rad(cam.pitch)
        fwd = np.array([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), np.sin(pitch)])
        right = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
        up = np.cross(right, fwd)
        # MuJoCo cameras look along -z with +y up: axes x = right, y = up, z = -forward
        m.cam_pos[self.cam_id] = (x, y, cam.height)
        m.cam_quat[self.cam_id] = _quat_from_axes(right, up, -fwd)
        self.update_lights(x, y, yaw)
        self.cull(x, y, yaw)
        mujoco.mj_kinematics(m, self.data)
        mujoco.mj_camlight(m, self.data)

    def cull(self, x: float, y: float, yaw: float, aspect: float = 2.0) -> None:
        """Hide geoms whose bounding circle lies wholly behind the camera or outside its
        horizontal field of view (for every frame aspect up to ``aspect``). Exact: the mirror
        image of a geom has the same (x, y), so reflections are unaffected. Hidden geoms go to
        group 5, which MuJoCo's default scene options do not draw."""
        if not self.culling:
            self.model.geom_group[:] = 0
            return
        half = np.arctan(np.tan(np.deg2rad(self.camera.fovy) / 2) * aspect) + np.deg2rad(5)
        d = self._geom_xy - (x, y)
        f = np.array([np.cos(yaw), np.sin(yaw)])
        rt = np.array([np.sin(yaw), -np.cos(yaw)])
        along = d @ f
        side = d @ rt
        c, s_ = np.cos(half), np.sin(half)
        # signed distances to the two side planes (positive: outside)
        out_r = side * c - along * s_
        out_l = -side * c - along * s_
        hidden = (along < -self._geom_r - 0.3) | (out_r > self._geom_r + 0.3) | (out_l > self._geom_r + 0.3)
        if self.draw_distance is not None:
            hidden |= np.hypot(d[:, 0], d[:, 1]) - self._geom_r > self.draw_distance
        hidden &= ~self._always
        self.model.geom_group[:] = np.where(hidden, 5, 0)

    def update_lights(self, x: float, y: float, yaw: float) -> None:
        """Switch on the (at most 7) lights nearest the camera, favouring those ahead of it."""
        if len(self.lights) == 0:
            return
        d = self.light_pos[:, :2] - (x, y)
        dist = np.hypot(d[:, 0], d[:, 1])
        ahead = d @ np.array([np.cos(yaw), np.sin(yaw)])
        score = dist - 0.5 * np.clip(ahead, 0, None) + np.where(ahead < -2.0, 6.0, 0.0)
        score = np.where(self.light_kind == "window", score - 12.0, score)  # distant light stays on
        near = dist < 25
        vis = np.zeros(len(self.lights), bool)
        vis[near] = self.layout.lines_of_sight((x, y), self.light_pos[near, :2])
        score = np.where(vis, score, score + 100.0)
        order = np.argsort(score, kind="stable")[: self.max_lights - 1]
        active = np.zeros(len(self.lights), bool)
        active[order] = True
        self.model.light_active[:] = active


def build_world(
    plan: FloorPlan,
    seed: int = 0,
    objects: tuple[ObjectPlacement, ...] | list[ObjectPlacement] = (),
    quality: str = "fast",
    camera: CameraSpec | None = None,
) -> World:
    """Compile ``plan`` (with novel ``objects``) to a :class:`World`; textures come from ``seed``."""
    if quality not in QUALITIES:
        raise SpecError(f"quality must be one of {QUALITIES}; got {quality!r}")
    objects = tuple(objects)
    for ob in objects:
        if not isinstance(ob, ObjectPlacement):
            raise SpecError(f"objects must be ObjectPlacement; got {type(ob).__name__}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x7E47]))
    layout = Layout(plan)
    b = _Builder(plan, rng, quality)
    b.build(layout, list(objects))
    return World(plan, layout, b, int(seed), objects, camera or CameraSpec())
