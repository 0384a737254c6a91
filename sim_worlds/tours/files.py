"""The tour directory format: writing it frame by frame, atomically and resumably
(:class:`TourWriter`), and reading it — or an image folder, or a video — back (:func:`read_tour`).

A tour directory holds ``frames/NNNNNN.png`` (lossless RGB), ``truth.csv`` (one row per
frame, :data:`~sim_worlds.tours.truth.TRUTH_COLUMNS`), ``masks.npz`` (patch-grid masks of every frame),
``pixel_masks/NNNNNN.npz`` (pixel masks, for frames that show an object or a mirrored light)
and ``meta.json`` (written last: its presence marks a complete tour). Reading does not import mujoco.
"""

from __future__ import annotations

import csv
import json
import os
import re
import tempfile
import threading
import warnings
from collections import deque
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np

from ..errors import SpecError, TourFormatError
from ..plan.fittings import FIXTURE_CLASSES
from ..plan.grid import GRID_HOP, GRID_PATCH
from .atomic import write_bytes_atomic
from .grids import decode_grids, encode_grids
from .truth import TRUTH_COLUMNS, TRUTH_DEFAULTS

__all__ = ["FORMAT_VERSION", "Tour", "TourWriter", "TruncatedVideoWarning", "read_tour"]

FORMAT_VERSION = 1
_IMAGE_EXT = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
_VIDEO_EXT = (".mp4", ".avi", ".mov", ".mkv", ".dv", ".m4v", ".webm")


# ---------------------------------------------------------------------------- writing
#: zlib level 1 with its run-length strategy and libpng's three fast row filters: lossless like
#: every PNG, 1.4-1.5x faster to encode than level 1's defaults and 3-20 % smaller on rendered
#: 720x480 frames, plain, through the robot camera and with the fittings (benchmarks/bench_render.py)
PNG_OPTIONS = (
    cv2.IMWRITE_PNG_COMPRESSION,
    1,
    cv2.IMWRITE_PNG_STRATEGY,
    cv2.IMWRITE_PNG_STRATEGY_RLE,
    cv2.IMWRITE_PNG_FILTER,
    cv2.IMWRITE_PNG_FAST_FILTERS,
)


def _png(img: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(img, cv2.COLOR_RGB2BGR) if img.ndim == 3 else img, PNG_OPTIONS)
    if not ok:  # pragma: no cover
        raise RuntimeError("PNG encoding failed")
    return buf.tobytes()


_ENCODER: ThreadPoolExecutor | None = None
_ENCODER_LOCK = threading.Lock()


def _forget_encoder() -> None:  # a forked child has the objects but not the thread, nor the lock's owner
    global _ENCODER, _ENCODER_LOCK
    _ENCODER, _ENCODER_LOCK = None, threading.Lock()


os.register_at_fork(after_in_child=_forget_encoder)


def _encoder() -> ThreadPoolExecutor:
    """This process's one thread that encodes and writes frames (made again in a forked child).
    One thread for every writer: each writer's frames stay in order, and OpenCV's encoder releases
    the GIL, so it runs beside the next render."""
    global _ENCODER
    with _ENCODER_LOCK:
        if _ENCODER is None:
            _ENCODER = ThreadPoolExecutor(1, thread_name_prefix="tour-writer")
        return _ENCODER


