"""Numba kernels of the thesis's earlier methods: the 3-way a-NN search tree, the dense Gram
matrix and Prim's minimum spanning tree.

Each kernel takes only arrays and scalars; its validating wrapper is beside it in the stage. Sparse
frames are CSR: ``indptr`` (int64, Q+1), ``indices`` (int32, sorted within a row), ``values``
(float32, each row of unit L2 length). Plain numpy references live in ``tests/naive.py``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._core.numba_config import NJIT_FLAGS
from .._core.sparse import sparse_dot


@njit(**NJIT_FLAGS)
def sparse_dot_search(ai, av, qi, qv):
    """Dot product of a long sparse vector ``(ai, av)`` with a short one ``(qi, qv)``: each of
    the short one's bins is looked up by binary search (a tree centroid, the mean of many
    patches, has thousands of bins; a patch about ten)."""
    s = 0.0
    n = ai.shape[0]
    for j in range(qi.shape[0]):
        k = np.searchsorted(ai, qi[j])
        if k < n and ai[k] == qi[j]:
            s += av[k] * np.float64(qv[j])
    return s


@njit(**NJIT_FLAGS)
def _heap_push(hs, hn, size, score, node):
    """Push onto a max-heap of (score, node) held in two arrays; returns the new size."""
    i = size
    hs[i] = score
    hn[i] = node
    while i > 0:
        parent = (i - 1) // 2
        if hs[parent] >= hs[i]:
            break
        hs[parent], hs[i] = hs[i], hs[parent]
        hn[parent], hn[i] = hn[i], hn[parent]
        i = parent
    return size + 1


@njit(**NJIT_FLAGS)
def _heap_pop(hs, hn, size):
    """Pop the best (score, node) of the max-heap; returns (node, new size)."""
    node = hn[0]
    size -= 1
    hs[0] = hs[size]
    hn[0] = hn[size]
    i = 0
    while True:
        l = 2 * i + 1
        r = l + 1
        m = i
        if l < size and hs[l] > hs[m]:
            m = l
        if r < size and hs[r] > hs[m]:
            m = r
        if m == i:
            break
        hs[m], hs[i] = hs[i], hs[m]
        hn[m], hn[i] = hn[i], hn[m]
        i = m
    return node, size


@njit(**NJIT_FLAGS)
def _descend(
    node, qi, qv, c_indptr, c_indices, c_values, c_norm2, node_cent, node_child, node_leaf, hs, hn, size, checks
):
    """From ``node`` down to a leaf, each step to the child of the largest ``2 q·c − |c|²``; with
    ``checks`` the other children go on the heap ``hs``/``hn`` (best-bin-first). Returns the leaf and the heap size."""
    while node_leaf[node] == 0:
        top = -np.inf
        nxt = -1
        for c in range(3):
            r = node_cent[node, c]
            if r < 0:
                continue
            lo, hi = c_indptr[r], c_indptr[r + 1]
            d = 2.0 * sparse_dot_search(c_indices[lo:hi], c_values[lo:hi], qi, qv) - c_norm2[r]
            if d > top:
                if nxt >= 0 and checks != 0:
                    size = _heap_push(hs, hn, size, top, nxt)
                top = d
                nxt = node_child[node, c]
            elif checks != 0:
                size = _heap_push(hs, hn, size, d, node_child[node, c])
        node = nxt
    return node, size


@njit(**NJIT_FLAGS)
def _scan_leaf(node, qi, qv, t_indptr, t_indices, t_values, leaf_ptr, leaf_items, labels, best, bl):
    """The nearest (largest dot) of a leaf's training rows, if nearer than ``best``: (best, its label)."""
    for k in range(leaf_ptr[node], leaf_ptr[node + 1]):
        r = leaf_items[k]
        d = sparse_dot(t_indices[t_indptr[r] : t_indptr[r + 1]], t_values[t_indptr[r] : t_indptr[r + 1]], qi, qv)
        if d > best:
            best = d
            bl = labels[r]
    return best, bl


