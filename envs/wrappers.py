"""Wrappers: the hdloc recogniser as an observation for RL agents, and recording of episodes
in the sim_worlds tour format."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hdloc.errors import InputError
from sim_worlds.drive.route import FEET
from sim_worlds.tours.truth import truth_row

__all__ = ["LocationObservation", "RecordTour"]


def _frame_space(space: gym.Space) -> tuple[spaces.Box, str | None]:
    """The RGB frame space inside ``space`` and its key (None when the space is the frame)."""

    def is_rgb(s):
        return isinstance(s, spaces.Box) and s.dtype == np.uint8 and len(s.shape) == 3 and s.shape[2] == 3

    if is_rgb(space):
        return space, None
    if isinstance(space, spaces.Dict) and "frame" in space.spaces and is_rgb(space.spaces["frame"]):
        return space.spaces["frame"], "frame"
    raise InputError(
        "the wrapped environment's observations must be RGB frames (Box (H, W, 3) uint8, or a Dict with such a "
        f"'frame'); got {space}"
    )


def _check_monitor(novelty, model, h: int, w: int) -> None:
    """A NoveltyMonitor fit for this environment: frames of its size, and its own model when it learns."""
    if tuple(novelty.model.frame_shape_) != (h, w):
        raise InputError(
            "the novelty monitor's model was trained on "
            f"{novelty.model.frame_shape_[1]}x{novelty.model.frame_shape_[0]} frames but the environment "
            f"renders {w}x{h}"
        )
    if novelty.model is model and novelty.learn:
        raise InputError(
            "the novelty monitor learns (it adds regions and percepts to its model): give it its own copy of "
            "the model (copy.deepcopy), or learn=False"
        )


class LocationObservation(gym.ObservationWrapper):
    """Runs the hdloc recogniser on every frame and observes what it says.

    The observation is a ``Dict``:

    - ``distances`` — ``A_j`` for the J regions (float32, eq. 4.5);
    - ``region`` — the recognised region in ``[0, J)``, or ``J`` for "novel region" (when the
      best ``A_j`` stays above the model's novelty threshold for ``novel_frames`` frames);
    - ``novel_fraction`` — fraction of patches farther than the model's novelty threshold
      (eq. 5.6) from their percept: a cue for novel objects;
    - ``labels`` — the percept label grid (int32);
    - ``frame`` — the frame itself, when ``include_frame=True``;
    - ``reflections`` — fraction of cells judged reflections of distant lights, when
      ``reflections=True`` (those cells are then left out of ``distances`` and the region);
    - with the model's place memory (``LocationModel.fit_places``): ``place_region`` (the region of
      the matched remembered frame) and ``place_confidence``; when that memory remembers poses
      (``envs.fit_location_model``'s does), ``place_pose`` — where the matched frame was taken:
      x, y (metres) and the cosine and sine of its heading;
    - with ``novelty`` (an :class:`hdloc.NoveltyMonitor` for frames of this size): ``place_distance``
      (L1 to the nearest remembered frame, 0–2), ``novel_region`` (1 while the monitor has a novel
      region open) and ``novel_objects`` (the fraction of cells in novel objects it reports) — cues
      for curiosity; the monitor learns across episodes when its ``learn`` is on (a novel region
      open at the end of an episode is learned on ``reset``), so it needs its own copy of the model;
    - and the wrapped observation's other keys (a goal, say), unchanged.

    Streaming state (the novel-region counter, temporal smoothing) is reset on ``reset``. With
    ``odometry`` the place filter is told each action's motion (a step forward, a turn; a ride in a
    lift: nothing), as a robot's wheel odometry would: its ``PlaceConfig(sequence="poses")`` then
    follows the agent far better (``benchmarks/bench_rl.py --cues``); it knows the action, not
    whether a step was blocked.
    """

    def __init__(
        self,
        env: gym.Env,
        model,
        include_frame: bool = False,
        novel_frames: int = 25,
        reflections: bool = False,
        frames_per_metre: float = 1 / FEET,
        novelty=None,
        odometry: bool = False,
    ) -> None:
        super().__init__(env)
        frame_space, self._key = _frame_space(env.observation_space)
        h, w = frame_space.shape[:2]
        from hdloc._core.validation import check_frame_size
        from hdloc.novelty import NovelRegionDetector

        check_frame_size((h, w), model.frame_shape_, "the environment's frame")
        self.model = model
        self.include_frame = bool(include_frame)
        self.novel_frames = int(novel_frames)
        self.reflections = bool(reflections)
        self.novelty = novelty
        self.odometry, self._motion = bool(odometry), None
        if novelty is not None:
            _check_monitor(novelty, model, h, w)
        self._cells = float(np.prod(model.config.features.grid_shape(h, w)))
        self.places = getattr(model, "places_", None)  # recognition by remembered frames (LocationModel.fit_places)
        poses = None if self.places is None else getattr(self.places, "poses_", None)
        self._poses = None if poses is None or poses.shape[1] < 3 or np.isnan(poses).all() else poses
        self.observation_space = self._spaces(env, frame_space)
        self._stream = model.stream(reflections=self.reflections, frames_per_metre=frames_per_metre)
        # "novel region": the best A_j over the model's region threshold for novel_frames frames in a row
        # (Costello (2011), Ch. V §IV.B, criteria (a) and (b) read strictly; (c) off)
        thr = model.region_threshold_
        self._regions = (
            NovelRegionDetector(thr, self.novel_frames, max_dominance=1.0, min_fraction=1.0)
            if thr is not None and np.isfinite(thr) and np.isfinite(model.novelty_threshold_ or np.nan)
            else None
        )

    def _spaces(self, env: gym.Env, frame_space: spaces.Box) -> spaces.Dict:
        model = self.model
        j = model.n_regions
        grid = model.config.features.grid_shape(*frame_space.shape[:2])
        per_term = 1 if model.config.recognition.normalize_by_present else model.n_percepts
        sp = {
            "distances": spaces.Box(0.0, np.float32(np.sqrt(2.0) * per_term), (j,), np.float32),  # eq. 4.5's terms ≤ √2
            "region": spaces.Discrete(j + 1),
            "novel_fraction": spaces.Box(0.0, 1.0, (1,), np.float32),
            "labels": spaces.Box(0, model.n_percepts - 1, grid, np.int32),
        }
        if self.include_frame:
            sp["frame"] = frame_space
        if self.reflections:
            sp["reflections"] = spaces.Box(0.0, 1.0, (1,), np.float32)
        if self.novelty is not None:
            sp["place_distance"] = spaces.Box(0.0, 2.0, (1,), np.float32)
            sp["novel_region"] = spaces.Box(0.0, 1.0, (1,), np.float32)
            sp["novel_objects"] = spaces.Box(0.0, 1.0, (1,), np.float32)
        if self.places is not None:
            sp["place_region"] = spaces.Discrete(int(self.places.labels_.max()) + 1)
            sp["place_confidence"] = spaces.Box(0.0, 1.0, (1,), np.float32)
            if self._poses is not None:  # where the matched remembered frame was taken: x, y, cos, sin of yaw
                lo, hi = np.nanmin(self._poses[:, :2], 0), np.nanmax(self._poses[:, :2], 0)
                sp["place_pose"] = spaces.Box(
                    np.r_[lo, -1.0, -1.0].astype(np.float32), np.r_[hi, 1.0, 1.0].astype(np.float32), (4,), np.float32
                )
        if isinstance(env.observation_space, spaces.Dict):
            sp.update({k: s for k, s in env.observation_space.spaces.items() if k != "frame"})
        return spaces.Dict(sp)

    def _place_pose(self, frame: int) -> np.ndarray:
        """The matched remembered frame's pose as x, y, cos and sin of its heading (a frame of a tour
        remembered without poses: the space's centre, facing nowhere)."""
        x, y, yaw = self._poses[frame, :3]
        space = self.observation_space["place_pose"]
        if not np.isfinite([x, y, yaw]).all():
            return ((space.low + space.high) / 2).astype(np.float32) * np.array([1, 1, 0, 0], np.float32)
        return np.clip(np.array([x, y, np.cos(yaw), np.sin(yaw)], np.float32), space.low, space.high)

    def step(self, action):
        self._motion = self._action_motion(action) if self.odometry else None
        return super().step(action)

    def _action_motion(self, action) -> tuple[float, float] | None:
        """What ``action`` asks of a corridor environment: (forward metres, left turn in radians)."""
        env = self.env.unwrapped
        step, turn = getattr(env, "step_m", None), getattr(env, "turn", None)
        if step is None or turn is None:
            return None
        if getattr(env, "continuous", False):
            a = np.asarray(action, np.float64)
            return None if a.size > 2 and a[2] > 0 else (max(float(a[0]), 0.0) * step, float(a[1]) * turn)
        return {0: (step, 0.0), 1: (0.0, turn), 2: (0.0, -turn)}.get(int(action))  # 3, a lift ride: unknown

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._motion = None
        self._stream.reset()
        if self._regions is not None:
            self._regions.reset()
        if self.novelty is not None:
            self.novelty.finish()  # a novel region open when the last episode ended is learned
            self.novelty.reset()
        return super().reset(seed=seed, options=options)

    def observation(self, observation: Any) -> dict:
        frame = np.ascontiguousarray(observation if self._key is None else observation[self._key])
        res = self._stream.step(frame, self._motion)
        region, novel = res.region, 0.0
        if self._regions is not None:
            novel = float(np.mean(res.patch_distances > self.model.novelty_threshold_))
            self._regions.step(res)
            if self._regions.active is not None:
                region = self.model.n_regions
        out = {
            "distances": res.distances.astype(np.float32),
            "region": int(region),
            "novel_fraction": np.array([novel], np.float32),
            "labels": res.labels.astype(np.int32).copy(),
        }
        if self.include_frame:
            out["frame"] = np.array(frame, copy=True)
        if self.reflections:
            out["reflections"] = np.array([float(res.reflection_cells.mean())], np.float32)
        if self.places is not None:
            out["place_region"] = int(res.place.label)
            out["place_confidence"] = np.array([min(max(res.place.confidence, 0.0), 1.0)], np.float32)
            if self._poses is not None:
                out["place_pose"] = self._place_pose(res.place.frame)
        if self.novelty is not None:
            s = self.novelty.step(frame)
            out["place_distance"] = np.array([min(max(s.match.distance, 0.0), 2.0)], np.float32)
            out["novel_region"] = np.array([float(s.in_novel_region)], np.float32)
            out["novel_objects"] = np.array([min(sum(o.n_cells for o in s.objects) / self._cells, 1.0)], np.float32)
        if isinstance(observation, dict):
            for k, v in observation.items():
                if k != "frame":
                    out[k] = v
        return out


