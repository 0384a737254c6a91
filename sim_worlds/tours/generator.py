"""Tours: a scripted drive rendered frame by frame with ground truth, written to and read from
disk in the interchange format of the project.

A tour directory holds ``frames/NNNNNN.png`` (lossless RGB), ``truth.csv`` (one row per
frame, a ``hallway`` column among others), ``masks.npz`` (patch-grid masks of every frame),
``pixel_masks/NNNNNN.npz`` (pixel masks, for frames that show an object or a mirrored light) and
``meta.json`` (written last: it marks a complete tour). Writing is atomic per file and resumable."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..drive.route import WALL_CLEARANCE, DriveConfig, Poses, drive
from ..errors import SpecError, TourFormatError
from ..plan.days import get_day
from ..plan.grid import GRID_HOP, GRID_PATCH
from ..plan.objects import ObjectPlacement
from ..plan.people import CLUTTER_ID0, MAX_PEOPLE, ROBOT_SPEED, Crowd, clutter_placements, open_doors, walkers
from ..plan.presets import world_building, world_floor
from ..render.camera import Camera, get_camera
from ..render.renderer import FrameRenderer
from .files import FORMAT_VERSION, Tour, TourWriter, TruncatedVideoWarning, read_tour
from .truth import TRUTH_COLUMNS, truth_row
from .worlds import get_world

if TYPE_CHECKING:  # mujoco is imported only when a world is built: reading tours does not need it
    pass


__all__ = [
    "TourSpec",
    "TourGenerator",
    "TourWriter",
    "write_tour",
    "read_tour",
    "Tour",
    "FORMAT_VERSION",
    "TRUTH_COLUMNS",
    "TourFormatError",
    "TruncatedVideoWarning",
]


#: how a tour's masks are made: ``pixels`` from a segmentation of every pixel (and pixel masks for
#: frames that show an object or a mirrored light); ``grid`` from one at the patch grid's
#: resolution (``sim_worlds.tours.masks.grid_frame_masks``: a fifth of the frame's size, drawn in a corner
#: of the frame renderer's own buffer; about a third of the pixels' cost), when the frame's width
#: and height are multiples of its pitch (otherwise pixels)
TRUTH_RESOLUTIONS = ("pixels", "grid")


@dataclass(frozen=True)
class TourSpec:
    """Everything that determines a tour: the same spec gives byte-identical frames."""

    world: str = "thesis_floor3"
    day: str = "sunny"
    seed: int = 0
    route: str = "loop"
    width: int = 720
    height: int = 480
    frames: int | None = None  # None: the whole route
    quality: str = "fast"
    world_seed: int = 0  # textures of the building: keep it fixed across tours of one building
    frames_per_metre: float = DriveConfig().frames_per_metre
    objects: tuple[ObjectPlacement, ...] = ()
    masks: bool = True  # object and mirror masks (one segmentation render per frame)
    camera: str = "ideal"  # the camera model (sim_worlds.render.camera.CAMERAS): "ideal" or "robot"
    details: bool = True  # the fittings (sim_worlds.plan.fittings): doors, boards, signs; False: the plain world
    truth: str = "pixels"  # "grid": masks from a segmentation at the patch grid's resolution (no pixel masks)
    lane: float = 0.0  # metres left of the route's centre line (negative: right), as a robot keeping to a side
    reverse: bool = False  # the route driven the other way round
    rig: str = "default"  # the robot's camera: height, pitch, field of view (sim_worlds.build.world.RIGS)
    people: int = 0  # people walking each floor's hallways (sim_worlds.plan.people), in the masks as their own class
    clutter: bool = False  # carts, chairs, boxes and bins against the walls, open doors: anew each tour's seed
    heading: float = 0.0  # degrees the camera looks left of the driving direction (negative: right)

    def __post_init__(self) -> None:
        building = world_building(self.world)
        plan = world_floor(self.world)  # validates the name
        if building is not None:
            if not isinstance(self.route, str) or self.route not in building.routes:
                raise SpecError(
                    f"TourSpec.route: {self.world!r} is a building of several floors; its routes are "
                    f"{sorted(building.routes)}; got {self.route!r}"
                )
            if self.objects:
                raise SpecError(
                    "TourSpec.objects: novel objects are placed on one floor's world (e.g. 'thesis_floor3'), not yet "
                    f"on the building {self.world!r}"
                )
        elif isinstance(self.route, str) and self.route not in plan.routes:
            raise SpecError(
                f"TourSpec.route: unknown route {self.route!r} on {self.world!r}; choose one of {sorted(plan.routes)}"
            )
        for name in ("seed", "world_seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                raise SpecError(f"TourSpec.{name} must be an int >= 0 (a random seed); got {v!r}")
        fpm = self.frames_per_metre
        if isinstance(fpm, bool) or not isinstance(fpm, (int, float)) or not np.isfinite(fpm) or not 0 < fpm <= 100:
            raise SpecError(f"TourSpec.frames_per_metre must be a number in (0, 100]; got {fpm!r}")
        for o in self.objects:
            if not isinstance(o, ObjectPlacement):
                raise SpecError(f"TourSpec.objects must hold ObjectPlacement values; got {o!r}")
            if not all(np.isfinite(v) for v in (o.x, o.y, o.yaw)):
                raise SpecError(f"TourSpec.objects: {o.kind} at ({o.x}, {o.y}) must have finite coordinates")
        self._check_drive(plan, building)
        self._check_crowd(building)
        from ..build.world import get_rig

        get_rig(self.rig)
        get_camera(self.camera)
        if self.truth not in TRUTH_RESOLUTIONS:
            raise SpecError(f"TourSpec.truth must be one of {TRUTH_RESOLUTIONS}; got {self.truth!r}")
        if not isinstance(self.details, bool):
            raise SpecError(f"TourSpec.details must be True or False; got {self.details!r}")
        get_day(self.day)
        from ..build.world import QUALITIES

        if self.quality not in QUALITIES:
            raise SpecError(f"TourSpec.quality must be one of {QUALITIES}; got {self.quality!r}")
        if self.frames is not None and (not isinstance(self.frames, int) or self.frames < 1):
            raise SpecError(f"TourSpec.frames must be a positive int or None; got {self.frames!r}")
        for name in ("width", "height"):
            v = getattr(self, name)
            if not isinstance(v, int) or not 16 <= v <= 4096:
                raise SpecError(f"TourSpec.{name} must be an int in [16, 4096]; got {v!r}")

    def _check_drive(self, plan, building) -> None:
        """The lane within every hallway's room to drive (the walls' clearance kept) and ``reverse`` a bool."""
        if not isinstance(self.reverse, bool):
            raise SpecError(f"TourSpec.reverse must be True or False; got {self.reverse!r}")
        if building is not None and self.reverse:
            raise SpecError(
                f"TourSpec.reverse: the routes of the building {self.world!r} ride lifts one way; "
                "reverse drives one floor's routes"
            )
        h = self.heading
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not np.isfinite(h) or not -180 <= h <= 180:
            raise SpecError(f"TourSpec.heading must be a number of degrees in [-180, 180]; got {h!r}")
        lane = self.lane
        if isinstance(lane, bool) or not isinstance(lane, (int, float)) or not np.isfinite(lane):
            raise SpecError(f"TourSpec.lane must be a number of metres; got {lane!r}")
        plans = list(building.floors) if building is not None else [plan]
        room = min(h.width / 2 for p in plans for h in p.hallways) - WALL_CLEARANCE
        if abs(lane) > room + 1e-9:
            raise SpecError(
                f"TourSpec.lane: {lane} m would take the robot within {WALL_CLEARANCE} m of a wall on {self.world!r}; "
                f"choose a lane in [-{room:.2f}, {room:.2f}]"
            )

    def _check_crowd(self, building) -> None:
        """``people`` a count within :data:`MAX_PEOPLE`, ``clutter`` a bool."""
        n = self.people
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 0 <= n <= MAX_PEOPLE:
            raise SpecError(f"TourSpec.people must be an int in [0, {MAX_PEOPLE}]; got {n!r}")
        if not isinstance(self.clutter, bool):
            raise SpecError(f"TourSpec.clutter must be True or False; got {self.clutter!r}")
        if self.clutter and any((o.object_id or 0) >= CLUTTER_ID0 for o in self.objects):
            raise SpecError(f"TourSpec.objects: with clutter, object ids from {CLUTTER_ID0} are the clutter's")

    def clutter_objects(self) -> tuple[ObjectPlacement, ...]:
        """The things this tour's ``clutter`` stands about (none without it), from its seed; on a
        building, every floor's (:meth:`clutter_by_floor`)."""
        return tuple(o for placed in self.clutter_by_floor().values() for o in placed)

    def clutter_by_floor(self) -> dict:
        """:meth:`clutter_objects` by the floor they stand on (the one key ``None`` on a world of one
        floor; a building's levels, each floor its own things, their ids running on from the floor below)."""
        from ..plan.layout import Layout

        building = world_building(self.world)
        plans = {None: world_floor(self.world)} if building is None else {fp.level: fp for fp in building.storeys()}
        if not self.clutter:
            return dict.fromkeys(plans, ())
        out, first = {}, CLUTTER_ID0
        for level, plan in plans.items():
            lay = Layout(plan)
            out[level] = clutter_placements(lay.plan, self.seed, lay.is_free, level, first)
            first += len(out[level])
        return out

    def route_frames(self) -> int:
        """Frames of the whole route at this spec's speed, computed from the plan (no world is
        built): the most ``frames`` may ask for."""
        return len(_drive(self, _streams(self)[0]))

    def to_json(self) -> dict:
        d = {
            k: getattr(self, k)
            for k in (
                "world",
                "day",
                "seed",
                "route",
                "width",
                "height",
                "frames",
                "quality",
                "world_seed",
                "frames_per_metre",
                "masks",
            )
        }
        if self.camera != "ideal":  # tours written before cameras existed keep their spec
            d["camera"] = self.camera
        if self.details:  # so do tours of the plain world
            d["details"] = True
        if self.truth != "pixels":
            d["truth"] = self.truth
        if self.lane:  # the conditions of a tour, when it has them
            d["lane"] = float(self.lane)
        if self.reverse:
            d["reverse"] = True
        if self.rig != "default":
            d["rig"] = self.rig
        if self.people:
            d["people"] = int(self.people)
        if self.clutter:
            d["clutter"] = True
        if self.heading:
            d["heading"] = float(self.heading)
        d["objects"] = [_placement_json(o) for o in self.objects]
        return d


