"""envs.fit_location_model: a model for an environment in one call, and what the wrapper reads from it."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from test_envs import SMALL, ReplayEnv

import envs
from envs import CorridorNavEnv, CorridorTourEnv, LocationObservation


@pytest.fixture(scope="module")
def nav_model():
    """The model of a steered CorridorNav at 64x48 with the route at 4 headings (not cached)."""
    nav = CorridorNavEnv(**SMALL, quality="rl")
    return nav, envs.fit_location_model(nav, cache=False, headings=4)


def test_fit_location_model_trains_once_then_loads(tmp_path):
    """A model for an environment in one call: the scripted tour at the env's size, with the place
    memory; the second call loads it from the cache; another seed is another model."""
    import hdloc

    env = CorridorTourEnv(**SMALL, quality="rl")
    model = envs.fit_location_model(env, cache=tmp_path)
    assert model.places_ is not None
    assert model.places_.frame_shape_[:2] == (48, 64) and len(model.places_.labels_) == len(model.frame_region_)
    assert len(model.frame_region_) > 500  # the whole scripted loop
    files = list(tmp_path.glob("*.npz"))
    assert len(files) == 1
    again = envs.fit_location_model(gym.wrappers.TimeLimit(env, 10), cache=tmp_path)  # a wrapped env: the same spec
    np.testing.assert_array_equal(again.local_means_, model.local_means_)
    assert list(tmp_path.glob("*.npz")) == files
    wrapped = LocationObservation(env, again)
    obs, _ = wrapped.reset(seed=0)
    assert wrapped.observation_space.contains(obs) and "place_region" in obs
    # the place memory knows the scripted tour's poses: the observation says where the matched frame was taken
    poses = again.places_.poses_
    assert poses.shape == (len(model.frame_region_), 3) and np.isfinite(poses).all()
    x, y, c, s_ = obs["place_pose"]  # one remembered frame's x, y and heading
    assert np.min(np.hypot(poses[:, 0] - x, poses[:, 1] - y) + np.abs(np.cos(poses[:, 2]) - c)) < 1e-4
    assert c * c + s_ * s_ == pytest.approx(1.0, abs=1e-5)
    other = envs.fit_location_model(CorridorTourEnv(**SMALL, quality="rl", day="cloudy"), cache=tmp_path)
    assert len(list(tmp_path.glob("*.npz"))) == 2 and other.info_ is not None
    with pytest.raises(hdloc.InputTypeError, match="environment id or a Gymnasium"):
        envs.fit_location_model(42)
    with pytest.raises(hdloc.InputError, match="hdloc corridor environment"):
        envs.fit_location_model(ReplayEnv([np.zeros((48, 64, 3), np.uint8)] * 3))
    with pytest.raises(hdloc.InputError, match="tours must be an int >= 1"):
        envs.fit_location_model(env, tours=0)
    with pytest.raises(hdloc.InputError, match="headings must be an int in"):
        envs.fit_location_model(env, headings=0)


def test_a_steered_environments_model_remembers_the_route_at_other_headings(nav_model):
    """An agent turns: the model of an environment it steers remembers the route's views at other
    headings too (one pose a metre, each labelled by the scripted frame beside it) and filters over
    the remembered poses, within one and a half of the agent's steps and turns; views taken facing
    those ways are placed where they were taken, which the scripted tour's memory alone cannot do."""
    import hdloc
    from sim_worlds import TourGenerator

    nav, model = nav_model
    places, n = model.places_, int(np.sum(model.places_.tour_ == 0))
    assert places.n_tours_ == 4 and places.config.sequence == "poses" and n == len(model.frame_region_)
    stride = round(nav.tour_spec.frames_per_metre)  # one remembered view a metre, 90 degrees apart: the wider
    assert places.config.reach == pytest.approx(1.5 * stride / nav.tour_spec.frames_per_metre)
    assert places.config.turn == pytest.approx(1.5 * 90.0)
    scripted = places.poses_[:n]
    # the scripted tour's memory alone (what headings=1 keeps), from the same descriptors
    alone = hdloc.PlaceRecognizer().fit_features(places.descriptors_[:n], (48, 64), places.labels_[:n], scripted)
    for k in (1, 2, 3):
        turned = places.poses_[places.tour_ == k]
        np.testing.assert_allclose(turned[:, :2], scripted[::stride, :2])
        turn = turned[:, 2] - scripted[::stride, 2]
        np.testing.assert_allclose(np.cos(turn), np.cos(k * np.pi / 2), atol=1e-6)
        np.testing.assert_allclose(np.sin(turn), np.sin(k * np.pi / 2), atol=1e-6)
        np.testing.assert_array_equal(places.labels_[places.tour_ == k], places.labels_[:n:stride])
    # another tour's views, facing back along the route: placed within 3 m by the model, not by the scripted
    # memory (facing a side wall, a view says less: 44 % against 8 % at these 64x48 frames)
    gen = TourGenerator(dataclasses.replace(nav.tour_spec, seed=3, heading=180.0))
    try:
        idx = range(5, len(gen), 25)
        views, where = [gen.render(i, False)[0] for i in idx], [(gen.poses.x[i], gen.poses.y[i]) for i in idx]
    finally:
        gen.close()

    def placed(memory):
        hits = [memory.poses_[memory.match([v])[0].frame, :2] for v in views]  # each view on its own
        return np.mean([np.hypot(*(h - w)) < 3 for h, w in zip(hits, where)])

    assert placed(places) >= 0.7 and placed(alone) <= placed(places) - 0.5


def test_odometry_tells_the_place_filter_each_actions_motion(nav_model, monkeypatch):
    """LocationObservation(odometry=True) passes each action's motion to the place filter (forward one
    step, a turn either way); without it, none; the wrapped environment still passes check_env."""
    from gymnasium.utils.env_checker import check_env

    from hdloc.recognition.place_stream import PlaceStream

    nav, model = nav_model
    seen, real_step = [], PlaceStream.step

    def step(self, frame, motion=None):
        seen.append(motion)
        return real_step(self, frame, motion)

    monkeypatch.setattr(PlaceStream, "step", step)
    for odometry, want in ((True, [(nav.step_m, 0.0), (0.0, nav.turn), (0.0, -nav.turn)]), (False, [None] * 3)):
        env = LocationObservation(CorridorNavEnv(**SMALL, quality="rl"), model, odometry=odometry)
        env.reset(seed=0)
        seen.clear()
        for action in (0, 1, 2):
            env.step(action)
        assert seen == want
    check_env(LocationObservation(CorridorNavEnv(**SMALL, quality="rl"), model, odometry=True), skip_render_check=True)
