"""A sweep's throughput: the same cells one by one in this process (no Ray: the baseline), then on
local Ray with 1 and with 2 worker CPUs, each from an empty tour cache. Prints wall time,
cells/minute, s/cell, frames/s (rendered and scored frames of both tours) and the peak memory of a
worker. Run: ``python benchmarks/bench_sweep.py [--buildings 4 --frames 200 --width 360 --height 240]``
(needs the ``scale`` extra).
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path


def main() -> None:
    from hdloc.studies.sweep import SweepConfig, run_cell, run_sweep

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--buildings", type=int, default=4)
    ap.add_argument("--first", type=int, default=101, help="the first procedural building's number")
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--width", type=int, default=360)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--cpus", default="1,2", help="Ray worker CPUs to measure, comma-separated")
    a = ap.parse_args()
    worlds = tuple(f"procedural-{k}" for k in range(a.first, a.first + a.buildings))
    print(
        f"{len(worlds)} cells (procedural buildings, sunny -> cloudy), {a.frames} frames a tour, {a.width}x{a.height}"
    )
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_sweep") as root:

        def config(name: str, cpus: int | None = None) -> SweepConfig:
            return SweepConfig(
                worlds=worlds, frames=a.frames, width=a.width, height=a.height, out=str(Path(root) / name), cpus=cpus
            )

        c = config("serial")
        t = time.perf_counter()
        for cell in c.cells():
            run_cell(c, cell)
        wall = time.perf_counter() - t
        results.append(
            ("one by one, in this process (no Ray)", wall, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
        )
        for cpus in (int(x) for x in a.cpus.split(",")):
            c = config(f"ray{cpus}", cpus)
            t = time.perf_counter()
            rows = run_sweep(c, progress=False)
            wall = time.perf_counter() - t  # Ray's start and stop included
            failed = [r for r in rows if r["status"] != "ok"]
            if failed:
                raise SystemExit(f"{len(failed)} cells failed: {failed[0]['error']}")
            results.append(
                (f"Ray, {cpus} worker CPU{'s' if cpus > 1 else ''}", wall, max(r["worker_peak_kb"] for r in rows))
            )
    n = len(worlds)
    frames = 2 * a.frames * n
    base = results[0][1]
    print(
        f"{'':40s} {'wall s':>8s} {'cells/min':>10s} {'s/cell':>7s} {'frames/s':>9s} {'peak MB':>8s} {'speed-up':>9s}"
    )
    for name, wall, peak_kb in results:
        print(
            f"{name:40s} {wall:8.1f} {60 * n / wall:10.2f} {wall / n:7.1f} {frames / wall:9.1f} {peak_kb / 1024:8.0f} "
            f"{base / wall:8.2f}x"
        )
    print("(peak MB: this process for the baseline, the largest Ray worker otherwise)")


if __name__ == "__main__":
    main()