def lamps_on(day, n_lamps: int, seed: int, level: int | None, i: int) -> np.ndarray:
    """Which of a storey's lamps are on in frame ``i`` of a tour (seed ``seed``): ``day.lamps_off``
    of them off all tour, ``day.flicker`` of the others off in a third of the frames — a function
    of the seed, the storey and the frame index alone, so a resumed tour has the same lamps."""
    storey = 0 if level is None else int(level) + 1000  # levels may be negative (a basement)
    rng = np.random.default_rng([int(seed), 0x1A4B, storey])
    order = rng.permutation(n_lamps)
    n_off, n_flicker = round(day.lamps_off * n_lamps), round(day.flicker * n_lamps)
    on = np.ones(n_lamps, bool)
    on[order[:n_off]] = False
    flickering = order[n_off : n_off + n_flicker]
    if flickering.size:
        frame = np.random.default_rng([int(seed), 0xF11C, storey, int(i)])
        on[flickering] = frame.random(flickering.size) >= 1 / 3
    return on


def _streams(spec: TourSpec) -> list[np.random.SeedSequence]:
    """The tour's two random streams: the drive's wobble, the day's jitter."""
    return np.random.SeedSequence([int(spec.seed), 0xD21E]).spawn(2)


def _drive(spec: TourSpec, drive_ss: np.random.SeedSequence) -> Poses:
    rng = np.random.default_rng(drive_ss)
    cfg = DriveConfig(frames_per_metre=spec.frames_per_metre)
    building = world_building(spec.world)
    if building is not None:
        from ..drive.building import drive_building

        poses = drive_building(building, spec.route, rng, cfg, lane=float(spec.lane))
    else:
        poses = drive(world_floor(spec.world), spec.route, rng, cfg, lane=float(spec.lane), reverse=spec.reverse)
    if not spec.heading:
        return poses
    turn = np.deg2rad(float(spec.heading))  # the same path and truth, the camera turned
    yaw = (poses.yaw + turn + np.pi) % (2 * np.pi) - np.pi
    return dataclasses.replace(poses, yaw=yaw)


