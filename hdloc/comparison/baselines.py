"""Baselines run on the same tours and splits as hdloc, each a frame → label classifier with
``fit(frames, labels)`` and ``predict(frame)``:

- ``GlobalHistogram`` — a global HSV histogram (16×4×4 bins) of the whole frame; ``mode="mean"``
  answers the label whose mean histogram is nearest, ``mode="frame"`` the label of the nearest
  training frame (Bhattacharyya distance, OpenCV's ``compareHist``).
- ``OrbBagOfWords`` — ORB features, a binary vocabulary (k-means on the descriptors' bits),
  tf-idf vectors, nearest training frame by cosine similarity → its label.
- ``SeqSLAM`` — small patch-normalised grey frames, a difference matrix against the training
  frames, and the best straight-line sequence of ``length`` frames ending at the query over a
  range of velocities (Milford and Wyeth 2012); streams: ``predict`` keeps the recent queries.

Each also splits into ``describe(frame)`` and ``fit_features`` / ``predict_features`` (on what
``describe`` gives), so one pass over the frames serves every baseline.
"""

from __future__ import annotations

import threading
from collections import deque

import cv2
import numpy as np

from .._core.renamed import Renamed
from ..errors import InputError
from ..features.thumbnails import patch_normalised_thumbnail

__all__ = ["FrameClassifier", "GlobalHistogram", "OrbBagOfWords", "SeqSLAM"]


class FrameClassifier:
    """What every baseline shares: the frame methods, each :meth:`describe` then its ``*_features``
    twin (a subclass gives ``describe``, ``fit_features``, ``scores_features`` and ``predict_features``)."""

    fit_described, predict_described, scores_described = (
        Renamed("fit_features"),
        Renamed("predict_features"),
        Renamed("scores_features"),
    )

    def fit(self, frames, labels):
        """Remember ``frames`` with their ``labels``; returns self."""
        return self.fit_features([self.describe(f) for f in frames], labels)

    def scores(self, frame: np.ndarray) -> np.ndarray:
        """:meth:`scores_features` of an RGB frame."""
        return self.scores_features(self.describe(frame))

    def predict(self, frame: np.ndarray):
        """The label of an RGB frame."""
        return self.predict_features(self.describe(frame))


class GlobalHistogram(FrameClassifier):
    name = "global HSV histogram"

    def __init__(self, mode: str = "mean", bins=(16, 4, 4)) -> None:
        if mode not in ("mean", "frame"):
            raise InputError(f"GlobalHistogram.mode must be 'mean' or 'frame'; got {mode!r}")
        self.mode, self.bins = mode, bins
        if mode == "frame":
            self.name = "global HSV histogram, nearest frame"
        else:
            self.name = "global HSV histogram, nearest hallway mean"

    def _hist(self, frame: np.ndarray) -> np.ndarray:
        hsv = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV_FULL)
        h = cv2.calcHist([hsv], [0, 1, 2], None, list(self.bins), [0, 256, 0, 256, 0, 256]).ravel()
        return (h / max(h.sum(), 1)).astype(np.float32)

    def describe(self, frame: np.ndarray) -> np.ndarray:
        return self._hist(frame)

    def fit_features(self, descriptors, labels) -> GlobalHistogram:
        H = np.array(descriptors)
        labels = list(labels)
        if self.mode == "mean":
            self.classes_ = sorted(set(labels), key=str)
            self.refs_ = np.array([H[[lab == c for lab in labels]].mean(0) for c in self.classes_], np.float32)
        else:
            self.classes_ = labels
            self.refs_ = H
        return self

    def scores_features(self, h: np.ndarray) -> np.ndarray:
        """Similarity to every reference (a class mean, or a frame): the Bhattacharyya coefficient."""
        return np.sqrt(h[None] * self.refs_).sum(1)

    def predict_features(self, h: np.ndarray):
        return self.classes_[int(np.argmax(self.scores_features(h)))]


