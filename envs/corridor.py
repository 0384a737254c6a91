"""Gymnasium environments over the corridor world.

``CorridorTourEnv`` streams the frames of a scripted drive with exact ground truth in
``info``; ``CorridorNavEnv`` lets an agent drive. Both build each storey once per process,
create their rendering context lazily (on the first frame, never in ``__init__``), and use
only ``self.np_random`` after ``super().reset(seed=seed)``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sim_worlds import FrameRenderer, TourGenerator, TourSpec, get_world
from sim_worlds.drive.route import FEET
from sim_worlds.errors import SpecError
from sim_worlds.plan.objects import ObjectPlacement
from sim_worlds.tours.truth import truth_row

from . import navigation as nav

NAV_REWARDS = nav.NAV_REWARDS

__all__ = ["CorridorTourEnv", "CorridorNavEnv"]


def _objects(objects) -> tuple[ObjectPlacement, ...]:
    out = []
    for o in objects or ():
        if isinstance(o, ObjectPlacement):
            out.append(o)
        elif isinstance(o, dict):
            out.append(ObjectPlacement(**o))
        else:
            kind, x, y = o
            out.append(ObjectPlacement(kind, float(x), float(y)))
    return tuple(out)


class _Base(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        world: str,
        day: str,
        width: int,
        height: int,
        quality: str,
        objects,
        masks: bool,
        truth_in_obs: bool,
        render_mode: str | None,
        details: bool = True,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise SpecError(f"render_mode must be None or 'rgb_array'; got {render_mode!r}")
        self.render_mode = render_mode
        # validates world, day, size and objects now, without building anything
        from sim_worlds import world_building, world_floor

        building = world_building(world) if isinstance(world, str) else None
        self._spec = TourSpec(
            world=world,
            day=day,
            width=width,
            height=height,
            quality=quality,
            objects=_objects(objects),
            frames=1,
            details=details,
            **({"route": sorted(building.routes)[0]} if building is not None else {}),
        )
        self.masks = bool(masks)
        self.truth_in_obs = bool(truth_in_obs)
        # a building of several floors: every storey (with its lifts); else the one floor
        self._building = world_building(world)
        self._plans = list(self._building.storeys()) if self._building is not None else [world_floor(world)]
        self._plan = self._plans[0]
        names = [n for p in self._plans for n in [h.name for h in p.hallways] + [r.name for r in p.rooms]]
        self.hallways = list(dict.fromkeys(names))  # a lift's car is one name on every floor
        frame_space = spaces.Box(0, 255, (height, width, 3), np.uint8)
        lo, hi = nav.floor_bounds(self._plans)
        if self.truth_in_obs:
            self.observation_space = spaces.Dict(
                {
                    "frame": frame_space,
                    "hallway": spaces.Discrete(len(self.hallways)),
                    "pose": spaces.Box(
                        np.array([lo[0], lo[1], -np.pi], np.float32),
                        np.array([hi[0], hi[1], np.pi], np.float32),
                        (3,),
                        np.float32,
                    ),
                }
            )
        else:
            self.observation_space = frame_space
        self._frame: np.ndarray | None = None
        self._closed = False

    def _obs(self, frame: np.ndarray, truth: dict) -> Any:
        frame = frame.copy()  # never share memory between steps
        if not self.truth_in_obs:
            return frame
        return {
            "frame": frame,
            "hallway": self.hallways.index(truth["hallway"]) if truth["hallway"] in self.hallways else 0,
            "pose": np.array([truth["x"], truth["y"], truth["yaw"]], np.float32),
        }

    @property
    def tour_spec(self) -> TourSpec:
        """The scripted tour of this environment's world, day, objects, frame size and quality (the whole
        route; what :func:`envs.fit_location_model` trains on)."""
        return dataclasses.replace(self._spec, frames=None, masks=False)

    def render(self):
        return None if self._frame is None else self._frame.copy()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._close_renderer()

    def _close_renderer(self) -> None:  # pragma: no cover - overridden
        pass


class CorridorTourEnv(_Base):
    """The scripted drive of one tour; an episode is the whole tour.

    **The action does nothing here**: the robot follows its scripted route at a steady speed
    with seeded wobble; the action space is ``Discrete(1)`` so any agent can step it. Each
    step returns the next frame, reward 0, and ``terminated`` on the tour's last frame.
    ``info`` holds the frame's ground truth (world, floor, hallway, stretch, pose, day,
    visible objects; with ``masks=True`` also pixel and patch-grid masks).

    Parameters
    ----------
    world, day, route : names (see ``sim_worlds.list_worlds()``, ``list_days()``)
    width, height : frame size (default 720×480, the thesis's)
    quality : "fast" (the thesis's picture), "quality" (MSAA) or "rl" (no floor mirror, 20 m draw
        distance, fewer lights: about 3x the steps/s at 64x64)
    objects : novel objects, as ``ObjectPlacement`` or ``(kind, x, y)``
    frames_per_metre : drive speed (default 1 frame per foot)
    max_frames : cut tours to this many frames
    masks : put masks in ``info`` (costs one segmentation render per step)
    truth_in_obs : observation is a ``Dict`` with the hallway index and pose beside the frame
    details : the building with its fittings (doors, boards, signs, vents: ``sim_worlds.plan.fittings``; the
        default); False: the plain world of painted walls and tiles
    """

    def __init__(
        self,
        world: str = "thesis_floor3",
        day: str = "sunny",
        route: str = "loop",
        width: int = 720,
        height: int = 480,
        quality: str = "fast",
        objects=(),
        frames_per_metre: float = 1 / FEET,
        max_frames: int | None = None,
        masks: bool = False,
        truth_in_obs: bool = False,
        render_mode: str | None = None,
        details: bool = True,
    ) -> None:
        super().__init__(world, day, width, height, quality, objects, masks, truth_in_obs, render_mode, details)
        routes = self._building.routes if self._building is not None else self._plan.routes
        if route not in routes:
            raise SpecError(f"unknown route {route!r} on {world!r}; choose one of {sorted(routes)}")
        self._kw = dict(
            world=world,
            day=day,
            route=route,
            width=width,
            height=height,
            quality=quality,
            objects=self._spec.objects,
            frames_per_metre=frames_per_metre,
            details=self._spec.details,
        )
        if max_frames is not None and (
            isinstance(max_frames, bool) or not isinstance(max_frames, (int, np.integer)) or max_frames < 1
        ):
            raise SpecError(f"CorridorTourEnv: max_frames must be None or an int >= 1; got {max_frames!r}")
        if isinstance(frames_per_metre, bool) or not isinstance(frames_per_metre, (int, float)):
            raise SpecError(f"CorridorTourEnv: frames_per_metre must be a number; got {frames_per_metre!r}")
        if not (np.isfinite(frames_per_metre) and 0 < frames_per_metre <= 100):
            raise SpecError(f"CorridorTourEnv: frames_per_metre must be in (0, 100]; got {frames_per_metre!r}")
        self.max_frames = max_frames
        self.action_space = spaces.Discrete(1)
        self._gen: TourGenerator | None = None
        self._i = 0
        self._tour_seed: int | None = None

    @property
    def tour_spec(self) -> TourSpec:
        """The scripted tour this environment drives (its route, frame rate, size and quality; the whole route)."""
        return TourSpec(frames=None, masks=False, **self._kw)

    def _generator(self, tour_seed: int) -> TourGenerator:
        spec = TourSpec(seed=tour_seed, frames=self.max_frames, **self._kw)
        if self._gen is not None and self._gen.spec == spec:
            return self._gen
        old = self._gen
        gen = TourGenerator(spec)
        if old is not None:
            gen.adopt_renderers(old)  # same world, same size: keep the GL contexts
        self._gen = gen
        return gen

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._tour_seed = int(self.np_random.integers(0, 2**31 - 1))
        gen = self._generator(self._tour_seed)
        self._i = 0
        frame, truth, masks = gen.render(0, with_truth=self.masks)
        self._frame = frame
        return self._obs(frame, truth), self._info(truth, masks, gen)

    def _info(self, truth: dict, masks: dict, gen: TourGenerator) -> dict:
        info = dict(truth)
        info["n_frames"] = len(gen)
        if self.masks:
            info["masks"] = masks
        return info

    def step(self, action):
        if self._gen is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise SpecError(f"action must be in {self.action_space}; got {action!r}")
        n = len(self._gen)
        if self._i >= n - 1:
            raise RuntimeError("the tour is over (terminated); call reset()")
        self._i += 1
        frame, truth, masks = self._gen.render(self._i, with_truth=self.masks)
        self._frame = frame
        return self._obs(frame, truth), 0.0, self._i >= n - 1, False, self._info(truth, masks, self._gen)

    def _close_renderer(self) -> None:
        if self._gen is not None:
            self._gen.close()

    def __getstate__(self):
        d = self.__dict__.copy()
        d["_gen"] = None
        d["_restore"] = (self._tour_seed, self._i)
        return d

    def __setstate__(self, d):
        restore = d.pop("_restore")
        self.__dict__.update(d)
        if restore[0] is not None:
            self._generator(restore[0])
            self._i = restore[1]


class CorridorNavEnv(_Base):
    """The agent drives the robot; the goal is to reach a hallway.

    Actions (``Discrete(3)``): 0 forward one step (``step_m``, default 1 ft), 1 turn left
    (``turn_deg``, default 15°), 2 turn right. With ``continuous=True``: ``Box(-1, 1, (2,))``,
    forward speed (negative: stay) times ``step_m`` and turn rate times ``turn_deg``
    (positive: left). Walls stop the robot. The observation is a ``Dict`` with the frame and
    the goal hallway's index. Reward: +1 on reaching the goal hallway (terminated), −0.01 per
    step; truncated after ``max_steps``. ``details``: the building with its fittings (the default).

    On a building of several floors (``world="thesis_building"``, ``procedural-SEED-buildingN``)
    the lifts are part of the world: a fourth action (``Discrete(4)``; continuous: a third
    component > 0) rides the lift to the next floor up, from the top floor to the lowest, when
    the robot stands in its car, and does nothing elsewhere. The ride takes one step; the car's
    doors stand open. Goals are hallways on any floor (their names are unique in a building);
    an episode starts on a random floor, and ``info["floor"]`` says which one it is on.
    Stairwells stay shut to the agent (their doors closed, their shafts not entered).

    The task, for agents that cannot learn from the sparse reward alone: ``reward="progress"`` adds
    0.1 per metre gained towards the goal hallway through free space (lost: the same, negative; a
    potential, so it sums to the start's distance and never changes the best policy);
    ``goal_within=M`` starts each episode at most ``M`` metres from the goal (a curriculum: raise it);
    ``ahead=True`` observes the free distance straight ahead, up to 5 m (``obs["ahead"]``).
    ``info["goal_distance"]`` is that distance to the goal (to a lift's car when the goal is on
    another floor).
    """

    def __init__(
        self,
        world: str = "thesis_floor3",
        day: str = "sunny",
        width: int = 720,
        height: int = 480,
        quality: str = "fast",
        objects=(),
        continuous: bool = False,
        step_m: float = FEET,
        turn_deg: float = 15.0,
        max_steps: int = 500,
        goal: str | None = None,
        masks: bool = False,
        truth_in_obs: bool = False,
        render_mode: str | None = None,
        details: bool = True,
        reward: str = "sparse",
        goal_within: float | None = None,
        ahead: bool = False,
    ) -> None:
        super().__init__(world, day, width, height, quality, objects, masks, truth_in_obs, render_mode, details)
        self._task(reward, goal_within, ahead)
        loop = [h.name for p in self._plans for h in p.hallways if h.name in nav.route_hallways(p)]
        self.floors = [p.level for p in self._plans]
        self._lifts = self._building is not None and bool(self._building.lifts)
        if goal is not None and goal not in self.hallways:
            raise SpecError(f"unknown goal hallway {goal!r}; choose one of {self.hallways}")
        self.goal_fixed = goal
        self._goal_choices = loop or self.hallways
        self.continuous = bool(continuous)
        n = 3 if self._lifts else 2  # a building: one more, the lift ride
        self.action_space = spaces.Box(-1.0, 1.0, (n,), np.float32) if self.continuous else spaces.Discrete(n + 1)
        base = self.observation_space
        if isinstance(base, spaces.Dict):
            self.observation_space = spaces.Dict({**base.spaces, "goal": spaces.Discrete(len(self.hallways))})
        else:
            self.observation_space = spaces.Dict({"frame": base, "goal": spaces.Discrete(len(self.hallways))})
        if self.ahead:
            ahead_space = spaces.Box(0.0, nav.AHEAD_M, (1,), np.float32)
            self.observation_space = spaces.Dict({**self.observation_space.spaces, "ahead": ahead_space})
        for name, v in (("step_m", step_m), ("turn_deg", turn_deg)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                raise SpecError(f"CorridorNavEnv: {name} must be a finite number > 0; got {v!r}")
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
            raise SpecError(f"CorridorNavEnv: max_steps must be an int >= 1; got {max_steps!r}")
        self.step_m, self.turn = float(step_m), np.deg2rad(turn_deg)
        self.max_steps = int(max_steps)
        self._worlds: dict = {}  # level (None: a one-floor world) -> (world, renderer)
        self._level = None if self._building is None else self.floors[0]
        self._pose = None
        self._goal = 0
        self._steps = 0

    def _task(self, reward: str, goal_within: float | None, ahead: bool) -> None:
        """The reward, the reach of the goals and the wall-ahead cue (checked by :func:`navigation.check_task`)."""
        self.reward_kind, self.goal_within, self.ahead = nav.check_task(reward, goal_within, ahead)
        self._fields: dict = {}  # (level, goal) -> metres to the goal through free space

    def goal_distance(self) -> float:
        """Metres from the robot to the goal hallway through free space on this floor (to a lift's car
        when the goal is on another floor); ``inf`` when it cannot be reached."""
        return self._distance(*self._pose[:2], self.hallways[self._goal])

    def _distance(self, x: float, y: float, goal: str) -> float:
        lay = self._ensure().layout
        key = (self._level, goal)
        if key not in self._fields:
            self._fields[key] = nav.distance_field(lay, nav.target_cells(lay, goal))
        return nav.distance_at(lay, self._fields[key], x, y)

    def _start(self, w, rng, goal: str | None) -> tuple[float, float, float, str]:
        """A start pose (:func:`navigation.start_pose`), the goal drawn from the loop's hallways unless given."""
        pick = (
            (lambda: goal)
            if goal is not None
            else (lambda: self._goal_choices[int(rng.integers(0, len(self._goal_choices)))])
        )
        return nav.start_pose(w.plan, w.layout, rng, pick, self._distance, self.goal_within)

    def _ensure(self):
        """The world (and its renderer) of the floor the robot is on, built once."""
        if self._level not in self._worlds:
            s = self._spec
            w = get_world(s.world, s.world_seed, s.objects, s.quality, s.details, self._level)
            self._worlds[self._level] = (w, FrameRenderer(w, s.width, s.height))
            from sim_worlds import get_day

            self._day = get_day(s.day)
        return self._worlds[self._level][0]

    @property
    def _renderer(self) -> FrameRenderer | None:
        return self._worlds[self._level][1] if self._level in self._worlds else None

    def _render(self):
        w = self._ensure()
        if w.day is not self._day:
            w.set_day(self._day)
        if self._day.lamps_off or self._day.flicker:
            from sim_worlds.tours.generator import lamps_on

            w.set_lamps(lamps_on(self._day, w.n_lamps, self._lamp_seed, self._level, self._steps))
        x, y, yaw = self._pose
        if w.lift_doors:
            w.set_lift(1.0)
        w.set_camera(x, y, yaw)
        frame = self._renderer.rgb()
        hallway, stretch, place = w.layout.place(x, y)
        visible, masks = [], None
        if self.masks:
            from sim_worlds.tours.masks import frame_masks

            visible, masks = frame_masks(w, self._renderer, x, y, yaw)
        truth = truth_row(
            world=self._spec.world,
            floor=w.plan.level,
            hallway=hallway,
            stretch=stretch,
            x=x,
            y=y,
            yaw=yaw,
            day=self._spec.day,
            objects=visible,
            masks=masks,
            place=place,
        )
        truth["goal"] = self.hallways[self._goal]
        if masks is not None:
            truth["masks"] = masks
        self._frame = frame
        return frame, truth

    def _obs_nav(self, frame, truth):
        obs = self._obs(frame, truth)
        if not isinstance(obs, dict):
            obs = {"frame": obs}
        obs["goal"] = self._goal
        if self.ahead:
            x, y, yaw = self._pose
            obs["ahead"] = np.array([nav.free_ahead(self._ensure().layout, x, y, yaw, nav.AHEAD_M)], np.float32)
        truth["goal_distance"] = self.goal_distance()
        return obs

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        w = self._ensure()
        rng = self.np_random
        goal = (options or {}).get("goal", self.goal_fixed)
        if self._building is not None:  # start on a random floor
            self._level = self.floors[int(rng.integers(0, len(self.floors)))]
            w = self._ensure()
        # start on the loop's centre line, facing along it, in a hallway other than the goal
        x, y, yaw, g = self._start(w, rng, goal)
        if g not in self.hallways:
            raise SpecError(f"unknown goal hallway {g!r}; choose one of {self.hallways}")
        self._goal = self.hallways.index(g)
        self._pose = (float(x), float(y), (yaw + np.pi) % (2 * np.pi) - np.pi)
        self._steps = 0
        if self._day.lamps_off or self._day.flicker:  # at night: which lamps are off, drawn for this episode
            self._lamp_seed = int(rng.integers(0, 2**31 - 1))
        frame, truth = self._render()
        return self._obs_nav(frame, truth), truth

    def step(self, action):
        if self._pose is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(np.asarray(action, np.float32) if self.continuous else action):
            raise SpecError(f"action must be in {self.action_space}; got {action!r}")
        x, y, yaw = self._pose
        level, before = self._level, self.goal_distance()
        if self.continuous:
            fwd, turn = float(action[0]), float(action[1])
            yaw += turn * self.turn
            dist = max(fwd, 0.0) * self.step_m
            ride = self._lifts and float(action[2]) > 0
        else:
            a = int(action)
            dist = self.step_m if a == 0 else 0.0
            yaw += self.turn if a == 1 else (-self.turn if a == 2 else 0.0)
            ride = a == 3
        if ride and self._ensure().in_lift(x, y):  # to the next floor up (from the top: the lowest)
            self._level = self.floors[(self.floors.index(self._level) + 1) % len(self.floors)]
            dist = 0.0
        nx, ny = x + np.cos(yaw) * dist, y + np.sin(yaw) * dist
        lay = self._ensure().layout
        if dist > 0 and lay.is_free(nx, ny, radius=0.3) and lay.place_kind(nx, ny) != "stairs":
            x, y = float(nx), float(ny)
        self._pose = (x, y, float((yaw + np.pi) % (2 * np.pi) - np.pi))
        self._steps += 1
        frame, truth = self._render()
        reached = truth["hallway"] == self.hallways[self._goal]
        reward = (1.0 if reached else 0.0) - 0.01
        after = self.goal_distance()
        if self.reward_kind == "progress" and self._level == level and np.isfinite(before) and np.isfinite(after):
            reward += nav.PROGRESS_PER_M * (before - after)  # shaping by a potential: it sums to the start's distance
        truncated = (not reached) and self._steps >= self.max_steps
        return self._obs_nav(frame, truth), reward, reached, truncated, truth

    def _close_renderer(self) -> None:
        for _, r in self._worlds.values():
            r.close()

    def __getstate__(self):
        d = self.__dict__.copy()
        d["_worlds"] = {}
        return d
