"""How close the corridor world's frames are to real footage, in what hdloc is built on, and what
the fittings cost to render.

For the default world and a procedural building, each as it was before the fittings
(``details=False``, the plain world) and as it is now, through the ideal camera and the robot-like
one, and for the shared real footage resized to the same width: non-zero bins per patch, distinct
bins per frame, edge density (OpenCV's Canny), and the earth mover's distances of the hue,
saturation and value histograms to the footage's (``hdloc.evaluation.realism``). Then the render
cost of each world beside its plain form in the same run, and a sheet of frames beside real ones.

Run: ``python benchmarks/bench_realism.py [--width 720 --height 480 --frames 200 --every 10
--out runs/realism]``.
"""

from __future__ import annotations

import argparse
import glob
import json
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

REAL = Path(__file__).resolve().parents[2] / "shared" / "realdata" / "gardens_point" / "day_left"


def real_frames(width: int, every: int) -> list[np.ndarray]:
    from hdloc.evaluation.realism import resize_to_width

    out = []
    for f in sorted(glob.glob(str(REAL / "*.jpg")))[::every]:
        img = cv2.cvtColor(cv2.imread(f), cv2.COLOR_BGR2RGB)
        out.append(resize_to_width(img, width))
    return out


def world_frames(world: str, details: bool, camera: str, a) -> tuple[list[np.ndarray], float]:
    """Every ``a.every``-th frame of a cloudy loop, and the median ms of rendering one (no truth)."""
    from sim_worlds import TourGenerator, TourSpec

    spec = TourSpec(world=world, day="cloudy", frames=a.frames, width=a.width, height=a.height, masks=False)
    g = TourGenerator(replace(spec, camera=camera, details=details))
    frames, ts = [], []
    for i in range(0, len(g), a.every):
        t = time.perf_counter()
        frames.append(g.render(i, with_truth=False)[0])
        ts.append(time.perf_counter() - t)
    g.close()
    return frames, float(np.median(ts[1:]) * 1000)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--width", type=int, default=720)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--worlds", default="thesis_floor3,procedural-1")
    ap.add_argument("--out", default="runs/realism")
    a = ap.parse_args()
    from hdloc.evaluation.realism import frame_statistics, histogram_distances
    from sim_worlds import ensure_backend

    ensure_backend()
    if not REAL.exists():
        raise SystemExit(f"error: the real footage {REAL} is not there")
    real = real_frames(a.width, a.every)
    rs = frame_statistics(real)
    rows = [("Gardens Point day_left", "-", rs, None, None)]
    sheet = {}
    for world in a.worlds.split(","):
        for details in (False, True):
            for camera in ("ideal", "robot"):
                frames, ms = world_frames(world, details, camera, a)
                rows.append(
                    (world, f"{'fittings' if details else 'plain'}, {camera}", frame_statistics(frames), ms, None)
                )
                if camera == "robot":
                    sheet[(world, details)] = frames
    base = {(r[0], r[1].split(",")[1]): r[3] for r in rows[1:] if r[1].startswith("plain")}
    print(
        f"\nframe statistics at {a.width}x{a.height} (real footage {real[0].shape[1]}x{real[0].shape[0]}), "
        f"every {a.every}th frame"
    )
    head = f"{'frames':<26} {'world':<18} {'nz/patch':>8} {'bins/frame':>10} {'edges':>7} "
    head += f"{'EMD h':>6} {'EMD s':>6} {'EMD v':>6} {'ms':>6} {'x plain':>7}"
    print(head)
    out = []
    for name, kind, st, ms, _ in rows:
        d = histogram_distances(st, rs)
        ratio = ms / base[(name, kind.split(",")[1])] if ms is not None else None
        print(
            f"{name:<26} {kind:<18} {st.nonzero_bins_per_patch:>8.1f} {st.distinct_bins_per_frame:>10.0f} "
            f"{st.edge_density:>7.3f} {d['hue']:>6.3f} {d['saturation']:>6.3f} {d['value']:>6.3f} "
            + (f"{ms:>6.1f} {ratio:>6.2f}x" if ms is not None else "")
        )
        out.append(
            {
                "source": name,
                "variant": kind,
                **st.to_dict(),
                "emd_to_real": d,
                "render_ms": ms,
                "render_x_plain": ratio,
            }
        )
    print(
        f"targets (0.7x the footage): nz/patch >= {0.7 * rs.nonzero_bins_per_patch:.1f}, bins/frame >= "
        f"{0.7 * rs.distinct_bins_per_frame:.0f}, edges >= {0.7 * rs.edge_density:.3f}; "
        "EMD at most half the plain world's"
    )
    outdir = Path(a.out)
    outdir.mkdir(parents=True, exist_ok=True)
    (outdir / "realism.json").write_text(json.dumps(out, indent=1))
    # the sheet: real frames on top, then each world plain and with its fittings (robot camera)
    from hdloc.evaluation.realism import frame_sheet

    rows = [[f[i] for i in (0, len(f) // 3, 2 * len(f) // 3)] for f in (real, *sheet.values())]
    img = frame_sheet(rows, a.width // 2, a.height // 2)
    cv2.imwrite(str(outdir / "sheet.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    print(
        f"wrote {outdir / 'realism.json'} and {outdir / 'sheet.png'} (rows: real footage, then "
        + ", ".join(f"{w} {'with fittings' if d else 'plain'}" for w, d in sheet)
        + ")"
    )


if __name__ == "__main__":
    main()