@njit(inline="always", **NJIT_FLAGS)
def _answer(qi, qv, train, tree, mle, checks, hs, hn):
    """:func:`tree_query`'s label for one query row (bins ``qi``, values ``qv``); ``train`` =
    ``(t_indptr, t_indices, t_values, labels)``, ``tree`` = the centroid and node arrays in
    :func:`tree_query`'s order; ``hs``, ``hn`` the best-bin-first heap's storage."""
    t_indptr, t_indices, t_values, labels = train
    c_indptr, c_indices, c_values, c_norm2, node_cent, node_child, node_leaf, node_label, node_major = tree[:9]
    leaf_ptr, leaf_items = tree[9], tree[10]
    size, node, first, seen, best, bl = 0, 0, True, 0, -np.inf, -1
    while True:
        node, size = _descend(
            node, qi, qv, c_indptr, c_indices, c_values, c_norm2, node_cent, node_child, node_leaf, hs, hn, size, checks
        )
        if first:
            first = False
            if node_label[node] >= 0 and checks == 0:
                return node_label[node]
            if mle:
                return node_major[node]
        best, bl = _scan_leaf(node, qi, qv, t_indptr, t_indices, t_values, leaf_ptr, leaf_items, labels, best, bl)
        seen += leaf_ptr[node + 1] - leaf_ptr[node]
        if seen >= checks or size == 0:
            return bl
        node, size = _heap_pop(hs, hn, size)


@njit(**NJIT_FLAGS)
def tree_query(
    q_indptr,
    q_indices,
    q_values,
    t_indptr,
    t_indices,
    t_values,
    c_indptr,
    c_indices,
    c_values,
    c_norm2,
    node_cent,
    node_child,
    node_leaf,
    node_label,
    node_major,
    leaf_ptr,
    leaf_items,
    labels,
    mle,
    checks,
):
    """Descend the 3-way tree for every query row to the child of the nearest centroid
    (largest ``2 q·c − |c|²``; centroids are CSR rows ``c_*``). With ``checks == 0`` (the
    thesis's tree) a pure leaf answers its label and an impure leaf the label of its exact
    nearest member, or its majority label when ``mle``. With ``checks > 0`` the search goes on
    best-bin-first (the unexplored branches in order of their centroid score, as FLANN's
    k-means tree) until ``checks`` training vectors have been compared, and answers the label
    of the nearest of them."""
    n = q_indptr.shape[0] - 1
    out = np.empty(n, np.int64)
    n_nodes = node_leaf.shape[0]
    hs = np.empty(3 * n_nodes + 1, np.float64)
    hn = np.empty(3 * n_nodes + 1, np.int64)
    train = (t_indptr, t_indices, t_values, labels)
    tree = (c_indptr, c_indices, c_values, c_norm2, node_cent, node_child, node_leaf, node_label, node_major)
    tree = tree + (leaf_ptr, leaf_items)
    for p in range(n):
        qi = q_indices[q_indptr[p] : q_indptr[p + 1]]
        qv = q_values[q_indptr[p] : q_indptr[p + 1]]
        out[p] = _answer(qi, qv, train, tree, mle, checks, hs, hn)
    return out


@njit(**NJIT_FLAGS)
def gram_dense(indptr, indices, values, colptr, rows, vals):
    """Dense ``X Xᵀ`` of a small CSR matrix (float32), through its postings."""
    n = indptr.shape[0] - 1
    g = np.zeros((n, n), np.float32)
    for p in range(n):
        for j in range(indptr[p], indptr[p + 1]):
            b = indices[j]
            v = values[j]
            for k in range(colptr[b], colptr[b + 1]):
                g[p, rows[k]] += v * vals[k]
    return g


@njit(**NJIT_FLAGS)
def prim_mst(dist):
    """Prim's minimum spanning tree of a dense distance matrix: ``(parent, weight)`` per vertex
    (vertex 0 is the root with parent −1)."""
    n = dist.shape[0]
    in_tree = np.zeros(n, np.bool_)
    best = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    best[0] = 0.0
    for _ in range(n):
        u = -1
        bu = np.inf
        for v in range(n):
            if not in_tree[v] and best[v] < bu:
                bu = best[v]
                u = v
        in_tree[u] = True
        for v in range(n):
            if not in_tree[v] and dist[u, v] < best[v]:
                best[v] = dist[u, v]
                parent[v] = u
    w = np.zeros(n)
    for v in range(1, n):
        w[v] = dist[v, parent[v]]
    return parent, w
