"""The place recogniser's filter: an HMM forward pass (and its Viterbi path) over the remembered
frames, whose transitions follow the order in which each tour was driven (``docs/recognition.md``)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..config import PlaceConfig

__all__ = ["transition_step", "emission", "viterbi_path"]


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
    path = np.empty(len(log_emissions), np.int64)
    path[-1] = int(np.argmax(delta))
    for t in range(len(back) - 1, -1, -1):
        path[t] = back[t][path[t + 1]]
    return path