class TourGenerator:
    """Renders the frames of a :class:`TourSpec` with their ground truth, one at a time."""

    def __init__(self, spec: TourSpec) -> None:
        self.spec = spec
        drive_ss, day_ss = _streams(spec)
        self.day = get_day(spec.day).jittered(np.random.default_rng(day_ss))
        poses = _drive(spec, drive_ss)
        self.poses: Poses = poses.take(spec.frames) if spec.frames else poses
        self.building = world_building(spec.world)
        # a building: one world per storey, each frame drawn in its floor's (sim_worlds.drive.building)
        levels = [None] if self.building is None else [fp.level for fp in self.building.floors]
        self.clutter_by_floor = spec.clutter_by_floor()
        self.storeys = {
            lv: get_world(
                spec.world, spec.world_seed, spec.objects + self.clutter_by_floor[lv], spec.quality, spec.details, lv,
                spec.people,
            )
            for lv in levels
        }  # fmt: skip
        from ..build.world import get_rig

        self.rig = get_rig(spec.rig)
        for w in self.storeys.values():
            w.set_rig(self.rig)
        # with clutter, doors stand open or shut anew each tour; else every door is shut
        self.doors_open = {
            lv: open_doors(w.n_doors, spec.seed, lv) if spec.clutter else np.zeros(w.n_doors, bool)
            for lv, w in self.storeys.items()
        }
        first = None if self.poses.level is None else int(self.poses.level[0])
        self.world = self.storeys[first]
        self._first = first
        from .masks import GRID_SAMPLE

        g = GRID_SAMPLE
        self._grid = spec.truth == "grid" and spec.width % g == 0 and spec.height % g == 0
        self._renderers: dict = {}
        self.renderer, self.truth_renderer = self._renderers_of(first)
        self.camera = Camera(get_camera(spec.camera), spec.seed)
        self.crowds = {  # each storey's people (a building's floors each have their own)
            lv: Crowd.of(w.plan, walkers(w.plan, spec.people, spec.seed, lv)) for lv, w in self.storeys.items()
        }
        self._seconds_per_frame = 1.0 / (spec.frames_per_metre * ROBOT_SPEED)

    def _place_people(self, w, crowd: Crowd, i: int, x: float, y: float) -> None:
        """This tour's walkers of storey ``w`` (its ``crowd``) where they are at frame ``i`` (the camera at
        ``(x, y)``), dressed as this tour dresses them."""
        xy, shown = crowd.at(i * self._seconds_per_frame, (x, y))
        w.set_people(xy, shown, None if w.people_owner is self else crowd.rgba)
        w.people_owner = self

    def _renderers_of(self, level):
        """The frame renderer and the grid truth's renderer (or None) of a storey, made once."""
        if level not in self._renderers:
            from .masks import GRID_SAMPLE

            w, s = self.storeys[level], self.spec
            frames = FrameRenderer(w, s.width, s.height)
            self._renderers[level] = (frames, frames.sampled(GRID_SAMPLE) if self._grid else None)
        return self._renderers[level]

    def __len__(self) -> int:
        return len(self.poses)

    def render(self, i: int, with_truth: bool = True) -> tuple[np.ndarray, dict, dict]:
        """``(frame, truth row, masks)`` of frame ``i``."""
        p = self.poses
        level = None if p.level is None else int(p.level[i])
        w = self.storeys[level]
        renderer, truth_renderer = self._renderers_of(level)
        x, y, yaw = float(p.x[i]), float(p.y[i]), float(p.yaw[i])
        if w.day is not self.day:
            w.set_day(self.day)
        if w.camera is not self.rig:  # storeys are shared between tours: this tour's camera
            w.set_rig(self.rig)
        if self.day.lamps_off or self.day.flicker:
            w.set_lamps(lamps_on(self.day, w.n_lamps, self.spec.seed, level, i))
        if len(self.crowds[level]):
            self._place_people(w, self.crowds[level], i, x, y)
        if w.doors_open is not self.doors_open[level]:
            w.set_doors(self.doors_open[level])
        if p.lift is not None:
            w.set_lift(float(p.lift[i]))
            w.set_stairs(float(p.stairs[i]))
        w.set_camera(x, y, yaw, 0.0 if p.z is None else float(p.z[i]))
        frame = self.camera.apply(renderer.rgb(), i)
        rx, ry = float(p.route_x[i]), float(p.route_y[i])
        hallway, stretch, place = w.layout.place(rx, ry)
        visible, masks = [], {}
        if with_truth:
            from .masks import frame_masks, grid_frame_masks

            if truth_renderer is not None:
                visible, masks = grid_frame_masks(w, truth_renderer, x, y, yaw)
            else:
                visible, masks = frame_masks(w, renderer, x, y, yaw)
        truth = truth_row(
            frame=i,
            world=self.spec.world,
            floor=w.plan.level,
            place=place,
            hallway=hallway,
            stretch=stretch,
            x=round(x, 4),
            y=round(y, 4),
            yaw=round(yaw, 5),
            distance=round(float(p.distance[i]), 4),
            turning=int(p.turning[i]),
            day=self.spec.day,
            objects=visible,
            masks=masks,
        )
        return frame, truth, masks

    def adopt_renderers(self, old: TourGenerator) -> None:
        """Take over ``old``'s renderers (its worlds' render contexts) when it renders the same worlds at
        the same size; ``old`` must not render afterwards."""
        same = old.storeys == self.storeys and (old.spec.width, old.spec.height) == (self.spec.width, self.spec.height)
        if not same or old._grid != self._grid:
            return
        self.close()
        self._renderers, old._renderers = old._renderers, {}
        self.renderer, self.truth_renderer = self._renderers_of(self._first)

    def close(self) -> None:
        for frame_r, truth_r in self._renderers.values():
            frame_r.close()
            if truth_r is not None:
                truth_r.close()
        self._renderers = {}


