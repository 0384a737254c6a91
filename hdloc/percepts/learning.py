"""Learning the global percepts without supervision (Costello (2011), Ch. IV §III.C–F): per-frame thinning, seeded
K-means on the sparse vectors, pruning of small clusters, merging of close means."""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .._core.sparse import postings
from .._core.units import chord_distance
from ..config import MERGE_RULES, PerceptConfig
from ..errors import InputError
from ..features.extract import PatchFeatures
from ._kernels import kmeans_assign, kmeans_sums, nearest_other_dot

__all__ = [
    "thin_frame",
    "thinning_divisor",
    "stack_features",
    "kmeans_sparse",
    "prune_and_merge",
    "learn_percepts",
    "Percepts",
]

_CHUNKS = 4  # fixed work split: results do not depend on the number of threads


def thin_frame(
    features: PatchFeatures, divisor: float = 20.0, keep: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Thinning of one frame (§III.C).

    Returns
    -------
    keep : ndarray of int64
        Patches whose nearest *other* patch is within ``mean(nearest distances) / divisor``; with
        ``keep`` (a share, beyond the thesis), the ``ceil(keep · Q)`` patches with the nearest
        twins (ties by patch order), in patch order.
    nearest : ndarray of float64, shape (Q,)
        Each patch's distance to its nearest other patch.
    """
    colptr, rows, vals = postings(features.indptr, features.indices, features.values, features.n_features)
    best = nearest_other_dot(features.indptr, features.indices, features.values, colptr, rows, vals)
    nearest = chord_distance(best)
    if features.n_patches < 2:
        return np.arange(features.n_patches), nearest
    if keep is not None:
        n_keep = int(np.ceil(keep * features.n_patches))
        return np.sort(np.argsort(nearest, kind="stable")[:n_keep]), nearest
    threshold = nearest.mean() / divisor
    return np.flatnonzero(nearest <= threshold), nearest


def thinning_divisor(nearest: Sequence[np.ndarray], share: float) -> float:
    """The one divisor of the tour for which §III.C's rule (keep the patches whose nearest other patch
    is within ``mean(nearest distances of the frame) / divisor``) keeps ``share`` of all patches: the
    thesis's 20 "repeatedly resulted in roughly a third ... being kept" on its frames; this finds the
    divisor that does so on the frames at hand."""
    ratio = np.concatenate([n / n.mean() if n.size and n.mean() > 0 else np.zeros(n.size) for n in nearest])
    if ratio.size == 0:
        return 20.0
    cut = float(np.quantile(ratio, share, method="inverted_cdf"))
    return 1.0 / cut if cut > 0 else np.inf


def _calibrated_thinning(nearest: Sequence[np.ndarray], share: float) -> list[np.ndarray]:
    divisor = thinning_divisor(nearest, share)
    return [np.flatnonzero(n <= (n.mean() / divisor if np.isfinite(divisor) else 0.0)) for n in nearest]


def stack_features(
    parts: Sequence[PatchFeatures], rows: Sequence[np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Concatenate (selected rows of) several frames into one CSR database."""
    ind_list, val_list, len_list = [], [], []
    for k, f in enumerate(parts):
        lens = np.diff(f.indptr)
        if rows is None:
            ind_list.append(f.indices)
            val_list.append(f.values)
            len_list.append(lens)
            continue
        r = rows[k]
        mask = np.repeat(np.isin(np.arange(f.n_patches), r), lens)
        ind_list.append(f.indices[mask])
        val_list.append(f.values[mask])
        len_list.append(lens[r])
    lens = np.concatenate(len_list) if len_list else np.zeros(0, np.int64)
    indptr = np.zeros(lens.size + 1, np.int64)
    np.cumsum(lens, out=indptr[1:])
    indices = np.concatenate(ind_list) if ind_list else np.zeros(0, np.int32)
    values = np.concatenate(val_list) if val_list else np.zeros(0, np.float32)
    return indptr, indices.astype(np.int32, copy=False), values.astype(np.float32, copy=False)


