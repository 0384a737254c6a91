"""The nearest-patch searches of the memories (beyond the thesis): over threads, and over rows
added a frame at a time during leader selection (exact, and through an inverted file)."""

from __future__ import annotations

import numpy as np

from .._core import threads
from .._core.sparse import RowIndex, nearest_rows, row_index, stack_csr
from ..features.extract import PatchFeatures, csr_rows
from ._kernels import list_postings, probe_chosen, probe_lists, probe_nearest

__all__ = ["search_nearest", "search_index"]

_MIN_ROWS = 64  # fewer patches a thread than this: not worth the hand-off


def _by_rows(f: PatchFeatures, run, min_rows: int = _MIN_ROWS) -> tuple[np.ndarray, ...]:
    """``run(indptr, indices, values)`` (a search of those CSR patches: arrays with one entry per
    patch) over all of ``f``'s patches, split over ``hdloc.set_threads`` threads by alternate grid
    rows (the floor's patches, in the popular bins, cost more than the ceiling's: halves by position
    would leave one thread waiting), the answers put back in the patches' order; ``min_rows``: the
    fewest patches worth a thread."""
    q, t = f.n_patches, threads.THREADS
    if t <= 1 or q < 2 * min_rows:
        return run(f.indptr, f.indices, f.values)
    pool = threads.pool(t - 1)  # made anew when hdloc.set_threads changed it, or in a forked child
    rows, cols = f.grid_shape if int(np.prod(f.grid_shape)) == q else (q, 1)
    grid = np.arange(q).reshape(rows, cols)
    sels = [grid[k::t].ravel() for k in range(t)]
    part = lambda sel: run(*csr_rows(f.indptr, f.indices, f.values, sel))  # noqa: E731
    others = [pool.submit(part, sel) for sel in sels[1:]]
    answers = [part(sels[0])] + [x.result() for x in others]
    out = tuple(np.empty(q, a.dtype) for a in answers[0])
    for sel, got in zip(sels, answers):
        for o, a in zip(out, got):
            o[sel] = a
    return out


def search_nearest(
    f: PatchFeatures, index: RowIndex, floor: float = 0.0, enough: bool = False, min_rows: int = _MIN_ROWS
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~hdloc._core.sparse.nearest_rows` of every patch of ``f`` against ``index``, over
    ``hdloc.set_threads`` threads (:func:`_by_rows`; ``min_rows``: the fewest patches worth a thread)."""
    return _by_rows(f, lambda ip, ix, vv: nearest_rows(ip, ix, vv, index, floor, enough), min_rows)


def _reached(n: int, searches) -> np.ndarray:
    """Per patch of ``n``: whether one of ``searches`` reaches it. Each search, given the patches
    not reached yet (ascending), says which of them it reaches; leader selection's segments come
    largest first, so the patches the largest reaches skip the smaller ones."""
    hit = np.zeros(n, bool)
    todo = np.arange(n)
    for search in searches:
        if todo.size == 0:
            break
        got = search(todo)
        hit[todo[got]] = True
        todo = todo[~got]
    return hit


class Growing:
    """Rows added a frame at a time and searchable all along, for leader selection: segments of
    doubling size, each with its :class:`RowIndex` (two of a size are merged, as a binary counter
    carries), so indexing costs ``O(n log n)`` over a build instead of a new index every frame."""

    def __init__(self, n_features: int) -> None:
        self.n_features = n_features
        self.parts: list[tuple[tuple[np.ndarray, np.ndarray, np.ndarray], RowIndex]] = []

    def add(self, ip: np.ndarray, ix: np.ndarray, vv: np.ndarray) -> None:
        if ip.shape[0] <= 1:
            return
        csr = (ip, ix, vv)
        while self.parts and self.parts[-1][1].n_rows <= csr[0].shape[0] - 1:
            csr = stack_csr([self.parts.pop()[0], csr])
        self.parts.append((csr, row_index(*csr, self.n_features)))

    def reaches(self, f: PatchFeatures, min_dot: float) -> np.ndarray:
        """Per patch of ``f``: whether some row has a dot of at least ``min_dot`` with it."""

        def part(index):
            def search(todo):
                sub = f if todo.size == f.n_patches else f.subset(todo)
                return search_nearest(sub, index, min_dot, enough=True)[1] >= min_dot

            return search

        return _reached(f.n_patches, (part(index) for _, index in self.parts))


class GrowingLists:
    """:class:`Growing` for an indexed memory: segments of doubling size, each filed under the
    same centroids with its own grouped postings (:func:`list_postings`), so leader selection
    files the rows it keeps once per doubling instead of all of them again every frame. A patch
    probes the same lists in every segment, so it reaches a row of the probed lists exactly when
    one segment's search of them does."""

    def __init__(self, n_features: int, cent_t: np.ndarray, n_probe: int) -> None:
        self.n_features, self.cent_t, self.n_probe = n_features, cent_t, int(n_probe)  # at most the lists
        self.parts: list[tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray, tuple, int]] = []

    def add(self, ip: np.ndarray, ix: np.ndarray, vv: np.ndarray, lists: np.ndarray, layout=None) -> None:
        """Rows (CSR) filed under ``lists``; ``layout``: their :func:`list_postings`, when already made."""
        if ip.shape[0] <= 1:
            return
        csr, lists = (ip, ix, vv), np.asarray(lists, np.int32)
        while layout is None and self.parts and self.parts[-1][3] <= csr[0].shape[0] - 1:
            last = self.parts.pop()
            csr, lists = stack_csr([last[0], csr]), np.concatenate([last[1], lists])
        if layout is None:
            layout = list_postings(*csr, lists, self.cent_t.shape[1], self.n_features)
        self.parts.append((csr, lists, layout, csr[0].shape[0] - 1))

    def reaches(self, f: PatchFeatures, min_dot: float) -> np.ndarray:
        """Per patch of ``f``: whether some row of the lists it probes has a dot of at least ``min_dot`` with it."""

        def run(ip: np.ndarray, ix: np.ndarray, vv: np.ndarray) -> tuple[np.ndarray]:
            n_q = ip.shape[0] - 1
            chosen, count = probe_lists(ip, ix, vv, self.cent_t, self.n_probe, 0, n_q)

            def part(layout, n):
                def search(todo):
                    sub = (ip, ix, vv) if todo.size == n_q else csr_rows(ip, ix, vv, todo)
                    return probe_chosen(*sub, chosen[todo], count[todo], layout, n, 0, todo.size, min_dot)[1] >= min_dot

                return search

            return (_reached(n_q, (part(layout, n) for _, _, layout, n in self.parts)),)

        if not self.parts:
            return np.zeros(f.n_patches, bool)
        return _by_rows(f, run)[0]


def search_index(f: PatchFeatures, ivf, n_b: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`probe_nearest` of every patch of ``f``, over ``hdloc.set_threads`` threads (:func:`_by_rows`)."""
    return _by_rows(f, lambda ip, ix, vv: probe_nearest(ip, ix, vv, *ivf, n_b, 0, ip.shape[0] - 1))
