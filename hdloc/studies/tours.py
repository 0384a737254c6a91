"""Opening tours, image folders and videos for the commands and the main job: the one place hdloc
reaches ``sim_worlds``, lazily (hdloc never imports it at module level)."""

from __future__ import annotations

from pathlib import Path

from .._core.validation import check_frame_size
from ..errors import InputError

__all__ = ["sim_worlds", "open_tour", "check_size", "frame_size", "lookalike_column", "hard_objects"]


def sim_worlds():
    try:
        import sim_worlds as module
    except ImportError as exc:  # pragma: no cover - ships with hdloc
        raise InputError(f"this command needs the sim_worlds package (it ships with hdloc): {exc}") from exc
    return module


def open_tour(path: str | Path, need_truth: bool = False):
    tour = sim_worlds().read_tour(path)
    if need_truth and not tour.has_truth:
        raise InputError(
            f"{path} has no ground truth (a plain image folder or video); evaluate needs a tour written by `hdloc "
            "tour` or `python -m sim_worlds tour`"
        )
    if len(tour) == 0:
        raise InputError(f"{path} holds no frames")
    return tour


def training_tour(model, given, purpose: str) -> str:
    """The tour ``model`` was trained on: ``given`` (``--train-tour``) or the one it recorded; a
    recorded tour that is not there any more is refused with the hint to pass ``--train-tour``."""
    if given is not None:
        return given
    trained = (model.info_.trained_on or [None])[0]
    if trained is None:
        raise InputError(f"the model does not say which tour it was trained on; pass --train-tour {purpose}")
    if not Path(trained).exists():
        raise InputError(
            f"the model was trained on {trained}, which is not there (moved, or trained on another machine?); "
            f"pass --train-tour with that tour {purpose}"
        )
    return trained


def check_size(tour, name, model):
    """``tour``, when its frames are the size the model was trained on; else a clear error."""
    w, h = frame_size(tour)
    check_frame_size((h, w), model.frame_shape_, f"the frames of {name}")
    return tour


def frame_size(tour) -> tuple[int, int]:
    if "width" in tour.meta:
        return int(tour.meta["width"]), int(tour.meta["height"])
    f = tour[0][0] if tour._files is not None else next(iter(tour))[0]
    return f.shape[1], f.shape[0]


def lookalike_column(tour, train) -> list | None:
    """Per frame of ``tour``: the stretch of the ``train`` tour it copies by the world's materials
    (``sim_worlds.plan.lookalikes.lookalike_of``), or ``None``; ``None`` for the whole column when either tour
    is not from a known world (a camera's footage)."""
    worlds = tour.meta.get("world"), train.meta.get("world")
    if not all(worlds) or not tour.has_truth or not train.has_truth:
        return None
    from sim_worlds.errors import SpecError
    from sim_worlds.plan.lookalikes import lookalike_of

    def floors(t):  # a building's tour: each frame's floor decides its plan
        return t.column("floor") if t.meta.get("building") else None

    try:
        return lookalike_of(
            worlds[0], tour.column("stretch"), worlds[1], train.column("stretch"), floors(tour), floors(train)
        )
    except (SpecError, KeyError):  # a world or stretch this version of sim_worlds does not know
        return None


def hard_objects(tour) -> dict:
    """The objects placed in a simulated ``tour`` that a colour feature is not expected to see
    (``sim_worlds.plan.objects.HARD_FOR_COLOUR``), id → kind; none for a camera's footage."""
    placed = tour.meta.get("objects") or []
    if not placed:
        return {}
    from sim_worlds.plan.objects import HARD_FOR_COLOUR

    out = {}
    for k, o in enumerate(placed):
        if isinstance(o, dict) and o.get("kind") in HARD_FOR_COLOUR:
            out[int(o["object_id"]) if o.get("object_id") is not None else k] = o["kind"]
    return out


def read_labels_csv(path: str | Path, names: list[str], n: int, folder="the folder") -> list[str]:
    """The label of each of ``n`` frames from a ``frame,label`` CSV, a frame named by its index or by
    its file name (``names``). UTF-8, a spreadsheet's byte-order mark allowed; labels and names are
    stripped. A file that is not UTF-8, lacks the columns, names a frame twice or one not there, gives a
    blank label or leaves a frame without one raises :class:`InputError` naming the line."""
    import csv
    import io

    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{p} is not UTF-8 text (byte {exc.start}); save it as UTF-8 (CSV UTF-8)") from None
    if "\x00" in text:
        raise InputError(f"{p} holds NUL bytes: it is not a CSV text file")
    index = {name: i for i, name in enumerate(names)}
    out: list = [None] * n
    where: dict[int, int] = {}
    try:
        rows = list(csv.DictReader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise InputError(f"{p} is not a readable CSV file: {exc}") from None
    if not rows or not {"frame", "label"} <= {(k or "").strip() for k in rows[0]}:
        raise InputError(f"{p} must have the columns frame,label")
    for k, r in enumerate(rows, 2):
        r = {(c or "").strip(): v for c, v in r.items() if isinstance(c, str)}
        key, label = (r.get("frame") or "").strip(), (r.get("label") or "").strip()
        i = int(key) if key.isascii() and key.isdigit() else index.get(key)
        if i is None or not 0 <= i < n:
            raise InputError(f"{p} line {k}: no frame {key!r} in {folder}")
        if not label:
            raise InputError(f"{p} line {k}: frame {key!r} has a blank label")
        if i in where:
            raise InputError(f"{p} line {k}: frame {key!r} is given twice (also on line {where[i]})")
        where[i] = k
        out[i] = label
    missing = [i for i, v in enumerate(out) if v is None]
    if missing:
        raise InputError(f"{p} gives no label for {len(missing)} frame(s), the first {missing[0]}")
    return out