class TourWriter:
    """Writes frames with their ground truth into a tour directory, one at a time.

    Every file is written to a temporary name and renamed; ``progress.jsonl`` records each
    finished frame, so an interrupted writer can be continued (``resume=True``). Frames are
    encoded and written by a background thread, at most :attr:`PENDING` behind :meth:`add`; an
    error there is raised by the next :meth:`add`, :meth:`wait` or :meth:`close`. ``close(meta)``
    writes ``truth.csv``, ``masks.npz`` and, last, ``meta.json``. Used by :func:`write_tour`
    and by the ``RecordTour`` wrapper of ``envs``.
    """

    def __init__(
        self, out: str | os.PathLike, spec_json: dict, grid_shape: tuple[int, int], resume: bool = False
    ) -> None:
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise FileExistsError(f"{out} is a file, not a directory; choose a directory for the tour")
        if out.exists() and any(out.iterdir()):
            if (out / "meta.json").exists():
                raise FileExistsError(
                    f"{out} already holds a complete tour; choose another --out directory or delete it"
                )
            if not (out / "spec.json").exists():
                raise FileExistsError(f"{out} exists and holds files that are not a tour; choose another directory")
            if not resume:
                raise FileExistsError(
                    f"{out} exists and is not empty; pass --resume to continue an interrupted tour there, or choose "
                    "another directory"
                )
            try:
                prev = json.loads((out / "spec.json").read_text())
            except (ValueError, UnicodeDecodeError) as exc:
                msg = f"{out / 'spec.json'} is not valid JSON ({exc}); the tour cannot be resumed"
                raise TourFormatError(msg) from None
            if prev != spec_json:
                raise SpecError(
                    f"{out} holds an interrupted tour of another spec ({prev}); it cannot be resumed with {spec_json}"
                )
        (out / "frames").mkdir(parents=True, exist_ok=True)
        (out / "pixel_masks").mkdir(exist_ok=True)
        write_bytes_atomic(out / "spec.json", json.dumps(spec_json, indent=1).encode())
        self.out, self.grid_shape = out, tuple(grid_shape)
        self.rows: list[dict] = []
        prog = out / "progress.jsonl"
        if prog.exists():
            for line in prog.read_text().splitlines():
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    break  # a line cut by the interrupt
                if row.get("frame") != len(self.rows) or not (out / "frames" / f"{row['frame']:06d}.png").exists():
                    break  # frames are recorded in order: none after a gap counts
                self.rows.append(row)
            prog.write_text("".join(json.dumps(r) + "\n" for r in self.rows))
        self._prog = open(prog, "a")  # noqa: SIM115 - open while the tour is written; closed in close()
        self._pending: deque[Future] = deque()
        self._failed = False  # a background write failed: later frames are not written (no gaps)

    #: frames handed to the background thread and not yet written, at most
    PENDING = 2

    def __len__(self) -> int:
        return len(self.rows)

    def add(self, frame: np.ndarray, truth: dict, masks: dict | None = None) -> None:
        """Append frame ``len(self)`` with its truth row (``objects``: a list of ids) and masks, if any.

        The frame (and its pixel masks) are copied, so the caller may reuse its arrays at once."""
        while len(self._pending) >= self.PENDING:
            self._pending.popleft().result()
        if self._failed:
            self.wait()  # an earlier frame's error, from a write already collected
            raise RuntimeError(f"an earlier frame of {self.out} could not be written; the tour stops there")
        i = len(self.rows)
        truth = dict(truth, frame=i)
        masks = masks or {}
        ids = masks.get("object_pixels")
        refl = masks.get("reflection_pixels")
        people = masks.get("person_pixels")
        pixel_masks = None
        shown = [m is not None and m.any() for m in (refl, people)]
        if (ids is not None and (ids >= 0).any()) or any(shown):
            h, w = frame.shape[:2]
            ids = ids.copy() if ids is not None else np.full((h, w), -1, np.int16)
            refl = np.packbits(refl) if refl is not None else np.packbits(np.zeros((h, w), bool))
            pixel_masks = {"object_pixels": ids, "reflection_pixels": refl, "shape": np.array(frame.shape[:2])}
            if shown[1]:
                pixel_masks["person_pixels"] = np.packbits(people)
        truth.update(encode_grids(masks))
        self._pending.append(_encoder().submit(self._write, i, np.array(frame), pixel_masks, json.dumps(truth)))
        self.rows.append(truth)

    def _write(self, i: int, frame: np.ndarray, pixel_masks: dict | None, row: str) -> None:
        """Frame ``i``'s files, then its line in ``progress.jsonl`` (the background thread's work)."""
        if self._failed:
            return
        try:
            write_bytes_atomic(self.out / "frames" / f"{i:06d}.png", _png(frame))
            if pixel_masks is not None:
                write_bytes_atomic(self.out / "pixel_masks" / f"{i:06d}.npz", _npz_bytes(**pixel_masks))
            self._prog.write(row + "\n")
            self._prog.flush()
        except BaseException:
            self._failed = True
            raise

    def drain(self) -> BaseException | None:
        """Wait for every frame added so far; return the first error of their writes, if any."""
        first = None
        while self._pending:
            try:
                self._pending.popleft().result()
            except BaseException as exc:  # noqa: BLE001 - handed to the caller
                first = first or exc
        return first

    def wait(self) -> None:
        """Block until every frame added so far is written, raising the first error of any."""
        exc = self.drain()
        if exc is not None:
            raise exc

    def close(self, meta: dict) -> Path:
        """Finish the tour: ``truth.csv``, ``masks.npz``, then ``meta.json``."""
        try:
            self.wait()
        finally:
            self._prog.close()
        n = len(self.rows)
        rows = [dict(r, objects=" ".join(str(o) for o in r.get("objects") or [])) for r in self.rows]  # CSV's form
        grids = decode_grids(rows, self.grid_shape)
        with tempfile.NamedTemporaryFile("w", dir=self.out, delete=False, suffix=".csv", newline="") as f:
            wr = csv.DictWriter(f, fieldnames=TRUTH_COLUMNS, extrasaction="ignore")
            wr.writeheader()
            wr.writerows(rows)
        os.replace(f.name, self.out / "truth.csv")
        write_bytes_atomic(self.out / "masks.npz", _npz_bytes(**grids))
        meta = {
            "format": "hdloc-tour",
            "format_version": FORMAT_VERSION,
            **meta,
            "n_frames": n,
            "grid": {"patch": GRID_PATCH, "hop": GRID_HOP, "shape": list(self.grid_shape)},
            "fixture_classes": list(FIXTURE_CLASSES),
        }
        write_bytes_atomic(self.out / "meta.json", json.dumps(meta, indent=1).encode())
        (self.out / "progress.jsonl").unlink(missing_ok=True)
        return self.out


