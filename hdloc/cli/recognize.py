"""``hdloc recognize``: the region of every frame of a video, an image folder or a tour."""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np

from .._core.atomic import atomic_open, write_text_atomic
from ..recognition.model import load_model
from ._common import check_new_file, open_tour


def recognize_tour(model, tour, progress: bool = True) -> tuple[list, float]:
    from tqdm.auto import tqdm

    stream = model.stream()
    out = []
    t_total = 0.0
    for frame, truth in tqdm(tour, total=len(tour), desc="recognise", unit="frame", disable=not progress):
        t = time.perf_counter()
        r = stream.step(frame)
        t_total += time.perf_counter() - t
        novel = (
            float(np.mean(r.patch_distances > model.novelty_threshold_))
            if model.novelty_threshold_ is not None
            else float("nan")
        )
        out.append((truth, r, novel))
    return out, t_total / max(len(out), 1) * 1000


def cmd_recognize(model_path: str, source: str, out: str | None, force: bool = False) -> Path | None:
    check_new_file(out, force)
    model = load_model(model_path)
    tour = open_tour(source)
    results, ms = recognize_tour(model, tour)
    rows = [
        {
            "frame": t["frame"],
            "region": r.region,
            "best_distance": float(r.distances.min()),
            "novel_fraction": n,
            "distances": " ".join(f"{d:.4f}" for d in r.distances),
        }
        | (
            {"place_region": r.place.label, "place_frame": r.place.frame, "place_confidence": r.place.frame_confidence}
            if r.place is not None
            else {}
        )
        for t, r, n in results
    ]
    if out is None:
        for row in rows:
            print(row["frame"], row["region"], f"{row['best_distance']:.4f}", f"{row['novel_fraction']:.3f}")
        return None
    p = Path(out)
    if p.suffix == ".json":
        write_text_atomic(
            p, json.dumps({"model": model_path, "source": source, "ms_per_frame": ms, "frames": rows}, indent=1)
        )
    else:
        with atomic_open(p, "w", newline="") as f:
            wr = csv.DictWriter(f, fieldnames=list(rows[0]))
            wr.writeheader()
            wr.writerows(rows)
    return p


def run(a) -> None:
    """``hdloc recognize`` with parsed arguments."""
    out = cmd_recognize(a.model, a.input, a.out, a.force)
    if out:
        print(f"wrote {out}")
