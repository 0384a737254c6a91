"""Does the recogniser help an agent? PPO on CorridorNav with and without the wrapper's cues.

    pip install -e ".[rl,scale]"   # Stable-Baselines3 on the CPU build of torch; matplotlib
    python benchmarks/bench_rl.py [--steps 50000] [--seeds 0 1 2] [--variants pixels cues odometry both truth random]
        [--eval-every 10000] [--episodes 20] [--goal-within 20] [--day sunny] [--other-day evening]
        [--out runs/bench_rl]

``hdloc/CorridorNav-v0`` on the default world at 64×48, ``quality="rl"``, 1 m steps and 30° turns,
200 steps an episode, a goal hallway of the loop at most ``--goal-within`` metres (20) from the start
through free space, ``reward="progress"`` and the wall-ahead cue (``ahead=True``) for every variant.
The observation variants, each with the same policy family (Stable-Baselines3 PPO,
``MultiInputPolicy``) and budget:

- ``pixels``: the frame and the goal;
- ``cues``: the wrapper's compact cues (``envs.LocationObservation``: the place memory's region,
  confidence and the pose of the matched remembered frame, the thesis's ``A_j`` and region) and the
  goal, without pixels;
- ``odometry``: the cues, their place filter told each action's motion (``odometry=True``), and the goal;
- ``both``: the frame, the cues and the goal;
- ``truth``: the true pose and hallway and the goal (an upper bound);
- ``random``: a uniformly random policy (no learning).

Every ``--eval-every`` environment steps a run is evaluated on ``--episodes`` held-out start poses
(reset seeds no training episode uses) on the training day; at the end also on ``--other-day``. One
run per variant × seed is written to ``runs.csv`` as it finishes (a second call skips the finished
runs); ``curves.png`` draws success against environment steps (mean and range over seeds) and
``summary.md`` tabulates the final figures. The wrapper's cost: wrapped and bare steps/s in one
process, and the process's memory over 10,000 wrapped steps.

``--cues`` trains no agent: it measures how often the wrapper's place cue is right while an
explorer drives (``cue_accuracy``), for a place memory of the scripted tour alone and for
``envs.fit_location_model``'s default (the route's views at 12 headings, a filter over the
remembered poses; also told each action's motion, ``LocationObservation(odometry=True)``), on both
days, and each wrapped environment's steps/s beside the bare one's.
"""

from __future__ import annotations

import argparse
import csv
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

VARIANTS = ("pixels", "cues", "odometry", "both", "truth", "random")
ENV_KW = dict(
    width=64, height=48, quality="rl", step_m=1.0, turn_deg=30.0, max_steps=200, reward="progress", ahead=True
)
GOAL_WITHIN = [20.0]  # metres through free space from start to goal (--goal-within)
CUE_KEYS = ("place_region", "place_confidence", "place_pose", "distances", "region")
EVAL_SEED = 1_000_000  # held-out start poses: training episodes draw their resets from the env's own stream
FIELDS = ["variant", "seed", "steps", "day", "success", "steps_to_goal", "episodes", "train_s"]


def _scaled(env):
    """Numbers an MLP takes as they are: the pose's x and y to [-1, 1] over the floor, its heading as
    cosine and sine, the free distance ahead over its range (the same for every variant that has them)."""
    import gymnasium as gym
    from gymnasium import spaces

    from envs import navigation

    class Scaled(gym.ObservationWrapper):
        def __init__(self, env):
            super().__init__(env)
            sp = dict(env.observation_space.spaces)
            if "pose" in sp:
                self._lo, self._hi = sp["pose"].low[:2], sp["pose"].high[:2]
                sp["pose"] = spaces.Box(-1.0, 1.0, (4,), np.float32)
            if "place_pose" in sp:  # the matched remembered frame's x, y over the remembered tour's extent
                self._plo, self._phi = sp["place_pose"].low[:2], sp["place_pose"].high[:2]
                sp["place_pose"] = spaces.Box(-1.0, 1.0, (4,), np.float32)
            if "ahead" in sp:
                sp["ahead"] = spaces.Box(0.0, 1.0, (1,), np.float32)
            self.observation_space = spaces.Dict(sp)

        def observation(self, obs):
            obs = dict(obs)
            if "pose" in obs:
                x, y, yaw = obs["pose"]
                xy = np.clip(2 * (np.array([x, y]) - self._lo) / (self._hi - self._lo) - 1, -1, 1)
                obs["pose"] = np.array([*xy, np.cos(yaw), np.sin(yaw)], np.float32)
            if "place_pose" in obs:
                x, y, c, s = obs["place_pose"]
                span = np.maximum(self._phi - self._plo, 1e-6)
                xy = np.clip(2 * (np.array([x, y]) - self._plo) / span - 1, -1, 1)
                obs["place_pose"] = np.array([*xy, c, s], np.float32)
            if "ahead" in obs:
                obs["ahead"] = (obs["ahead"] / navigation.AHEAD_M).astype(np.float32)
            return obs

    return Scaled(env)


