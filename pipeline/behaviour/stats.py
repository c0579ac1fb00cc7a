"""The three comparisons of S9.1 and their false-discovery control.

1. heading in vivo vs in silico: each organism is one Bernoulli trial
   (resets of the same organism are not independent, so n = organisms);
   success = moved "forward", i.e. within 45 deg of the predicted heading
   (four directions: forward/left/backward/right). One-sided binomial test
   against q = 1/4: ``scipy.stats.binomtest(k, n, 0.25,
   alternative="greater")``; the paper's 5 of 6 gives p = 4.6e-3.
2. net displacement upright vs inverted in vivo, and
3. the same in silico: Wilcoxon signed-rank on paired observations,
   two-sided, ``scipy.stats.wilcoxon``. In vivo, upright run i pairs with
   inverted run i of the same organism (by ``trial`` where given, else by
   order); an organism with a single inverted run pairs it with each of
   its upright runs, as the paper did for two organisms. In silico, noisy
   run i upright pairs with run i inverted (same noise); a pair in which
   either simulation went unstable has no displacement at all (not 0) and
   is left out, and the test reports how many pairs were excluded
   (:func:`pair_silico`).

Benjamini-Hochberg over the tests that could be run:
``scipy.stats.false_discovery_control(p, method="bh")``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy import stats

LEVELS = (0.0001, 0.001, 0.01, 0.05)


@dataclass
class TestResult:
    name: str
    test: str
    n: int
    p: float | None
    statistic: float | None = None
    p_bh: float | None = None
    detail: dict = field(default_factory=dict)
    note: str = ""

    def to_dict(self) -> dict:
        d = {"name": self.name, "test": self.test, "n": self.n, "statistic": self.statistic,
             "p": self.p, "p_bh": self.p_bh, "significant_at": significance(self.p_bh), **self.detail}
        if self.note:
            d["note"] = self.note
        return d


def significance(p: float | None) -> float | None:
    """Smallest conventional level (1e-4, 1e-3, 0.01, 0.05) below p."""
    if p is None:
        return None
    for a in LEVELS:
        if p < a:
            return a
    return None


def heading_test(successes: int, n: int) -> TestResult:
    """S9.1 test 1: one-sided binomial against q = 1/4."""
    name = "heading in vivo vs in silico"
    test = 'scipy.stats.binomtest(k, n, 0.25, alternative="greater")'
    if n < 1:
        return TestResult(name, test, 0, None, note="no organism with an upright track")
    r = stats.binomtest(int(successes), int(n), 0.25, alternative="greater")
    return TestResult(name, test, int(n), float(r.pvalue), statistic=float(successes),
                      detail={"k": int(successes), "q": 0.25})


def displacement_test(name: str, upright: Sequence[float], inverted: Sequence[float]) -> TestResult:
    """S9.1 tests 2, 3: Wilcoxon signed-rank, two-sided, on pairs."""
    test = 'scipy.stats.wilcoxon(inverted - upright, alternative="two-sided")'
    u, v = np.asarray(upright, float), np.asarray(inverted, float)
    n = len(u)
    detail = {"median_upright_um": float(np.median(u)) if n else None,
              "median_inverted_um": float(np.median(v)) if n else None}
    if n != len(v):
        raise ValueError(f"{name}: {len(u)} upright but {len(v)} inverted observations")
    if n < 1:
        return TestResult(name, test, 0, None, detail=detail, note="no paired observations")
    diff = v - u
    if np.all(diff == 0):
        return TestResult(name, test, n, 1.0, statistic=0.0, detail=detail,
                          note="all differences are zero")
    r = stats.wilcoxon(diff, alternative="two-sided")
    return TestResult(name, test, n, float(r.pvalue), statistic=float(r.statistic), detail=detail)


def benjamini_hochberg(results: Sequence[TestResult]) -> None:
    """Fill ``p_bh`` of every result that has a p-value (in place)."""
    have = [r for r in results if r.p is not None]
    if not have:
        return
    adj = stats.false_discovery_control([r.p for r in have], method="bh")
    for r, a in zip(have, np.atleast_1d(adj)):
        r.p_bh = float(a)


def pair_silico(upright: Sequence[tuple[float, bool]], inverted: Sequence[tuple[float, bool]]
                ) -> tuple[list[tuple[float, float]], int]:
    """(upright, inverted) displacement pairs of the noisy silico runs from
    (displacement, stable) lists in run order, and the number of pairs left
    out because a run of the pair was unstable (S9.1 test 3)."""
    m = min(len(upright), len(inverted))
    pairs = [(u, v) for (u, su), (v, sv) in zip(upright[:m], inverted[:m]) if su and sv]
    return pairs, m - len(pairs)


def pair_vivo(upright: Sequence[tuple[int | None, float]], inverted: Sequence[tuple[int | None, float]]
              ) -> list[tuple[float, float]]:
    """Pairs (upright, inverted) displacement for one organism, from
    (trial, displacement) lists; see module docstring."""
    if not upright or not inverted:
        return []
    if len(inverted) == 1:
        return [(u, inverted[0][1]) for _, u in upright]
    if all(t is not None for t, _ in upright) and all(t is not None for t, _ in inverted):
        inv = {t: d for t, d in inverted}
        return [(u, inv[t]) for t, u in upright if t in inv]
    return [(u, v) for (_, u), (_, v) in zip(upright, inverted)]
