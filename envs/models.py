"""A location model for an environment in one call: the scripted tour rendered at the environment's
frame size and quality, the thesis's model and the place memory trained on it, cached by spec."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path

import gymnasium as gym
import numpy as np

import hdloc
from hdloc.errors import InputError, InputTypeError
from sim_worlds import TourGenerator, TourSpec

__all__ = ["fit_location_model", "model_cache_dir"]

#: bump when what is trained for a spec changes, so cached models of the old recipe are not reused
RECIPE = 5  # 2: scripted poses; 3: views at other headings; 4: the pose filter; 5: grey frames by gradients


def model_cache_dir() -> Path:
    """Where :func:`fit_location_model` keeps its models: ``$HDLOC_CACHE/models``, else
    ``$XDG_CACHE_HOME/hdloc/models``, else ``~/.cache/hdloc/models``."""
    root = os.environ.get("HDLOC_CACHE")
    if root:
        return Path(root) / "models"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "hdloc" / "models"


def _tour_spec(env) -> tuple[TourSpec, tuple[float, float] | None]:
    """The environment's scripted tour, and the agent's step (m) and turn (degrees) when it steers."""
    if isinstance(env, str):
        env = gym.make(env)
    if not isinstance(env, gym.Env):
        raise InputTypeError(f"env must be an environment id or a Gymnasium environment; got {type(env).__name__}")
    spec = getattr(env.unwrapped, "tour_spec", None)
    if not isinstance(spec, TourSpec):
        raise InputError(f"fit_location_model needs an hdloc corridor environment; got {type(env.unwrapped).__name__}")
    turn = float(getattr(env.unwrapped, "turn", 0.0))
    return spec, ((float(env.unwrapped.step_m), float(np.rad2deg(turn))) if turn > 0 else None)


def fit_location_model(
    env,
    tours: int = 1,
    seed: int = 0,
    cache: bool | str | os.PathLike = True,
    progress: bool = False,
    headings: int | None = None,
) -> hdloc.LocationModel:
    """The thesis's model (and the place memory) for ``env``, ready for :class:`envs.LocationObservation`.

    ``env``: an environment (wrapped or not) or its id (``"hdloc/CorridorNav-v0"``). The environment's
    scripted tour — its world, day, objects, frame size and quality — is rendered with tour seeds
    ``seed, seed + 1, ...``; the model is trained on the first (``LocationConfig.for_tour``'s
    default, model seed ``seed``) with the place memory, and updated with the others (Costello
    (2011), Table 4-3). ``cache``: True keeps the model in :func:`model_cache_dir` under a hash of
    everything that decides it (so the second call loads it); a path keeps it there; False trains
    every time.

    ``headings``: the place memory also remembers the route's views at ``headings - 1`` other
    headings, evenly spaced round the circle, one pose a metre (``TourSpec.heading``; each a tour
    of its own, labelled by the region of the scripted frame it was taken beside). An agent that
    turns faces ways the scripted tour never looked, and a memory of the scripted views alone
    places it wrongly (``benchmarks/bench_rl.py --cues``). Default: 12 (every 30°) for an
    environment the agent steers, 1 for a scripted tour. With more than one heading the place
    memory's filter follows the remembered poses (``PlaceConfig(sequence="poses")``: from a frame to
    those within one and a half of the agent's step and turn, or of the views' spacing, whichever
    is larger), since a turn crosses from one heading's tour to another's and the agent may drive
    any way.
    """
    for name, v in (("tours", tours), ("seed", seed)):
        if isinstance(v, bool) or not isinstance(v, int) or v < (1 if name == "tours" else 0):
            raise InputError(f"fit_location_model: {name} must be an int >= {1 if name == 'tours' else 0}; got {v!r}")
    spec, moves = _tour_spec(env)
    headings = (12 if moves else 1) if headings is None else headings
    if isinstance(headings, bool) or not isinstance(headings, int) or not 1 <= headings <= 72:
        raise InputError(f"fit_location_model: headings must be an int in [1, 72]; got {headings!r}")
    places = None
    if headings > 1:  # one step or turn of the agent, or of the remembered views if they lie farther apart
        step, turn = moves or (0.0, 0.0)
        spacing = _stride(spec) / spec.frames_per_metre
        reach, turn = 1.5 * max(step, spacing), min(180.0, 1.5 * max(turn, 360.0 / headings))
        places = hdloc.PlaceConfig(sequence="poses", reach=reach, turn=turn)
    key = {"recipe": RECIPE, "tour": spec.to_json(), "tours": tours, "seed": seed, "headings": headings}
    key["places"] = None if places is None else places.to_dict()
    digest = hashlib.sha256(json.dumps(key, sort_keys=True, default=str).encode()).hexdigest()[:16]
    path = None
    if cache is not False:
        folder = model_cache_dir() if cache is True else Path(cache)
        path = folder / f"{spec.world}_{spec.width}x{spec.height}_{digest}.npz"
        if path.exists():
            return hdloc.load_model(path)
    model = _train(spec, tours, seed, progress, headings, places)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        model.save(path)
    return model


def _frames(spec: TourSpec, progress: bool, stride: int = 1) -> tuple[list, np.ndarray]:
    """The tour's frames (every ``stride``-th) and where each was taken: (x, y, yaw) rows."""
    gen = TourGenerator(spec)
    try:
        steps = range(0, len(gen), stride)
        if progress:
            from tqdm.auto import tqdm

            what = f"tour {spec.seed}" + (f" at {spec.heading:g} degrees" if spec.heading else "")
            steps = tqdm(steps, desc=f"rendering {what}", unit="frame")
        frames = [gen.render(i, False)[0] for i in steps]
        p = gen.poses
        return frames, np.stack([p.x, p.y, p.yaw], 1)[: len(gen) : stride]
    finally:
        gen.close()


def _stride(spec: TourSpec) -> int:
    """Frames of the scripted tour between two remembered views at another heading: about a metre."""
    return max(1, round(spec.frames_per_metre))


def _train(spec: TourSpec, tours: int, seed: int, progress: bool, headings: int, places) -> hdloc.LocationModel:
    first, poses = _frames(dataclasses.replace(spec, seed=seed), progress)
    cfg = hdloc.LocationConfig.for_tour(len(first), spec.width, spec.height)
    model = hdloc.train_location_model(first, cfg, seed=seed, progress=progress)
    model.fit_places(first, places, poses=poses)  # the place memory knows where each frame was taken
    stride = _stride(spec)
    regions = list(model.training_regions(len(first)))[::stride]
    for k in range(1, headings):
        turned = dataclasses.replace(spec, seed=seed, heading=(360.0 * k / headings + 180.0) % 360.0 - 180.0)
        frames, turned_poses = _frames(turned, progress, stride)
        model.places_.update(frames, regions[: len(frames)], poses=turned_poses)
    for k in range(1, tours):
        model.update(_frames(dataclasses.replace(spec, seed=seed + k), progress)[0], progress=progress)
    return model
