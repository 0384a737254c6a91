"""Longer tests, run by `pytest -m slow` (CI runs them as a second target)."""

import pytest

import hdloc
from hdloc.evaluation import metrics as ev
from sim_worlds import TourGenerator, TourSpec

pytestmark = pytest.mark.slow


def _tour(day, seed, w=720, h=480):
    g = TourGenerator(TourSpec(day=day, seed=seed, width=w, height=h))
    frames, truth = [], []
    for i in range(len(g)):
        f, t, _ = g.render(i, with_truth=False)
        frames.append(f)
        truth.append(t)
    return frames, truth


def test_full_resolution_default_world():
    """At the thesis's 720x480 on the whole default loop: the thesis's settings find a sensible
    number of percepts and regions that line up with the true hallway changes, and another
    day's tour is recognised frame by frame better than chance."""
    frames, truth = _tour("sunny", 1)
    model = hdloc.train_location_model(frames, seed=0)
    assert 8 <= model.n_percepts <= 25
    assert 5 <= model.n_regions <= 14
    hall = [t["hallway"] for t in truth]
    b = ev.border_scores(model.borders_, ev.true_transitions(hall), tolerance=10)
    assert b["recall"] >= 0.6
    mapping = ev.map_regions(list(model.frame_region_), hall)
    test, test_truth = _tour("cloudy", 2)
    pred = [mapping[model.recognize(f).region] for f in test]
    acc = ev.accuracy_table(pred, [t["hallway"] for t in test_truth])["overall"]
    assert acc > 1 / 6 * 2  # twice chance over six hallways


def test_sb3_agent_on_wrapped_nav():
    sb3 = pytest.importorskip("stable_baselines3", reason="the rl extra is not installed")
    from stable_baselines3.common.env_checker import check_env as sb3_check

    import envs

    g = TourGenerator(TourSpec(route="partial", frames=80, width=64, height=48))
    frames = [g.render(i, False)[0] for i in range(80)]
    cfg = hdloc.LocationConfig(
        percepts=hdloc.PerceptConfig(thin=False, k=12, min_cluster_size=0.01),
        regions=hdloc.RegionConfig(min_region_frames=10),
    )
    model = hdloc.train_location_model(frames, cfg)
    env = envs.LocationObservation(envs.CorridorNavEnv(width=64, height=48, max_steps=200), model)
    sb3_check(env)
    agent = sb3.PPO("MultiInputPolicy", env, n_steps=256, batch_size=64, seed=0, verbose=0)
    agent.learn(total_timesteps=2048)
    obs, _ = env.reset(seed=1)
    action, _ = agent.predict(obs, deterministic=True)
    assert env.action_space.contains(int(action))


def test_the_main_job_renders_its_tours_in_spawned_processes(tmp_path):
    """``render_tours`` with two workers (the main job's default; the default suite runs the job in one
    process): spawned processes write the same tours as the calling process does."""
    import numpy as np

    from hdloc.studies.experiment import render_tours
    from sim_worlds import read_tour

    specs = [TourSpec(frames=4, width=64, height=48, seed=s, day=d) for s, d in ((1, "sunny"), (2, "cloudy"))]
    pooled = render_tours([(s, tmp_path / f"p{k}") for k, s in enumerate(specs)], workers=2)
    alone = render_tours([(s, tmp_path / f"a{k}") for k, s in enumerate(specs)], workers=1)
    for p, a in zip(pooled, alone):
        assert all(np.array_equal(x, y) for x, y in zip(read_tour(p).frames(), read_tour(a).frames()))