def write_tour(spec: TourSpec, out: str | os.PathLike, resume: bool = False, progress: bool = True) -> Path:
    """Render the tour ``spec`` into the directory ``out`` (which must not exist, unless resuming).

    Returns the directory. An interrupted write is continued by calling again with ``resume=True``.
    """
    gen = TourGenerator(spec)  # the world and the drive, before anything is written
    n = len(gen)
    if spec.frames is not None and spec.frames > n:
        gen.close()
        raise SpecError(
            f"TourSpec.frames is {spec.frames} but the {spec.route!r} route of {spec.world!r} has {n} frames at "
            f"{spec.frames_per_metre:.3g} frames per metre; ask for at most {n}, or omit it for the whole route"
        )
    try:
        from ..render.backend import ensure_backend

        ensure_backend()  # no directory for a tour that cannot be rendered here
        writer = TourWriter(out, spec.to_json(), _grid(spec), resume)
    except BaseException:
        gen.close()
        raise
    from tqdm.auto import tqdm

    bar = tqdm(total=n, initial=len(writer), desc=f"tour {spec.world}/{spec.day}", unit="frame", disable=not progress)
    try:
        for i in range(len(writer), n):
            frame, truth, masks = gen.render(i, with_truth=spec.masks)
            writer.add(frame, truth, masks)
            bar.update(1)
    except BaseException:
        writer.drain()  # what was rendered is on disk for a resume; the first error is the one raised
        raise
    finally:
        bar.close()
        gen.close()
    return writer.close(_tour_meta(gen))


