"""Rendering cost of the corridor world beside a plain MuJoCo render of a one-box scene, with
everything drawn (``World.culling`` off: no culling of what the camera cannot see, the floor and
ceiling whole) and with its picture difference, with ground truth from every pixel and from the
patch grid's resolution (``TourSpec(truth="grid")``), the robot camera's cost beside the render's
(``TourSpec(camera="robot")``: white balance, exposure, noise and JPEG), and tour-writing throughput.
The one-box scene is timed in the same interleaved blocks as the world's frames, so the ratio
does not carry the machine's drift between two measurements.
Run: ``python benchmarks/bench_render.py [--tour-frames 600]``."""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np
from _common import median_ms


def culled_and_whole(g, frames, box=None, blocks: int = 3) -> tuple[float, float, float, float, float]:
    """ms a frame with ``World.culling`` on and off and of the one-box scene (``box()``, one
    render, as many times as there are frames), in interleaved blocks over the same frames, and the
    pictures' mean absolute difference and share of pixels differing by more than 8."""
    on, off, one_box, diffs = [], [], [], []
    for _ in range(blocks):
        if box is not None:
            box()  # warm
            for _i in frames:
                t = time.perf_counter()
                box()
                one_box.append(time.perf_counter() - t)
        for culling, out in ((True, on), (False, off)):
            g.world.culling = culling
            g.render(frames[0], with_truth=False)  # warm
            for i in frames:
                t = time.perf_counter()
                g.render(i, with_truth=False)
                out.append(time.perf_counter() - t)
    for i in frames:
        pics = []
        for culling in (True, False):
            g.world.culling = culling
            pics.append(g.render(i, with_truth=False)[0].astype(int))
        d = np.abs(pics[0] - pics[1])
        diffs.append((d.mean(), (d.max(2) > 8).mean()))
    g.world.culling = True
    mean, share = np.mean(diffs, axis=0)
    base = 1000 * float(np.median(one_box)) if one_box else float("nan")
    return base, 1000 * float(np.median(on)), 1000 * float(np.median(off)), float(mean), float(share)


def truth_costs(g, gg, frames, blocks: int = 3) -> tuple[float, float, float]:
    """Median ms of a frame without truth, with pixel truth (``g``) and with grid truth (``gg``,
    nan when it falls back to pixels), in interleaved blocks over the same frames."""
    out = {"none": [], "pixels": [], "grid": []}
    for gen in (g, gg):
        gen.render(frames[0], with_truth=True)  # warm
    for _ in range(blocks):
        for key, gen, truth in (("none", g, False), ("pixels", g, True), ("grid", gg, True)):
            if key == "grid" and gen.truth_renderer is None:
                continue
            for i in frames:
                t = time.perf_counter()
                gen.render(i, with_truth=truth)
                out[key].append(time.perf_counter() - t)
    med = {k: 1000 * float(np.median(v)) if v else float("nan") for k, v in out.items()}
    return med["none"], med["pixels"], med["grid"]


def _print_rows(rows) -> None:
    print(
        f"{'setting':<18} {'one-box ms':>10} {'world ms':>9} {'all drawn':>10} {'world/box':>10} {'all/box':>8} "
        f"{'|diff|':>7} {'px > 8':>7} {'same, ms':>9} {'+truth ms':>10} {'+grid truth':>12} {'truth share':>11} "
        f"{'grid share':>10}"
    )
    for name, base, plain, whole, diff, share, same, truth, grid in rows:
        print(
            f"{name:<18} {base:>10.2f} {plain:>9.2f} {whole:>10.2f} {plain / base:>9.1f}x {whole / base:>7.1f}x "
            f"{diff:>7.3f} {share:>7.2%} {same:>9.2f} {truth:>10.2f} {grid:>12.2f} {(truth - same) / truth:>10.0%} "
            f"{(grid - same) / grid:>10.0%}"
        )
    print("(same, ms: the frames the truth was timed on, without it, interleaved with it; the shares are of those)")


