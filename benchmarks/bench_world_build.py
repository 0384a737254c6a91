"""What building a world costs with its textures kept from an earlier build in the process (a tour
with other objects, the same walls) beside building it with every texture drawn afresh, the two
taking turns so the ratio does not carry the machine's drift. Byte-identical frames either way
(tests/world/test_build.py). Run: ``python benchmarks/bench_world_build.py [--world thesis_floor3] [--builds 3]``."""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--world", default="thesis_floor3")
    p.add_argument("--builds", type=int, default=3, help="builds of each kind")
    a = p.parse_args()
    from sim_worlds import ObjectPlacement, clear_world_cache, get_world
    from sim_worlds.build.textures import forget_textures

    get_world(a.world, details=True)  # the first build also pays MuJoCo's and numpy's warm-up
    fresh, kept = [], []
    for k in range(a.builds):
        cone = (ObjectPlacement("cone", 10.0 + k, 0.3),)  # another world each time: the walls the same
        clear_world_cache()  # the textures go too
        t = time.perf_counter()
        get_world(a.world, objects=cone, details=True)
        fresh.append(time.perf_counter() - t)
        t = time.perf_counter()
        get_world(a.world, objects=(ObjectPlacement("bin", 10.0 + k, -0.3),), details=True)
        kept.append(time.perf_counter() - t)
    forget_textures()
    f, s = float(np.median(fresh)) * 1000, float(np.median(kept)) * 1000
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"{a.world} with its fittings, median of {a.builds} builds of each kind")
    print(f"  every texture drawn afresh (baseline): {f:7.0f} ms a world")
    print(f"  textures kept from the last build:     {s:7.0f} ms a world ({f / s:.1f}x faster)")
    print(f"  peak memory {peak:.0f} MiB")


if __name__ == "__main__":
    main()
