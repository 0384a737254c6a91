"""The place recogniser's filters: HMM forward passes (and their Viterbi paths) over the remembered
frames, whose transitions follow the order in which each tour was driven, or where each frame was
taken (``docs/recognition.md``)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..config import PlaceConfig

__all__ = ["transition_step", "emission", "viterbi_path", "pose_links", "motion_links", "pose_step"]
__all__ += ["pose_viterbi_path"]


def transition_step(a: np.ndarray, chain_start: np.ndarray, config: PlaceConfig) -> np.ndarray:
    """The HMM's prediction: from posterior ``a`` over remembered frames, advance ``s`` frames
    along the same tour with probability ``steps[s]`` (0 = stay), or jump anywhere (``jump``).
    ``chain_start[j]`` is the first frame of ``j``'s tour (no step crosses into another tour)."""
    n = a.size
    pred = config.steps[0] * a
    idx = np.arange(n)
    for s in range(1, config.max_step + 1):
        ok = idx - s >= chain_start
        pred[s:] += np.where(ok[s:], config.steps[s] * a[:-s], 0.0)
    # mass that would run off the end of a tour (or into the next) is spread like a jump
    lost = 1.0 - pred.sum()
    return (1.0 - config.jump) * pred + (config.jump + max(lost, 0.0)) / n


def emission(sim: np.ndarray, sharpness: float) -> np.ndarray:
    """exp(sharpness * z), z the similarities in standard deviations above their mean."""
    sd = sim.std()
    z = (sim - sim.mean()) / (sd if sd > 0 else 1.0)
    return np.exp(sharpness * (z - z.max()))


def viterbi_path(log_emissions: Sequence[np.ndarray], chain_start: np.ndarray, config: PlaceConfig) -> np.ndarray:
    """The most probable sequence of remembered frames (offline: every frame sees the whole
    sequence) under the transitions of :func:`transition_step`: advance 0..``max_step`` frames
    along a tour, or jump anywhere. ``log_emissions[t]`` (N,). Returns (T,) frame indices."""
    n = chain_start.size
    idx = np.arange(n)
    log_p = np.log(np.asarray(config.steps) + 1e-300)
    log_jump = np.log(config.jump / n + 1e-300)
    delta = np.log(np.full(n, 1.0 / n)) + log_emissions[0]
    back = []
    for e in log_emissions[1:]:
        best = delta + log_p[0]
        arg = idx.copy()
        for s in range(1, config.max_step + 1):
            cand = np.full(n, -np.inf)
            ok = idx - s >= chain_start
            cand[ok] = delta[idx[ok] - s] + log_p[s]
            better = cand > best
            best = np.where(better, cand, best)
            arg = np.where(better, idx - s, arg)
        j = int(np.argmax(delta))
        jump = delta[j] + log_jump
        better = jump > best
        best = np.where(better, jump, best)
        arg = np.where(better, j, arg)
        back.append(arg)
        delta = best + e
    return _backtrack(delta, back)


def _backtrack(delta: np.ndarray, back: list[np.ndarray]) -> np.ndarray:
    """The Viterbi path ending in the best last frame, read back through each step's best predecessor."""
    path = np.empty(len(back) + 1, np.int64)
    path[-1] = int(np.argmax(delta))
    for t in range(len(back) - 1, -1, -1):
        path[t] = back[t][path[t + 1]]
    return path


def _near(frm: np.ndarray, to: np.ndarray, config: PlaceConfig) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs ``(i, j)``: pose ``to[j]`` within ``config.reach`` metres and (when the poses have
    a heading) ``config.turn`` degrees of pose ``frm[i]``; in blocks of ``frm`` against all of ``to``."""
    rows, cols = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
    for a in range(0, len(frm), 1024):
        b = frm[a : a + 1024]
        near = np.hypot(b[:, None, 0] - to[None, :, 0], b[:, None, 1] - to[None, :, 1]) <= config.reach
        if to.shape[1] >= 3:
            turned = np.abs(np.angle(np.exp(1j * (b[:, None, 2] - to[None, :, 2]))))
            near &= turned <= np.deg2rad(config.turn) + 1e-9
        r, c = np.nonzero(near)
        rows.append(a + r)
        cols.append(c)
    return np.concatenate(rows), np.concatenate(cols)


def _uniform_rows(rows: np.ndarray, cols: np.ndarray, n: int) -> tuple[np.ndarray, ...]:
    """Link pairs as CSR rows ``(indptr, indices, weights)``, each row's links as likely."""
    rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
    order = np.lexsort((cols, rows))
    rows, cols = rows[order], cols[order]
    counts = np.bincount(rows, minlength=n)
    return np.concatenate([[0], np.cumsum(counts)]), cols, 1.0 / np.repeat(counts, counts)