def kmeans_sparse(
    indptr,
    indices,
    values,
    n_features: int,
    k: int,
    rng: np.random.Generator,
    max_iter: int = 100,
    threads: int = 2,
    progress=None,
):
    """Lloyd's K-means on sparse rows with dense means, from ``k`` distinct random rows.

    Returns ``(means (k, n_features) float64, counts (k,), labels (N,) int32, n_iter)``.
    Empty clusters keep their previous mean (and a count of 0, so pruning removes them).
    """
    n = indptr.shape[0] - 1
    if k > n:
        raise InputError(
            f"K-means needs at least k={k} vectors; the database has {n}. Lower PerceptConfig.k or train on more "
            "frames."
        )
    pick = rng.choice(n, size=k, replace=False)
    means = np.zeros((k, n_features), np.float64)
    for i, q in enumerate(np.sort(pick)):
        means[i, indices[indptr[q] : indptr[q + 1]]] = values[indptr[q] : indptr[q + 1]]
    labels = np.full(n, -1, np.int32)
    bounds = np.linspace(0, n, _CHUNKS + 1).astype(np.int64)
    counts = np.zeros(k, np.int64)
    it = 0
    with ThreadPoolExecutor(max_workers=max(1, threads)) as pool:
        for it in range(1, max_iter + 1):
            means_t = np.ascontiguousarray(means.T.astype(np.float32))
            sqn = np.einsum("ij,ij->i", means, means)
            changed = sum(
                pool.map(
                    lambda c: kmeans_assign(indptr, indices, values, means_t, sqn, labels, bounds[c], bounds[c + 1]),
                    range(_CHUNKS),
                )
            )
            parts = list(
                pool.map(
                    lambda c: kmeans_sums(indptr, indices, values, labels, k, n_features, bounds[c], bounds[c + 1]),
                    range(_CHUNKS),
                )
            )
            sums = parts[0][0]
            counts = parts[0][1]
            for s, c in parts[1:]:
                sums += s
                counts = counts + c
            nz = counts > 0
            means[nz] = sums[nz] / counts[nz, None]
            if progress is not None:
                progress(it, changed)
            if changed == 0:
                break
    return means, counts, labels, it


def prune_and_merge(
    means: np.ndarray,
    counts: np.ndarray,
    min_members: int,
    merge_distance: float = 1.0,
    rule: str = "neighbours",
) -> tuple[np.ndarray, np.ndarray]:
    """Prune clusters with fewer than ``min_members`` and merge close means (§III.F).

    The remaining means are normalised. A mean with no other mean closer than ``merge_distance``
    (one orthogonal to all others among them) is kept as it is. ``rule="neighbours"`` (the thesis's
    text: a mean "is merged by averaging with the mean vectors within that distance"): the means are
    taken largest cluster first, and each one not merged yet is averaged with the means not merged yet
    that lie within the distance *of it* — a ball, never a chain. ``rule="components"``: the connected
    components of "distance < merge_distance" are merged, so a chain of close means becomes one
    percept however far apart its ends are. Averages are count-weighted and re-normalised; percepts
    come largest first."""
    if rule not in MERGE_RULES:
        raise InputError(f"prune_and_merge: rule must be one of {MERGE_RULES}; got {rule!r}")
    keep = counts >= max(min_members, 1)
    if not keep.any():
        raise InputError(
            f"every cluster has fewer than {min_members} members (largest: {int(counts.max()) if counts.size else 0}); "
            "lower PerceptConfig.min_cluster_size (a fraction such as 0.01 suits small runs)"
        )
    m = means[keep]
    c = counts[keep].astype(np.float64)
    m = m / np.linalg.norm(m, axis=1, keepdims=True)
    adj = chord_distance(m @ m.T) < merge_distance
    group = _balls(adj, c) if rule == "neighbours" else _components(adj)
    nc = int(group.max()) + 1
    out = np.zeros((nc, m.shape[1]))
    out_c = np.zeros(nc, np.int64)
    for g in range(nc):
        sel = group == g
        out[g] = (m[sel] * c[sel, None]).sum(0)
        out_c[g] = int(c[sel].sum())
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    order = np.argsort(-out_c, kind="stable")  # largest percept first
    return out[order].astype(np.float32), out_c[order]


