"""The Gymnasium environments and wrappers."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs  # noqa: F401 - registers the ids
from envs import CorridorNavEnv, CorridorTourEnv, LocationObservation, RecordTour
from sim_worlds import read_tour

SMALL = dict(width=64, height=48)


def rollout(env, seed, n=6, action=0):
    obs, info = env.reset(seed=seed)
    frames = [obs if isinstance(obs, np.ndarray) else obs["frame"]]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(action)
        frames.append(obs if isinstance(obs, np.ndarray) else obs["frame"])
        if term or trunc:
            break
    return frames


@pytest.mark.parametrize(
    "env_id, kw",
    [
        ("hdloc/CorridorTour-v0", dict(max_frames=30)),
        ("hdloc/CorridorTour-v0", dict(max_frames=30, truth_in_obs=True, masks=True)),
        ("hdloc/CorridorNav-v0", dict()),
        ("hdloc/CorridorNav-v0", dict(continuous=True)),
        ("hdloc/CorridorTour-v0", dict(max_frames=20, masks=True, details=True)),
        ("hdloc/CorridorNav-v0", dict(details=True)),
    ],
)
def test_check_env(env_id, kw):
    env = gym.make(env_id, **SMALL, **kw)
    check_env(env.unwrapped, skip_render_check=False)
    if kw.get("details"):  # the fittings are in the world it renders, and in the truth it gives
        from sim_worlds.build.world import GEOM_KINDS

        env.reset(seed=0)
        u = env.unwrapped
        world = u._gen.world if hasattr(u, "_gen") else u._ensure()
        assert (world.geom_kind == GEOM_KINDS.index("detail")).sum() > 100
        if kw.get("masks"):
            assert "fixture_grid" in env.step(0)[4]["masks"]
    env.close()
    env.close()  # idempotent


def test_same_seed_same_frames_different_seeds_differ():
    a = CorridorTourEnv(**SMALL, max_frames=20)
    b = CorridorTourEnv(**SMALL, max_frames=20)
    fa, fb, fc = rollout(a, 3), rollout(b, 3), rollout(a, 4)
    assert all(np.array_equal(x, y) for x, y in zip(fa, fb))
    assert not all(np.array_equal(x, y) for x, y in zip(fa, fc))
    n = CorridorNavEnv(**SMALL)
    assert all(np.array_equal(x, y) for x, y in zip(rollout(n, 1), rollout(n, 1)))


def test_observations_do_not_share_memory():
    env = CorridorTourEnv(**SMALL, max_frames=10)
    o1, _ = env.reset(seed=0)
    o2, *_ = env.step(0)
    assert not np.shares_memory(o1, o2)
    o1_copy = o1.copy()
    env.step(0)
    np.testing.assert_array_equal(o1, o1_copy)


def test_tour_episode_is_one_tour_with_truth():
    env = CorridorTourEnv(**SMALL, max_frames=8)
    obs, info = env.reset(seed=0)
    assert info["hallway"] == "H1" and {"floor", "x", "y", "yaw", "day", "objects"} <= set(info)
    steps = 0
    term = False
    while not term:
        obs, r, term, trunc, info = env.step(0)
        steps += 1
    assert steps == 7 and r == 0.0
    with pytest.raises(RuntimeError, match="tour is over"):
        env.step(0)


def test_nav_walls_stop_and_goal_reward():
    env = CorridorNavEnv(**SMALL, goal="H2")
    obs, info = env.reset(seed=0)
    assert obs["goal"] == env.hallways.index("H2")
    env._pose = (10.0, 0.0, np.pi / 2)  # facing the north wall of H1, 1.25 m away
    for _ in range(10):
        obs, r, term, trunc, info = env.step(0)
    assert info["y"] < 1.25  # the wall stopped the robot
    env._pose = (29.9, 0.0, 0.0)
    obs, r, term, trunc, info = env.step(0)
    assert term and r == pytest.approx(0.99)
    with pytest.raises(ValueError, match="action must be in"):
        env.step(7)


def test_pickle_round_trip():
    env = CorridorTourEnv(**SMALL, max_frames=10)
    env.reset(seed=5)
    env.step(0)
    env2 = pickle.loads(pickle.dumps(env))
    a = env.step(0)[0]
    b = env2.step(0)[0]
    np.testing.assert_array_equal(a, b)
    nav = CorridorNavEnv(**SMALL)
    nav.reset(seed=1)
    nav2 = pickle.loads(pickle.dumps(nav))
    np.testing.assert_array_equal(nav.step(0)[0]["frame"], nav2.step(0)[0]["frame"])


@pytest.mark.slow  # two spawned processes, each importing and building the world: the sync case runs by default
def test_async_vector_env_two_steps():
    venv = gym.make_vec(
        "hdloc/CorridorTour-v0",
        num_envs=2,
        vectorization_mode="async",
        vector_kwargs={"context": "spawn"},
        **SMALL,
        max_frames=10,
    )
    obs, info = venv.reset(seed=0)
    assert obs.shape == (2, 48, 64, 3)
    for _ in range(2):
        obs, r, term, trunc, info = venv.step(np.zeros(2, np.int64))
    assert obs.shape == (2, 48, 64, 3) and not np.array_equal(obs[0], obs[1])
    venv.close()


def test_bad_arguments():
    with pytest.raises(TypeError):
        gym.make("hdloc/CorridorTour-v0", colour="blue")
    with pytest.raises(ValueError, match="unknown world"):
        CorridorTourEnv(world="mars")
    with pytest.raises(ValueError, match="unknown route"):
        CorridorTourEnv(route="spiral")
    with pytest.raises(ValueError, match="unknown goal"):
        CorridorNavEnv(goal="H99")
    # values that would drive backwards, never truncate or fail later inside the layout
    for kw, field in (
        ({"max_steps": 0}, "max_steps"),
        ({"max_steps": -4}, "max_steps"),
        ({"step_m": -0.3}, "step_m"),
        ({"turn_deg": float("nan")}, "turn_deg"),
    ):
        with pytest.raises(ValueError, match=field):
            CorridorNavEnv(**kw)
    for kw, field in (({"max_frames": 0}, "max_frames"), ({"frames_per_metre": -1.0}, "frames_per_metre")):
        with pytest.raises(ValueError, match=field):
            CorridorTourEnv(**kw)
    env = CorridorTourEnv(**SMALL, max_frames=5)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be in"):
        env.step(3)


# ------------------------------------------------------------------ wrappers on a stub env
class ReplayEnv(gym.Env):
    """Replays canned frames (a stub for the wrappers)."""

    metadata = {"render_modes": []}

    def __init__(self, frames, obs_space=None):
        self.frames = frames
        self.observation_space = obs_space or gym.spaces.Box(0, 255, frames[0].shape, np.uint8)
        self.action_space = gym.spaces.Discrete(1)
        self.i = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.i = 0
        return self.frames[0].copy(), {
            "hallway": "H1",
            "x": 0.0,
            "y": 0.0,
            "yaw": 0.0,
            "floor": 3,
            "world": "stub",
            "day": "sunny",
        }

    def step(self, action):
        self.i += 1
        done = self.i >= len(self.frames) - 1
        return (
            self.frames[self.i].copy(),
            0.0,
            done,
            False,
            {"hallway": "H1", "x": float(self.i), "y": 0.0, "yaw": 0.0, "floor": 3, "world": "stub", "day": "sunny"},
        )


@pytest.fixture(scope="module")
def small_model():
    import hdloc
    from sim_worlds import TourGenerator, TourSpec

    g = TourGenerator(TourSpec(route="partial", frames=60, **SMALL))
    frames = [g.render(i, False)[0] for i in range(60)]
    cfg = hdloc.LocationConfig(  # no thinning on 20-patch frames, as LocationConfig.for_tour decides
        percepts=hdloc.PerceptConfig(k=8, min_cluster_size=0.01, thin=False),
        regions=hdloc.RegionConfig(min_region_frames=10),
    )
    return hdloc.train_location_model(frames, cfg), frames


def test_location_observation_on_stub(small_model):
    model, frames = small_model
    env = LocationObservation(ReplayEnv(frames[:12]), model)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert obs["region"] == model.recognize(frames[0]).region
    np.testing.assert_allclose(obs["distances"], model.recognize(frames[0]).distances, rtol=1e-6)
    obs2, *_ = env.step(0)
    assert env.observation_space.contains(obs2)
    assert not np.shares_memory(obs["labels"], obs2["labels"])
    check_env(
        LocationObservation(CorridorTourEnv(**SMALL, max_frames=20), model, include_frame=True), skip_render_check=True
    )


def test_location_observation_with_the_place_memory(small_model):
    import copy

    model, frames = small_model
    model = copy.deepcopy(model).fit_places(frames)
    env = LocationObservation(ReplayEnv(frames[:12]), model)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs) and "place_region" in obs
    regions = model.training_regions(len(frames))
    got = [obs["place_region"]] + [env.step(0)[0]["place_region"] for _ in range(10)]
    assert np.mean(np.array(got) == regions[:11]) >= 0.8  # the frames it remembers, replayed
    check_env(LocationObservation(CorridorTourEnv(**SMALL, max_frames=20), model), skip_render_check=True)


def test_two_streams_on_one_model_keep_their_own_place_filter(small_model):
    """A SyncVectorEnv of two wrapped environments sharing one model: each environment gets exactly
    the answers it gets run alone (each stream owns its filter; the model is read only)."""
    import copy

    model, frames = small_model
    model = copy.deepcopy(model).fit_places(frames)
    tours = [frames[:24], frames[36:12:-1]]  # one forwards, one backwards over other frames

    def alone(tour):
        env = LocationObservation(ReplayEnv(tour), model)
        obs, _ = env.reset(seed=0)
        out = [obs]
        for _ in range(len(tour) - 2):
            out.append(env.step(0)[0])
        return out

    solo = [alone(t) for t in tours]
    vec = gym.vector.SyncVectorEnv([lambda t=t: LocationObservation(ReplayEnv(t), model) for t in tours])
    obs, _ = vec.reset(seed=0)
    both = [obs]
    for _ in range(len(tours[0]) - 2):
        both.append(vec.step(np.zeros(2, np.int64))[0])
    for k in range(2):
        for key in ("place_region", "place_confidence", "region"):
            got = np.array([o[key][k] for o in both])
            np.testing.assert_array_equal(got, np.array([o[key] for o in solo[k]]).reshape(got.shape), err_msg=key)
    assert model.places_._alpha is None  # the shared model's own filter was never stepped


def test_location_observation_rejects_non_frames(small_model):
    model, frames = small_model
    stub = ReplayEnv(frames[:3], obs_space=gym.spaces.Box(-1, 1, (4,), np.float32))
    with pytest.raises(ValueError, match="must be RGB frames"):
        LocationObservation(stub, model)
    with pytest.raises(ValueError, match="trained on 64x48"):
        LocationObservation(ReplayEnv([np.zeros((30, 30, 3), np.uint8)] * 3), model)


def test_location_observation_on_nav_keeps_goal(small_model):
    model, _ = small_model
    env = LocationObservation(CorridorNavEnv(**SMALL), model)
    obs, _ = env.reset(seed=0)
    assert "goal" in obs and env.observation_space.contains(obs)


def test_record_tour(tmp_path):
    env = RecordTour(CorridorTourEnv(**SMALL, max_frames=5, masks=True), tmp_path / "rec")
    env.reset(seed=0)
    done = False
    frames = []
    while not done:
        obs, r, done, trunc, info = env.step(0)
        frames.append(obs)
    env.close()
    tour = read_tour(tmp_path / "rec" / "episode_0000")
    assert len(tour) == 5 and tour.has_truth
    np.testing.assert_array_equal(tour[4][0], frames[-1])
    assert tour.truth[0]["hallway"] == "H1"
    with pytest.raises(FileExistsError):
        RecordTour(CorridorTourEnv(**SMALL), tmp_path / "rec")


def test_location_observation_with_reflections(small_model):
    model, frames = small_model
    env = LocationObservation(ReplayEnv(frames[:8]), model, reflections=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs) and "reflections" in obs
    for _ in range(3):
        obs, *_ = env.step(0)
        assert env.observation_space.contains(obs)


def test_location_observation_with_a_novelty_monitor(small_model):
    import copy

    import hdloc

    model, frames = small_model
    mon = hdloc.NoveltyMonitor(copy.deepcopy(model)).fit(frames)
    env = LocationObservation(ReplayEnv(frames[:12]), model, novelty=mon)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert obs["place_distance"][0] < 1e-6 and obs["novel_region"][0] == 0.0  # a remembered frame
    strange = ReplayEnv([np.full_like(frames[0], (200, 30, 160))] * 40)  # a colour never seen
    env2 = LocationObservation(strange, model, novelty=mon)
    obs, _ = env2.reset(seed=0)
    over = [obs]
    for _ in range(30):
        over.append(env2.step(0)[0])
    assert min(o["place_distance"][0] for o in over) > mon.regions_.threshold
    assert over[-1]["novel_region"][0] == 1.0 and over[0]["novel_region"][0] == 0.0  # declared after (b)'s frames
    assert over[-1]["novel_objects"][0] > 0.0
    check_env(LocationObservation(CorridorTourEnv(**SMALL, max_frames=20), model, novelty=mon), skip_render_check=True)
    with pytest.raises(ValueError, match="own copy"):
        LocationObservation(
            ReplayEnv(frames[:3]), model, novelty=hdloc.NoveltyMonitor(model, patches=mon.patches_, frames=mon.frames_)
        )


def _relaxed_distances(free, targets, cell):
    """Plain numpy reference: relax every cell against its 8 neighbours until nothing changes."""
    d = np.where(targets & free, 0.0, np.inf)
    pad = lambda a: np.pad(a, 1, constant_values=np.inf)  # noqa: E731
    while True:
        p = pad(d)
        h, w = d.shape
        best = d.copy()
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if di or dj:
                    best = np.minimum(best, p[1 + di : 1 + di + h, 1 + dj : 1 + dj + w] + cell * np.hypot(di, dj))
        best[~free] = np.inf
        if np.array_equal(best, d):
            return d
        d = best


def test_distance_field_matches_the_numpy_reference():
    from envs import navigation as nav
    from sim_worlds import world_floor
    from sim_worlds.plan.layout import CELL, Layout

    lay = Layout(world_floor("thesis_floor3"))
    targets = nav.target_cells(lay, "H4")
    assert targets.any()
    got = nav.distance_field(lay, targets)
    want = _relaxed_distances(lay.free, targets, CELL)
    np.testing.assert_allclose(got, want)
    assert np.isfinite(got[lay.free]).mean() > 0.95 and np.isinf(got[~lay.free]).all()


def test_progress_reward_sums_to_the_distance_gained_and_goals_come_near():
    """reward="progress" is a potential: over an episode its extra reward is 0.1 × (start − end
    distance); goal_within starts every episode within reach; the wall-ahead cue sees walls."""
    env = CorridorNavEnv(**SMALL, quality="rl", reward="progress", goal_within=6.0, ahead=True, max_steps=30)
    sparse = CorridorNavEnv(**SMALL, quality="rl", max_steps=30)
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        assert 0 < info["goal_distance"] <= 6.0 and env.observation_space.contains(obs)
        start, extra = info["goal_distance"], 0.0
        for k in range(30):
            obs, r, term, trunc, info = env.step(k % 3 if seed == 2 else 0)
            extra += r - ((1.0 if term else 0.0) - 0.01)
            if term or trunc:
                break
        assert extra == pytest.approx(0.1 * (start - info["goal_distance"]), abs=1e-9)
    obs, _ = sparse.reset(seed=0)
    assert "ahead" not in obs and sparse.step(0)[1] in (-0.01, 0.99)  # the default stays sparse
    obs, _ = env.reset(seed=0)
    for _ in range(6):  # six turns of 15°: facing a side wall of the narrow corridor
        obs, *_ = env.step(1)
    assert 0.0 <= float(obs["ahead"][0]) < 5.0
    check_env(env, skip_render_check=True)
    for bad, match in (
        (dict(reward="dense"), "reward must be one of"),
        (dict(goal_within=0), "goal_within must be None or a finite number > 0"),
        (dict(ahead="yes"), "ahead must be True or False"),
    ):
        with pytest.raises(ValueError, match=match):
            CorridorNavEnv(**SMALL, **bad)


def test_nav_at_night_switches_lamps_off_per_episode():
    """day="night" in CorridorNav: a fifth of the lamps off (and some flickering), drawn per episode
    from its seed; the same seed, the same lamps."""
    env = CorridorNavEnv(**SMALL, quality="rl", day="night")

    def off(seed):
        env.reset(seed=seed)
        w = env._ensure()
        lamps = np.flatnonzero(w.light_kind == "lamp")
        return w.model.light_diffuse[lamps].sum(1) == 0

    a, b = off(0), off(1)
    assert round(0.2 * a.size) <= a.sum() <= round(0.3 * a.size) + 1
    assert np.array_equal(off(0), a) and not np.array_equal(a, b)
