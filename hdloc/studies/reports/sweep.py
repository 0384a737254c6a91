"""A sweep's results: ``results.csv`` (one row per cell), ``summary.json`` (each method's accuracy
over the cells and per building, the day × day table, run times) and ``report.md`` with pictures
(accuracy per building as a distribution per method, day × day heat maps, the slowest cells)."""

from __future__ import annotations

import csv
import io
import time
from pathlib import Path

import numpy as np

from ..._core.atomic import write_text_atomic
from ..outputs import write_json
from .plots import save_figure

__all__ = ["write_results", "summarise"]

_FIRST = (
    "world",
    "train_day",
    "test_day",
    "seed",
    "condition",
    "status",
    "error",
    "train_frames",
    "test_frames",
    "labels",
)
_LAST = ("render_s", "cell_s", "run_id", "node", "pid", "worker_peak_kb")


def write_results(out: Path, config, rows: list[dict], n_cells: int, run: dict) -> dict:
    """Write ``results.csv``, ``summary.json`` and ``report.md`` (+ ``figures/``) for the finished
    ``rows`` of a sweep of ``n_cells`` cells; returns the summary."""
    _write_csv(out / "results.csv", rows, config.methods)
    summary = summarise(config, rows, n_cells, run)
    write_json(out / "summary.json", summary)
    figures = _figures(out, config, rows, summary)
    _write_text(out / "report.md", _markdown(config, rows, summary, figures))
    return summary


def _columns(rows: list[dict], methods) -> list[str]:
    per = [f"{m}_{k}" for m in methods for k in ("accuracy", "macro", "worst", "ms_per_frame", "fit_s", "s")]
    known = list(_FIRST) + per + list(_LAST)
    extra = sorted({k for r in rows for k in r} - set(known))
    return known + extra


def _write_csv(path: Path, rows: list[dict], methods) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=_columns(rows, methods), restval="", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    _write_text(path, buf.getvalue())


def _write_text(path: Path, text: str) -> None:
    write_text_atomic(path, text)


def _stats(values) -> dict:
    v = np.asarray(values, float)
    if v.size == 0:
        return {"n": 0}
    return {
        "n": int(v.size),
        "mean": float(v.mean()),
        "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
        "median": float(np.median(v)),
        "min": float(v.min()),
        "max": float(v.max()),
    }


def summarise(config, rows: list[dict], n_cells: int, run: dict) -> dict:
    """Each method's accuracy over the finished cells, per building (the mean over its cells) and
    train day × test day; counts, failures and how fast the cells ran."""
    ok = [r for r in rows if r.get("status") == "ok"]
    methods: dict = {}
    for m in config.methods:
        key = f"{m}_accuracy"
        per_building = {
            w: float(np.mean([r[key] for r in ok if r["world"] == w])) for w in config.worlds if _any(ok, world=w)
        }
        days = {
            a: {b: float(np.mean(v)) for b in config.test_days if (v := _vals(ok, key, train_day=a, test_day=b))}
            for a in config.train_days
        }
        conditions = _per_condition(ok, key, config.conditions)
        methods[m] = {
            "per_condition": conditions,
            "cells": _stats([r[key] for r in ok]),
            "per_building": per_building,
            "buildings": _stats(list(per_building.values())),
            "day_by_day": days,
            "ms_per_frame": _stats([r[f"{m}_ms_per_frame"] for r in ok]),
        }
    wall = run.get("wall_s", 0.0)
    ran = run.get("cells_run", 0)
    return {
        "format": "hdloc-sweep-summary",
        "cells": n_cells,
        "finished": len(ok),
        "failed": [{"cell": _cell_name(r), "error": r.get("error", "")} for r in rows if r.get("status") != "ok"],
        "missing": n_cells - len(rows),
        "methods": methods,
        "this_run": {"cells_run": ran, "wall_s": wall, "cells_per_minute": 60 * ran / wall if wall > 0 and ran else 0},
        "cell_s": _stats([r["cell_s"] for r in ok]),
        "config": config.to_dict(),
        "written": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }


def _per_condition(ok: list[dict], key: str, conditions) -> dict:
    """Per condition: the mean of ``key`` over its cells, and its worst building's mean."""
    out = {}
    for c in conditions:
        cells = [r for r in ok if r.get("condition", "plain") == c]
        if cells:
            by_world = [
                np.mean([r[key] for r in cells if r["world"] == w]) for w in sorted({r["world"] for r in cells})
            ]
            out[c] = {"mean": float(np.mean([r[key] for r in cells])), "worst_building": float(min(by_world))}
    return out


def _any(rows, **kw) -> bool:
    return any(all(r[k] == v for k, v in kw.items()) for r in rows)


def _vals(rows, key, **kw) -> list[float]:
    return [r[key] for r in rows if all(r[k] == v for k, v in kw.items())]


def _cell_name(r: dict) -> str:
    c = r.get("condition", "plain")
    return f"{r['world']} {r['train_day']}→{r['test_day']} seed {r['seed']}" + ("" if c == "plain" else f" ({c})")


# ---------------------------------------------------------------------------------------- pictures