def pose_links(poses: np.ndarray | None, tour: np.ndarray, config: PlaceConfig) -> tuple[np.ndarray, ...]:
    """The transitions of ``sequence="poses"`` as CSR rows ``(indptr, indices, weights)``: from each
    remembered frame to every frame taken within ``config.reach`` metres and ``config.turn`` degrees
    of it (``poses``: (frames, k) rows of x, y and, when k >= 3, the heading in radians), each as
    likely; a frame without a finite pose, to its own tour's frames within ``max_step`` either way.
    Every frame links to itself."""
    n = tour.size
    known = np.zeros(n, bool) if poses is None else np.isfinite(poses[:, : min(3, poses.shape[1])]).all(1)
    ids = np.flatnonzero(known)
    r, c = _near(poses[ids], poses[ids], config) if ids.size else (np.zeros(0, np.int64),) * 2
    rows, cols = [ids[r]], [ids[c]]
    lost = np.flatnonzero(~known)
    for s in range(-config.max_step, config.max_step + 1):
        j = lost + s
        ok = (j >= 0) & (j < n)
        ok[ok] &= tour[j[ok]] == tour[lost[ok]]
        rows.append(lost[ok])
        cols.append(j[ok])
    return _uniform_rows(np.concatenate(rows), np.concatenate(cols), n)


def motion_links(
    poses: np.ndarray | None,
    tour: np.ndarray,
    config: PlaceConfig,
    forward: float,
    turn: float,
    still: tuple[np.ndarray, ...] | None = None,
) -> tuple[np.ndarray, ...]:
    """:func:`pose_links` after a known motion (odometry: ``forward`` metres along the heading, then a
    ``turn`` to the left in radians): from each remembered frame with a pose to every frame taken within
    ``config.reach`` metres and ``config.turn`` degrees of where that motion takes it, each as likely. A
    frame the motion takes where no frame was taken, or without a pose (or without a heading: ``poses``
    of fewer than 3 columns), keeps :func:`pose_links`'s links (``still``, when already made)."""
    still = pose_links(poses, tour, config) if still is None else still
    if poses is None or poses.shape[1] < 3:
        return still
    ids = np.flatnonzero(np.isfinite(poses[:, :3]).all(1))
    p = poses[ids, :3]
    moved = np.c_[p[:, 0] + forward * np.cos(p[:, 2]), p[:, 1] + forward * np.sin(p[:, 2]), p[:, 2] + turn]
    r, c = _near(moved, p, config)
    rows, cols = ids[r], ids[c]
    ip, ix, _ = still
    owner = np.repeat(np.arange(tour.size), np.diff(ip))
    keep = ~np.isin(owner, rows)  # frames with nowhere to go: their links without the motion
    return _uniform_rows(np.r_[rows, owner[keep]], np.r_[cols, ix[keep]], tour.size)


def pose_step(a: np.ndarray, links: tuple[np.ndarray, ...], jump: float) -> np.ndarray:
    """The prediction of ``sequence="poses"``: from posterior ``a``, move along :func:`pose_links`
    or jump anywhere (``jump``)."""
    indptr, indices, weights = links
    pred = np.bincount(indices, weights=np.repeat(a, np.diff(indptr)) * weights, minlength=a.size)
    return (1.0 - jump) * pred + jump / a.size


def pose_viterbi_path(log_emissions: Sequence[np.ndarray], links: tuple[np.ndarray, ...], jump: float) -> np.ndarray:
    """:func:`viterbi_path` under the transitions of :func:`pose_step`. Returns (T,) frame indices."""
    indptr, indices, weights = links
    n = indptr.size - 1
    src = np.repeat(np.arange(n), np.diff(indptr))
    order = np.argsort(indices, kind="stable")  # the links grouped by the frame they lead to
    to, src, log_w = indices[order], src[order], np.log((1.0 - jump) * weights[order])
    starts = np.searchsorted(to, np.arange(n))  # every frame links to itself: no group is empty
    log_jump = np.log(jump / n + 1e-300)
    delta = np.log(np.full(n, 1.0 / n)) + log_emissions[0]
    back = []
    for e in log_emissions[1:]:
        cand = delta[src] + log_w
        best = np.maximum.reduceat(cand, starts)
        first = np.flatnonzero(cand == best[to])
        first = first[np.r_[True, to[first][1:] != to[first][:-1]]]  # the first best link into each frame
        arg = src[first]
        j = int(np.argmax(delta))
        jumped = delta[j] + log_jump > best
        best, arg = np.where(jumped, delta[j] + log_jump, best), np.where(jumped, j, arg)
        back.append(arg)
        delta = best + e
    return _backtrack(delta, back)