class RecordTour(gym.Wrapper):
    """Writes every episode in the sim_worlds tour format, ``directory/episode_NNNN/``, so that
    any episode (an agent's too) can be evaluated later. Ground truth comes from ``info``
    (the fields sim_worlds gives); an episode is finished when it ends or on ``close``."""

    def __init__(self, env: gym.Env, directory: str | Path) -> None:
        super().__init__(env)
        _frame_space(env.observation_space)
        self.directory = Path(directory)
        if self.directory.exists() and any(self.directory.iterdir()):
            raise FileExistsError(f"{self.directory} exists and is not empty; choose another directory")
        self._writer = None
        self._episode = -1
        self._info0: dict = {}

    def _frame(self, obs) -> np.ndarray:
        return obs if isinstance(obs, np.ndarray) else obs["frame"]

    def _add(self, obs, info) -> None:
        masks = info.get("masks")
        numbers = {k: info.get(k) or 0 for k in ("floor", "x", "y", "yaw", "distance", "turning")}
        truth = truth_row(
            **numbers,
            **{k: info.get(k, "") for k in ("world", "hallway", "stretch", "day")},
            objects=info.get("objects", ()),
            masks=masks,
        )
        self._writer.add(self._frame(obs), truth, masks)

    def _finish(self) -> None:
        if self._writer is not None and len(self._writer):
            h, w = self._frame_shape
            self._writer.close(
                {
                    "world": self._info0.get("world", ""),
                    "day": self._info0.get("day", ""),
                    "width": w,
                    "height": h,
                    "source": "RecordTour",
                    "episode": self._episode,
                }
            )
        self._writer = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        from sim_worlds.tours.generator import GRID_HOP, GRID_PATCH, TourWriter

        self._finish()
        obs, info = self.env.reset(seed=seed, options=options)
        self._episode += 1
        frame = self._frame(obs)
        self._frame_shape = frame.shape[:2]
        h, w = self._frame_shape
        grid = ((h - GRID_PATCH) // GRID_HOP + 1, (w - GRID_PATCH) // GRID_HOP + 1)
        self._writer = TourWriter(
            self.directory / f"episode_{self._episode:04d}", {"episode": self._episode, "seed": seed}, grid
        )
        self._info0 = info
        self._add(obs, info)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self._writer is not None:
            self._add(obs, info)
            if terminated or truncated:
                self._finish()
        return obs, reward, terminated, truncated, info

    def close(self) -> None:
        self._finish()
        super().close()
