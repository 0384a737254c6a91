"""``hdloc sweep``: many experiments as Ray tasks (:func:`hdloc.studies.sweep.run_sweep`)."""

from __future__ import annotations

import sys

from ..studies.sweep import SweepConfig, parse_conditions, parse_days, parse_worlds, run_sweep


def config_from_args(a) -> SweepConfig:
    return SweepConfig(
        worlds=parse_worlds(a.worlds),
        train_days=parse_days(a.train_days),
        test_days=parse_days(a.test_days),
        seeds=a.seeds,
        frames=a.frames,
        width=a.width,
        height=a.height,
        methods=tuple(m.strip() for m in a.methods.split(",") if m.strip()),
        by=a.by,
        camera=a.camera,
        out=a.out,
        tours=a.tours,
        address=a.address,
        cpus=a.cpus,
        cell_memory_gb=a.cell_memory_gb,
        force=a.force,
        conditions=parse_conditions(a.conditions),
    )


def run(a) -> None:
    """``hdloc sweep`` with parsed arguments."""
    config = config_from_args(a)
    try:
        rows = run_sweep(config)
    except KeyboardInterrupt:
        print(
            f"interrupted; the finished cells are kept in {config.out}: run the same command again to run the rest",
            file=sys.stderr,
        )
        raise SystemExit(130) from None
    failed = sum(r is not None and r["status"] != "ok" for r in rows)
    print(f"{len(rows) - failed} of {len(rows)} cells finished, {failed} failed; report: {config.out}/report.md")
