"""Every numba kernel of hdloc against a plain numpy reference.

``REFERENCES`` names, for each kernel, the test that compares it with numpy (here or in another
test module); a kernel that only serves another kernel names the one whose test runs it.
``test_every_kernel_has_a_reference`` fails when a kernel is added without either.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import naive
import numpy as np
import pytest
from conftest import blocky_frame

import hdloc

# kernel -> "module::test" comparing it with numpy, or "via <kernel>" for a helper of another kernel
REFERENCES = {
    "hdloc._core.sparse.gather_dots": "test_kernels::test_gather_dots",
    "hdloc._core.sparse.accumulate": "via hdloc._core.sparse.nearest_neighbour",
    "hdloc._core.sparse.best_touched": "via hdloc._core.sparse.nearest_neighbour",
    "hdloc._core.sparse.ordered_postings": "via hdloc._core.sparse.postings",
    "hdloc._core.sparse.postings": "test_kernels::test_postings",
    "hdloc._core.sparse.nearest_neighbour": "test_kernels::test_nearest_neighbour",
    "hdloc._core.sparse.sparse_dot": "test_kernels::test_sparse_dots",
    "hdloc._core.sparse.nearest_by_value": "test_kernels::test_nearest_by_value_is_the_nearest_neighbour",
    "hdloc._core.sparse._bound": "via hdloc._core.sparse._walk_list",
    "hdloc._core.sparse._first_below": "via hdloc._core.sparse._walk_list",
    "hdloc._core.sparse._take_query": "via hdloc._core.sparse.nearest_by_value",
    "hdloc._core.sparse._out_of_reach": "via hdloc._core.sparse._walk_list",
    "hdloc._core.sparse._walk_list": "via hdloc._core.sparse.nearest_by_value",
    "hdloc._core.sparse.lower_bound": "via hdloc._core.sparse._out_of_reach",
    "hdloc._core.sparse.by_value": "test_kernels::test_nearest_by_value_is_the_nearest_neighbour",
    "hdloc._core.sparse.row_norms2": "test_kernels::test_nearest_by_value_is_the_nearest_neighbour",
    "hdloc.comparison._kernels.sparse_dot_search": "test_kernels::test_sparse_dots",
    "hdloc.comparison._kernels._heap_push": "via hdloc.comparison._kernels._descend",
    "hdloc.comparison._kernels._descend": "via hdloc.comparison._kernels._answer",
    "hdloc.comparison._kernels._scan_leaf": "via hdloc.comparison._kernels._answer",
    "hdloc.comparison._kernels._heap_pop": "via hdloc.comparison._kernels._answer",
    "hdloc.comparison._kernels._answer": "via hdloc.comparison._kernels.tree_query",
    "hdloc.comparison._kernels.tree_query": "test_kernels::test_tree_query_with_every_check_is_exact",
    "hdloc.comparison._kernels.gram_dense": "test_kernels::test_gram_and_minimum_spanning_tree",
    "hdloc.comparison._kernels.prim_mst": "test_kernels::test_gram_and_minimum_spanning_tree",
    "hdloc.features._kernels.bin_codes": "test_kernels::test_patch_features",
    "hdloc.features._kernels.patch_histograms": "test_kernels::test_patch_features",
    "hdloc.memory._kernels.greedy_leaders": "test_memory::test_greedy_leaders_matches_a_plain_loop",
    "hdloc.memory._kernels.probe_nearest": (
        "test_memory::test_the_inverted_file_search_matches_a_plain_search_of_the_probed_lists"
    ),
    "hdloc.memory._kernels.list_postings": (
        "test_memory::test_the_inverted_file_search_matches_a_plain_search_of_the_probed_lists"
    ),
    "hdloc.memory._kernels.probe_lists": (
        "test_memory::test_the_inverted_file_search_matches_a_plain_search_of_the_probed_lists"
    ),
    "hdloc.memory._kernels.probe_chosen": (
        "test_memory::test_the_inverted_file_search_matches_a_plain_search_of_the_probed_lists"
    ),
    "hdloc.memory._kernels._choose_lists": "via hdloc.memory._kernels.probe_lists",
    "hdloc.memory._kernels._search_list": "via hdloc.memory._kernels.probe_chosen",
    "hdloc.memory._kernels._buckets": "via hdloc.memory._kernels.list_postings",
    "hdloc.memory._kernels._count_bins": "via hdloc.memory._kernels.list_postings",
    "hdloc.memory._kernels._sizes": "via hdloc.memory._kernels.list_postings",
    "hdloc.memory._kernels._fill_list": "via hdloc.memory._kernels.list_postings",
    "hdloc.memory._kernels._popcount": "test_kernels::test_popcount_counts_the_set_bits",
    "hdloc.memory._kernels.l1_to_rows": "test_memory::test_frame_descriptors_kept_sparse_give_the_dense_distances",
    "hdloc.memory._kernels.kept_postings": "test_memory::test_the_index_of_some_rows_is_the_index_made_anew",
    "hdloc.memory._kernels.dtw_alignment": "test_splits::test_dtw_alignment_is_a_minimum_cost_path_by_exhaustive_search",  # noqa: E501
    "hdloc.percepts._kernels.nearest_mean": "test_segment::test_matches_reference",
    "hdloc.percepts._kernels.label_sums": "test_kernels::test_label_sums",
    "hdloc.percepts._kernels.nearest_other_dot": "test_kernels_learning::test_nearest_other_matches_reference",
    "hdloc.percepts._kernels.kmeans_assign": "test_kernels::test_kmeans_step",
    "hdloc.percepts._kernels.kmeans_sums": "test_kernels::test_kmeans_step",
    "hdloc.recognition._kernels.area_distances": "test_kernels_learning::test_area_distances_match_reference",
    "hdloc.recognition._kernels._label_per_region": "via hdloc.recognition._kernels.area_distances",
    "hdloc.recognition._kernels._region_area": "via hdloc.recognition._kernels.area_distances",
    "hdloc.recognition._kernels.mixture_costs": "test_kernels_learning::test_mixture_costs_match_reference",
    "hdloc.recognition._kernels.sparse_cell_histograms": "test_places::test_sparse_cell_histograms_match_plain_loops",
    "hdloc.recognition._kernels._unit_cells": "via hdloc.recognition._kernels.sparse_cell_histograms",
    "hdloc.recognition._kernels.row_dots": "test_places::test_sparse_cells_and_row_dots_match_numpy",
    "hdloc.recognition._kernels.sparse_cells": "test_places::test_sparse_cells_and_row_dots_match_numpy",
    "hdloc.regions._kernels.cross_max_dot": "test_kernels::test_chamfer_kernels",
    "hdloc.regions._kernels.chamfer_from_best": "test_kernels::test_chamfer_kernels",
}


def _kernels() -> dict:
    from numba.core.registry import CPUDispatcher

    found = {}
    for m in pkgutil.walk_packages(hdloc.__path__, "hdloc."):
        if m.name.rsplit(".", 1)[-1] not in ("_kernels", "sparse"):
            continue
        mod = importlib.import_module(m.name)
        for name, v in vars(mod).items():
            if isinstance(v, CPUDispatcher) and v.py_func.__module__ == m.name:
                found[f"{m.name}.{name}"] = v
    return found


def test_every_kernel_has_a_reference():
    kernels = _kernels()
    assert len(kernels) >= 25
    missing = sorted(set(kernels) - set(REFERENCES))
    assert not missing, f"kernels without a numpy reference test: {missing}"
    assert not sorted(set(REFERENCES) - set(kernels)), "REFERENCES names kernels that no longer exist"
    for kernel, ref in REFERENCES.items():
        if ref.startswith("via "):
            user, seen = ref[4:], {kernel}
            top = user
            while REFERENCES[top].startswith("via "):  # a helper of a helper: the chain ends in a test
                assert top not in seen, f"{kernel}: a loop of helpers"
                seen.add(top)
                top = REFERENCES[top][4:]
            assert REFERENCES[top].startswith("test_"), f"{kernel}: {top} must itself have a test"
            helper = kernel.rsplit(".", 1)[1]
            assert helper in inspect.getsource(kernels[user].py_func), f"{user} does not call {helper}"
            continue
        module, test = ref.split("::")
        fn = getattr(importlib.import_module(module), test, None)
        assert fn is not None, f"{kernel}: no test {ref}"
        assert kernel.rsplit(".", 1)[1] in inspect.getsource(fn), f"{ref} does not run {kernel}"


# ------------------------------------------------------------------ the references missing elsewhere
@pytest.fixture
def feats(rng):
    return hdloc.extract_features(blocky_frame(rng, 75, 105, n_colours=8))


def _unit_rows(rng, n, d, density=0.05):
    x = rng.random((n, d)) * (rng.random((n, d)) < density)
    x[np.arange(n), rng.integers(0, d, n)] += 0.5
    return (x / np.linalg.norm(x, axis=1, keepdims=True)).astype(np.float32)


def _csr(dense):
    import scipy.sparse as sp

    m = sp.csr_matrix(dense.astype(np.float32))
    m.sort_indices()
    return m.indptr.astype(np.int64), m.indices.astype(np.int32), m.data.astype(np.float32)


def test_gather_dots(rng):
    from hdloc._core.sparse import gather_dots

    x = _unit_rows(rng, 6, 40)
    means_t = np.ascontiguousarray(_unit_rows(rng, 5, 40).T)
    ip, ix, vv = _csr(x)
    dots = np.empty(5)
    for q in range(6):
        gather_dots(ip, ix, vv, means_t, q, dots)
        np.testing.assert_allclose(dots, x[q].astype(np.float64) @ means_t, rtol=1e-5, atol=1e-7)


def test_postings(rng):
    from hdloc._core.sparse import postings

    x = _unit_rows(rng, 9, 30)
    colptr, rows, vals = postings(*_csr(x), 30)
    for b in range(30):
        want = np.flatnonzero(x[:, b])
        np.testing.assert_array_equal(rows[colptr[b] : colptr[b + 1]], want)
        np.testing.assert_allclose(vals[colptr[b] : colptr[b + 1]], x[want, b])


def test_nearest_neighbour(rng):
    from hdloc._core.sparse import nearest_neighbour, postings

    a, b = _unit_rows(rng, 20, 50), _unit_rows(rng, 30, 50)
    b[7] = a[3]  # an exact twin
    idx, dot = nearest_neighbour(*_csr(a), *postings(*_csr(b), 50), 30)
    g = a.astype(np.float64) @ b.T.astype(np.float64)
    np.testing.assert_allclose(dot, g.max(axis=1), rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(g[np.arange(20), idx], g.max(axis=1))
    assert idx[3] == 7


def _clustered_rows(rng, n, d, centres):
    """Unit rows near a few centres (a popular bin each, as real patches are): many near ties."""
    c = _unit_rows(rng, centres, d, 0.1)
    x = c[rng.integers(0, centres, n)] + 0.15 * _unit_rows(rng, n, d, 0.08)
    x[: n // 10] = np.round(x[: n // 10], 1)  # some rows of few, repeated values: exact ties
    return (x / np.linalg.norm(x, axis=1, keepdims=True)).astype(np.float32)


@pytest.mark.parametrize("budget", [0.0, 1.0, 1e9])
def test_nearest_by_value_is_the_nearest_neighbour(rng, budget):
    """The bounded search gives nearest_neighbour's rows and dots bit for bit (any budget: 0 always
    accumulates, 1e9 never does), its floor keeps every row reaching it exact, and ``enough`` says
    only whether a row reaches the floor; both against numpy's dense products too."""
    from hdloc._core.sparse import by_value, nearest_by_value, nearest_neighbour, postings, row_index, row_norms2

    b = _clustered_rows(rng, 400, 60, 6)
    a = np.vstack([_clustered_rows(rng, 150, 60, 6), b[[5, 77, 300]], _unit_rows(rng, 20, 60, 0.3)])
    a[-1] = 0.0  # a patch with no bin
    a[-1, 59] = 1.0
    b[:, 59] = 0.0
    b = (b / np.linalg.norm(b, axis=1, keepdims=True)).astype(np.float32)
    bi, bx, bv = _csr(b)
    index = row_index(bi, bx, bv, 60)
    np.testing.assert_allclose(row_norms2(bi, bv), (b.astype(np.float64) ** 2).sum(1), rtol=1e-12)
    assert index.max_norm2 == pytest.approx(1.0, abs=1e-6)
    for k in range(60):  # each bin's entries: the same as the postings', by value, largest first
        lo, hi = index.colptr[k], index.colptr[k + 1]
        assert np.all(np.diff(index.v_vals[lo:hi]) <= 0)
        assert sorted(zip(index.v_rows[lo:hi], index.v_vals[lo:hi])) == sorted(
            zip(index.rows[lo:hi], index.vals[lo:hi])
        )
    v_rows, v_vals = by_value(*postings(bi, bx, bv, 60))
    np.testing.assert_array_equal(v_rows, index.v_rows)
    want_i, want_d = nearest_neighbour(*_csr(a), *postings(bi, bx, bv, 60), len(b))
    run = lambda floor, enough: nearest_by_value(*_csr(a), *index, floor, enough, budget)  # noqa: E731
    idx, dot = run(0.0, False)
    np.testing.assert_array_equal(idx, want_i)
    np.testing.assert_array_equal(dot, want_d)
    g = a.astype(np.float64) @ b.T.astype(np.float64)
    np.testing.assert_allclose(dot, g.max(axis=1), atol=1e-6)
    assert idx[-1] == 0 and dot[-1] == 0.0  # no common bin
    assert list(idx[150:153]) == [5, 77, 300]  # the twins (ties: the lowest row)
    assert np.sum(np.isclose(g, g.max(axis=1, keepdims=True), rtol=0, atol=1e-12).sum(1) > 1) > 0  # ties were met
    for floor in (0.5, 0.9, 0.99):
        i2, d2 = run(floor, False)
        hi = want_d >= floor
        np.testing.assert_array_equal(i2[hi], want_i[hi])
        np.testing.assert_array_equal(d2[hi], want_d[hi])
        assert np.all(d2[~hi] < floor) and np.all(d2[~hi] <= want_d[~hi])
        met = ~hi & (d2 > 0)  # a row's real dot, or none met: row 0, dot 0
        np.testing.assert_allclose(d2[met], g[np.flatnonzero(met), i2[met]], atol=1e-6)
        assert not i2[~hi & (d2 == 0)].any()
        i3, d3 = run(floor, True)
        np.testing.assert_array_equal(d3 >= floor, hi)
        met = d3 > 0
        np.testing.assert_allclose(d3[met], g[np.flatnonzero(met), i3[met]], atol=1e-6)
    empty = row_index(np.zeros(1, np.int64), np.zeros(0, np.int32), np.zeros(0, np.float32), 60)
    i4, d4 = nearest_by_value(*_csr(a), *empty, 0.0, False, budget)
    assert not i4.any() and not d4.any()


