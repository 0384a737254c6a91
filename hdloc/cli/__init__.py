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
"""

from __future__ import annotations

import argparse
import sys


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings on the command line as one ``warning: ...`` line each (not file:line and source)."""
    print(f"warning: {' '.join(str(message).split())}", file=sys.stderr if file is None else file)


def main(argv: list[str] | None = None) -> int:
    import warnings

    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        return _run(list(sys.argv[1:] if argv is None else argv))


def _run(argv: list[str]) -> int:
    if argv[:1] == ["tour"]:
        from sim_worlds.__main__ import main as sim_main

        return sim_main(argv)
    p = argparse.ArgumentParser(
        prog="hdloc", description="Appearance-based indoor location recognition (Costello, 2011)."
    )
    sub = p.add_subparsers(dest="cmd", required=True)
    sub.add_parser("tour", help="write a tour with ground truth (see `hdloc tour --help`)")
    e = sub.add_parser("experiment", help="the main job: Table 4-3 on the default world, with baselines and a report")
    e.add_argument("--out", default="runs/experiment")
    e.add_argument("--force", action="store_true", help="overwrite --out")
    e.add_argument("--quick", action="store_true", help="360x240 frames (about 8 minutes on two cores)")
    e.add_argument("--world", default="seed_floor3")
    e.add_argument("--width", type=int, default=720)
    e.add_argument("--height", type=int, default=480)
    e.add_argument("--frames", type=int, default=None, help="frames per tour (default: the whole loop, ~615)")
    e.add_argument("--by", choices=("hallway", "stretch"), default="hallway")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--no-baselines", action="store_true")
    e.add_argument("--workers", type=int, default=2, help="processes rendering the tours")
    e.add_argument(
        "--camera",
        choices=("robot", "ideal"),
        default="robot",
        help="camera model of the tours: robot (auto white balance and exposure, noise, JPEG) or ideal",
    )
    t = sub.add_parser("train", help="train on the first tour, update with the others")
    t.add_argument("tours", nargs="+")
    t.add_argument("--out", required=True)
    t.add_argument("--force", action="store_true")
    t.add_argument("--oracle-regions", action="store_true", help="use the true hallways as regions")
    t.add_argument("--by", choices=("hallway", "stretch"), default="hallway")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument(
        "--split",
        action="store_true",
        help="each further tour (of the same route) first splits the regions it shows should be two",
    )
    v = sub.add_parser("evaluate", help="per-hallway accuracy of a model on tours with ground truth")
    v.add_argument("tours", nargs="+")
    v.add_argument("--model", required=True)
    v.add_argument("--train-tour", help="the tour whose regions map to hallways (default: the model's first)")
    v.add_argument("--report", help="write metrics.json into this directory")
    v.add_argument("--force", action="store_true")
    v.add_argument("--by", choices=("hallway", "stretch"), default="hallway")
    v.add_argument(
        "--reference",
        help="a reference traversal (tour, image folder or video): match every frame of the TOURs to its frames",
    )
    v.add_argument(
        "--tolerance", type=int, default=3, help="with --reference: query frame i is right on reference frames i±K"
    )
    r = sub.add_parser("recognize", help="per-frame region of a video, an image folder or a tour")
    r.add_argument("input")
    r.add_argument("--model", required=True)
    r.add_argument("--out", help="a .csv or .json file (default: print)")
    r.add_argument("--force", action="store_true", help="overwrite --out")
    n = sub.add_parser("novelty", help="novel objects and novel regions on tours, learned as they are found")
    n.add_argument("tours", nargs="+")
    n.add_argument("--model", help="a trained model: the monitor is built from its training tour")
    n.add_argument("--monitor", help="a monitor saved with --save-monitor (instead of --model)")
    n.add_argument(
        "--train-tour",
        help="the tour the model was trained on (default: the model's first); its frames are remembered, its poses "
        "judge the tours",
    )
    n.add_argument("--report", help="write novelty.json, per-frame JSON and pictures into this directory")
    n.add_argument("--force", action="store_true", help="overwrite --report and --save-model")
    n.add_argument("--no-learn", action="store_true", help="detect only: learn neither objects nor regions")
    n.add_argument(
        "--no-lighting", action="store_true", help="no lighting test (changes of light may be reported as objects)"
    )
    n.add_argument("--save-model", help="write the model, with what it learned, to this file")
    n.add_argument(
        "--save-monitor", help="write the monitor (model and memories, with what it learned) to this directory"
    )
    n.add_argument(
        "--split",
        action="store_true",
        help="after each tour, split the trained regions it shows should be two (tours of the training route)",
    )
    a = p.parse_args(argv)
    try:
        _check_values(a)
        if a.cmd == "experiment":
            from .experiment import cmd_experiment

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
            )
        elif a.cmd == "train":
            from .train import cmd_train

            info = cmd_train(a.tours, a.out, a.force, a.oracle_regions, a.seed, a.by, split=a.split)
            for sp in info["splits"]:
                print(
                    f"{sp['tour']} split region {sp['region']} at training frame(s) {sp['training_borders']}: now "
                    f"regions {sp['regions']}"
                )
            if a.split and not info["splits"]:
                print("no region to split")
            print(f"wrote {info['model']}: {info['percepts']} percepts, {info['regions']} regions")
        elif a.cmd == "evaluate":
            from .evaluate import cmd_correspondence, cmd_evaluate

            if a.reference is not None:
                cmd_correspondence(a.model, a.tours, a.reference, a.tolerance, a.report, a.force)
            else:
                cmd_evaluate(a.model, a.tours, a.train_tour, a.report, a.force, a.by)
        elif a.cmd == "novelty":
            from .novelty import cmd_novelty

            cmd_novelty(
                a.model,
                a.tours,
                a.train_tour,
                a.report,
                a.force,
                learn=not a.no_learn,
                lighting=not a.no_lighting,
                save_model=a.save_model,
                monitor_path=a.monitor,
                save_monitor=a.save_monitor,
                split=a.split,
            )
        elif a.cmd == "recognize":
            from .recognize import cmd_recognize

            out = cmd_recognize(a.model, a.input, a.out, a.force)
            if out:
                print(f"wrote {out}")
    except KeyboardInterrupt:
        print("interrupted: nothing half-written was kept; run the command again", file=sys.stderr)
        return 130
    except _user_errors() as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    return 0


def _user_errors() -> tuple[type[BaseException], ...]:
    """Bad input (reported as one line, exit code 2), as opposed to bugs (a traceback): hdloc's own
    errors, sim_worlds' input errors when it is loaded, and files that are missing or in the way."""
    from .._core.errors import HdlocError

    errors: tuple = (HdlocError, FileExistsError, FileNotFoundError, NotADirectoryError, IsADirectoryError)
    errors += (PermissionError,)
    if "sim_worlds" in sys.modules:
        from sim_worlds.__main__ import user_errors

        errors += user_errors()
    return errors


def _check_values(a) -> None:
    """Values argparse accepts but no command can use, refused before any work."""
    from .._core.errors import HdlocError

    if getattr(a, "workers", 1) < 1:
        raise HdlocError(f"--workers must be >= 1; got {a.workers}")
    if getattr(a, "tolerance", 0) < 0:
        raise HdlocError(f"--tolerance must be >= 0; got {a.tolerance}")
    if getattr(a, "seed", 0) < 0:
        raise HdlocError(f"--seed must be >= 0 (a random seed); got {a.seed}")
    for name in ("frames", "width", "height"):
        v = getattr(a, name, None)
        if v is not None and v < 1:
            raise HdlocError(f"--{name} must be >= 1; got {v}")
