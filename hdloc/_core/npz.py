"""Our ``.npz`` files (arrays plus a JSON header, never pickle): writing them so that an
interrupt loses nothing (temporary name, then rename), and reading them with clear errors."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from ..errors import ModelFormatError
from .atomic import atomic_open

__all__ = ["save_npz_atomic", "load_npz"]


def save_npz_atomic(path, arrays: dict):
    """Write ``arrays`` as one ``.npz`` (no pickle) to a temporary name beside ``path`` and rename
    it, so an interrupted write leaves any earlier file intact. Returns the path."""
    path = Path(path)
    with atomic_open(path, "wb") as f:
        np.savez(f, **arrays)
    return path


def load_npz(
    path, keys: tuple[str, ...], what: str, fmt: str, version: int, optional: tuple[str, ...] = ()
) -> tuple[dict, dict]:
    """Read ``keys`` (one of them ``meta_json``) and those of ``optional`` the file has from an
    npz written by :func:`save_npz_atomic` and check its header's ``format`` and
    ``format_version``: ``(arrays, header)``. A missing
    file is a ``FileNotFoundError``; anything else wrong a :class:`ModelFormatError` saying what."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no {what} file at {path}")
    if path.is_dir():
        raise ModelFormatError(f"{path} is a directory, not an hdloc {what} file")
    if not zipfile.is_zipfile(path):
        raise ModelFormatError(
            f"{path} is not a readable hdloc {what} file (truncated or corrupt?): not an .npz archive"
        )
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in keys if k not in z.files]
            if missing:
                raise ModelFormatError(f"{path} is not an hdloc {what}: it lacks {missing}")
            arrays = {k: z[k] for k in keys + tuple(o for o in optional if o in z.files)}
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        if isinstance(exc, ModelFormatError):
            raise
        raise ModelFormatError(f"{path} is not a readable hdloc {what} file (truncated or corrupt?): {exc}") from exc
    try:
        meta = json.loads(arrays["meta_json"].tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFormatError(f"{path} has a corrupt JSON header: {exc}") from exc
    if not isinstance(meta, dict):
        raise ModelFormatError(f"{path}: the JSON header must be an object; got a {type(meta).__name__}")
    if meta.get("format") != fmt:
        raise ModelFormatError(f"{path} is not an hdloc {what} (format {meta.get('format')!r})")
    if meta.get("format_version") != version:
        raise ModelFormatError(
            f"{path} is {what} format version {meta.get('format_version')!r}; this hdloc reads version {version!r}. "
            "Rebuild it, or use the hdloc that wrote it."
        )
    return arrays, meta
