"""Files and directories the commands and the main job write: output directories that ``--force`` may
clear without losing anything hdloc did not write (a manifest of its own outputs), files that must not
be overwritten by accident, and JSON written to a temporary name, then renamed."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

from .._core.atomic import unwatch_writes, watch_writes, write_text_atomic
from ..errors import InputError, InputTypeError

__all__ = ["METRICS_VERSION", "MANIFEST", "OutputDir", "check_distinct_outputs", "check_new_file", "write_json"]

METRICS_VERSION = 1
MANIFEST = ".hdloc-outputs.json"


class OutputDir:
    """A directory a command writes into, with a journal of what hdloc wrote there.

    Its manifest (``.hdloc-outputs.json``) lists every file hdloc's atomic writer creates in it,
    recorded *before* the file is created, so a run killed at any moment has listed everything it
    wrote. ``--force`` removes only listed files; a directory holding anything else (a file the user
    added, even after a killed run) is refused, naming what is in the way. Ownership is decided by
    that record alone, never by file times. Call :meth:`prepare` after the inputs are checked and
    :meth:`close` (also on failure); between them every atomic write below the directory is
    journaled (``resume=True`` keeps an earlier run's files and list)."""

    def __init__(self, path: str | os.PathLike, force: bool):
        self.path = Path(path)
        self.force = force
        self._files: set[str] = set()

    def check(self) -> None:
        """Refuse now, before any work, what :meth:`prepare` would refuse, and a folder that cannot
        be made or written."""
        self._to_remove()
        check_writable_folder(self.path, self.path)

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
        written = _read_manifest(p)
        dirs = tuple(w for w in written if w.endswith("/"))  # folders hdloc made whole (a tour rendered there)
        present = {q.relative_to(p).as_posix() for q in p.rglob("*") if q.is_file() or q.is_symlink()} - {MANIFEST}
        foreign = sorted(q for q in present - written if not q.startswith(dirs))
        if foreign:
            more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
            raise InputError(
                f"{p} holds files hdloc did not write ({foreign[0]}{more}); --force clears only hdloc's own outputs: "
                "choose another directory"
            )
        return [p / q for q in sorted(present)]

    def prepare(self, resume: bool = False) -> Path:
        """Empty the directory of hdloc's earlier outputs (or, with ``resume``, keep them and their
        list) and start the journal."""
        if resume:
            self._files = _read_manifest(self.path) if self.path.is_dir() else set()
        else:
            for q in self._to_remove():
                q.unlink()
            for d in (
                sorted((d for d in self.path.rglob("*") if d.is_dir()), key=lambda d: -len(d.parts))
                if self.path.exists()
                else []
            ):
                if not any(d.iterdir()):
                    d.rmdir()
            self._files = set()
        self.path.mkdir(parents=True, exist_ok=True)
        self._write_manifest()
        watch_writes(self._record)
        return self.path

    def record(self, path: str | os.PathLike) -> None:
        """List the file ``path`` (below the directory) as hdloc's before hdloc writes it by other
        means than the atomic writer (a log appended line by line)."""
        self._record(Path(path))

    def record_folder(self, path: str | os.PathLike) -> None:
        """List the folder ``path`` (below the directory) as hdloc's whole, before hdloc makes it: a
        tour rendered there by another process, whose every file is hdloc's."""
        self._record(Path(path), folder=True)

    def _record(self, path: Path, folder: bool = False) -> None:
        try:
            rel = Path(os.path.abspath(path)).relative_to(os.path.abspath(self.path)).as_posix()
        except ValueError:
            return  # not below this directory
        rel += "/" if folder else ""
        if rel == MANIFEST or rel in self._files:
            return
        self._files.add(rel)
        self._write_manifest()

    def _write_manifest(self) -> None:
        data = {"format": "hdloc-outputs", "files": sorted(self._files)}
        text = json.dumps(data, indent=1)
        tmp = self.path / f".{MANIFEST}.{os.getpid()}.partial"
        tmp.write_text(text)  # not through the atomic writer: the journal must not journal itself
        os.replace(tmp, self.path / MANIFEST)

    def close(self) -> None:
        """Stop journaling; the list keeps what was written (a file it lists that is gone is dropped)."""
        unwatch_writes(self._record)
        self._files = {f for f in self._files if (self.path / f).exists() or f.endswith("/")}
        if self.path.is_dir():
            self._write_manifest()


def _read_manifest(p: Path) -> set[str]:
    """The files an earlier hdloc command listed in ``p``'s manifest (none without one). A path that
    leaves the directory is never listed."""
    m = p / MANIFEST
    if not m.exists():
        return set()
    try:
        data = json.loads(m.read_text())
        files = data["files"]
        if not isinstance(files, list):
            raise TypeError
    except (ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError):
        raise InputError(f"{m} is not an hdloc output list; remove it, or choose another directory") from None
    return {f for f in files if isinstance(f, str) and not f.startswith("/") and ".." not in Path(f).parts}


def check_distinct_outputs(outputs: dict) -> None:
    """Refuse, before any work, two outputs (flag → path, or None) that are the same place or one inside
    the other: the second would overwrite or clear the first."""
    given = [(flag, Path(p).resolve()) for flag, p in outputs.items() if p is not None]
    for i, (fa, pa) in enumerate(given):
        for fb, pb in given[i + 1 :]:
            if pa == pb or pa in pb.parents or pb in pa.parents:
                raise InputError(f"{fa} and {fb} name the same place ({pa} and {pb}): give each its own")


def check_new_file(path: str | os.PathLike | None, force: bool) -> None:
    """A file a command will write: refused if it exists (without ``force``) or is a directory."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{p} is a directory; name a file")
    if p.exists() and not force:
        raise InputError(f"{p} exists; pass --force to overwrite it")
    check_writable_folder(p.parent, p)


def check_writable_folder(folder: Path, path: Path) -> None:
    """Refuse, before any work, an output whose folder cannot be made or written: its nearest existing
    ancestor is a file, or a folder that refuses a new file (tried with a file of our own, removed)."""
    have = Path(folder).absolute()
    while not have.exists() and have != have.parent:
        have = have.parent
    if not have.is_dir():
        raise InputError(f"cannot write {path}: {have} is a file, not a folder")
    try:
        fd, probe = tempfile.mkstemp(dir=have, prefix=".hdloc-probe-")
    except OSError as exc:
        raise InputError(f"cannot write {path}: {have} refuses new files ({exc.strerror})") from None
    os.close(fd)
    os.unlink(probe)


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