def test_sparse_dots(rng):
    from hdloc._core.sparse import sparse_dot
    from hdloc.comparison._kernels import sparse_dot_search

    a, q = _unit_rows(rng, 1, 300, 0.3)[0], _unit_rows(rng, 1, 300, 0.02)[0]
    ai, qi = np.flatnonzero(a).astype(np.int32), np.flatnonzero(q).astype(np.int32)
    want = float(a.astype(np.float64) @ q.astype(np.float64))
    assert sparse_dot(ai, a[ai], qi, q[qi]) == pytest.approx(want, rel=1e-6)
    assert sparse_dot_search(ai, a[ai], qi, q[qi]) == pytest.approx(want, rel=1e-6)


def test_tree_query_with_every_check_is_exact(rng):
    """The tree with as many checks as training vectors answers like exact nearest neighbour
    (tree_query, through SearchTree.classify)."""
    from hdloc.comparison.earlier import LabelledVectors, SearchTree
    from hdloc.features.extract import PatchFeatures

    x = _unit_rows(rng, 300, 60, 0.08)
    labels = rng.integers(0, 5, 300).astype(np.int32)
    q = _unit_rows(rng, 40, 60, 0.08)
    tree = SearchTree(LabelledVectors(*_csr(x), labels, 60), min_leaf=10, seed=0, checks=10_000)
    got = tree.classify(PatchFeatures(*_csr(q), (40, 1), (15, 15), 60))
    want = labels[np.argmax(q.astype(np.float64) @ x.T.astype(np.float64), axis=1)]
    np.testing.assert_array_equal(np.asarray(got).ravel(), want)