def _tour_meta(gen: TourGenerator) -> dict:
    """``meta.json`` of a written tour: the spec, the floor and its camera, hallways and materials;
    where clutter stood and which doors were open; a building's every floor."""
    spec = gen.spec
    meta = {
        **spec.to_json(),
        "floor": gen.world.plan.level,
        "floor_name": gen.world.plan.name,
        "resolution": [spec.width, spec.height],
        "camera": _intrinsics(gen.world, spec.width, spec.height),  # replaces the spec's camera model name:
        "camera_model": spec.camera,  # so the name has a key of its own
        "hallways": [h.name for h in gen.world.plan.hallways],
        "materials": _materials(gen.world),
    }
    if any(gen.clutter_by_floor.values()):  # where this tour's clutter stood (ids as in the object masks)
        meta["clutter_objects"] = [
            _placement_json(o) | ({} if level is None else {"floor": level})
            for level, placed in gen.clutter_by_floor.items()
            for o in placed
        ]
    if gen.spec.clutter:
        meta["doors_open"] = [int(k) for k in np.flatnonzero(gen.doors_open[gen._first])]
        if gen.building is not None:  # the first floor's, above; every floor's here
            by_floor = {str(lv): [int(k) for k in np.flatnonzero(d)] for lv, d in gen.doors_open.items()}
            meta["doors_open_by_floor"] = by_floor
    if gen.building is not None:  # a building: every floor's hallways, and each floor's materials
        worlds = gen.storeys.values()
        meta["building"] = gen.building.name
        meta["floors"] = [w.plan.level for w in worlds]
        # the one-floor world each floor is (a tour of it drives the same floor)
        meta["floor_worlds"] = dict(zip(map(str, meta["floors"]), gen.building.floor_worlds))
        meta["hallways"] = list(dict.fromkeys(h.name for w in worlds for h in w.plan.hallways))
        meta["materials_by_floor"] = {str(w.plan.level): _materials(w) for w in worlds}
    return meta


def _placement_json(o: ObjectPlacement) -> dict:
    return {"kind": o.kind, "x": o.x, "y": o.y, "yaw": o.yaw, "object_id": o.object_id}


def _materials(world) -> list[str]:
    """The names of a world's materials, in the order ``material_grid`` indexes them."""
    return [world.model.material(i).name.removeprefix("mat_") for i in range(world.model.nmat)]


def _intrinsics(world, width: int, height: int) -> dict:
    from .truth import camera_intrinsics

    return camera_intrinsics(world, width, height)


def _grid(spec: TourSpec) -> tuple[int, int]:
    return ((spec.height - GRID_PATCH) // GRID_HOP + 1, (spec.width - GRID_PATCH) // GRID_HOP + 1)


# ---------------------------------------------------------------------------- reading