def _balls(adj: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Each mean's group: largest first, a mean not yet grouped takes the ungrouped means adjacent to it."""
    n = adj.shape[0]
    group = -np.ones(n, np.int64)
    g = 0
    for s in np.argsort(-counts, kind="stable"):
        if group[s] >= 0:
            continue
        group[(adj[s] | (np.arange(n) == s)) & (group < 0)] = g
        g += 1
    return group


def _components(adj: np.ndarray) -> np.ndarray:
    """Connected components of ``adj`` by flood fill, in index order (deterministic)."""
    n = adj.shape[0]
    comp = -np.ones(n, np.int64)
    nc = 0
    for s in range(n):
        if comp[s] >= 0:
            continue
        stack = [s]
        comp[s] = nc
        while stack:
            u = stack.pop()
            for v in np.flatnonzero(adj[u] & (comp < 0)):
                comp[v] = nc
                stack.append(v)
        nc += 1
    return comp


#: the merge distances a calibrated merge may choose between (unit vectors: 0 to sqrt(2))
MERGE_DISTANCES = tuple(round(0.5 + 0.025 * i, 3) for i in range(37))


def calibrated_merge_distance(
    means: np.ndarray,
    counts: np.ndarray,
    min_members: int,
    target: tuple[int, int],
    start: float = 1.0,
    rule: str = "neighbours",
) -> float:
    """The merge distance nearest to ``start`` (the thesis's 1.0) whose merge leaves a number of
    percepts within ``target`` (the thesis's distance "was experimentally found to provide 16-19
    percepts for the global area which is roughly the same as the human user found": the number was
    for that outcome). ``start`` itself when it already does; otherwise the nearest distance of
    :data:`MERGE_DISTANCES` that does, larger distances first when there are too many percepts and
    smaller when too few; when none does, the one whose count comes nearest to the range."""
    lo, hi = target

    def miss(d: float) -> int:
        n = prune_and_merge(means, counts, min_members, d, rule)[0].shape[0]
        return lo - n if n < lo else (n - hi if n > hi else 0)

    if miss(start) == 0:
        return float(start)
    order = sorted(MERGE_DISTANCES, key=lambda d: (abs(d - start), d))
    best, best_miss = float(start), miss(start)
    for d in order:
        m = miss(d)
        if m == 0:
            return float(d)
        if m < best_miss:
            best, best_miss = float(d), m
    return best


@dataclass(frozen=True)
class Percepts:
    """The global percepts and how they were found."""

    means: np.ndarray  # (M, n_features) float32, unit rows
    counts: np.ndarray  # (M,) members
    n_database: int  # vectors after thinning
    n_vectors: int  # vectors before thinning
    kmeans_iterations: int
    merge_distance: float = 1.0  # the distance the means were merged at


def learn_percepts(
    features: Sequence[PatchFeatures],
    config: PerceptConfig,
    rng: np.random.Generator,
    threads: int = 2,
    progress: bool = False,
) -> Percepts:
    """Thinning → K-means → prune → merge over the frames of one tour."""
    from tqdm.auto import tqdm

    n_features = features[0].n_features
    n_vectors = sum(f.n_patches for f in features)
    if config.thin:
        with ThreadPoolExecutor(max_workers=max(1, threads)) as pool:
            thinned = list(
                tqdm(
                    pool.map(lambda f: thin_frame(f, config.thin_divisor, config.thin_keep), features),
                    total=len(features),
                    desc="thinning",
                    unit="frame",
                    disable=not progress,
                )
            )
        kept = [k for k, _ in thinned]
        if config.thin_share is not None and config.thin_keep is None:
            kept = _calibrated_thinning([n for _, n in thinned], config.thin_share)
        indptr, indices, values = stack_features(features, kept)
    else:
        indptr, indices, values = stack_features(features)
    n_db = indptr.shape[0] - 1
    if config.thin and config.thin_keep is None and n_db < config.k <= n_vectors:
        raise InputError(
            f"thinning kept {n_db} of {n_vectors} vectors, fewer than k={config.k}: the rule keeps only patches "
            f"with a near twin in their frame (within the mean nearest distance / {config.thin_divisor:g}), which "
            "textured or small frames rarely have; keep a share of each frame instead, e.g. "
            "PerceptConfig(thin_keep=0.3), or thin=False"
        )
    bar = tqdm(total=config.max_iter, desc="k-means", unit="iter", disable=not progress)
    means, counts, _, n_iter = kmeans_sparse(
        indptr,
        indices,
        values,
        n_features,
        config.k,
        rng,
        config.max_iter,
        threads,
        lambda it, ch: (bar.update(1), bar.set_postfix(changed=ch)),
    )
    bar.close()
    distance = config.merge_distance
    if config.merge_percepts is not None:
        distance = calibrated_merge_distance(
            means, counts, config.min_members(n_db), config.merge_percepts, distance, config.merge
        )
    m, c = prune_and_merge(means, counts, config.min_members(n_db), distance, config.merge)
    return Percepts(m, c, n_db, n_vectors, n_iter, distance)