def _npz_bytes(**arrays) -> bytes:
    import io

    b = io.BytesIO()
    np.savez_compressed(b, **arrays)
    return b.getvalue()


class Tour:
    """A tour on disk (or a folder of images, or a video): ``len``, ``meta``, iteration over
    ``(frame, truth)`` with ``frame`` RGB uint8 and ``truth`` a dict (``{"frame": i}`` only when
    there is no ground truth)."""

    def __init__(
        self, path: Path, meta: dict, truth: list[dict] | None, files: list[Path] | None, video: Path | None
    ) -> None:
        self.path, self.meta, self.truth, self._files, self._video = path, meta, truth, files, video
        self._masks = None
        self._n = len(files) if files is not None else int(meta.get("n_frames", 0))

    @property
    def has_truth(self) -> bool:
        return self.truth is not None

    def __len__(self) -> int:
        return self._n

    def frame(self, i: int) -> np.ndarray:
        if self._files is None:
            raise IndexError("random access is not available for video files; iterate instead")
        try:  # read the bytes here: cv2.imread crashes on a path that is not valid UTF-8
            data = np.fromfile(self._files[i], np.uint8)
        except OSError as exc:
            raise TourFormatError(f"cannot read image {self._files[i]}: {exc.strerror or exc}") from None
        img = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
        if img is None:
            raise TourFormatError(f"cannot read image {self._files[i]} (not an image, or damaged)")
        return np.ascontiguousarray(cv2.cvtColor(img, cv2.COLOR_BGR2RGB))

    def __getitem__(self, i: int) -> tuple[np.ndarray, dict]:
        if not -len(self) <= i < len(self):
            raise IndexError(f"frame {i} out of range for a tour of {len(self)} frames")
        i %= len(self)
        return self.frame(i), (self.truth[i] if self.truth else {"frame": i})

    def __iter__(self) -> Iterator[tuple[np.ndarray, dict]]:
        if self._video is not None:
            cap = cv2.VideoCapture(_opencv_path(self._video))
            i = 0
            try:
                while True:
                    ok, img = cap.read()
                    if not ok:
                        break
                    yield np.ascontiguousarray(cv2.cvtColor(img, cv2.COLOR_BGR2RGB)), {"frame": i}
                    i += 1
            finally:
                cap.release()
            if i != self._n:
                warnings.warn(
                    f"{self._video}: decoded {i} frames where its header announces {self._n} (truncated or damaged?)",
                    TruncatedVideoWarning,
                    stacklevel=2,
                )
            return
        for i in range(len(self)):
            yield self[i]

    def frames(self) -> Iterator[np.ndarray]:
        for f, _ in self:
            yield f

    def column(self, name: str) -> list:
        if not self.truth:
            raise TourFormatError(f"{self.path} has no ground truth")
        return [r[name] for r in self.truth]

    def masks(self) -> dict[str, np.ndarray]:
        """Patch-grid masks of every frame: ``object_grid`` (N, R, C) int16, ``reflection_grid`` bool,
        ``fixture_grid`` int8 (what fitting each patch shows: indexes ``meta["fixture_classes"]``),
        ``material_grid`` int16 (the majority material: indexes ``meta["materials"]``, −1 where
        nothing is drawn), ``person_grid`` bool (a person is most of the patch). The last three are
        absent from tours written before they existed."""
        if self._masks is None:
            p = self.path / "masks.npz"
            if not p.exists():
                raise TourFormatError(f"{self.path} has no masks.npz")
            with np.load(p, allow_pickle=False) as z:
                self._masks = {k: z[k] for k in z.files}
        return self._masks

    def pixel_masks(self, i: int) -> dict[str, np.ndarray]:
        """Pixel masks of frame ``i``: ``object_pixels`` (H, W) int16 ids, ``reflection_pixels`` and
        ``person_pixels`` bool."""
        h, w = self.meta["height"], self.meta["width"]
        p = self.path / "pixel_masks" / f"{i:06d}.npz"
        out = {
            "object_pixels": np.full((h, w), -1, np.int16),
            "reflection_pixels": np.zeros((h, w), bool),
            "person_pixels": np.zeros((h, w), bool),
        }
        if p.exists():
            with np.load(p, allow_pickle=False) as z:
                out["object_pixels"] = z["object_pixels"]
                for k in ("reflection_pixels", "person_pixels"):
                    if k in z.files:
                        out[k] = np.unpackbits(z[k])[: h * w].reshape(h, w).astype(bool)
        return out


