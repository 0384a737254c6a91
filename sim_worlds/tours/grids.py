"""The patch-grid masks of a tour on their way to ``masks.npz``: each frame's grids encoded into its
row of ``progress.jsonl`` (sparse where a grid is mostly empty), and every frame's rows decoded into
the arrays of the file. One table says how each grid is kept."""

from __future__ import annotations

import numpy as np

__all__ = ["GRIDS", "encode_grids", "decode_grids"]

#: grid -> (dtype, value where nothing is, how a frame's grid is kept in its row):
#: ``ids`` — the cells holding a value and their values; ``cells`` — the True cells; ``dense`` — every cell
GRIDS = {
    "object_grid": (np.int16, -1, "ids"),
    "reflection_grid": (np.bool_, False, "cells"),
    "fixture_grid": (np.int8, 0, "ids"),
    "material_grid": (np.int16, -1, "dense"),
    "person_grid": (np.bool_, False, "cells"),
}


def encode_grids(masks: dict) -> dict:
    """A frame's grids as its row keeps them (``_<name>``); a grid the frame lacks is kept empty."""
    out = {}
    for name, (_, empty, kind) in GRIDS.items():
        g = masks.get(name)
        if kind == "dense":
            out[f"_{name}"] = None if g is None else g.ravel().tolist()
        elif kind == "cells":
            out[f"_{name}"] = [] if g is None else np.flatnonzero(g).tolist()
        else:
            cells = np.zeros(0, np.int64) if g is None else np.flatnonzero(g != empty)
            out[f"_{name}"] = (cells.tolist(), [] if g is None else g.flat[cells].tolist())
    return out


def decode_grids(rows: list[dict], shape: tuple[int, int]) -> dict[str, np.ndarray]:
    """Every frame's grids from the rows :func:`encode_grids` filled, popping their keys; rows written
    before a grid existed leave it empty."""
    n = len(rows)
    out = {name: np.full((n, *shape), empty, dtype) for name, (dtype, empty, _) in GRIDS.items()}
    for r in rows:
        i = r["frame"]
        for name, (_, _, kind) in GRIDS.items():
            v = r.pop(f"_{name}", None)
            if v is None:
                continue
            if kind == "dense":
                out[name][i].flat[:] = v
            elif kind == "cells":
                out[name][i].flat[v] = True
            else:
                out[name][i].flat[v[0]] = v[1]
    return out
