"""Places by remembered frames: per-cell histograms in the thesis's colour space, a causal filter
along the remembered tours (beyond the thesis; ``docs/recognition.md``).

The thesis collapses every patch to one of ~9 percepts before it recognises a region; on our
world and on real footage that loses what tells places apart. Here a frame keeps its colours:
one 10,000-bin histogram per image cell (3 x 4 by default), white-balanced and
exposure-equalised, compared with every remembered frame by cosine similarity; an HMM forward
pass over the remembered frames, whose transitions follow the order in which each tour was
driven, turns the similarities into a posterior over places. A frame's answer is the remembered
frame with the highest posterior and its label (a region, a hallway, anything given at
:meth:`PlaceRecognizer.fit`).
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Hashable, Iterable, Sequence
from pathlib import Path

import numpy as np

from .._core.npz import load_npz, save_npz_atomic
from .._core.progress import progress as _progress
from .._core.renamed import Renamed
from .._core.sparse import postings
from .._core.threads import map_threads
from .._core.validation import check_frame, check_frame_size, check_is_fitted
from ..config import PlaceConfig
from ..errors import InputError, InputTypeError
from .descriptors import (
    PlaceDescriptor,
    bin_lut,
    cell_map,
    colour_similarities,
    describe_place,
    grey_similarities,
    normalise_cells,
    prepare_hsv,
)
from .labels import encode_labels, tour_poses
from .place_filter import (
    emission,
    motion_links,
    pose_links,
    pose_step,
    pose_viterbi_path,
    transition_step,
    viterbi_path,
)
from .place_stream import PlaceStream
from .results import PlaceMatch

#: descriptors whose similarities are made at once (over threads) when matching a whole sequence
_BLOCK = 256

FORMAT_VERSION = 3  # 3: grey frames by gradient orientations (2: patch-normalised thumbnails; 1: value histograms)
__all__ = ["PlaceRecognizer", "PlaceStream", "PlaceMatch", "PlaceDescriptor", "GreyFootageWarning", "describe_place"]
__all__ += ["prepare_hsv", "cell_map", "bin_lut", "normalise_cells", "transition_step", "emission", "viterbi_path"]


class GreyFootageWarning(UserWarning):
    """Frames without colour (hue and saturation carry nothing): matching falls back to their grey layout."""


class PlaceRecognizer:
    """Recognise places by remembered frames (see the module's docstring).

    ``fit(frames, labels)`` remembers a tour (labels: any hashable per frame — the regions of a
    :class:`~hdloc.LocationModel`, hallway names; default 0); ``update(frames, labels=None)``
    adds another — unlabelled, each frame takes the label of the place it is recognised as, so a
    further tour only adds what it saw and never averages anything away. ``step(frame)`` answers
    one frame of a stream (the filter remembers the stream; ``reset()`` starts a new one);
    ``match(frames)`` a whole sequence.

    Fitted attributes: ``labels_`` (N,) int codes, ``classes_`` (the labels the codes stand for, or
    None when they were ints), ``tour_`` (N,) (which tour each remembered frame came from),
    ``tour_frame_`` (N,), ``n_tours_``, ``frame_shape_``, and ``poses_`` (N, k) float: where each
    remembered frame was taken when ``poses`` were given (e.g. x, y and heading; NaN for a tour given
    without), else None — a match then says where the robot is, not only which place.
    """

    _fitted_attribute = "labels_"  # None until fit: check_is_fitted reads it
    _not_fitted_hint = "has no remembered frames yet; call fit(frames) first"

    fit_descriptors, update_descriptors, match_descriptors, decode_descriptors = (
        Renamed("fit_features"),
        Renamed("update_features"),
        Renamed("match_features"),
        Renamed("decode_features"),
    )

    def __init__(self, config: PlaceConfig | None = None) -> None:
        self.config = config or PlaceConfig()
        self._cells: dict = {}
        self.labels_: np.ndarray | None = None
        self.classes_: list | None = None  # the labels given, when they were not ints
        self._warned = False

    # ------------------------------------------------------------------ fitting

    def describe(self, frame: np.ndarray) -> PlaceDescriptor:
        """The frame's descriptor, checked against the remembered frames' size."""
        frame = check_frame(frame)
        shape = getattr(self, "frame_shape_", None)
        if shape is not None:
            check_frame_size(frame.shape, shape, against="the PlaceRecognizer remembers")
        return describe_place(frame, self.config, self._cells, checked=True)

    def fit(
        self,
        frames: Iterable[np.ndarray],
        labels: Sequence[int] | None = None,
        progress: bool = False,
        poses: np.ndarray | None = None,
    ):
        """Remember one tour (forgetting any earlier); ``poses``: one row per frame (``poses_``).
        Returns ``self``."""
        self.labels_ = None
        self.frame_shape_ = None
        self._descs: list[PlaceDescriptor] = []
        self._add(frames, labels, progress, first=True, poses=poses)
        return self

    def update(
        self,
        frames: Iterable[np.ndarray],
        labels: Sequence[int] | None = None,
        progress: bool = False,
        poses: np.ndarray | None = None,
    ):
        """Remember a further tour. Without ``labels`` each frame takes the label it is recognised
        as (by the filter over the tour). Returns ``self``."""
        check_is_fitted(self)
        self._add(frames, labels, progress, first=False, poses=poses)
        return self

    @property
    def descriptors_(self) -> tuple[PlaceDescriptor, ...]:
        """The remembered frames' descriptors, tour after tour."""
        check_is_fitted(self)
        return tuple(self._descs)

    def fit_features(
        self,
        descs: Sequence[PlaceDescriptor],
        frame_shape: tuple[int, int],
        labels: Sequence[int] | None = None,
        poses: np.ndarray | None = None,
    ):
        """:meth:`fit` with a tour's descriptors (from :meth:`describe` of a recogniser with the same
        config) and its frames' (height, width). Returns ``self``."""
        self.labels_ = None
        self._descs = []
        self.frame_shape_ = tuple(int(v) for v in frame_shape)
        self._add_descs(list(descs), labels, first=True, poses=poses)
        return self

    def update_features(
        self, descs: Sequence[PlaceDescriptor], labels: Sequence[int] | None = None, poses: np.ndarray | None = None
    ):
        """:meth:`update` with the tour's descriptors (from :meth:`describe`). Returns ``self``."""
        check_is_fitted(self)
        self._add_descs(list(descs), labels, first=False, poses=poses)
        return self

    def _add(self, frames, labels, progress: bool, first: bool, poses=None) -> None:
        descs = []
        for f in _progress(frames, progress, "remember places"):
            d = self.describe(f)  # checks the frame, and its size against the first frame's
            if self.frame_shape_ is None:
                self.frame_shape_ = tuple(f.shape[:2])
            descs.append(d)
        self._add_descs(descs, labels, first, poses)

    def _add_descs(self, descs: list, labels, first: bool, poses=None) -> None:
        if not descs:
            raise InputError("PlaceRecognizer: the tour has no frames")
        poses = tour_poses(poses, len(descs), None if first else getattr(self, "poses_", None))
        if first:
            self.classes_ = None
        if labels is None:
            lab = np.zeros(len(descs), np.int64) if first else self.labels_[self.decode_features(descs)]
        else:
            lab, self.classes_ = encode_labels(labels, len(descs), self.classes_, first)
        n_prev = 0 if first else len(self.labels_)
        tour = 0 if first else int(self.n_tours_)
        self._descs.extend(descs)
        self.labels_ = lab if first else np.concatenate([self.labels_, lab])
        new_tour = np.full(len(descs), tour, np.int64)
        self.tour_ = new_tour if first else np.concatenate([self.tour_, new_tour])
        tf = np.arange(len(descs), dtype=np.int64)
        self.tour_frame_ = tf if first else np.concatenate([self.tour_frame_, tf])
        if not first and poses is not None and getattr(self, "poses_", None) is None:  # the first tour with poses
            self.poses_ = np.full((n_prev, poses.shape[1]), np.nan)
        self.poses_ = poses if first or poses is None else np.concatenate([self.poses_, poses])
        self.n_tours_ = tour + 1
        self._index(n_prev)
        self.reset()

    def _index(self, n_prev: int) -> None:
        """(Re)build the inverted index of the remembered descriptors."""
        d, self._post = self._descs, None  # the old index goes first: it is as large as the new one
        indptr = np.zeros(len(d) + 1, np.int64)
        indptr[1:] = np.cumsum([x.indices.size for x in d])
        indices = np.concatenate([x.indices for x in d]).astype(np.int32)
        values = np.concatenate([x.values for x in d]).astype(np.float32)
        self._post = postings(indptr, indices, values, self.config.n_features)
        self._grey = np.array([x.grey for x in d], np.float32)
        self._sat_median = float(np.median([x.saturation for x in d]))  # the memory's colour, read every frame
        self._chain_start = np.zeros(len(d), np.int64)
        starts = np.flatnonzero(np.r_[True, self.tour_[1:] != self.tour_[:-1]])
        for a, b in zip(starts, np.r_[starts[1:], len(d)]):
            self._chain_start[a:b] = a
        self._links = None  # sequence="poses": made when first needed (_pose_links)
        self._moved = {}  # and per motion (_motion_links)

    def _pose_links(self) -> tuple[np.ndarray, ...]:
        """The transitions of ``sequence="poses"`` (:func:`pose_links`), for the current settings."""
        cfg = self.config
        key = (cfg.reach, cfg.turn, cfg.max_step)
        if self._links is None or self._links[0] != key:
            self._links = (key, pose_links(getattr(self, "poses_", None), self.tour_, cfg))
        return self._links[1]

    # ------------------------------------------------------------------ matching
    def _grey_mode(self, desc: PlaceDescriptor) -> bool:
        a = self.config.achromatic
        if a != "auto":
            return bool(a)
        footage = self._sat_median < self.config.grey_saturation
        grey = footage or desc.saturation < self.config.grey_saturation
        if grey and not self._warned:
            what = (
                "grey footage (no hue or saturation)"
                if footage
                else "a frame without hue or saturation (grey footage, night, or a plain wall filling the view)"
            )
            warnings.warn(
                f"{what}: places are matched on their grey structure only (PlaceConfig.grey: {self.config.grey}), "
                "which tells fewer places apart than colour; expect lower accuracy",
                GreyFootageWarning,
                stacklevel=3,
            )
            self._warned = True
        return grey

    def similarities(self, desc: PlaceDescriptor) -> np.ndarray:
        """Cosine similarity (mean over cells) of a descriptor to every remembered frame (with
        ``PlaceConfig.mirror`` and ``shift``, the best over its mirror image and moved views)."""
        check_is_fitted(self)
        return self._grey_similarities(desc) if self._grey_mode(desc) else self._colour_similarities(desc)

    def _grey_similarities(self, d: PlaceDescriptor) -> np.ndarray:
        return grey_similarities(self._grey, d, self.config)

    def _colour_similarities(self, d: PlaceDescriptor) -> np.ndarray:
        return colour_similarities(d, self._post, len(self.labels_), self.config)

    def reset(self) -> None:
        """Start a new stream: the filter forgets where the robot was.

        ``reset``/``step`` drive this recognizer's one default stream; for several streams over
        one fitted recognizer (vectorised environments), give each its own :meth:`stream`.
        """
        self._alpha = None

    def step(self, frame: np.ndarray) -> PlaceMatch:
        """The answer for the next frame of the default stream."""
        check_is_fitted(self)
        return self._step_desc(self.describe(frame))

    def stream(self) -> PlaceStream:
        """A new stream with its own filter: it reads this recognizer and never changes it."""
        check_is_fitted(self)
        return PlaceStream(self)

    def _label(self, code: int) -> Hashable:
        return int(code) if self.classes_ is None else self.classes_[int(code)]

    def _step_desc(self, desc: PlaceDescriptor) -> PlaceMatch:
        match, self._alpha = self.filter_step(desc, self._alpha)
        return match

    def _motion_links(self, motion: tuple[float, float]) -> tuple[np.ndarray, ...]:
        """:func:`motion_links` for ``motion`` (forward metres, left turn in radians), kept per motion."""
        cfg = self.config
        key = (round(float(motion[0]), 4), round(float(motion[1]), 5), cfg.reach, cfg.turn, cfg.max_step)
        cache = self._moved
        if key not in cache:
            if len(cache) >= 16:  # a continuous agent's motions: keep the latest few
                cache.pop(next(iter(cache)))
            poses = getattr(self, "poses_", None)
            cache[key] = motion_links(poses, self.tour_, cfg, key[0], key[1], self._pose_links())
        return cache[key]

    def filter_step(
        self,
        desc: PlaceDescriptor,
        alpha: np.ndarray | None,
        motion: tuple[float, float] | None = None,
        sim: np.ndarray | None = None,
    ) -> tuple[PlaceMatch, np.ndarray | None]:
        """One step of the sequence filter as a function of its belief, the recognizer unchanged (what
        a :class:`PlaceStream` holds is ``alpha``): the answer for ``desc`` after the belief ``alpha``
        (None: a new stream), and the new belief; ``motion``: how the robot moved since the last frame
        (``sequence="poses"`` only); ``sim``: :meth:`similarities` of ``desc``, when already made."""
        sim = self.similarities(desc) if sim is None else sim
        cfg = self.config
        if cfg.sequence == "none":
            sd = sim.std()
            post = sim
            conf_of = lambda j: float((sim[j] - sim.mean()) / (sd if sd > 0 else 1.0))  # noqa: E731
            label = int(self.labels_[int(np.argmax(sim))])
        else:
            n = sim.size
            if alpha is None:
                prior = np.full(n, 1.0 / n)
            elif cfg.sequence == "poses" and motion is not None:  # odometry: moved, or (a step blocked) not
                moved = pose_step(alpha, self._motion_links(motion), cfg.jump)
                prior = (1.0 - cfg.stay) * moved + cfg.stay * pose_step(alpha, self._pose_links(), cfg.jump)
            elif cfg.sequence == "poses":
                prior = pose_step(alpha, self._pose_links(), cfg.jump)
            else:
                prior = transition_step(alpha, self._chain_start, cfg)
            a = prior * emission(sim, cfg.sharpness)
            a /= a.sum()
            alpha = a
            post = a
            # the label of the most probable frame (a label's summed mass favours large regions while
            # the posterior is still spread); its confidence is the posterior mass of that label
            label = int(self.labels_[int(np.argmax(a))])
            conf_of = lambda j: float(a[self.labels_ == label].sum())  # noqa: E731
        top = np.argsort(-post, kind="stable")[:5]  # ties: the first, the frame the label is of
        j = int(top[0])
        if cfg.sequence == "none":
            frame_conf = conf_of(j)
        elif cfg.sequence == "poses":  # the posterior mass where the robot may be from frame j
            ip, ix, _ = self._pose_links()
            frame_conf = float(post[ix[ip[j] : ip[j + 1]]].sum())
        else:
            w = slice(max(int(self._chain_start[j]), j - cfg.max_step), j + cfg.max_step + 1)
            frame_conf = float(post[w][self.tour_[w] == self.tour_[j]].sum())
        match = PlaceMatch(
            j,
            int(self.tour_[j]),
            int(self.tour_frame_[j]),
            self._label(label),
            conf_of(j),
            frame_conf,
            float(sim[j]),
            tuple(int(t) for t in top),
        )
        return match, alpha

    def _similarity_rows(self, descs: Sequence[PlaceDescriptor]):
        """:meth:`similarities` of each descriptor, in order, a block of them at a time over
        ``hdloc.set_threads`` threads (each row as :meth:`similarities` gives it)."""
        check_is_fitted(self)
        for a in range(0, len(descs), _BLOCK):
            block = descs[a : a + _BLOCK]
            grey = [self._grey_mode(d) for d in block]  # here: it may warn, once

            def row(k: int) -> np.ndarray:
                return self._grey_similarities(block[k]) if grey[k] else self._colour_similarities(block[k])

            yield from map_threads(row, range(len(block)))

    def match_features(self, descs) -> list[PlaceMatch]:
        """The answers of a new stream over ``descs`` (the default stream is left as it was)."""
        descs = list(descs)
        out, alpha = [], None
        for d, sim in zip(descs, self._similarity_rows(descs)):
            m, alpha = self.filter_step(d, alpha, sim=sim)
            out.append(m)
        return out

    def decode_features(self, descs: Sequence[PlaceDescriptor]) -> np.ndarray:
        """The remembered frame of every descriptor of a sequence by :func:`viterbi_path` (offline)."""
        logs = []
        for sim in self._similarity_rows(list(descs)):
            sd = sim.std()
            z = (sim - sim.mean()) / (sd if sd > 0 else 1.0)
            logs.append(self.config.sharpness * (z - z.max()))
        if self.config.sequence == "poses":
            return pose_viterbi_path(logs, self._pose_links(), self.config.jump)
        return viterbi_path(logs, self._chain_start, self.config)

    def decode(self, frames: Iterable[np.ndarray], progress: bool = False) -> np.ndarray:
        """Offline answers for a whole sequence (each frame sees the sequence before and after it):
        the remembered frame of every frame; their labels are ``labels_[decode(frames)]``."""
        check_is_fitted(self)
        return self.decode_features([self.describe(f) for f in _progress(frames, progress, "decode places")])

    def match(self, frames: Iterable[np.ndarray], progress: bool = False) -> list[PlaceMatch]:
        """Answers for a whole sequence (causal: each frame sees only the frames before it), as a
        fresh stream; the recogniser's own stream is left where it was."""
        check_is_fitted(self)
        return self.match_features([self.describe(f) for f in _progress(frames, progress, "match places")])

    # ------------------------------------------------------------------ persistence
    def to_arrays(self, prefix: str = "") -> dict:
        """The remembered frames as plain arrays (and a JSON header, ``meta_json``), keys prefixed."""
        check_is_fitted(self)
        d = self._descs
        meta = {
            "format": "hdloc-places",
            "format_version": FORMAT_VERSION,
            "config": self.config.to_dict(),
            "frame_shape": list(self.frame_shape_),
            "n_tours": int(self.n_tours_),
            "classes": self.classes_,
        }
        arrays = dict(
            indptr=np.r_[0, np.cumsum([x.indices.size for x in d])].astype(np.int64),
            indices=np.concatenate([x.indices for x in d]).astype(np.int32),
            values=np.concatenate([x.values for x in d]).astype(np.float32),
            grey=np.array([x.grey for x in d], np.float32),
            saturation=np.array([x.saturation for x in d], np.float64),
            labels=self.labels_,
            tour=self.tour_,
            tour_frame=self.tour_frame_,
            meta_json=np.frombuffer(json.dumps(meta).encode(), np.uint8),
        )
        if getattr(self, "poses_", None) is not None:
            arrays["poses"] = self.poses_
        return {prefix + k: v for k, v in arrays.items()}

    def save(self, path: str | os.PathLike) -> Path:
        """Write the remembered frames as one ``.npz`` (no pickle) with a JSON header; labels other
        than ints must be strings (or numbers) to be saved."""
        if self.classes_ is not None and not all(isinstance(c, (str, int, float)) for c in self.classes_):
            raise InputTypeError("PlaceRecognizer.save keeps int, float or string labels; these are not")
        return save_npz_atomic(path, self.to_arrays())

    @classmethod
    def load(cls, path: str | os.PathLike) -> PlaceRecognizer:
        """A recogniser written by :meth:`save` (checked; a bad file raises ``ModelFormatError``)."""
        arrays, meta = load_npz(path, ARRAYS, "place memory", "hdloc-places", FORMAT_VERSION, optional=OPTIONAL)
        return from_arrays(arrays, meta, path)

    def __repr__(self) -> str:
        if self.labels_ is None:
            return "PlaceRecognizer(not fitted)"
        return f"PlaceRecognizer({len(self.labels_)} frames of {self.n_tours_} tour(s), {self.config.sequence})"


ARRAYS = ("indptr", "indices", "values", "grey", "saturation", "labels", "tour", "tour_frame", "meta_json")
OPTIONAL = ("poses",)  # arrays a place memory has only when it was given them


def from_arrays(arrays: dict, meta: dict, path, prefix: str = "") -> PlaceRecognizer:
    """A :class:`PlaceRecognizer` from :meth:`PlaceRecognizer.to_arrays` (checked; ``path`` names
    the file in errors)."""
    from ..errors import ModelFormatError

    a = {k: arrays[prefix + k] for k in ARRAYS}
    try:
        if meta.get("format") != "hdloc-places" or meta.get("format_version") != FORMAT_VERSION:
            raise InputError(
                f"place memory format {meta.get('format')!r} version {meta.get('format_version')!r}; this hdloc reads "
                f"version {FORMAT_VERSION}: fit the place memory again"
            )
        rec = PlaceRecognizer(PlaceConfig.from_dict(meta["config"]))
        ip, ix, vv = a["indptr"], a["indices"], a["values"]
        n = len(a["labels"])
        if ip.shape != (n + 1,) or ip[-1] != ix.size or ix.size != vv.size or a["grey"].shape[0] != n:
            raise InputError("the arrays disagree on the number of frames")
        if ix.size and (ix.min() < 0 or ix.max() >= rec.config.n_features):
            raise InputError("descriptor indices out of range")
        rec._descs = [
            PlaceDescriptor(ix[ip[k] : ip[k + 1]], vv[ip[k] : ip[k + 1]], a["grey"][k], float(a["saturation"][k]))
            for k in range(n)
        ]
        rec.labels_ = a["labels"].astype(np.int64)
        rec.tour_ = a["tour"].astype(np.int64)
        rec.tour_frame_ = a["tour_frame"].astype(np.int64)
        poses = arrays.get(prefix + "poses")
        if poses is not None and (poses.ndim != 2 or poses.shape[0] != n or poses.dtype.kind != "f"):
            raise InputError(f"poses must be a float array of one row per frame ({n}); got {poses.shape}")
        rec.poses_ = None if poses is None else poses.astype(np.float64)
        rec.n_tours_ = int(meta["n_tours"])
        classes = meta.get("classes")
        if classes is not None and (not isinstance(classes, list) or len(classes) <= int(a["labels"].max(initial=-1))):
            raise InputError("the header's classes do not cover the labels")
        rec.classes_ = classes
        rec.frame_shape_ = tuple(int(v) for v in meta["frame_shape"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFormatError(f"{path} is not a valid place memory: {exc}") from exc
    rec._index(0)
    rec.reset()
    return rec