def _figures(out: Path, config, rows: list[dict], summary: dict) -> list[str]:
    """The pictures (matplotlib, from the ``report`` extra); none, and the report says so, without it."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    ok = [r for r in rows if r.get("status") == "ok"]
    if not ok:
        return []
    (out / "figures").mkdir(exist_ok=True)
    names = []
    for name, draw in (("accuracy_by_building.png", _plot_buildings), ("day_by_day.png", _plot_days)):
        fig = draw(plt, config, summary)
        save_figure(fig, out / "figures" / name)
        plt.close(fig)
        names.append(f"figures/{name}")
    return names


def _plot_buildings(plt, config, summary):
    methods = config.methods
    fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(methods), 3.6), dpi=110)
    data = [list(summary["methods"][m]["per_building"].values()) for m in methods]
    ax.boxplot([[100 * x for x in d] for d in data], showfliers=False)
    rng = np.random.default_rng(0)  # jitter of the dots only
    for k, d in enumerate(data, 1):
        ax.scatter(k + rng.uniform(-0.12, 0.12, len(d)), [100 * x for x in d], s=12, alpha=0.7, zorder=3)
    ax.set_xticks(range(1, len(methods) + 1), methods)
    ax.set_ylabel("accuracy per building (%)")
    ax.set_ylim(0, 102)
    ax.set_title(f"{len(data[0])} buildings, mean over days and seeds", fontsize=9)
    fig.tight_layout()
    return fig


def _plot_days(plt, config, summary):
    methods = config.methods
    fig, axes = plt.subplots(1, len(methods), figsize=(0.6 + 2.6 * len(methods), 2.9), dpi=110, squeeze=False)
    for ax, m in zip(axes[0], methods):
        table = summary["methods"][m]["day_by_day"]
        grid = np.array([[table[a].get(b, np.nan) for b in config.test_days] for a in config.train_days]) * 100
        ax.imshow(grid, vmin=0, vmax=100, cmap="viridis")
        for (i, j), v in np.ndenumerate(grid):
            if np.isfinite(v):
                ax.text(j, i, f"{v:.0f}", ha="center", va="center", color="w" if v < 60 else "k", fontsize=8)
        ax.set_xticks(range(len(config.test_days)), config.test_days, rotation=45, fontsize=7)
        ax.set_yticks(range(len(config.train_days)), config.train_days, fontsize=7)
        ax.set_title(m, fontsize=9)
        ax.set_xlabel("test day", fontsize=7)
    axes[0][0].set_ylabel("training day", fontsize=7)
    fig.tight_layout()
    return fig


def _markdown(config, rows: list[dict], summary: dict, figures: list[str]) -> str:
    ok = [r for r in rows if r.get("status") == "ok"]
    c = summary
    lines = [
        "# Sweep",
        "",
        f"{len(config.worlds)} worlds × {len(config.train_days)} training days × {len(config.test_days)} test days × "
        f"{config.seeds} seeds = {c['cells']} cells at {config.width}×{config.height}, "
        f"{config.frames or 'all'} frames per tour, camera {config.camera!r}, scored by {config.by}.",
        f"Finished {c['finished']}, failed {len(c['failed'])}, not run {c['missing']}. This run: "
        f"{c['this_run']['cells_run']} cells in {c['this_run']['wall_s']:.0f} s "
        f"({c['this_run']['cells_per_minute']:.2f} cells/minute).",
        "",
        "| method | mean over cells | std | per building: median | min | max | ms/frame |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for m in config.methods:
        s, b = c["methods"][m]["cells"], c["methods"][m]["buildings"]
        if s["n"] == 0:
            lines.append(f"| {m} | – | – | – | – | – | – |")
            continue
        ms = c["methods"][m]["ms_per_frame"]["mean"]
        lines.append(
            f"| {m} | {100 * s['mean']:.1f} % | {100 * s['std']:.1f} | {100 * b['median']:.1f} % | "
            f"{100 * b['min']:.1f} % | {100 * b['max']:.1f} % | {ms:.1f} |"
        )
    if len(config.conditions) > 1:
        lines += ["", "| method | " + " | ".join(config.conditions) + " |", "|---|" + "---:|" * len(config.conditions)]
        for m in config.methods:
            per = c["methods"][m]["per_condition"]
            cols = [f"{100 * per[k]['mean']:.1f} %" if k in per else "–" for k in config.conditions]
            lines.append(f"| {m} | " + " | ".join(cols) + " |")
    lines += [""] + [f"![{Path(f).stem}]({f})" for f in figures]
    if not figures and ok:
        lines.append('No pictures: they need matplotlib (`pip install -e ".[report]"`).')
    slow = sorted(ok, key=lambda r: -r["cell_s"])[:10]
    if slow:
        lines += [
            "",
            "## The slowest cells",
            "",
            "Training and scoring (s) is the cell's own time; its tours were rendered before it (a tour shared by",
            "several cells counts in each; 0 when it came from the cache).",
            "",
            "| cell | training and scoring s | of which per method (s) | its tours' rendering s |",
            "|---|---:|---|---:|",
        ]
        for r in slow:
            per = ", ".join(f"{m} {r[f'{m}_s']:.1f}" for m in config.methods)
            lines.append(f"| {_cell_name(r)} | {r['cell_s']:.1f} | {per} | {r['render_s']:.1f} |")
    if c["failed"]:
        lines += ["", "## Failed cells", ""] + [f"- {f['cell']}: {f['error']}" for f in c["failed"]]
    return "\n".join(lines) + "\n"
