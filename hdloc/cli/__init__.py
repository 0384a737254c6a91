"""``hdloc`` command line (also ``python -m hdloc``): a thin layer over the library.

- ``hdloc experiment`` — the main job: on the default world, four training tours on different
  days and a held-out test tour on another; train on one, update with the others, print the
  thesis's Table 4-3 (per hallway, 1, 3 and 4 tours) beside baselines, and write a report.
- ``hdloc tour ...`` — write a tour (the options of ``python -m sim_worlds tour``).
- ``hdloc train TOUR... --out MODEL`` — train on the first tour, update with the others.
- ``hdloc evaluate --model MODEL TOUR...`` — per-hallway accuracy against ground truth.
- ``hdloc recognize --model MODEL INPUT`` — per-frame region, distances and novelty.
- ``hdloc novelty --model MODEL TOUR...`` — novel objects and novel regions, learned as found
  (judged against ground truth when the tours carry it).
- ``hdloc sweep --worlds ... --train-days ... --test-days ...`` — every (world, training day, test
  day, seed) cell as a Ray task, resumable; ``results.csv``, ``summary.json`` and a report.
"""

from __future__ import annotations

import argparse
import sys

from ..errors import InputError


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings on the command line as one ``warning: ...`` line each (not file:line and source)."""
    print(f"warning: {' '.join(str(message).split())}", file=sys.stderr if file is None else file)


def main(argv: list[str] | None = None) -> int:
    import warnings

    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        return _run(list(sys.argv[1:] if argv is None else argv))


def build_parser() -> argparse.ArgumentParser:
    """The ``hdloc`` argument parser: one sub-command per job (``tour`` is sim_worlds' own)."""
    p = argparse.ArgumentParser(
        prog="hdloc", description="Appearance-based indoor location recognition (Costello, 2011)."
    )
    sub = p.add_subparsers(dest="cmd", required=True)
    sub.add_parser("tour", help="write a tour with ground truth (see `hdloc tour --help`)")
    for add in (_add_experiment, _add_train, _add_evaluate, _add_recognize, _add_novelty, _add_sweep):
        add(sub)
    return p


def _add_experiment(sub) -> None:
    c = sub.add_parser("experiment", help="the main job: Table 4-3 on the default world, with baselines and a report")
    c.add_argument("--out", default="runs/experiment")
    c.add_argument("--force", action="store_true", help="overwrite --out")
    c.add_argument("--quick", action="store_true", help="360x240 frames (a few minutes on two cores)")
    c.add_argument("--world", default="thesis_floor3")
    c.add_argument("--width", type=int, default=720)
    c.add_argument("--height", type=int, default=480)
    c.add_argument("--frames", type=int, default=None, help="frames per tour (default: the whole loop, ~615)")
    c.add_argument("--by", choices=("hallway", "stretch"), default="hallway")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--no-baselines", action="store_true")
    c.add_argument("--workers", type=int, default=2, help="processes rendering the tours")
    c.add_argument(
        "--camera",
        choices=("robot", "ideal"),
        default="robot",
        help="camera model of the tours: robot (auto white balance and exposure, noise, JPEG) or ideal",
    )
    c.add_argument(
        "--details",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="the building with its fittings: doors, boards, signs, vents (the default); --no-details: the plain world",
    )
    c.add_argument(
        "--condition",
        default="plain",
        help="the held-out tour under a condition of hdloc sweep --conditions (night, lane, reverse, rig-low, ...; "
        "'+' joins them)",
    )
    c.add_argument(
        "--real",
        metavar="DIR",
        help="a folder of images or a video of real footage: the report sets the test tour's frames beside it",
    )


def _add_train(sub) -> None:
    from ..config import PERCEPT_SETTINGS

    c = sub.add_parser("train", help="train on the first tour, update with the others")
    c.add_argument("tours", nargs="+")
    c.add_argument("--out", required=True)
    c.add_argument("--force", action="store_true")
    c.add_argument("--oracle-regions", action="store_true", help="use the true hallways as regions")
    c.add_argument("--by", choices=("hallway", "stretch"), default="hallway")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument(
        "--split",
        action="store_true",
        help="each further tour (of the same route) first splits the regions it shows should be two",
    )
    c.add_argument(
        "--percepts",
        choices=PERCEPT_SETTINGS,
        default="thesis",
        help="the thesis's method with its constants set to the outcomes it states (thesis, the default), as "
        "printed (literal), or the earlier settings (components, scaled): docs/thesis_method.md",
    )
    c.add_argument(
        "--shift",
        type=int,
        default=0,
        help="the place memory also compares each frame with its views moved up to N cell columns sideways "
        "(footage from another lane or side of the path; 2N+1 times the matching): docs/recognition.md",
    )
    c.add_argument(
        "--mirror", action="store_true", help="the place memory also matches mirror images (driven the other way)"
    )


def _add_evaluate(sub) -> None:
    c = sub.add_parser("evaluate", help="per-hallway accuracy of a model on tours with ground truth")
    c.add_argument("tours", nargs="+")
    c.add_argument("--model", required=True)
    c.add_argument("--train-tour", help="the tour whose regions map to hallways (default: the model's first)")
    c.add_argument("--report", help="write metrics.json into this directory")
    c.add_argument("--force", action="store_true")
    c.add_argument("--by", choices=("hallway", "stretch"), default="hallway")
    c.add_argument(
        "--reference",
        help="a reference traversal (tour, image folder or video): match every frame of the TOURs to its frames",
    )
    c.add_argument(
        "--tolerance",
        type=int,
        default=None,
        help="with --reference: query frame i is right on reference frames i±K (default 3)",
    )


def _add_recognize(sub) -> None:
    c = sub.add_parser("recognize", help="per-frame region of a video, an image folder or a tour")
    c.add_argument("input")
    c.add_argument("--model", required=True)
    c.add_argument("--out", help="a .csv or .json file (default: print)")
    c.add_argument("--force", action="store_true", help="overwrite --out")


def _add_novelty(sub) -> None:
    c = sub.add_parser("novelty", help="novel objects and novel regions on tours, learned as they are found")
    c.add_argument("tours", nargs="+")
    c.add_argument("--model", help="a trained model: the monitor is built from its training tour")
    c.add_argument("--monitor", help="a monitor saved with --save-monitor (instead of --model)")
    c.add_argument(
        "--train-tour",
        help="the tour the model was trained on (default: the model's first); its frames are remembered, its poses "
        "judge the tours",
    )
    c.add_argument("--report", help="write novelty.json, per-frame JSON and pictures into this directory")
    c.add_argument("--force", action="store_true", help="overwrite --report and --save-model")
    c.add_argument("--no-learn", action="store_true", help="detect only: learn neither objects nor regions")
    c.add_argument(
        "--no-lighting", action="store_true", help="no lighting test (changes of light may be reported as objects)"
    )
    c.add_argument(
        "--exact",
        action="store_true",
        help="search the memories exactly everywhere (slower; by default an inverted file, exact where it decides)",
    )
    c.add_argument("--save-model", help="write the model, with what it learned, to this file")
    c.add_argument(
        "--save-monitor", help="write the monitor (model and memories, with what it learned) to this directory"
    )
    c.add_argument(
        "--split",
        action="store_true",
        help="after each tour, split the trained regions it shows should be two (tours of the training route)",
    )


def _add_sweep(sub) -> None:
    c = sub.add_parser(
        "sweep",
        help="many experiments (worlds x training days x test days x seeds) as Ray tasks; needs the scale extra",
        description="Every (world, training day, test day, seed) cell: render its two tours (cached by their spec), "
        "train each method on one, score it on the other. Interrupted and started again with the same --out, it runs "
        "only the cells not finished (failed cells run again). Tours and --out must be on a file system every node "
        "sees when --address joins a cluster (a node that does not see a tour renders it again).",
    )
    c.add_argument("--worlds", default="thesis_floor3", help="comma-separated; ranges like procedural-1..20")
    c.add_argument("--train-days", default="sunny", help="comma-separated day names, or 'all'")
    c.add_argument(
        "--test-days", default="cloudy", help="comma-separated day names, or 'all' (the daylight days; night by name)"
    )
    c.add_argument(
        "--conditions",
        default="plain",
        help="what changes in each test tour, comma-separated: plain, night, lamps, lane, lane-right, reverse, "
        "rig-low, rig-tall, people, crowd, clutter, or several joined by '+' (night+reverse)",
    )
    c.add_argument("--seeds", type=int, default=1, help="random seeds per cell: 0 .. N-1 (tour wobble, model)")
    c.add_argument("--frames", type=int, default=200, help="frames per tour (default 200)")
    c.add_argument("--width", type=int, default=360)
    c.add_argument("--height", type=int, default=240)
    c.add_argument(
        "--methods", default="places,thesis,seqslam", help="comma-separated: places, thesis, seqslam, orb, histogram"
    )
    c.add_argument("--by", choices=("hallway", "stretch"), default="hallway")
    c.add_argument("--camera", choices=("robot", "ideal"), default="robot")
    c.add_argument("--out", default="runs/sweep")
    c.add_argument("--tours", help="the tour cache (default: OUT/tours); share it between sweeps")
    c.add_argument("--address", help="a Ray cluster to join (default: start Ray on this machine)")
    c.add_argument("--cpus", type=int, help="with a local Ray: CPUs it may use (default: all)")
    c.add_argument("--cell-memory-gb", type=float, help="memory each cell declares (default: estimated)")
    c.add_argument("--force", action="store_true", help="start again: clear what an earlier sweep wrote in --out")


def _run(argv: list[str]) -> int:
    if argv[:1] == ["tour"]:
        from sim_worlds.__main__ import main as sim_main

        return sim_main(argv)
    a = build_parser().parse_args(argv)
    try:
        _check_values(a)
        import importlib

        importlib.import_module(f".{a.cmd}", __name__).run(a)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler, not at exit
    except KeyboardInterrupt:
        print("interrupted; run the command again (with --force to replace what it had written)", file=sys.stderr)
        return 130
    except _user_errors() as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `hdloc recognize ... | head`: the reader has gone, which is no error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 0
    return 0


def _user_errors() -> tuple[type[BaseException], ...]:
    """Bad input (reported as one line, exit code 2), as opposed to bugs (a traceback): hdloc's own
    errors, sim_worlds' input errors when it is loaded, and files that are missing or in the way."""
    from ..errors import HdlocError

    errors: tuple = (HdlocError, FileExistsError, FileNotFoundError, NotADirectoryError, IsADirectoryError)
    errors += (PermissionError,)
    if "sim_worlds" in sys.modules:
        from sim_worlds.__main__ import user_errors

        errors += user_errors()
    return errors


def _check_values(a) -> None:
    """Values argparse accepts but no command can use, refused before any work."""

    if getattr(a, "workers", 1) < 1:
        raise InputError(f"--workers must be >= 1; got {a.workers}")
    if (getattr(a, "tolerance", 0) or 0) < 0:
        raise InputError(f"--tolerance must be >= 0; got {a.tolerance}")
    if getattr(a, "seed", 0) < 0:
        raise InputError(f"--seed must be >= 0 (a random seed); got {a.seed}")
    for name in ("frames", "width", "height"):
        v = getattr(a, name, None)
        if v is not None and v < 1:
            raise InputError(f"--{name} must be >= 1; got {v}")
