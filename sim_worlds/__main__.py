"""``python -m sim_worlds tour|map|list``: write tours and draw floor plans."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def _objects(specs: list[str]):
    from .errors import SpecError
    from .plan.objects import ObjectPlacement

    out = []
    for s in specs or []:
        parts = s.split(":")
        try:
            if len(parts) != 3:
                raise ValueError(f"{len(parts)} fields")
            out.append(ObjectPlacement(parts[0], float(parts[1]), float(parts[2])))
        except ValueError as exc:
            raise SpecError(f"--object {s!r}: expected KIND:X:Y (e.g. cone:12:0.5): {exc}") from None
    return tuple(out)


def user_errors() -> tuple[type[BaseException], ...]:
    """The exceptions a command line reports as one line with exit code 2: bad input, not bugs."""
    from .errors import SimWorldsError
    from .render.backend import RenderBackendError

    errors = [SimWorldsError, RenderBackendError, FileExistsError, FileNotFoundError, NotADirectoryError]
    errors += [IsADirectoryError, PermissionError]
    mj = sys.modules.get("mujoco")
    if mj is not None and hasattr(mj, "FatalError"):
        errors.append(mj.FatalError)
    return tuple(errors)


def build_parser() -> argparse.ArgumentParser:
    from .plan.days import list_days
    from .plan.presets import list_worlds

    p = argparse.ArgumentParser(prog="python -m sim_worlds", description=__doc__)
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("tour", help="render a scripted tour with ground truth into a directory")
    t.add_argument("--world", default="thesis_floor3", help=f"one of {list_worlds()}")
    t.add_argument("--day", default="sunny", help=f"one of {list_days()}")
    t.add_argument("--seed", type=int, default=0, help="drive wobble and day jitter")
    t.add_argument("--world-seed", type=int, default=0, help="the building's textures (keep fixed across tours)")
    t.add_argument("--route", default="loop")
    t.add_argument("--frames", type=int, default=None, help="stop after N frames (default: the whole route)")
    t.add_argument("--width", type=int, default=720)
    t.add_argument("--height", type=int, default=480)
    t.add_argument(
        "--quality",
        choices=("fast", "quality", "rl"),
        default="fast",
        help="rl: no mirror, 20 m draw distance (for agents)",
    )
    t.add_argument("--frames-per-metre", type=float, default=None, help="default 3.28 (1 frame per foot)")
    t.add_argument("--object", action="append", metavar="KIND:X:Y", help="place a novel object (repeatable)")
    t.add_argument(
        "--camera",
        default="ideal",
        help="camera model: ideal (the rendered picture), robot (AWB, AE, noise, JPEG), night (grey, high gain, blur)",
    )
    t.add_argument(
        "--lane", type=float, default=0.0, metavar="M", help="drive M metres left of the centre line (negative: right)"
    )
    t.add_argument("--reverse", action="store_true", help="drive the route the other way round")
    t.add_argument(
        "--heading", type=float, default=0.0, metavar="DEG", help="the camera turned DEG degrees left of the way driven"
    )
    t.add_argument("--rig", default="default", help="another robot's camera: default, low (lower, wider) or tall")
    t.add_argument("--people", type=int, default=0, metavar="N", help="N people walking the hallways")
    t.add_argument("--clutter", action="store_true", help="carts, chairs, boxes and bins, placed anew by --seed")
    t.add_argument(
        "--details",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="with the fittings: doors, boards, signs, vents (the default); --no-details: the plain world",
    )
    t.add_argument("--out", required=True)
    t.add_argument("--resume", action="store_true", help="continue an interrupted tour in --out")
    t.add_argument("--no-progress", action="store_true")
    m = sub.add_parser("map", help="draw the floor plan from above as a PNG")
    m.add_argument("--world", default="thesis_floor3")
    m.add_argument("--route", default="loop")
    m.add_argument("--out", default="map.png")
    m.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    sub.add_parser("list", help="list worlds, days, routes and object kinds")
    return p


def _tour(a: argparse.Namespace) -> None:
    from .tours.generator import TourSpec, write_tour

    kw = {} if a.frames_per_metre is None else {"frames_per_metre": a.frames_per_metre}
    spec = TourSpec(
        a.world,
        a.day,
        a.seed,
        a.route,
        a.width,
        a.height,
        a.frames,
        a.quality,
        a.world_seed,
        objects=_objects(a.object),
        camera=a.camera,
        details=a.details,
        lane=a.lane,
        reverse=a.reverse,
        heading=a.heading,
        rig=a.rig,
        people=a.people,
        clutter=a.clutter,
        **kw,
    )
    _check_folder_can_be_made(Path(a.out))
    out = write_tour(spec, a.out, resume=a.resume, progress=not a.no_progress)
    print(f"wrote {out}")


def _check_folder_can_be_made(out: Path) -> None:
    """Refuse, before any rendering, an output folder whose nearest existing ancestor is a file."""
    from .errors import SpecError

    have = out.absolute()
    while not have.exists() and have != have.parent:
        have = have.parent
    if have != out.absolute() and not have.is_dir():
        raise SpecError(f"cannot write {out}: {have} is a file, not a folder")


def _map(a: argparse.Namespace) -> None:
    import cv2

    from .errors import SpecError
    from .tours.atomic import write_bytes_atomic

    out = Path(a.out)
    if out.is_dir():
        raise SpecError(f"--out {out} is a directory; name a .png file")
    if out.exists() and not a.force:
        raise SpecError(f"{out} exists; pass --force to overwrite it")

    from .drive.mapview import draw_building_map, draw_map
    from .plan.presets import world_building, world_floor

    building = world_building(a.world)
    if building is not None:  # every floor, a panel each; "loop" is only the one-floor worlds' default
        route = None if a.route == "loop" and "loop" not in building.routes else a.route
        if route is not None and route not in building.routes:
            raise SpecError(f"unknown route {a.route!r} on {a.world!r}; choose one of {sorted(building.routes)}")
        img = draw_building_map(building, route)
    else:
        img = draw_map(world_floor(a.world), a.route)
    ok, buf = cv2.imencode(out.suffix or ".png", cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    if not ok or not out.parent.is_dir():
        raise SpecError(f"cannot write {out} (a .png path in an existing directory?)")
    write_bytes_atomic(out, buf.tobytes())  # an interrupted write leaves the earlier file intact
    print(f"wrote {out}")


def _list(a: argparse.Namespace) -> None:
    from .plan.days import list_days
    from .plan.objects import OBJECT_KINDS
    from .plan.presets import list_worlds, world_building, world_floor

    for w in list_worlds():
        if "<" in w:
            routes = ["up", "down"] if "building" in w else ["loop", "reverse", "partial"]
        else:
            b = world_building(w)
            routes = sorted(b.routes) if b is not None else sorted(world_floor(w).routes)
        print(f"world {w}: routes {', '.join(routes)}")
    print("days:", ", ".join(list_days()))
    print("objects:", ", ".join(sorted(OBJECT_KINDS)))


def main(argv: list[str] | None = None) -> int:
    a = build_parser().parse_args(argv)
    try:
        {"tour": _tour, "map": _map, "list": _list}[a.cmd](a)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler, not at exit
    except KeyboardInterrupt:
        if a.cmd == "tour":
            print(f"interrupted; continue the tour with the same options and --resume --out {a.out}", file=sys.stderr)
        else:
            print("interrupted", file=sys.stderr)
        return 130
    except user_errors() as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `... list | head`: the reader has gone, which is no error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