def test_gram_and_minimum_spanning_tree(rng):
    from scipy.sparse.csgraph import minimum_spanning_tree

    from hdloc._core.sparse import postings
    from hdloc.comparison._kernels import gram_dense, prim_mst

    x = _unit_rows(rng, 12, 40, 0.2)
    ip, ix, vv = _csr(x)
    g = gram_dense(ip, ix, vv, *postings(ip, ix, vv, 40))
    np.testing.assert_allclose(g, x @ x.T, rtol=1e-5, atol=1e-6)
    dist = np.sqrt(np.maximum(2 - 2 * (x.astype(np.float64) @ x.T), 0)) + 1e-3
    np.fill_diagonal(dist, 0)
    parent, w = prim_mst(dist)
    assert parent[0] == -1 and np.all(parent[1:] >= 0)
    np.testing.assert_allclose(w[1:], dist[np.arange(1, 12), parent[1:]])
    assert w[1:].sum() == pytest.approx(minimum_spanning_tree(dist).sum(), rel=1e-9)


def test_patch_features(rng):
    from hdloc.features._kernels import bin_codes, patch_histograms

    frame = blocky_frame(rng, 45, 65, n_colours=6)
    f = hdloc.extract_features(frame)  # bin_codes, then patch_histograms
    want = naive.patch_features_dense(frame)
    np.testing.assert_allclose(f.to_dense(), want, atol=1e-6)
    assert bin_codes.signatures and patch_histograms.signatures  # both compiled by the call above