def make_env(variant: str, day: str, model=None):
    """The variant's observation of CorridorNav on ``day``."""
    import gymnasium as gym

    import envs

    base = envs.CorridorNavEnv(day=day, truth_in_obs=variant == "truth", goal_within=GOAL_WITHIN[0], **ENV_KW)
    if variant == "truth":
        return _scaled(gym.wrappers.FilterObservation(base, ["hallway", "pose", "goal", "ahead"]))
    if variant in ("pixels", "random"):
        return _scaled(gym.wrappers.FilterObservation(base, ["frame", "goal", "ahead"]))
    wrapped = envs.LocationObservation(base, model, include_frame=variant == "both", odometry=variant == "odometry")
    keys = list(CUE_KEYS) + ["goal", "ahead"] + (["frame"] if variant == "both" else [])
    return _scaled(gym.wrappers.FilterObservation(wrapped, keys))


def evaluate(policy, env, episodes: int, seed0: int) -> tuple[float, float]:
    """(success rate, mean steps to the goal of the successful episodes) over held-out starts."""
    wins, steps = 0, []
    for e in range(episodes):
        obs, _ = env.reset(seed=seed0 + e)
        term = trunc = False
        n = 0
        while not (term or trunc):
            action = env.action_space.sample() if policy is None else policy.predict(obs, deterministic=True)[0]
            obs, _, term, trunc, _ = env.step(action)
            n += 1
        if term:
            wins += 1
            steps.append(n)
    return wins / episodes, float(np.mean(steps)) if steps else float("nan")


