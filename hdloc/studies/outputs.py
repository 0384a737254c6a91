"""Files and directories the commands and the main job write: output directories that ``--force`` may
clear without losing anything hdloc did not write (a manifest of its own outputs), files that must not
be overwritten by accident, and JSON written to a temporary name, then renamed."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from .._core.atomic import write_text_atomic
from .._core.errors import InputError, InputTypeError

__all__ = ["METRICS_VERSION", "MANIFEST", "OutputDir", "check_new_file", "write_json"]

METRICS_VERSION = 1
MANIFEST = ".hdloc-outputs.json"


class OutputDir:
    """A directory a command writes into. ``--force`` clears only what an earlier hdloc command
    wrote there (listed in its manifest, ``.hdloc-outputs.json``); a directory holding anything
    else is refused, naming what is in the way. Call :meth:`prepare` after the inputs are
    checked and :meth:`close` (also on failure) to record what was written."""

    def __init__(self, path: str | os.PathLike, force: bool):
        self.path = Path(path)
        self.force = force

    def check(self) -> None:
        """Refuse now, before any work, what :meth:`prepare` would refuse."""
        self._to_remove()

    def _to_remove(self) -> list[Path]:
        p = self.path
        if p.exists() and not p.is_dir():
            raise InputError(f"{p} is a file, not a directory; choose a directory for the output")
        if not p.exists() or not any(p.iterdir()):
            return []
        if not self.force:
            raise InputError(
                f"{p} exists and is not empty; pass --force to overwrite what hdloc wrote there, or choose another "
                "directory"
            )
        written, started = _read_manifest(p)
        present = {q.relative_to(p).as_posix() for q in p.rglob("*") if q.is_file() or q.is_symlink()} - {MANIFEST}
        if started is not None:  # a run that was killed before it could list its files: what it wrote is newer
            written |= {q for q in present if (p / q).lstat().st_mtime >= started}
        foreign = sorted(present - written)
        if foreign:
            more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
            raise InputError(
                f"{p} holds files hdloc did not write ({foreign[0]}{more}); --force clears only hdloc's own outputs: "
                "choose another directory"
            )
        return [p / q for q in sorted(present)]

    def prepare(self) -> Path:
        for q in self._to_remove():
            q.unlink()
        for d in (
            sorted((d for d in self.path.rglob("*") if d.is_dir()), key=lambda d: -len(d.parts))
            if self.path.exists()
            else []
        ):
            if not any(d.iterdir()):
                d.rmdir()
        (self.path / MANIFEST).unlink(missing_ok=True)
        self.path.mkdir(parents=True, exist_ok=True)
        # "running": a run killed before close() is recognised, and what it wrote after this moment
        # counts as hdloc's (a file older than it does not)
        write_json(self.path / MANIFEST, {"format": "hdloc-outputs", "files": [], "running_since": time.time() - 1})
        return self.path

    def close(self) -> None:
        """Record every file now in the directory as hdloc's (at :meth:`prepare` it was empty, or
        held only hdloc's)."""
        files = sorted(
            q.relative_to(self.path).as_posix() for q in self.path.rglob("*") if q.is_file() and q.name != MANIFEST
        )
        write_json(self.path / MANIFEST, {"format": "hdloc-outputs", "files": files})


def _read_manifest(p: Path) -> tuple[set[str], float | None]:
    """The files an earlier hdloc command listed, and when a run that never finished began (or None)."""
    m = p / MANIFEST
    if not m.exists():
        return set(), None
    try:
        data = json.loads(m.read_text())
        files = data["files"]
        started = data.get("running_since")
        if started is not None and not isinstance(started, (int, float)):
            raise TypeError
    except (ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError):
        raise InputError(f"{m} is not an hdloc output list; remove it, or choose another directory") from None
    return {f for f in files if isinstance(f, str)}, started


def check_new_file(path: str | os.PathLike | None, force: bool) -> None:
    """A file a command will write: refused if it exists (without ``force``) or is a directory."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{p} is a directory; name a file")
    if p.exists() and not force:
        raise InputError(f"{p} exists; pass --force to overwrite it")


def write_json(path: Path, data) -> None:
    write_text_atomic(path, json.dumps(data, indent=1, default=_json_default))


def _json_default(o):
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise InputTypeError(type(o).__name__)
