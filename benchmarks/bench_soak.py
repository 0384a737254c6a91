"""Soak: does memory grow over long runs? 10,000 steps of each environment and 10,000 frames
through ``model.stream()`` (and the wrapped environment), with the resident set size sampled.

    python benchmarks/bench_soak.py [--steps 10000] [--size 64x64]

Printed per run: RSS after warm-up (the first 10 % of the steps), at the end, the growth in %
(target: < 5 %), and steps/s. The environments reset whenever an episode ends, so the soak
covers resets too; ``model.stream()`` cycles over a rendered tour's frames.
"""

from __future__ import annotations

import argparse
import os
import time


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def soak(name: str, step, n: int) -> None:
    warm = max(1, n // 10)
    samples = []
    for i in range(n):
        step(i)
        if i + 1 == warm:
            base = rss_mb()
            t_warm = time.perf_counter()
        if (i + 1) % max(1, n // 20) == 0:
            samples.append(rss_mb())
    end = rss_mb()
    rate = (n - warm) / (time.perf_counter() - t_warm)
    growth = 100 * (end - base) / base
    print(
        f"  {name:<34} {base:>9.1f} {end:>9.1f} {growth:>+8.2f}% {max(samples):>9.1f} {rate:>9.1f}"
        f"   {'ok' if growth < 5 else 'GROWS'}"
    )


def env_stepper(env, action):
    env.reset(seed=0)

    def step(_):
        out = env.step(action)
        if out[2] or out[3]:
            env.reset()

    return step


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=10_000)
    p.add_argument("--size", default="64x64")
    a = p.parse_args()
    w, h = (int(v) for v in a.size.split("x"))

    import gymnasium as gym

    import envs  # noqa: F401
    import hdloc
    from envs import LocationObservation
    from sim_worlds import TourGenerator, TourSpec

    print(f"{a.steps} steps at {w}x{h}:   RSS MB after warm-up, at the end, growth, peak, steps/s")
    for env_id, kw in (
        ("hdloc/CorridorTour-v0", dict(max_frames=300)),
        ("hdloc/CorridorNav-v0", dict(max_steps=300)),
    ):
        env = gym.make(env_id, width=w, height=h, quality="rl", **kw)
        soak(env_id, env_stepper(env, 0), a.steps)
        env.close()
    g = TourGenerator(TourSpec(width=max(w, 96), height=max(h, 64), frames=120, route="partial"))
    frames = [g.render(i, with_truth=False)[0] for i in range(len(g))]
    g.close()
    model = hdloc.train_location_model(frames, hdloc.LocationConfig.for_tour(len(frames), *frames[0].shape[1::-1]))
    model.fit_places(frames)
    stream = model.stream(reflections=True)
    soak("model.stream(reflections=True)", lambda i: stream.step(frames[i % len(frames)]), a.steps)
    env = LocationObservation(
        gym.make("hdloc/CorridorTour-v0", width=frames[0].shape[1], height=frames[0].shape[0], max_frames=300),
        model,
    )
    soak("LocationObservation(CorridorTour)", env_stepper(env, 0), a.steps)
    env.close()


if __name__ == "__main__":
    main()
