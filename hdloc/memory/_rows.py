"""A frame memory's descriptors kept sparse: one CSR row of word weights per remembered frame."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import InputError
from ._kernels import l1_to_rows


class Rows(NamedTuple):
    """Frame descriptors as CSR rows (a frame uses a few thousand of the memory's words: dense, the
    descriptors of 615 frames at 720×480 took 126 MB): ``indptr`` (int64), ``indices`` (int32
    columns, ascending within a row), ``values`` (float32, non-zero), ``width`` (columns)."""

    indptr: np.ndarray
    indices: np.ndarray
    values: np.ndarray
    width: int

    @classmethod
    def of(cls, vectors, width: int | None = None) -> Rows:
        """The rows of dense vectors (a 2-D array, or an iterable of 1-D vectors of any lengths up
        to ``width``, default the longest), each made sparse as it comes."""
        cols, vals, longest = [], [], 0
        for v in vectors:
            v = np.asarray(v, np.float32).ravel()
            c = np.flatnonzero(v)
            cols.append(c.astype(np.int32))
            vals.append(v[c])
            longest = max(longest, v.size)
        indptr = np.zeros(len(cols) + 1, np.int64)
        indptr[1:] = np.cumsum([c.size for c in cols])
        cat = lambda parts, dt: np.concatenate(parts).astype(dt, copy=False) if parts else np.zeros(0, dt)  # noqa: E731
        return cls(indptr, cat(cols, np.int32), cat(vals, np.float32), longest if width is None else int(width))

    @classmethod
    def from_entries(cls, rows, cols, vals, shape: tuple[int, int]) -> Rows:
        """The rows of ``(row, column, value)`` entries in any order, zeros dropped; an entry
        given twice is a ValueError (a file written by ``FrameMemory.save`` holds each once)."""
        r, c, v = (np.asarray(a).ravel() for a in (rows, cols, vals))
        order = np.lexsort((c, r))
        r, c, v = r[order].astype(np.int64), c[order].astype(np.int32), v[order].astype(np.float32)
        if r.size > 1 and np.any((r[1:] == r[:-1]) & (c[1:] == c[:-1])):
            raise InputError("the frame descriptors hold an entry twice")
        keep = v != 0
        indptr = np.zeros(int(shape[0]) + 1, np.int64)
        indptr[1:] = np.cumsum(np.bincount(r[keep], minlength=int(shape[0])))
        return cls(indptr, c[keep], v[keep], int(shape[1]))

    def __len__(self) -> int:
        return int(self.indptr.size - 1)

    def entry_rows(self) -> np.ndarray:
        """The row of each entry (int64)."""
        return np.repeat(np.arange(len(self), dtype=np.int64), np.diff(self.indptr))

    def stack(self, other: Rows) -> Rows:
        """These rows, then ``other``'s (as wide as the wider)."""
        indptr = np.concatenate([self.indptr, self.indptr[-1] + other.indptr[1:]])
        return Rows(
            indptr,
            np.concatenate([self.indices, other.indices]),
            np.concatenate([self.values, other.values]),
            max(self.width, other.width),
        )

    def dense(self) -> np.ndarray:
        out = np.zeros((len(self), self.width), np.float32)
        out[self.entry_rows(), self.indices] = self.values
        return out

    def l1(self, x: np.ndarray, lo: int = 0, hi: int | None = None) -> np.ndarray:
        """L1 distance from ``x`` to rows ``[lo, hi)``, both summing to 1: ``2 − 2 Σ min``."""
        x = np.asarray(x, np.float32)
        if x.size < self.width:  # words newer than x: it has none of them
            x = np.pad(x, (0, self.width - x.size))
        return l1_to_rows(self.indptr, self.indices, self.values, int(lo), len(self) if hi is None else int(hi), x)

    def columns(self, lo: int, hi: int) -> np.ndarray:
        """The columns used by rows ``[lo, hi)`` (ascending)."""
        return np.unique(self.indices[self.indptr[lo] : self.indptr[hi]])