def test_popcount_counts_the_set_bits(rng):
    from numba import njit

    from hdloc.memory._kernels import _popcount

    count = njit(lambda xs: [_popcount(x) for x in xs])
    xs = np.concatenate(
        [
            rng.integers(0, 2**63, 200, dtype=np.uint64) * np.uint64(2) + np.uint64(1),
            np.array([0, 1, 2**63, 2**64 - 1], np.uint64),
        ]
    )
    assert count(xs) == [bin(int(x)).count("1") for x in xs]


def test_label_sums(feats, rng):
    from hdloc.percepts._kernels import label_sums

    labels = rng.integers(0, 4, feats.n_patches).astype(np.int32)
    sums, counts = label_sums(feats.indptr, feats.indices, feats.values, labels, 4, feats.n_features)
    dense = feats.to_dense().astype(np.float64)
    for k in range(4):
        np.testing.assert_allclose(sums[k], dense[labels == k].sum(axis=0), atol=1e-6)
    np.testing.assert_array_equal(counts, np.bincount(labels, minlength=4))


def test_kmeans_step(feats, rng):
    from hdloc.percepts._kernels import kmeans_assign, kmeans_sums

    dense = feats.to_dense()
    # every mean touches every bin the frame uses: no two means tie on a patch
    support = dense.sum(axis=0) > 0
    means = dense[rng.choice(feats.n_patches, 5, replace=False)] + 0.05 * rng.random((5, dense.shape[1])) * support
    means_t = np.ascontiguousarray(means.T.astype(np.float32))
    sqn = (means.astype(np.float64) ** 2).sum(axis=1)
    labels = np.full(feats.n_patches, -1, np.int32)
    changed = kmeans_assign(feats.indptr, feats.indices, feats.values, means_t, sqn, labels, 0, feats.n_patches)
    want_labels, want_means = naive.kmeans_step(dense, means)
    np.testing.assert_array_equal(labels, want_labels)
    assert changed == feats.n_patches
    sums, counts = kmeans_sums(
        feats.indptr, feats.indices, feats.values, labels, 5, feats.n_features, 0, feats.n_patches
    )
    ok = counts > 0
    np.testing.assert_allclose((sums[ok] / counts[ok, None]), want_means[ok], atol=1e-6)


def test_chamfer_kernels(rng):
    from hdloc._core.sparse import postings
    from hdloc.regions._kernels import chamfer_from_best, cross_max_dot

    a = hdloc.extract_features(blocky_frame(rng, 45, 65))
    b = hdloc.extract_features(blocky_frame(rng, 45, 65))
    ba, bb = cross_max_dot(
        a.indptr, a.indices, a.values, *postings(b.indptr, b.indices, b.values, b.n_features), b.n_patches
    )
    g = a.to_dense().astype(np.float64) @ b.to_dense().T.astype(np.float64)
    np.testing.assert_allclose(ba, g.max(axis=1), atol=1e-6)
    np.testing.assert_allclose(bb, g.max(axis=0), atol=1e-6)
    assert chamfer_from_best(ba, bb) == pytest.approx(naive.chamfer(a.to_dense(), b.to_dense()), rel=1e-5)
