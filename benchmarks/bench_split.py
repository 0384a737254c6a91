"""A trained region that should be two (Costello (2011), Ch. V §IV.B's first case): found, split, and then recognised.

The thesis's first training tour was cloudy, which flattened two peaks of the perceptual-change
curve; the later, sunnier tours showed the borders. The bench world does the same: trained on a
cloudy loop, the model has one region over the end of H1 and the first half of H2, where a
sunny loop's curve has a border (the sunlit stretch).

1. Split candidates (``NoveltyMonitor.find_splits``) for models trained on a cloudy and on a sunny
   loop, against every other loop: which regions, where, and none where the days agree.
2. The thesis's case — trained on the cloudy loop, split with a sunny one — judged on two held-out
   loops (another sunny day, another cloudy day): the region recognised for each frame against the
   truth (the region of the nearest training pose, by the model's regions before or after the
   split), by ``A_j`` (eq. 4.5) and by the monitor's tracker; beside the model left unsplit, over
   the whole loop and on the stretch of the split region.
3. Cost: ``find_splits`` on a loop beside ``model.update`` on the same loop (the other way a
   further tour teaches the model).

Run: ``python benchmarks/bench_split.py [--width 360 --height 240] [--cache DIR]``
(``--cache``: keep the rendered loops there as ``.npz`` and reuse them).
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

import numpy as np

TOURS = {"cloudy3": ("cloudy", 3), "sunny1": ("sunny", 1), "sunny2": ("sunny", 2), "cloudy7": ("cloudy", 7)}


def _tour(name: str, w: int, h: int, cache: Path | None):
    from sim_worlds import TourGenerator, TourSpec

    day, seed = TOURS[name]
    g = TourGenerator(TourSpec(width=w, height=h, seed=seed, day=day, masks=False))
    f = cache / f"split_{name}_{w}x{h}.npz" if cache else None
    if f is not None and f.exists():
        frames = list(np.load(f)["frames"])
    else:
        frames = [g.render(i, False)[0] for i in range(len(g))]
        if f is not None:
            f.parent.mkdir(parents=True, exist_ok=True)
            np.savez(f, frames=np.array(frames))
    return frames, g.poses


def _nearest_pose(train_poses, poses) -> np.ndarray:
    """Per frame, the training frame at the nearest pose facing the same way (yaw within 45°)."""
    d = np.hypot(train_poses.x[None] - poses.x[:, None], train_poses.y[None] - poses.y[:, None])
    turn = np.abs(np.angle(np.exp(1j * (train_poses.yaw[None] - poses.yaw[:, None]))))
    return np.argmin(d + 100.0 * (turn > np.pi / 4), axis=1)


def _recognised(monitor, frames) -> tuple[np.ndarray, np.ndarray]:
    """The region of every frame by ``A_j`` (eq. 4.5) and by the monitor's tracker (nearest frames)."""
    import hdloc

    aj = np.array([monitor.model.recognize(f).region for f in frames])
    t = hdloc.memory.FrameTracker(monitor.frames_)
    return aj, np.array([t.step_features(monitor.patches_.features(f)).label for f in frames])


def _candidates(monitors, tours) -> dict:
    """Part 1: the split candidates each trained monitor finds on every other loop (timed)."""
    print(
        "\n1. split candidates (region: the further loop's border → the training frame it lines up with; the "
        "region's training frames)"
    )
    found = {}
    for k, mon in monitors.items():
        for other in TOURS:
            if other == k:
                continue
            t = time.perf_counter()
            c = mon.find_splits(tours[other][0])
            found[k, other] = (c, time.perf_counter() - t)
            desc = (
                "; ".join(
                    f"region {x.region}: {x.borders} → {x.training_borders} of [{x.training_start}, {x.training_end})"
                    for x in c
                )
                or "none"
            )
            print(f"  trained on {k:<8} further loop {other:<8} {desc}")
    return found


def _split_and_recognise(base, tours) -> None:
    """Part 2: the cloudy model split with the sunny loop, both recognising held-out loops."""
    print(
        "\n2. trained on cloudy3, split with sunny1; recognised region = truth (the nearest training pose's region), "
        "held-out loops"
    )
    split = copy.deepcopy(base)
    cands = split.split_regions(tours["sunny1"][0])
    print(
        f"  split: {[(c.region, c.regions) for c in cands]}; {base.model.n_regions} → {split.model.n_regions} regions"
    )
    train_poses = tours["cloudy3"][1]
    n0 = len(train_poses)
    print(
        f"  {'held-out loop':<14} {'model':<10} {'regions':>7} {'A_j':>6} {'tracker':>8}   on the split stretch: "
        f"{'A_j':>5} {'tracker':>8}"
    )
    for held in ("sunny2", "cloudy7"):
        frames, poses = tours[held]
        near = _nearest_pose(train_poses, poses)
        stretch = np.zeros(len(frames), bool)
        for c in cands:
            stretch |= (near >= c.training_start) & (near < c.training_end)
        for name, mon in (("unsplit", base), ("split", split)):
            truth = mon.model.training_regions(n0)[near]
            aj, tr = _recognised(mon, frames)
            ok_a, ok_t = aj == truth, tr == truth
            on = f"{ok_a[stretch].mean():>5.2f} {ok_t[stretch].mean():>8.2f}" if stretch.any() else "    -        -"
            print(
                f"  {held:<14} {name:<10} {mon.model.n_regions:>7} {ok_a.mean():>6.2f} {ok_t.mean():>8.2f}   "
                f"{'':>21}{on}"
            )


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--width", type=int, default=360)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--cache", type=Path, default=None, help="keep/reuse the rendered loops here")
    a = p.parse_args()
    import hdloc

    W, H = a.width, a.height
    t0 = time.perf_counter()
    tours = {k: _tour(k, W, H, a.cache) for k in TOURS}
    print(
        f"{W}x{H}: {len(tours)} loops ({', '.join(f'{k} {len(v[0])}' for k, v in tours.items())} frames), ready in "
        f"{time.perf_counter() - t0:.0f} s"
    )
    monitors = {}
    for k in ("cloudy3", "sunny1"):
        frames = tours[k][0]
        model = hdloc.train_location_model(frames, hdloc.LocationConfig.for_tour(len(frames), W, H))
        monitors[k] = hdloc.NoveltyMonitor(model, hdloc.MonitorConfig(lighting=False)).fit(frames)
        print(f"  trained on {k}: {model.n_regions} regions starting at frames {model.region_starts.tolist()}")
    found = _candidates(monitors, tours)
    base = monitors["cloudy3"]
    _split_and_recognise(base, tours)
    print("\n3. cost on the sunny1 loop (trained on cloudy3)")
    frames = tours["sunny1"][0]
    c, t_find = found["cloudy3", "sunny1"]
    m = copy.deepcopy(base.model)
    t = time.perf_counter()
    m.update(frames)
    t_up = time.perf_counter() - t
    print(f"  model.update        {1000 * t_up / len(frames):7.1f} ms/frame  (baseline)")
    print(f"  monitor.find_splits {1000 * t_find / len(frames):7.1f} ms/frame  ({t_find / t_up:.1f}x)")


if __name__ == "__main__":
    main()
