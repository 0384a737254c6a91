"""Steps/s of the environments (single and async x2) and of the wrapped environment, beside
the raw render cost of the same frames in the same run. CorridorNav is driven by a seeded random
walk (forward three times in four, else a turn), so it sees corridors as an exploring agent does;
always forward, it soon faces a wall, which draws in half the time.
Run: ``python benchmarks/bench_envs.py``."""

from __future__ import annotations

import time

import numpy as np


def walk(n: int, n_envs: int = 0) -> np.ndarray:
    """A seeded random walk of CorridorNav's actions: 0 forward (p 3/4), 1 or 2 a turn."""
    a = np.random.default_rng(0).choice(3, size=(n, max(n_envs, 1)), p=[0.75, 0.125, 0.125])
    return a if n_envs else a[:, 0]


def steps_per_s(env, n: int, action) -> float:
    """Steps/s over ``n`` steps; ``action`` is one action, or one per step (a sequence)."""
    actions = action if isinstance(action, np.ndarray) and len(action) == n else [action] * n
    env.reset(seed=0)
    t = time.perf_counter()
    done = 0
    for i in range(n):
        out = env.step(actions[i])
        done += 1
        term, trunc = out[2], out[3]
        if np.any(term) or np.any(trunc):
            env.reset()
    return done / (time.perf_counter() - t)


def main() -> None:
    import gymnasium as gym

    import envs  # noqa: F401
    import hdloc
    from sim_worlds import TourGenerator, TourSpec

    rows = []
    for w, h, n in ((64, 64, 300), (720, 480, 60)):
        g = TourGenerator(TourSpec(width=w, height=h, frames=n + 1))
        g.render(0, False)
        t = time.perf_counter()
        for _i in range(1, n + 1):
            g.renderer.rgb()
        raw = n / (time.perf_counter() - t)
        g.close()
        for env_id in ("hdloc/CorridorTour-v0", "hdloc/CorridorNav-v0"):
            nav = "Nav" in env_id
            kw = dict(width=w, height=h)
            if not nav:
                kw["max_frames"] = 2000
            env = gym.make(env_id, **kw)
            single = steps_per_s(env, n, walk(n) if nav else 0)
            env.close()
            venv = gym.make_vec(
                env_id, num_envs=2, vectorization_mode="async", vector_kwargs={"context": "spawn"}, **kw
            )
            vec = steps_per_s(venv, n // 2, walk(n // 2, 2) if nav else np.zeros((n // 2, 2), np.int64)) * 2
            venv.close()
            rows.append((f"{env_id.split('/')[1]} {w}x{h}", raw, single, vec))
        # wrapped: a model trained on 60 frames of this size
        frames = [
            f
            for f, *_ in (
                TourGenerator(TourSpec(width=w, height=h, frames=60, route="partial")).render(i, False)
                for i in range(60)
            )
        ]
        model = hdloc.train_location_model(
            frames, hdloc.LocationConfig(percepts=hdloc.PerceptConfig(thin=w > 100, k=16, min_cluster_size=0.01))
        )
        env = envs.LocationObservation(gym.make("hdloc/CorridorTour-v0", width=w, height=h, max_frames=2000), model)
        rows.append((f"LocationObservation(Tour) {w}x{h}", raw, steps_per_s(env, n, 0), float("nan")))
        env.close()
        if w == 64:  # the agents' quality: no mirror, 20 m draw distance, fewer lights
            for env_id in ("hdloc/CorridorTour-v0", "hdloc/CorridorNav-v0"):
                kw = dict(width=w, height=h, quality="rl", **({"max_frames": 2000} if "Tour" in env_id else {}))
                nav = "Nav" in env_id
                env = gym.make(env_id, **kw)
                single = steps_per_s(env, n, walk(n) if nav else 0)
                env.close()
                venv = gym.make_vec(
                    env_id, num_envs=2, vectorization_mode="async", vector_kwargs={"context": "spawn"}, **kw
                )
                vec = steps_per_s(venv, n // 2, walk(n // 2, 2) if nav else np.zeros((n // 2, 2), np.int64)) * 2
                venv.close()
                rows.append((f"{env_id.split('/')[1]} {w}x{h} quality=rl", raw, single, vec))
    print(f"{'environment':<36} {'raw render/s':>12} {'steps/s':>9} {'async x2':>9} {'steps/raw':>10}")
    for name, raw, s, v in rows:
        print(f"{name:<36} {raw:>12.1f} {s:>9.1f} {v:>9.1f} {s / raw:>9.2f}x")


if __name__ == "__main__":
    main()