def run(variant: str, seed: int, a, model) -> list[dict]:
    """One run: train (unless random), evaluate every ``eval_every`` steps; its rows."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    env = make_env(variant, a.day, model)
    test = make_env(variant, a.day, model)
    rows, t0 = [], time.perf_counter()

    def record(policy, steps: int, day: str, env_) -> None:
        s, n = evaluate(policy, env_, a.episodes, EVAL_SEED + 1000 * seed)
        rows.append(dict(variant=variant, seed=seed, steps=steps, day=day, success=s, steps_to_goal=n))
        rows[-1] |= dict(episodes=a.episodes, train_s=round(time.perf_counter() - t0, 1))
        print(f"  {variant:<7} seed {seed} {steps:>7} steps {day:<8} success {s:.2f} steps {n:.0f}", flush=True)

    if variant == "random":
        env.action_space.seed(seed)
        test.action_space.seed(seed)
        record(None, a.steps, a.day, test)
    else:

        class Every(BaseCallback):
            def _on_step(self) -> bool:
                if self.num_timesteps % a.eval_every == 0 and self.num_timesteps < a.steps:
                    record(self.model, self.num_timesteps, a.day, test)
                return True

        env.reset(seed=seed)
        agent = PPO("MultiInputPolicy", env, n_steps=512, batch_size=128, seed=seed, verbose=0, device="cpu")
        agent.learn(total_timesteps=a.steps, callback=Every())
        record(agent, a.steps, a.day, test)
    other = make_env(variant, a.other_day, model)
    if variant == "random":
        other.action_space.seed(seed)
    record(None if variant == "random" else agent, a.steps, a.other_day, other)
    if a.gif and variant == a.gif_variant and seed == a.seeds[0]:
        drive_gif(agent, test, Path(a.out) / "agent.gif", EVAL_SEED + 1000 * seed)
    for e in (env, test, other):
        e.close()
    return rows


def drive_gif(agent, env, path: Path, seed: int, episodes: int = 3, max_frames: int = 150) -> None:
    """A GIF of the trained agent on held-out starts (at most ``max_frames``): each frame at three times
    its size, with the goal, the recognised place and its confidence (the wrapper's cues, when the
    variant has them) drawn on it."""
    import cv2
    from PIL import Image

    base = env.unwrapped
    pictures = []
    for e in range(episodes):
        obs, info = env.reset(seed=seed + e)
        done = False
        while not done and len(pictures) < max_frames:
            big = cv2.resize(base.render(), None, fx=3, fy=3, interpolation=cv2.INTER_NEAREST)
            text = [f"goal {info['goal']}  now {info['hallway']}  {info['goal_distance']:.1f} m"]
            if "place_region" in obs:
                text.append(f"place {int(obs['place_region'])}  confidence {float(obs['place_confidence'][0]):.2f}")
            for k, t in enumerate(text):
                cv2.putText(big, t, (4, 12 + 13 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.33, (255, 255, 0), 1, cv2.LINE_AA)
            pictures.append(Image.fromarray(big).quantize(64))
            obs, _, term, trunc, info = env.step(agent.predict(obs, deterministic=True)[0])
            done = term or trunc
    tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.gif")
    pictures[0].save(tmp, save_all=True, append_images=pictures[1:], duration=120, loop=0, optimize=True)
    os.replace(tmp, path)
    print(f"  wrote {path} ({len(pictures)} frames)", flush=True)


def wrapper_cost(model, n: int = 10_000) -> dict:
    """Steps/s of the wrapped and the bare environment in one process; memory over ``n`` wrapped steps."""
    import envs

    bare = envs.CorridorNavEnv(**ENV_KW)
    wrapped = envs.LocationObservation(envs.CorridorNavEnv(**ENV_KW), model)
    out = {}
    for name, env, steps in (("bare", bare, 2000), ("wrapped", wrapped, n)):
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        rss = []
        t = time.perf_counter()
        for k in range(steps):
            _, _, term, trunc, _ = env.step(int(rng.integers(0, 3)))
            if term or trunc:
                env.reset()
            if k % 1000 == 0:
                rss.append(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
        out[f"{name}_steps_s"] = steps / (time.perf_counter() - t)
        out[f"{name}_peak_mb"] = rss[-1]
        out[f"{name}_growth_mb"] = rss[-1] - rss[1]  # after the first thousand steps (caches warm)
        env.close()
    return out


def cue_accuracy(model, day: str, steps: int = 3000, seed: int = 0, odometry: bool = False) -> dict:
    """How often the wrapper's ``place_pose`` is right while an explorer drives: forward while the way
    ahead is clear (three steps in four), else a turn; the same actions for every model. The share
    of steps whose matched remembered frame lies within 3 m of the true position, and within 60° of
    the true heading, overall and on the steps facing along the route (within 20° of the scripted
    tour's direction at the nearest scripted frame, either way)."""
    import envs

    env = envs.LocationObservation(envs.CorridorNavEnv(day=day, truth_in_obs=True, **ENV_KW), model, odometry=odometry)
    route = np.asarray(model.places_.poses_)[: int(np.sum(model.places_.tour_ == 0))]  # the scripted tour
    rng, rows = np.random.default_rng(seed), []
    obs, _ = env.reset(seed=EVAL_SEED + seed)
    for k in range(steps):
        action = 0 if obs["ahead"][0] > 1.2 and rng.random() < 0.75 else int(rng.integers(1, 3))
        obs, _, term, trunc, _ = env.step(action)
        (x, y, yaw), (px, py, c, s) = obs["pose"], obs["place_pose"]
        near = route[np.argmin(np.hypot(route[:, 0] - x, route[:, 1] - y))]
        rows.append((np.hypot(px - x, py - y), c * np.cos(yaw) + s * np.sin(yaw), abs(np.cos(yaw - near[2]))))
        if term or trunc:
            obs, _ = env.reset(seed=EVAL_SEED + seed + k + 1)
    env.close()
    err, head, along = np.array(rows).T
    along = along > np.cos(np.deg2rad(20))
    return {
        "within_3m": float(np.mean(err < 3)),
        "heading_60": float(np.mean(head > 0.5)),
        "along_share": float(np.mean(along)),
        "along_within_3m": float(np.mean(err[along] < 3)),
        "median_m": float(np.median(err)),
    }


def _with_sequence(model, sequence: str):
    """A copy of ``model`` whose place memory matches with ``PlaceConfig(sequence=...)``."""
    import copy
    import dataclasses

    model = copy.deepcopy(model)
    model.places_.config = dataclasses.replace(model.places_.config, sequence=sequence)
    return model


def cues(a) -> None:
    """``--cues``: the place cue's accuracy for the scripted tour's memory alone (``headings=1``) and
    for ``envs.fit_location_model``'s default, on the same explorer's steps, on both days."""
    import gymnasium as gym

    import envs

    env = gym.make("hdloc/CorridorNav-v0", day=a.day, **ENV_KW)
    one, twelve = envs.fit_location_model(env, headings=1), envs.fit_location_model(env)
    models = {
        "the scripted tour, filter (headings=1)": one,
        "the scripted tour, single frames": _with_sequence(one, "none"),
        "12 headings, single frames": _with_sequence(twelve, "none"),
        "12 headings, tour filter": _with_sequence(twelve, "hmm"),
        "12 headings, pose filter (default)": twelve,
        "12 headings, pose filter, odometry": twelve,
    }
    print(f"the wrapper's place cue while an explorer drives CorridorNav 64x48 ({a.cue_steps} steps a day):")
    head = f"{'within 3 m':>10} {'heading':>8} {'along: within 3 m':>18} {'median':>7}"
    print(f"  {'place memory':<38} {'day':<8} {head}")
    for what, model in models.items():
        for day in (a.day, a.other_day):
            r = cue_accuracy(model, day, a.cue_steps, odometry=what.endswith("odometry"))
            print(
                f"  {what:<38} {day:<8} {100 * r['within_3m']:>9.1f}% {100 * r['heading_60']:>7.1f}% "
                f"{100 * r['along_within_3m']:>10.1f}% of {100 * r['along_share']:.0f}% {r['median_m']:>6.1f} m",
                flush=True,
            )
    for what, model in (("the scripted tour's memory", one), ("the default memory", twelve)):
        c = wrapper_cost(model, 3000)
        print(f"  wrapped with {what}: {c['wrapped_steps_s']:.0f} steps/s (bare {c['bare_steps_s']:.0f} steps/s)")


def read_done(path: Path) -> tuple[list[dict], set]:
    if not path.exists():
        return [], set()
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows, {(r["variant"], int(r["seed"])) for r in rows}


def append_rows(path: Path, rows: list[dict]) -> None:
    """Add one finished run's rows (the CSV is rewritten through a temporary file, then renamed)."""
    old, _ = read_done(path)
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, FIELDS)
        w.writeheader()
        w.writerows(old + rows)
    os.replace(tmp, path)