class OrbBagOfWords(FrameClassifier):
    name = "ORB bag of words (tf-idf)"

    def __init__(self, n_features: int = 500, vocabulary: int = 256, seed: int = 0) -> None:
        self.n_features, self.k, self.seed = n_features, vocabulary, seed
        self._local = threading.local()  # a detector per thread: describing may run on several

    def __getstate__(self) -> dict:  # the detectors are made again where it is unpickled or copied
        return {k: v for k, v in self.__dict__.items() if k != "_local"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._local = threading.local()

    @property
    def orb(self):
        orb = getattr(self._local, "orb", None)
        if orb is None:
            orb = self._local.orb = cv2.ORB_create(nfeatures=self.n_features)
        return orb

    def _desc(self, frame):
        grey = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
        _, d = self.orb.detectAndCompute(grey, None)
        return np.zeros((0, 32), np.uint8) if d is None else d

    def _words(self, d):
        if len(d) == 0:
            return np.zeros(0, np.int64)
        bits = np.unpackbits(d, axis=1).astype(np.float32)
        dist = (bits**2).sum(1)[:, None] - 2 * bits @ self.centres_.T + (self.centres_**2).sum(1)[None]
        return dist.argmin(1)

    def _tfidf(self, words):
        v = np.bincount(words, minlength=self.k).astype(np.float64)
        v = v / max(v.sum(), 1) * self.idf_
        n = np.linalg.norm(v)
        return v / n if n > 0 else v

    def describe(self, frame: np.ndarray) -> np.ndarray:
        return self._desc(frame)

    def fit_features(self, descs, labels) -> OrbBagOfWords:
        descs = list(descs)
        packed = np.concatenate([d for d in descs if len(d)] or [np.zeros((1, 32), np.uint8)])
        rng = np.random.default_rng(self.seed)
        pick = rng.choice(len(packed), size=min(len(packed), 20000), replace=False)
        sample = np.unpackbits(packed[pick], axis=1).astype(np.float32)  # only the sample's bits: 32x the bytes
        k = min(self.k, len(sample))
        crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 1e-3)
        cv2.setRNGSeed(self.seed)
        _, _, centres = cv2.kmeans(sample, k, None, crit, 1, cv2.KMEANS_PP_CENTERS)
        self.centres_, self.k = centres, k
        words = [self._words(d) for d in descs]
        df = np.zeros(k)
        for w in words:
            df[np.unique(w)] += 1
        self.idf_ = np.log((1 + len(words)) / (1 + df)) + 1
        self.refs_ = np.array([self._tfidf(w) for w in words])
        self.labels_ = list(labels)
        return self

    def scores_features(self, d) -> np.ndarray:
        """Cosine similarity of the tf-idf word vectors to every reference frame."""
        return self.refs_ @ self._tfidf(self._words(d))

    def predict_features(self, d):
        return self.labels_[int(np.argmax(self.scores_features(d)))]


class SeqSLAM(FrameClassifier):
    name = "SeqSLAM-style sequences"

    def __init__(self, size=(32, 24), patch: int = 8, length: int = 10, velocities=(0.8, 1.0, 1.25)) -> None:
        self.size, self.patch, self.length, self.velocities = size, patch, length, velocities
        self._recent: deque = deque(maxlen=length)

    def _thumb(self, frame):
        return patch_normalised_thumbnail(frame, self.size, self.patch)

    def describe(self, frame: np.ndarray) -> np.ndarray:
        return self._thumb(frame)

    def fit_features(self, thumbs, labels) -> SeqSLAM:
        self.refs_ = np.array(list(thumbs))
        self.labels_ = list(labels)
        self._recent.clear()
        return self

    def reset(self) -> None:
        self._recent.clear()

    def scores_features(self, thumb) -> np.ndarray:
        """Minus the best sequence difference ending at every reference frame (higher is better);
        the frame joins the sequence of recent frames (call in stream order)."""
        d = np.abs(self.refs_ - thumb[None]).mean(1)
        # local contrast enhancement of the difference column (as SeqSLAM does)
        self._recent.append((d - d.mean()) / (d.std() + 1e-6))
        D = np.array(self._recent)  # (L, N): oldest first
        L, N = D.shape
        best = np.full(N, np.inf)
        for v in self.velocities:
            offs = np.round((np.arange(L) - (L - 1)) * v).astype(np.int64)  # <= 0
            js = np.arange(N)[:, None] + offs[None]  # candidate end j, earlier frames j + off
            ok = (js >= 0).all(1)
            score = D[np.arange(L)[None], np.clip(js, 0, N - 1)].sum(1)
            score[~ok] = np.inf
            best = np.minimum(best, score)
        if not np.isfinite(best).any():  # too few reference frames for any sequence: the last frame alone
            best = D[-1]
        return -best

    def predict_features(self, thumb):
        return self.labels_[int(np.argmax(self.scores_features(thumb)))]
