"""The thesis's earlier methods, kept for comparison (Costello (2011), Ch. III and VI; Ch. III and VI, Tables 4-1, 4-2,
6-1, 6-2): exact nearest neighbour, the 3-way K-means approximate-NN search tree, the MLE
tree, minimum-spanning-tree clustering with the automatic number of cuts, Hunter's thinning.

Every classifier has ``segment(features) -> (labels, distances)`` like
:class:`~hdloc.percepts.NearestMeanClassifier`, so it can stand wherever nearest mean does.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import numpy as np

from .._core.sparse import nearest_rows, postings, row_index
from .._core.units import chord_distance
from ..errors import InputError
from ..features.extract import PatchFeatures, csr_rows
from ..percepts._kernels import nearest_other_dot
from ..percepts.learning import stack_features
from ._kernels import gram_dense, prim_mst, sparse_dot_search, tree_query

__all__ = ["ExactNearestNeighbour", "SearchTree", "mst_clusters", "auto_cuts", "hunter_thinning", "LabelledVectors"]


class LabelledVectors:
    """A labelled training database: CSR rows of unit vectors and an int label per row."""

    def __init__(
        self, indptr: np.ndarray, indices: np.ndarray, values: np.ndarray, labels: np.ndarray, n_features: int
    ) -> None:
        self.indptr, self.indices, self.values = indptr, indices, values
        self.labels = np.asarray(labels, np.int64)
        self.n_features = int(n_features)
        if self.labels.shape != (indptr.shape[0] - 1,):
            raise InputError(
                f"labels must give one label per vector ({indptr.shape[0] - 1}); got shape {self.labels.shape}"
            )

    @classmethod
    def from_frames(cls, features: Sequence[PatchFeatures], labels: Sequence[np.ndarray]) -> LabelledVectors:
        """Stack the patches of several frames with a label grid per frame."""
        ip, ix, vv = stack_features(features)
        return cls(ip, ix, vv, np.concatenate([np.asarray(lab).ravel() for lab in labels]), features[0].n_features)

    def __len__(self) -> int:
        return int(self.indptr.shape[0] - 1)

    def subset(self, rows: np.ndarray) -> LabelledVectors:
        rows = np.asarray(rows, np.int64)
        f = PatchFeatures(self.indptr, self.indices, self.values, (len(self), 1), (0, 0), self.n_features).subset(rows)
        return LabelledVectors(f.indptr, f.indices, f.values, self.labels[rows], self.n_features)


class ExactNearestNeighbour:
    """Label of the exact nearest training vector (the thesis's first, supervised system: > 2 h/frame
    on its hardware; an inverted index makes it tractable here)."""

    def __init__(self, data: LabelledVectors) -> None:
        self.data = data
        self._index = row_index(data.indptr, data.indices, data.values, data.n_features)

    def nearest(self, features: PatchFeatures) -> tuple[np.ndarray, np.ndarray]:
        """The nearest training vector of every patch and its dot (exact; ties: the lowest)."""
        return nearest_rows(features.indptr, features.indices, features.values, self._index)

    def segment(self, features: PatchFeatures) -> tuple[np.ndarray, np.ndarray]:
        idx, dot = self.nearest(features)
        labels = self.data.labels[idx].astype(np.int32)
        dist = chord_distance(dot, np.float32)
        return labels.reshape(features.grid_shape), dist.reshape(features.grid_shape)


class SearchTree:
    """The 3-way K-means approximate-NN search tree (Tugcu; the thesis's Ch. III).

    Each node starts from three training vectors drawn at random as centroids and refines them
    with ``kmeans_iters`` K-means iterations over its vectors (``kmeans_iters=0``: the random
    vectors themselves); its vectors go to the child of the nearest centroid. A node stops as a
    pure leaf (one label), or an impure leaf when it has fewer than ``min_leaf`` vectors or
    reaches ``max_depth``. A query descends to a leaf: a pure leaf answers its label; an impure
    leaf its exact nearest member's label, or — the MLE tree (``mle=True``) — its majority label.
    ``insert`` adds training vectors on the fly (a leaf that grows past ``2 · min_leaf`` and is
    impure is split).

    ``checks > 0`` makes it FLANN's hierarchical K-means tree instead (beyond the thesis): pure
    nodes are split too, down to leaves below ``min_leaf``, and a query goes on best-bin-first
    through the unexplored branches until it has compared ``checks`` training vectors; it
    answers the label of the nearest. On the default world's 36,747-vector database this is
    what reaches the thesis's 98% validation agreement on a frame of another day (the thesis's
    tree: 91–93%); see ``benchmarks/bench_earlier.py``.

    Why the K-means step matters: the patch vectors are sparse (about 10 of 10,000 bins), so a
    query often shares no bin with any of three random vectors and its branch is then an
    arbitrary tie; a centroid that is the mean of its cluster covers the cluster's bins.
    """

    def __init__(
        self,
        data: LabelledVectors,
        min_leaf: int = 50,
        max_depth: int = 20,
        seed: int = 0,
        mle: bool = False,
        kmeans_iters: int = 10,
        checks: int = 0,
    ) -> None:
        self.data = data
        self.min_leaf, self.max_depth, self.mle = int(min_leaf), int(max_depth), bool(mle)
        self.kmeans_iters, self.checks = int(kmeans_iters), int(checks)
        if self.min_leaf < 1 or self.max_depth < 0 or self.kmeans_iters < 0:
            raise InputError(
                f"min_leaf must be >= 1, max_depth and kmeans_iters >= 0; got {min_leaf}, {max_depth}, {kmeans_iters}"
            )
        self.rng = np.random.default_rng(seed)
        self._cent: list[list[int]] = []
        self._child: list[list[int]] = []
        self._items: list[list[int] | None] = []
        self._depth: list[int] = []
        self._cvec: list[tuple[np.ndarray, np.ndarray]] = []  # centroid vectors (bins, values)
        self._build_node(np.arange(len(data)), 0)
        self._compiled = None

    # ------------------------------------------------------------------ building
    def _new(self, depth: int) -> int:
        self._cent.append([-1, -1, -1])
        self._child.append([-1, -1, -1])
        self._items.append(None)
        self._depth.append(depth)
        return len(self._cent) - 1

    def _gather(self, items: np.ndarray):
        """The non-zeros of rows ``items``: (row position per non-zero, bins, values)."""
        d = self.data
        ip, ix, vv = csr_rows(d.indptr, d.indices, d.values, items)
        return np.repeat(np.arange(items.size), np.diff(ip)), ix, vv.astype(np.float64)

    def _split(self, items: np.ndarray) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray] | None:
        """Three random centroids refined by K-means: (centroid vectors, child per item), or
        None when no draw separates the vectors (duplicates)."""
        seg, cols, vals = self._gather(items)
        nb = self.data.n_features
        for _ in range(10):  # random centroids that may coincide: draw again until they separate
            k = min(3, items.size)
            cents = np.zeros((k, nb))
            for c, r in enumerate(self.rng.choice(items.size, size=k, replace=False)):
                m = seg == r
                cents[c, cols[m]] = vals[m]
            assign = None
            for _ in range(self.kmeans_iters + 1):
                norm2 = (cents * cents).sum(axis=1)
                score = np.stack(
                    [
                        2 * np.bincount(seg, weights=vals * cents[c, cols], minlength=items.size) - norm2[c]
                        for c in range(k)
                    ],
                    axis=1,
                )
                new = score.argmax(axis=1)
                if assign is not None and np.array_equal(new, assign):
                    break
                assign = new
                if _ == self.kmeans_iters:
                    break
                present = np.unique(assign)
                for c in present:  # the mean of each non-empty cluster (eq. 4.1's Euclidean means)
                    m = assign[seg] == c
                    cents[c] = np.bincount(cols[m], weights=vals[m], minlength=nb) / np.count_nonzero(assign == c)
                cents, k = cents[present], present.size
                assign = np.searchsorted(present, assign)
            if np.unique(assign).size > 1:
                vecs = []
                for c in range(k):
                    nz = np.flatnonzero(cents[c])
                    vecs.append((nz.astype(np.int64), cents[c, nz]))
                return vecs, assign
        return None

    def _build_node(self, items: np.ndarray, depth: int, node: int | None = None) -> int:
        if node is None:
            node = self._new(depth)
        labels = self.data.labels[items]
        pure = len(items) == 0 or np.all(labels == labels[0])
        if (pure and not self.checks) or len(items) < self.min_leaf or depth >= self.max_depth:
            self._items[node] = list(map(int, items))
            return node
        split = self._split(items)
        if split is None:  # nothing separates these vectors: a leaf
            self._items[node] = list(map(int, items))
            return node
        vecs, assign = split
        for c, v in enumerate(vecs):
            self._cvec.append(v)
            self._cent[node][c] = len(self._cvec) - 1
        for c in range(len(vecs)):
            self._child[node][c] = self._build_node(items[assign == c], depth + 1)
        return node

    def insert(self, data: LabelledVectors) -> SearchTree:
        """Add training vectors: each goes down to its leaf; grown impure leaves are split."""
        if data.n_features != self.data.n_features:
            raise InputError(f"the new vectors have {data.n_features} bins, the tree's {self.data.n_features}")
        old = len(self.data)
        d = self.data
        ip = np.concatenate([d.indptr, data.indptr[1:] + d.indptr[-1]])
        self.data = LabelledVectors(
            ip,
            np.concatenate([d.indices, data.indices]),
            np.concatenate([d.values, data.values]),
            np.concatenate([d.labels, data.labels]),
            d.n_features,
        )
        new_rows = np.arange(old, len(self.data))
        leaves = self._descend(data)
        for leaf in np.unique(leaves):
            self._items[leaf] += [int(r) for r in new_rows[leaves == leaf]]
            items = np.array(self._items[leaf])
            labels = self.data.labels[items]
            if (
                len(items) > 2 * self.min_leaf
                and not np.all(labels == labels[0])
                and self._depth[leaf] < self.max_depth
            ):
                self._items[leaf] = None
                self._build_node(items, self._depth[leaf], node=leaf)
        self._compiled = None
        return self

    # ------------------------------------------------------------------ querying
    def _compile(self):
        if self._compiled is None:
            n = len(self._cent)
            leaf = np.array([it is not None for it in self._items], np.int8)
            ptr = np.zeros(n + 1, np.int64)
            items = []
            label = np.full(n, -1, np.int64)
            major = np.full(n, -1, np.int64)
            for i, it in enumerate(self._items):
                it = it or []
                items += it
                ptr[i + 1] = ptr[i] + len(it)
                if it:
                    labs = self.data.labels[it]
                    major[i] = Counter(labs.tolist()).most_common(1)[0][0]
                    if np.all(labs == labs[0]):
                        label[i] = labs[0]
            cptr = np.concatenate([[0], np.cumsum([v[0].size for v in self._cvec], dtype=np.int64)]).astype(np.int64)
            cidx = np.concatenate([v[0] for v in self._cvec] + [np.zeros(0, np.int64)]).astype(np.int32)
            cval = np.concatenate([v[1] for v in self._cvec] + [np.zeros(0)]).astype(np.float64)
            cn2 = np.array([float(v[1] @ v[1]) for v in self._cvec] + [0.0])
            self._compiled = (
                np.array(self._cent, np.int64),
                np.array(self._child, np.int64),
                leaf,
                label,
                major,
                ptr,
                np.array(items, np.int64),
                cptr,
                cidx,
                cval,
                cn2,
            )
        return self._compiled

    def _descend(self, q: LabelledVectors) -> np.ndarray:
        out = np.empty(len(q), np.int64)
        for p in range(len(q)):
            qi, qv = q.indices[q.indptr[p] : q.indptr[p + 1]], q.values[q.indptr[p] : q.indptr[p + 1]]
            node = 0
            while self._items[node] is None:
                scores = [
                    (
                        2 * sparse_dot_search(self._cvec[r][0], self._cvec[r][1], qi, qv)
                        - float(self._cvec[r][1] @ self._cvec[r][1])
                        if r >= 0
                        else -np.inf
                    )
                    for r in self._cent[node]
                ]
                node = self._child[node][int(np.argmax(scores))]
            out[p] = node
        return out

    @property
    def n_nodes(self) -> int:
        return len(self._cent)

    @property
    def n_leaves(self) -> int:
        return sum(it is not None for it in self._items)

    def classify(self, features: PatchFeatures) -> np.ndarray:
        cent, child, leaf, label, major, ptr, items, cptr, cidx, cval, cn2 = self._compile()
        d = self.data
        return tree_query(
            features.indptr,
            features.indices,
            features.values,
            d.indptr,
            d.indices,
            d.values,
            cptr,
            cidx,
            cval,
            cn2,
            cent,
            child,
            leaf,
            label,
            major,
            ptr,
            items,
            d.labels,
            self.mle,
            self.checks,
        )

    def segment(self, features: PatchFeatures) -> tuple[np.ndarray, np.ndarray]:
        """Label grid and a distance grid of NaN (the tree gives labels, not distances)."""
        lab = self.classify(features).astype(np.int32).reshape(features.grid_shape)
        return lab, np.full(features.grid_shape, np.nan, np.float32)

    @classmethod
    def validated(
        cls, data: LabelledVectors, frame: PatchFeatures, agreement: float = 0.98, tries: int = 20, seed: int = 0, **kw
    ) -> tuple[SearchTree, float, int]:
        """Build trees with different seeds until one agrees with exact NN on ``frame`` for at
        least ``agreement`` of its patches (else keep the best of ``tries``): ``(tree, agreement, tries used)``."""
        exact = ExactNearestNeighbour(data).segment(frame)[0].ravel()
        best, best_a = None, -1.0
        for t in range(tries):
            tree = cls(data, seed=seed + t, **kw)
            a = float(np.mean(tree.classify(frame) == exact))
            if a > best_a:
                best, best_a = tree, a
            if a >= agreement:
                return tree, a, t + 1
        return best, best_a, tries


def auto_cuts(edge_lengths: np.ndarray, ratio: float = 2.0, smooth: int = 1) -> int:
    """The automatic number of MST cuts (the thesis's Ch. III, Fig. 3-9): sort the edge lengths in
    decreasing order; the threshold slope is the slope of a line fitted to their last half; walk
    from the longest edge while the local slope is at least ``ratio`` times the threshold slope;
    the number of edges passed is the number of cuts (at least 1)."""
    d = np.sort(np.asarray(edge_lengths, np.float64))[::-1]
    d = d[d > 1e-9]  # zero-length edges join duplicates: they are never cut and carry no slope
    n = d.size
    if n < 4:
        return 1
    half = np.arange(n // 2, n)
    thr = abs(np.polyfit(half, d[half], 1)[0])
    if thr == 0:
        return 1
    local = -np.diff(d)
    if smooth > 1:
        local = np.convolve(local, np.ones(smooth) / smooth, mode="same")
    k = 0
    while k < local.size and local[k] / thr >= ratio:
        k += 1
    return max(1, k)


def mst_clusters(data: LabelledVectors | PatchFeatures, cuts: int | None = None) -> tuple[np.ndarray, int, np.ndarray]:
    """Minimum-spanning-tree clustering (Euclidean): cut the ``cuts`` longest edges (the automatic
    number when None). Returns ``(cluster per vector, cuts, sorted edge lengths)``."""
    ip, ix, vv = data.indptr, data.indices, data.values
    n = ip.shape[0] - 1
    nf = data.n_features
    colptr, rows, vals = postings(ip, ix, vv, nf)
    g = gram_dense(ip, ix, vv, colptr, rows, vals)
    dist = chord_distance(g.astype(np.float64))
    parent, w = prim_mst(dist)
    edges = np.argsort(-w[1:], kind="stable") + 1  # vertices whose parent edge is longest first
    if cuts is None:
        cuts = auto_cuts(w[1:])
    cut = set(edges[:cuts].tolist())
    # union-find over the kept edges
    root = np.arange(n)

    def find(a):
        while root[a] != a:
            root[a] = root[root[a]]
            a = root[a]
        return a

    for v in range(1, n):
        if v not in cut:
            ra, rb = find(v), find(int(parent[v]))
            if ra != rb:
                root[max(ra, rb)] = min(ra, rb)
    reps = np.array([find(v) for v in range(n)])
    _, clusters = np.unique(reps, return_inverse=True)
    return clusters.astype(np.int64), int(cuts), np.sort(w[1:])[::-1]


def hunter_thinning(
    features: Sequence[PatchFeatures], dedupe: float = 1e-7
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hunter's thinning: drop exact duplicates (within ``dedupe``), then drop vectors whose nearest
    neighbour in the database is farther than the mean nearest-neighbour distance among the
    vectors of the first two frames. Returns the CSR ``(indptr, indices, values)`` kept."""
    ip, ix, vv = stack_features(features)
    n = ip.shape[0] - 1
    # duplicates: identical index/value rows (rounded to the tolerance)
    keys = {}
    keep = []
    for q in range(n):
        key = (
            ix[ip[q] : ip[q + 1]].tobytes(),
            np.round(vv[ip[q] : ip[q + 1]] / max(dedupe, 1e-12)).astype(np.int64).tobytes(),
        )
        if key not in keys:
            keys[key] = q
            keep.append(q)
    f = PatchFeatures(ip, ix, vv, (n, 1), (0, 0), features[0].n_features).subset(np.array(keep, np.int64))
    colptr, rows, vals = postings(f.indptr, f.indices, f.values, f.n_features)
    nn = chord_distance(nearest_other_dot(f.indptr, f.indices, f.values, colptr, rows, vals))
    first = min(len(features), 2)
    first_rows = np.flatnonzero(np.array(keep) < sum(x.n_patches for x in features[:first]))
    g = f.subset(first_rows)
    c2, r2, v2 = postings(g.indptr, g.indices, g.values, g.n_features)
    nn2 = chord_distance(nearest_other_dot(g.indptr, g.indices, g.values, c2, r2, v2))
    thr = float(nn2.mean())
    out = f.subset(np.flatnonzero(nn <= thr))
    return out.indptr, out.indices, out.values