class TruncatedVideoWarning(UserWarning):
    """A video decoded to fewer (or more) frames than its header announces."""


def _convert(row: dict, where: str) -> dict:
    out = dict(row)
    if None in out or any(v is None for v in out.values()):
        raise TourFormatError(f"{where}: the row has {'more' if None in out else 'fewer'} fields than the header")
    try:
        for k in ("frame", "floor", "turning", "reflection_cells"):
            out[k] = int(out[k])
        for k in ("x", "y", "yaw", "distance"):
            out[k] = float(out[k])
        out["objects"] = [int(v) for v in out["objects"].split()] if out.get("objects") else []
    except (TypeError, ValueError):
        raise TourFormatError(f"{where}: field {k!r} is {out.get(k)!r}, not a number (cut short?)") from None
    return out


def _read_meta(meta_p: Path) -> dict:
    try:
        meta = json.loads(meta_p.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise TourFormatError(f"{meta_p} is not UTF-8 text: {exc}") from None
    except json.JSONDecodeError as exc:
        raise TourFormatError(f"{meta_p} is not valid JSON: {exc}") from None
    if not isinstance(meta, dict):
        raise TourFormatError(f"{meta_p} must hold a JSON object; got a {type(meta).__name__}")
    if meta.get("format") != "hdloc-tour":
        raise TourFormatError(f"{meta_p} is not an hdloc tour (format {meta.get('format')!r})")
    if meta.get("format_version") != FORMAT_VERSION:
        raise TourFormatError(
            f"{meta_p} is tour format version {meta.get('format_version')!r}; this sim_worlds reads version "
            f"{FORMAT_VERSION!r}"
        )
    for key in ("n_frames", "width", "height"):
        v = meta.get(key)
        if isinstance(v, bool) or not isinstance(v, int) or v < (0 if key == "n_frames" else 1):
            raise TourFormatError(f"{meta_p}: field {key!r} must be a non-negative int; got {v!r}")
    return meta


def _read_truth(path: Path, n: int) -> list[dict]:
    p = path / "truth.csv"
    if not p.exists():
        raise TourFormatError(f"{p} is missing (the tour's ground truth)")
    try:
        with open(p, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            have = reader.fieldnames or []
            missing = [c for c in TRUTH_COLUMNS if c not in have and c not in TRUTH_DEFAULTS]
            if missing:
                raise TourFormatError(f"{p} lacks the column(s) {missing} (header: {reader.fieldnames})")
            fill = {c: v for c, v in TRUTH_DEFAULTS.items() if c not in have}
            truth = [{**_convert(r, f"{p} line {k + 2}"), **fill} for k, r in enumerate(reader)]
    except UnicodeDecodeError as exc:
        raise TourFormatError(f"{p} is not UTF-8 text: {exc}") from None
    except csv.Error as exc:
        raise TourFormatError(f"{p} is not valid CSV: {exc}") from None
    for k, r in enumerate(truth):
        if r["frame"] != k:
            raise TourFormatError(f"{p} line {k + 2}: frame {r['frame']} where frame {k} belongs (rows out of order?)")
    return truth


def _natural_key(p: Path) -> list:
    """Sort key reading runs of digits as numbers: 1.png, 2.png, 10.png in that order."""
    parts = re.split(r"([0-9]+)", p.name)  # ASCII digits only: "¹" or "٣" are text, not numbers
    return [(0, int(t), t) if k % 2 else (1, 0, t.lower()) for k, t in enumerate(parts)]


def read_tour(directory: str | os.PathLike) -> Tour:
    """Open a tour directory, a plain folder of images (sorted by name, numbers as numbers: 1, 2, 10), or a
    video file. A corrupt tour raises :class:`TourFormatError` naming the file and the field."""
    path = Path(directory)
    if not path.exists():
        raise FileNotFoundError(f"no tour at {path}")
    if path.is_file():
        if path.suffix.lower() not in _VIDEO_EXT:
            raise TourFormatError(
                f"{path} is neither a tour directory, an image folder nor a video ({', '.join(_VIDEO_EXT)})"
            )
        cap = cv2.VideoCapture(_opencv_path(path))
        if not cap.isOpened():
            raise TourFormatError(f"OpenCV cannot open the video {path}")
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        cap.release()
        return Tour(path, {"source": "video", "n_frames": n}, None, None, path)
    meta_p = path / "meta.json"
    if meta_p.exists():
        meta = _read_meta(meta_p)
        n = meta["n_frames"]
        truth = _read_truth(path, n)
        files = [path / "frames" / f"{i:06d}.png" for i in range(n)]
        missing = [p for p in files if not p.exists()]
        if missing or len(truth) != n:
            raise TourFormatError(
                f"{path} is incomplete: {len(missing)} frame files missing, {len(truth)} truth rows for {n} frames "
                "(meta.json: n_frames)"
            )
        return Tour(path, meta, truth, files, None)
    if (path / "progress.jsonl").exists() or (path / "spec.json").exists():
        try:
            spec = json.loads((path / "spec.json").read_text())
        except (OSError, ValueError, UnicodeDecodeError):
            spec = None
        if isinstance(spec, dict) and "route" in spec and "world" in spec:
            raise TourFormatError(
                f"{path} holds an interrupted tour (no meta.json); finish it with "
                f"`hdloc tour ... --resume --out {path}` and the options that started it"
            )
        raise TourFormatError(
            f"{path} holds an interrupted recording (no meta.json), e.g. an episode of envs.RecordTour that did not "
            "end; it cannot be resumed: record it again"
        )
    files = sorted((p for p in path.iterdir() if p.suffix.lower() in _IMAGE_EXT), key=_natural_key)
    if not files:
        raise TourFormatError(f"{path} has no meta.json and no images ({', '.join(_IMAGE_EXT)})")
    return Tour(path, {"source": "images", "n_frames": len(files)}, None, files, None)


def _opencv_path(path: Path) -> str:
    """``path`` for OpenCV's own file reading (a video), which crashes on a name that is not valid
    UTF-8: such a path is refused with a clear error instead."""
    text = str(path)
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise TourFormatError(
            f"{os.fsencode(text)!r}: OpenCV cannot open a video whose path is not valid UTF-8; rename it"
        ) from None
    return text