def summarise(rows: list[dict], a, cost: dict, out: Path) -> str:
    """The Markdown summary: per variant, final success on both days (mean and range over seeds)."""
    lines = [
        f"PPO on CorridorNav ({a.steps} steps, seeds {' '.join(map(str, a.seeds))}, {a.episodes} held-out starts, "
        f"goals within {a.goal_within:g} m)",
        "",
        f"| variant | success ({a.day}) | steps to goal | success ({a.other_day}) | loss |",
        "| --- | --- | --- | --- | --- |",
    ]
    for v in a.variants:
        fin = lambda day: [
            float(r["success"])
            for r in rows
            if r["variant"] == v
            and r["day"] == day  # noqa: E731
            and int(r["steps"]) == a.steps
        ]
        same, other = fin(a.day), fin(a.other_day)
        n = [
            float(r["steps_to_goal"])
            for r in rows
            if r["variant"] == v and r["day"] == a.day and int(r["steps"]) == a.steps and r["steps_to_goal"] != "nan"
        ]
        if not same:
            continue
        rng = lambda x: f"{100 * np.mean(x):.0f} % ({100 * min(x):.0f}–{100 * max(x):.0f})"  # noqa: E731
        loss = f"{100 * (np.mean(same) - np.mean(other)):+.0f} pts" if other else "–"
        lines.append(
            f"| {v} | {rng(same)} | {np.mean(n):.0f} | {rng(other) if other else '–'} | {loss} |"
            if n
            else f"| {v} | {rng(same)} | – | {rng(other) if other else '–'} | {loss} |"
        )
    if cost:
        lines += [
            "",
            f"wrapped {cost['wrapped_steps_s']:.0f} steps/s against bare {cost['bare_steps_s']:.0f} "
            f"(one process); memory growth over 10,000 wrapped steps {cost['wrapped_growth_mb']:.1f} MB",
        ]
    text = "\n".join(lines) + "\n"
    tmp = out / f"summary.md.{os.getpid()}.tmp"
    tmp.write_text(text)
    os.replace(tmp, out / "summary.md")
    return text


