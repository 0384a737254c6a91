"""``hdloc experiment``: the main job (:func:`hdloc.studies.experiment.run_experiment`)."""

from __future__ import annotations

from ..studies.experiment import ExperimentConfig, run_experiment


def cmd_experiment(
    out: str,
    quick: bool,
    force: bool,
    world: str,
    width: int,
    height: int,
    frames: int | None,
    by: str,
    seed: int,
    baselines: bool = True,
    workers: int = 2,
    camera: str = "robot",
    details: bool = True,
    real: str | None = None,
    condition: str = "plain",
) -> dict:
    cfg = ExperimentConfig(
        out=out,
        world=world,
        width=width,
        height=height,
        quick=quick,
        frames=frames,
        by=by,
        seed=seed,
        baselines=baselines,
        workers=workers,
        force=force,
        camera=camera,
        details=details,
        real=real,
        condition=condition,
    )
    return run_experiment(cfg).metrics


def run(a) -> None:
    """``hdloc experiment`` with parsed arguments."""
    cmd_experiment(
        a.out,
        a.quick,
        a.force,
        a.world,
        a.width,
        a.height,
        a.frames,
        a.by,
        a.seed,
        baselines=not a.no_baselines,
        workers=a.workers,
        camera=a.camera,
        details=a.details,
        real=a.real,
        condition=a.condition,
    )