def renderer_setup(n: int = 4, w: int = 240, h: int = 160) -> None:
    """ms from a world to its first frame: a ``mujoco.Renderer`` of its own (its own GL context, as
    every renderer had before the shared context) beside the library's ``FrameRenderer`` (the
    thread's shared GL context), on the same posed worlds, taking turns."""
    import mujoco

    from sim_worlds import FrameRenderer, TourGenerator, TourSpec

    own, shared = [], []
    for seed in range(n):
        g = TourGenerator(TourSpec(width=w, height=h, frames=20, seed=seed))
        g.render(0, with_truth=False)  # poses the world (and, the first time, makes the shared context)
        for kind in ("own", "shared") if seed % 2 else ("shared", "own"):
            t = time.perf_counter()
            if kind == "own":
                r = mujoco.Renderer(g.world.model, h, w)
                r.update_scene(g.world.data, camera=g.world.cam_id)
                r.render()
            else:
                r = FrameRenderer(g.world, w, h)
                r.rgb()
            (own if kind == "own" else shared).append(time.perf_counter() - t)
            r.close()
        g.close()
    a, b = 1000 * float(np.median(own)), 1000 * float(np.median(shared))
    print(
        f"a world's first {w}x{h} frame: {b:.0f} ms in the shared GL context (FrameRenderer), "
        f"{a:.0f} ms with a mujoco.Renderer of its own ({a / b:.1f}x; medians of {n} worlds)"
    )


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--tour-frames", type=int, default=600)
    a = p.parse_args()
    import mujoco

    from sim_worlds import TourGenerator, TourSpec, ensure_backend, write_tour

    ensure_backend()
    spec = mujoco.MjSpec()
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 720, 480
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[1, 1, 1], rgba=[1, 0, 0, 1])
    spec.worldbody.add_camera(name="c", pos=[0, -5, 1], xyaxes=[1, 0, 0, 0, 0, 1])
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    rows, shots = [], []
    for w, h in ((720, 480), (64, 64)):
        r = mujoco.Renderer(m, h, w)
        for quality in ("fast", "quality") if w == 720 else ("fast",):
            g = TourGenerator(TourSpec(width=w, height=h, quality=quality, frames=200))
            # the one-box scene in the same interleaved blocks as the world's frames
            base, plain, whole, diff, share = culled_and_whole(
                g, list(range(10, 200, 6)), lambda: (r.update_scene(d, camera="c"), r.render())
            )
            gg = TourGenerator(TourSpec(width=w, height=h, quality=quality, frames=200, truth="grid"))
            # the truth's cost: each frame with and without it, interleaved, on the same frames
            frames_only, pixels, grid = truth_costs(g, gg, list(range(10, 200, 6)))
            rows.append((f"{w}x{h} {quality}", base, plain, whole, diff, share, frames_only, pixels, grid))
            if w == 720 and quality == "fast":
                shots = [g.render(i, with_truth=False)[0] for i in range(10, 200, 19)]
            g.close()
            gg.close()
        r.close()
    _print_rows(rows)
    from sim_worlds.render.camera import Camera, get_camera

    cam = Camera(get_camera("robot"), seed=0)
    k = iter(range(10**6))
    robot = median_ms(lambda: cam.apply(shots[next(k) % len(shots)], next(k)), 30)
    fast = rows[0][2]
    print(f"robot camera on 720x480 frames: {robot:.2f} ms a frame, {robot / fast:.2f}x the render ({fast:.2f} ms)")
    for truth in ("pixels", "grid"):
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            write_tour(TourSpec(frames=a.tour_frames, truth=truth), f"{tmp}/t", progress=False)
            dt = time.perf_counter() - t
        print(
            f"tour of {a.tour_frames} frames 720x480 with {truth} truth written in {dt:.1f} s "
            f"({a.tour_frames / dt:.1f} frames/s; target >= 30 frames/s)"
        )
    renderer_setup()


if __name__ == "__main__":
    main()
