"""Writing a file so that an interrupt loses nothing: the one atomic writer.

The bytes go to a fresh temporary name beside the target (never a name a user may own, such as
``report.tmp``) and are renamed over it when complete, so an interrupted write leaves any earlier
file intact and no half-written file behind.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from ..errors import InputError

__all__ = ["atomic_open", "write_text_atomic", "write_bytes_atomic", "watch_writes", "unwatch_writes"]


def _file_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_MODE = _file_mode()


#: callables told of every path the atomic writer is about to create (an output directory's journal)
_WATCHERS: list = []


def watch_writes(watcher) -> None:
    """From now on, ``watcher(path)`` is called before the atomic writer creates ``path``
    (:class:`hdloc.studies.outputs.OutputDir` records what it is about to write, so that a run
    killed at any moment has listed every file it wrote); :func:`unwatch_writes` ends it."""
    _WATCHERS.append(watcher)


def unwatch_writes(watcher) -> None:
    if watcher in _WATCHERS:
        _WATCHERS.remove(watcher)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", **kwargs) -> Iterator[IO]:
    """``open(path, mode)`` that renames into place on success and removes its temporary file on any
    failure. ``mode`` is ``"w"`` or ``"wb"``; ``kwargs`` go to :func:`open` (``newline=``, ``encoding=``)."""
    if mode not in ("w", "wb"):
        raise InputError(f"atomic_open writes whole files: mode must be 'w' or 'wb'; got {mode!r}")
    path = Path(path)
    for watcher in list(_WATCHERS):
        watcher(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".partial")
    except OSError as exc:  # name the user's path, not the temporary one
        raise OSError(exc.errno, f"cannot write {path}: {exc.strerror}") from None
    try:
        os.chmod(tmp, _MODE)  # mkstemp's 0600 would make outputs unreadable to the user's group
        with os.fdopen(fd, mode, **kwargs) as f:
            yield f
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    with atomic_open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return Path(path)


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_open(path, "wb") as f:
        f.write(data)
    return Path(path)
