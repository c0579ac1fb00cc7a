"""Pareto dominance, fronts and AFPO's survivor selection (thesis S5.1).

Objective values are given as an (N, M) array together with a sense per
column (``"max"`` or ``"min"``); internally every column is turned into one
to maximise. Invalid individuals carry -inf (after the sign flip) in every
column, so every valid individual dominates them.

Ranking (SPEC "Where the published code and the thesis text differ"):

``fronts`` (thesis, default): successive non-dominated fronts.
``count`` (published code): "Pareto level" = number of individuals that
    dominate you; levels are taken in increasing order.

Ties: with ``tie_break="none"`` (default) individuals with identical
objective vectors do not dominate each other. ``"newer"`` reproduces the
published code: of two exact ties the older one (lower id) counts as
dominated by the newer one.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

SENSES = ("max", "min")
RANKINGS = ("fronts", "count")
TIE_BREAKS = ("none", "newer")


def as_maximised(values: np.ndarray, senses: Sequence[str]) -> np.ndarray:
    """Flip "min" columns so every column is maximised.

    Parameters
    ----------
    values : ndarray, shape (N, M)
        Objective values.
    senses : sequence of {'max', 'min'}
        One per column.

    Returns
    -------
    ndarray, shape (N, M)
        A copy with the ``min`` columns negated.
    """
    v = np.asarray(values, float)
    if v.ndim != 2 or v.shape[1] != len(senses):
        raise ValueError(f"values must be (N, {len(senses)}), got {v.shape}")
    for s in senses:
        if s not in SENSES:
            raise ValueError(f"objective sense must be 'max' or 'min', got {s!r}")
    sign = np.array([1.0 if s == "max" else -1.0 for s in senses])
    return v * sign


def dominance_matrix(F: np.ndarray, ids: Sequence[int] | None = None,
                     tie_break: str = "none") -> np.ndarray:
    """D[i, j] is True when i dominates j (F already maximised): i is at
    least as good in every objective and better in one.

    Parameters
    ----------
    F : ndarray, shape (N, M)
        Maximised objective values.
    ids : sequence of int, optional
        Individual ids (larger = newer), needed by ``tie_break='newer'``.
    tie_break : {'none', 'newer'}
        ``none`` (thesis): exact ties dominate neither way; ``newer``
        (published code): of two exact ties the older is dominated.

    Returns
    -------
    ndarray of bool, shape (N, N)
    """
    if tie_break not in TIE_BREAKS:
        raise ValueError(f"tie_break must be one of {TIE_BREAKS}, got {tie_break!r}")
    ge = (F[:, None, :] >= F[None, :, :]).all(-1)
    gt = (F[:, None, :] > F[None, :, :]).any(-1)
    D = ge & gt
    if tie_break == "newer":
        idv = np.arange(len(F)) if ids is None else np.asarray(ids)
        eq = (F[:, None, :] == F[None, :, :]).all(-1)
        D |= eq & (idv[:, None] > idv[None, :])
    np.fill_diagonal(D, False)
    return D


def pareto_fronts(F: np.ndarray, ids: Sequence[int] | None = None, tie_break: str = "none",
                  ranking: str = "fronts") -> list[np.ndarray]:
    """Indices grouped by front (best first), each front in ascending index
    order. ``F`` is maximised (see :func:`as_maximised`).

    Parameters
    ----------
    F : ndarray, shape (N, M)
        Maximised objective values.
    ids : sequence of int, optional
        Individual ids, for ``tie_break``.
    tie_break : {'none', 'newer'}
        See :func:`dominance_matrix`.
    ranking : {'fronts', 'count'}
        ``fronts`` (thesis): non-dominated sorting; ``count`` (published
        code): level = number of individuals that dominate one.

    Returns
    -------
    list of ndarray of int
        The fronts, best first.
    """
    if ranking not in RANKINGS:
        raise ValueError(f"ranking must be one of {RANKINGS}, got {ranking!r}")
    n = len(F)
    if n == 0:
        return []
    D = dominance_matrix(F, ids, tie_break)
    if ranking == "count":
        level = D.sum(axis=0)
        return [np.flatnonzero(level == lv) for lv in np.unique(level)]
    fronts = []
    remaining = np.ones(n, bool)
    while remaining.any():
        dominated = (D & remaining[:, None]).any(axis=0)
        front = np.flatnonzero(remaining & ~dominated)
        fronts.append(front)
        remaining[front] = False
    return fronts


def stochastic_fill(candidates: np.ndarray, k: int, weights: np.ndarray,
                    rng: np.random.Generator) -> list[int]:
    """Draw ``k`` of ``candidates`` without replacement with probability
    proportional to ``weights`` (performance, negative values as 0); once no
    positive weight is left the rest are drawn uniformly.

    Parameters
    ----------
    candidates : ndarray of int
        Indices to draw from.
    k : int
        How many to draw (at most ``len(candidates)``).
    weights : ndarray
        One weight per candidate.
    rng : numpy.random.Generator

    Returns
    -------
    list of int
        The drawn indices, in draw order.
    """
    cand = list(int(c) for c in candidates)
    w = [max(float(weights[c]), 0.0) if np.isfinite(weights[c]) else 0.0 for c in cand]
    chosen: list[int] = []
    for _ in range(min(k, len(cand))):
        tot = sum(w)
        if tot > 0:
            p = np.asarray(w) / tot
            i = int(rng.choice(len(cand), p=p))
        else:
            i = int(rng.integers(len(cand)))
        chosen.append(cand.pop(i))
        w.pop(i)
    return chosen


def select(values: np.ndarray, senses: Sequence[str], k: int, performance: np.ndarray,
           rng: np.random.Generator, ids: Sequence[int] | None = None, tie_break: str = "none",
           ranking: str = "fronts") -> tuple[list[int], list[int]]:
    """AFPO survivor selection (S5.1): keep whole fronts while they fit, then
    fill the rest of the ``k`` places from the first front that does not fit,
    stochastically in proportion to performance.

    Parameters
    ----------
    values : ndarray, shape (N, M)
        Raw objective values.
    senses : sequence of {'max', 'min'}
        One per column.
    k : int
        Survivors to keep.
    performance : ndarray, shape (N,)
        Weights of the stochastic fill.
    rng : numpy.random.Generator
    ids : sequence of int, optional
        Individual ids, for ``tie_break``.
    tie_break : {'none', 'newer'}
        See :func:`dominance_matrix`.
    ranking : {'fronts', 'count'}
        See :func:`pareto_fronts`.

    Returns
    -------
    selected : list of int
        Indices of the ``k`` survivors.
    front_sizes : list of int
        Sizes of all fronts, best first.
    """
    F = as_maximised(values, senses)
    fronts = pareto_fronts(F, ids, tie_break, ranking)
    chosen: list[int] = []
    for front in fronts:
        room = k - len(chosen)
        if room <= 0:
            break
        if len(front) <= room:
            chosen += [int(i) for i in front]
        else:
            chosen += stochastic_fill(front, room, np.asarray(performance, float), rng)
    return chosen, [int(len(f)) for f in fronts]