def plot(rows: list[dict], a, out: Path) -> None:
    """Success on the training day against environment steps: mean and range over seeds per variant."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no curves.png (pip install -e '.[scale]')")
        return
    fig, ax = plt.subplots(figsize=(7, 4))
    for v in a.variants:
        pts = [r for r in rows if r["variant"] == v and r["day"] == a.day]
        if not pts:
            continue
        steps = sorted({int(r["steps"]) for r in pts})
        vals = [[float(r["success"]) for r in pts if int(r["steps"]) == s] for s in steps]
        mean = [np.mean(x) for x in vals]
        if v == "random":
            ax.axhline(mean[-1], ls=":", color="grey", label="random")
            continue
        (line,) = ax.plot(steps, mean, marker="o", label=v)
        ax.fill_between(steps, [min(x) for x in vals], [max(x) for x in vals], color=line.get_color(), alpha=0.2)
    ax.set(xlabel="environment steps", ylabel=f"success on held-out starts ({a.day})", ylim=(-0.02, 1.02))
    ax.set_title("PPO on CorridorNav 64×48: does the recogniser help?")
    ax.legend()
    fig.tight_layout()
    tmp = out / f"curves.{os.getpid()}.tmp.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, out / "curves.png")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=50_000, help="environment steps of training per run")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    p.add_argument("--eval-every", type=int, default=10_000)
    p.add_argument("--episodes", type=int, default=20, help="held-out starts per evaluation")
    p.add_argument("--day", default="sunny")
    p.add_argument("--other-day", default="evening")
    p.add_argument("--out", default="runs/bench_rl")
    p.add_argument("--no-cost", action="store_true", help="skip the wrapper's steps/s and memory")
    p.add_argument("--gif", action="store_true", help="write agent.gif: the first seed's --gif-variant agent driving")
    p.add_argument("--gif-variant", default="both", choices=VARIANTS[:-1])
    p.add_argument(
        "--goal-within", type=float, default=GOAL_WITHIN[0], help="start at most this many metres from the goal"
    )
    p.add_argument("--cues", action="store_true", help="only the place cue's accuracy under an explorer (no training)")
    p.add_argument("--cue-steps", type=int, default=3000, help="explorer steps a day for --cues")
    a = p.parse_args()
    GOAL_WITHIN[0] = a.goal_within
    if a.cues:
        cues(a)
        return
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        sys.exit("bench_rl needs the rl extra: pip install -e '.[rl]'")
    import gymnasium as gym

    import envs

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    print("the wrapper's model: the scripted tour at 64x48 (envs.fit_location_model, cached) ...", flush=True)
    model = envs.fit_location_model(gym.make("hdloc/CorridorNav-v0", day=a.day, **ENV_KW))
    cost = {} if a.no_cost else wrapper_cost(model)
    if cost:
        print(
            f"wrapped {cost['wrapped_steps_s']:.0f} steps/s, bare {cost['bare_steps_s']:.0f} steps/s; "
            f"memory growth over 10,000 wrapped steps {cost['wrapped_growth_mb']:.1f} MB",
            flush=True,
        )
    csv_path = out / "runs.csv"
    for v in a.variants:
        for s in a.seeds:
            if (v, s) in read_done(csv_path)[1]:
                print(f"  {v} seed {s}: done before, skipped")
                continue
            append_rows(csv_path, run(v, s, a, model))
    rows = read_done(csv_path)[0]
    plot(rows, a, out)
    print("\n" + summarise(rows, a, cost, out))


if __name__ == "__main__":
    main()
