"""Compilation of a floor plan to a MuJoCo model with ``mujoco.MjSpec``, and the world object
that owns it: the geom table, the lights (at most 8 active, chosen near the camera), the day.

One compiled model per storey: MuJoCo draws only the first reflective geom of a model as a
mirror, so each storey's single floor plane is its mirror.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import SpecError
from ..plan.days import Day, get_day
from ..plan.floorplan import FloorPlan
from ..plan.grid import GEOM_KINDS
from ..plan.layout import CELL, Layout
from ..plan.objects import ObjectPlacement
from ..plan.people import PERSON_PARTS
from ..render.backend import check_gl_variable
from .builder import Builder, CameraSpec
from .geometry import quat_from_axes
from .people import add_people
from .planes import cover
from .rigs import RIGS, get_rig

check_gl_variable()  # a clear error, before mujoco's own on a bad MUJOCO_GL
import mujoco  # noqa: E402

log = logging.getLogger(__name__)

__all__ = ["World", "build_world", "GEOM_KINDS", "CameraSpec", "RIGS", "get_rig"]

#: ``fast``: exact picture, no MSAA, no shadows (the default); ``quality``: MSAA 4 and a
#: 2048 shadow map; ``rl``: for agents at small sizes — no floor mirror, nothing drawn beyond
#: 20 m, at most 4 scene lights (not the thesis's picture; its mirror masks are empty).
QUALITIES = ("fast", "quality", "rl")

MAX_ACTIVE_LIGHTS = 8  # fixed-function GL; the headlight takes one
SIGHT_STEP = np.deg2rad(0.25)  # radians between the rays that find what the camera can see


@dataclass(frozen=True)
class Panel:
    """An emissive panel (a distant light source when kind is window or skylight); corners in metres."""

    kind: str
    corners: np.ndarray  # (4, 3)
    owner: str
    material: int


class World:
    """A compiled storey: model, data, geom table, lights and emissive panels.

    Use :func:`build_world`. ``set_day`` and ``set_camera`` change the scene without
    recompiling; ``update_lights`` switches on the lights nearest the camera.
    """

    def __init__(
        self,
        plan: FloorPlan,
        layout: Layout,
        builder: Builder,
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
        self.geom_fixture = np.array(builder.geom_fixture, np.int8)  # indexes details.FIXTURE_CLASSES
        ids = [m.geom(n).id for n in builder.geom_names]
        if ids != list(range(m.ngeom)):
            raise RuntimeError("geom table out of order")  # pragma: no cover
        self.lights = builder.lights
        self.light_pos = np.array([li.pos for li in self.lights], float).reshape(-1, 3)
        self.light_kind = np.array([li.kind for li in self.lights])
        self._is_window = self.light_kind == "window"
        self.light_base = np.array([li.base for li in self.lights], float).reshape(-1, 3)
        self.panels = [Panel(k, c, o, m.material(mat).id) for k, c, o, mat in builder.panels]
        self._set_up_culling(builder)
        self.quality = builder.quality
        self.mirror = self.quality != "rl"
        self.draw_distance = 20.0 if self.quality == "rl" else None
        self.max_lights = 5 if self.quality == "rl" else MAX_ACTIVE_LIGHTS
        if not self.mirror:
            m.mat_reflectance[m.geom_matid[self._planes["floor"].geom]] = 0.0
        self.cam_id = m.camera("robot_cam").id
        m.cam_fovy[self.cam_id] = camera.fovy
        self._mat = {k: m.material(v).id for k, v in builder.materials.items()}
        self._enclose(builder, plan)
        person = self.geom_kind == GEOM_KINDS.index("person")  # add_people adds each person's parts in a row
        self.person_geoms = np.flatnonzero(person).astype(np.int64).reshape(-1, len(PERSON_PARTS))
        self.geom_person = person.astype(np.int64)  # the masks' label table: 1 where a geom is a person
        self._person_z = m.geom_pos[self.person_geoms, 2].copy()
        self._off_stage = np.zeros(m.ngeom, bool)  # geoms this tour does not show: its people, open doors' handles
        self._off_stage[self.person_geoms.ravel()] = True  # until a tour places them
        self.doors = np.array(builder.doors, np.int64).reshape(-1, 2)  # (leaf, handle) geoms of the fittings' doors
        self._door_mat = m.geom_matid[self.doors[:, 0]].copy()
        self.doors_open = np.zeros(len(self.doors), bool)
        self.people_owner: object = None  # whose people these are now (storeys are shared between tours)
        self.day: Day | None = None
        self.set_day("sunny")

    def _set_up_culling(self, builder: Builder) -> None:
        """What :meth:`cull` needs: each geom's bounding circle (planes have no finite rbound in
        MuJoCo) and footprint on the layout grid, the floor's and ceiling's copies, the shafts."""
        m = self.model
        self._planes = builder.planes
        self._plane_geoms = np.array(
            [g for p in self._planes.values() for g in [p.geom] + [v.geom for v in p.views]], np.int64
        )
        self._shafts = [r.rect for r in self.plan.rooms if r.kind == "stairs"]
        self._shown_planes = np.array([p.geom for p in self._planes.values()], np.int64)
        self._seen = np.zeros(self.layout.free.shape, bool)
        self._in_sight = np.ones(m.ngeom, bool)
        self._footprints = self._footprint_cells(builder)
        rad = np.linalg.norm(m.geom_size, axis=1)
        planes = m.geom_type == mujoco.mjtGeom.mjGEOM_PLANE
        rad[planes] = np.hypot(m.geom_size[planes, 0], m.geom_size[planes, 1])
        self._geom_xy = m.geom_pos[:, :2].copy()
        self._geom_r = rad + 0.05
        self.culling = True

    def _enclose(self, builder: Builder, plan: FloorPlan) -> None:
        """Lifts and stairwells: their doors slide (:meth:`set_lift`, :meth:`set_stairs`); in a
        car or a stairwell whose door is shut nothing outside it can be seen, so only it is drawn
        and only its lights lit (:meth:`set_camera`)."""
        self.lift_doors = builder.lift_doors
        self.stair_doors = builder.stair_doors
        shut_in = [r for r in plan.rooms if r.kind in ("elevator", "stairs")]
        self.lift_rects = [r.rect for r in shut_in if r.kind == "elevator"]
        owners = np.array(self.geom_owner, object)
        self._enclosures = [
            (r.kind, r.rect, owners == r.name, np.flatnonzero([_inside(r.rect, p) for p in self.light_pos[:, :2]]))
            for r in shut_in
        ]
        self.lift_opening = 0.0
        self.stairs_opening = 0.0

    @property
    def floor_geom(self) -> int:
        """The geom that draws the floor now: the whole plane, or the copy :meth:`cull` placed
        under the camera's view (a segmentation shows this id on the floor)."""
        return int(self._shown_planes[0])

    @property
    def floor_geoms(self) -> np.ndarray:
        """Every geom that can draw the floor (the whole plane first, then its copies)."""
        p = self._planes["floor"]
        return np.array([p.geom] + [v.geom for v in p.views], np.int64)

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
            dark = min(1.0, scale / 0.05)  # below 5 % of the design light the glass fades to black (night)
            m.mat_emission[mid] = float(np.clip(0.35 * dark + 0.65 * scale, 0.0, 1.0))
            base = np.array((0.85, 0.92, 1.0) if key != "lamp" else (1.0, 1.0, 0.97))
            m.mat_rgba[mid, :3] = np.clip(base * np.array(tint) * (0.55 * dark + 0.45 * min(scale, 1.0)), 0, 1)
        m.vis.headlight.ambient[:] = 0.22 * day.ambient
        if getattr(self, "_lamp_panels", None) is not None:  # every lamp on again (set_lamps switches them off)
            m.geom_matid[self._lamp_panels[0]] = self._lamp_panels[1]
        self.day = day

    @property
    def n_lamps(self) -> int:
        """The ceiling lamps (lights of kind ``lamp``), in the order :meth:`set_lamps` takes them."""
        return int(np.count_nonzero(self.light_kind == "lamp"))

    def set_lamps(self, on: np.ndarray) -> None:
        """Switch lamps on or off (``on``: one bool per lamp, in :attr:`n_lamps` order): an off lamp
        casts no light and its panel is an unlit diffuser. Applies on top of :meth:`set_day`."""
        on = np.asarray(on, bool)
        if on.shape != (self.n_lamps,):
            raise SpecError(f"set_lamps needs one bool per lamp ({self.n_lamps}); got shape {on.shape}")
        m, lamps = self.model, np.flatnonzero(self.light_kind == "lamp")
        if getattr(self, "_lamp_panels", None) is None:  # each lamp's panel: the lamp geom nearest it
            mid = self._mat["lamp"]
            geoms = np.flatnonzero(m.geom_matid == mid)
            d = np.linalg.norm(self.light_pos[lamps, None, :2] - m.geom_pos[None, geoms, :2], axis=2)
            self._lamp_panels = (geoms[np.argmin(d, axis=1)] if geoms.size else np.zeros(0, int), mid)
        panels, mid = self._lamp_panels
        day = self.day
        for k, i in enumerate(lamps):
            m.light_diffuse[i] = self.light_base[i] * day.lamp * np.array(day.lamp_tint) * float(on[k])
        if panels.size:
            m.geom_matid[panels] = np.where(on, mid, -1)
            m.geom_rgba[panels[~on]] = (0.72, 0.72, 0.7, 1.0)

    def set_people(self, xy: np.ndarray, shown: np.ndarray, rgba: np.ndarray | None = None) -> None:
        """Stand this world's people at ``xy`` (``(n, 2)`` metres; ``shown``: which are drawn), dressed
        in ``rgba`` (``(n, parts, 4)``) when given; takes effect at the next :meth:`set_camera`."""
        n = len(self.person_geoms)
        xy, shown = np.asarray(xy, float).reshape(-1, 2), np.asarray(shown, bool).ravel()
        if len(xy) != n or len(shown) != n:
            raise SpecError(f"this world has {n} people; got {len(xy)} positions and {len(shown)} flags")
        m, g = self.model, self.person_geoms
        if rgba is not None:
            m.geom_rgba[g] = np.asarray(rgba, float).reshape(n, -1, 4)
        m.geom_pos[g, 0] = xy[:, None, 0]
        m.geom_pos[g, 1] = xy[:, None, 1]
        m.geom_pos[g, 2] = self._person_z
        self._geom_xy[g] = xy[:, None, :]
        self._footprints[g] = self._cell_rects(xy, xy, 2)[:, None, :]  # every part of a person: its cells
        self._off_stage[g] = ~shown[:, None]

    @property
    def n_doors(self) -> int:
        """The fittings' doors, in the order :meth:`set_doors` takes them."""
        return len(self.doors)

    def set_doors(self, open_: np.ndarray) -> None:
        """Open or shut the fittings' doors (one bool per door, in :attr:`n_doors` order): an open
        door shows the dark room beyond its frame instead of its leaf, and no handle (the leaf swung
        into the room); takes effect at the next :meth:`set_camera`. ``doors_open`` is what was set
        (storeys are shared between tours: each tour sets its own)."""
        open_ = np.asarray(open_, bool)
        if open_.shape != (self.n_doors,):
            raise SpecError(f"set_doors needs one bool per door ({self.n_doors}); got shape {open_.shape}")
        if self.n_doors:
            self.model.geom_matid[self.doors[:, 0]] = np.where(open_, self._mat["doorway"], self._door_mat)
            self._off_stage[self.doors[:, 1]] = open_
        self.doors_open = open_

    def set_rig(self, camera: CameraSpec) -> None:
        """Mount another robot's camera (height, pitch, field of view); takes effect at the next
        :meth:`set_camera`."""
        self.camera = camera
        self.model.cam_fovy[self.cam_id] = camera.fovy

    def set_camera(self, x: float, y: float, yaw: float, z: float = 0.0) -> None:
        """Place the robot camera at ``(x, y)`` looking along ``yaw`` (radians, 0 = +x), ``z``
        metres above this storey's floor (on a stairwell's flight; 0 elsewhere)."""
        m, cam = self.model, self.camera
        pitch = np.deg2rad(cam.pitch)
        fwd = np.array([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), np.sin(pitch)])
        right = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
        (rx, ry, rz), (fx, fy, fz) = right, fwd
        up = np.array([ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx])  # right × fwd (np.cross is slower)
        # MuJoCo cameras look along -z with +y up: axes x = right, y = up, z = -forward
        m.cam_pos[self.cam_id] = (x, y, cam.height + z)
        m.cam_quat[self.cam_id] = quat_from_axes(right, up, -fwd)
        self.update_lights(x, y, yaw)
        self.cull(x, y, yaw)
        for kind, rect, geoms, lights in self._enclosures:  # shut in a car or a stairwell: only it
            shut = (self.lift_opening if kind == "elevator" else self.stairs_opening) <= 0.0
            if shut and _inside(rect, (x, y)):
                m.geom_group[:] = 5
                m.geom_group[geoms] = 0
                m.geom_group[self._shown_planes] = 0
                m.light_active[:] = 0
                m.light_active[lights] = 1
                break
        mujoco.mj_kinematics(m, self.data)
        mujoco.mj_camlight(m, self.data)

    def in_lift(self, x: float, y: float) -> bool:
        """Whether ``(x, y)`` is inside the car of one of this storey's lifts."""
        return any(_inside(r, (x, y)) for r in self.lift_rects)

    def set_stairs(self, opening: float) -> None:
        """Open this storey's stairwell doors by ``opening`` (0 shut, 1 open); takes effect at the
        next :meth:`set_camera`."""
        if not 0.0 <= opening <= 1.0:
            raise SpecError(f"a stairwell door opens between 0 and 1; got {opening}")
        for g, closed, slide in self.stair_doors:
            self.model.geom_pos[g] = closed + slide * opening
        self.stairs_opening = float(opening)

    def set_lift(self, opening: float) -> None:
        """Open every lift door of this storey by ``opening`` (0 shut, 1 wide open); takes effect
        at the next :meth:`set_camera`."""
        if not 0.0 <= opening <= 1.0:
            raise SpecError(f"a lift door opens between 0 and 1; got {opening}")
        for g, closed, slide in self.lift_doors:
            self.model.geom_pos[g] = closed + slide * opening
        self.lift_opening = float(opening)

    def cull(self, x: float, y: float, yaw: float, aspect: float = 2.0) -> None:
        """Draw only what the camera at ``(x, y)`` looking along ``yaw`` can see, for every
        frame aspect up to ``aspect``; hidden geoms go to group 5, which MuJoCo's default scene
        options do not draw. With ``culling`` off, everything is drawn (the floor and the
        ceiling whole).

        - Out of view: a geom whose bounding circle lies wholly behind the camera or outside
          its horizontal field of view.
        - Behind walls: rays over the field of view, marched across the floor plan
          (:func:`sim_worlds.plan.sight.sight`), mark every cell they reach; a geom none of whose
          footprint's cells (one cell round) is marked is hidden. Walls reach floor to ceiling,
          so nothing shows over them.
        - The floor and the ceiling are drawn by the smallest of their copies that covers all
          the rays reach (:func:`.planes.cover`), or whole when none does.

        Both culls hold for the floor's mirror image too: a reflected ray keeps its direction
        across the plan, so it meets the same walls."""
        m = self.model
        half = np.arctan(np.tan(np.deg2rad(self.camera.fovy) / 2) * aspect) + np.deg2rad(5)
        box = self._sight(x, y, yaw, half) if self.culling else None
        self._shown_planes = np.array(
            [p.geom if box is None else cover(p, box, self._shafts, m.geom_pos) for p in self._planes.values()],
            np.int64,
        )
        if not self.culling:
            m.geom_group[:] = 0
            m.geom_group[self._plane_geoms] = 5
            m.geom_group[self._shown_planes] = 0
            m.geom_group[self._off_stage] = 5
            return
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
        hidden[self._plane_geoms] = True
        if box is not None:
            from ..plan.sight import any_seen

            which = np.flatnonzero(~hidden)
            any_seen(self._seen, self._footprints, which, self._in_sight)
            hidden[which] = ~self._in_sight[which]
        hidden[self._shown_planes] = False
        hidden |= self._off_stage
        m.geom_group[:] = np.where(hidden, 5, 0)

    def _sight(self, x: float, y: float, yaw: float, half: float) -> np.ndarray | None:
        """Mark in ``_seen`` the cells rays from the camera reach; return the bounding box of what
        they reach, padded by 1 m and the rays' spread, or None when the camera is not in free
        space (then nothing is hidden behind walls, and the planes are drawn whole)."""
        from ..plan.sight import sight  # numba only once a frame is drawn

        lay = self.layout
        box = sight(lay.free, lay.origin[0], lay.origin[1], CELL, x, y, yaw, half, SIGHT_STEP, 120.0, self._seen)
        if np.isnan(box[0]):
            return None
        reach = max(abs(box[0] - x), abs(box[2] - x), abs(box[1] - y), abs(box[3] - y))
        pad = 1.0 + reach * SIGHT_STEP
        return box + np.array([-pad, -pad, pad, pad])

    def _footprint_cells(self, builder: Builder) -> np.ndarray:
        """Each geom's footprint on the layout grid, one cell round: ``(n, 4)`` inclusive rows
        and columns. Boxes and planes by their oriented extent, other shapes by their bounding
        sphere; a sliding door's covers it shut and open."""
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        R = np.abs(d.geom_xmat.reshape(-1, 3, 3))
        size = m.geom_size.copy()
        size[m.geom_type == mujoco.mjtGeom.mjGEOM_PLANE, 2] = 0.0
        ext = np.einsum("gij,gj->gi", R, size)[:, :2]
        other = ~np.isin(m.geom_type, (mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_BOX))
        ext[other] = m.geom_rbound[other, None]
        lo, hi = d.geom_xpos[:, :2] - ext, d.geom_xpos[:, :2] + ext
        for g, _closed, slide in builder.lift_doors + builder.stair_doors:
            lo[g] = np.minimum(lo[g], lo[g] + slide[:2])
            hi[g] = np.maximum(hi[g], hi[g] + slide[:2])
        return self._cell_rects(lo, hi, 1)

    def _cell_rects(self, lo: np.ndarray, hi: np.ndarray, pad: int) -> np.ndarray:
        """The layout cells from ``lo`` to ``hi`` (``(n, 2)`` metres), ``pad`` cells round: ``(n, 4)``
        inclusive rows and columns, clipped to the grid."""
        lay = self.layout
        ny, nx = lay.free.shape
        j0 = np.clip(np.floor((lo[:, 0] - lay.origin[0]) / CELL).astype(np.int64) - pad, 0, nx - 1)
        j1 = np.clip(np.floor((hi[:, 0] - lay.origin[0]) / CELL).astype(np.int64) + pad, 0, nx - 1)
        i0 = np.clip(np.floor((lo[:, 1] - lay.origin[1]) / CELL).astype(np.int64) - pad, 0, ny - 1)
        i1 = np.clip(np.floor((hi[:, 1] - lay.origin[1]) / CELL).astype(np.int64) + pad, 0, ny - 1)
        return np.ascontiguousarray(np.stack([i0, i1, j0, j1], 1))

    def update_lights(self, x: float, y: float, yaw: float) -> None:
        """Switch on the (at most 7) lights nearest the camera, favouring those ahead of it."""
        if len(self.lights) == 0:
            return
        d = self.light_pos[:, :2] - (x, y)
        dist = np.hypot(d[:, 0], d[:, 1])
        ahead = d @ np.array([np.cos(yaw), np.sin(yaw)])
        score = dist - 0.5 * np.clip(ahead, 0, None) + np.where(ahead < -2.0, 6.0, 0.0)
        score = np.where(self._is_window, score - 12.0, score)  # distant light stays on
        near = dist < 25
        vis = np.zeros(len(self.lights), bool)
        vis[near] = self.layout.lines_of_sight((x, y), self.light_pos[near, :2])
        score = np.where(vis, score, score + 100.0)
        order = np.argsort(score, kind="stable")[: self.max_lights - 1]
        active = np.zeros(len(self.lights), bool)
        active[order] = True
        self.model.light_active[:] = active


def _inside(rect, p) -> bool:
    x0, y0, x1, y1 = rect
    return x0 <= p[0] <= x1 and y0 <= p[1] <= y1


def build_world(
    plan: FloorPlan,
    seed: int = 0,
    objects: tuple[ObjectPlacement, ...] | list[ObjectPlacement] = (),
    quality: str = "fast",
    camera: CameraSpec | None = None,
    people: int = 0,
) -> World:
    """Compile ``plan`` (with novel ``objects`` and ``people`` walkers' geoms) to a :class:`World`;
    textures come from ``seed``."""
    if quality not in QUALITIES:
        raise SpecError(f"quality must be one of {QUALITIES}; got {quality!r}")
    objects = tuple(objects)
    for ob in objects:
        if not isinstance(ob, ObjectPlacement):
            raise SpecError(f"objects must be ObjectPlacement; got {type(ob).__name__}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x7E47]))
    layout = Layout(plan)
    b = Builder(plan, rng, quality, np.random.SeedSequence([int(seed), 0xDE7A11]))
    b.build(layout, list(objects))
    add_people(b, people)
    return World(plan, layout, b, int(seed), objects, camera or CameraSpec())
