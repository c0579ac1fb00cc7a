"""Fig. S17 (thesis S5.4-5.5): mean best-so-far performance relative to the
optimum vs evaluations, with a bootstrapped 68 % interval of the mean over
actuation patterns, one panel per workspace."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.algorithm_check.enumeration import ws_name
from pipeline.io import atomic_path

#: Fig. S17's curve colours (EA green, SGD blue, SGDre orange)
COLOURS = {"afpo": "tab:green", "pgpe": "tab:blue", "pgpe-restart": "tab:orange"}
LABELS = {"afpo": "AFPO (EA)", "pgpe": "PGPE (SGD)", "pgpe-restart": "PGPE + restarts (SGDre)"}
#: the 68 % bootstrapped interval of Fig. S17 (+-1 sd for a normal mean)
INTERVAL = 0.68
N_BOOTSTRAP = 1000


def step_values(curve: list[tuple[int, float]], grid: np.ndarray) -> np.ndarray:
    """Best-so-far (relative) on ``grid`` from a search's (evaluations, value)
    steps: 0 before the first, the last value after the search stopped (it
    stops on the optimum or at the budget)."""
    if not curve:
        return np.zeros(len(grid))
    e, v = np.array(curve, float).T
    idx = np.searchsorted(e, grid, side="right") - 1
    return np.where(idx >= 0, v[np.clip(idx, 0, None)], 0.0)


def bootstrap_interval(values: np.ndarray, level: float = INTERVAL, n_boot: int = N_BOOTSTRAP,
                       seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over rows (patterns) and its bootstrapped percentile interval
    (Fig. S17: 68 %), per column. Deterministic (fixed ``seed``)."""
    v = np.asarray(values, float)
    mean = v.mean(axis=0)
    if len(v) < 2:
        return mean, mean.copy(), mean.copy()
    idx = np.random.default_rng(seed).integers(0, len(v), size=(n_boot, len(v)))
    boots = v[idx].mean(axis=1)
    lo, hi = np.quantile(boots, [(1 - level) / 2, (1 + level) / 2], axis=0)
    return mean, lo, hi


def plot_fig_s17(path: Path, curves: list[dict], summary: dict) -> None:
    """Fig. S17: per workspace, each algorithm's mean best-so-far
    performance relative to the optimum vs evaluations, with a bootstrapped
    68 % interval of the mean over patterns."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spaces = summary["workspaces"]
    fig, axes = plt.subplots(1, len(spaces), figsize=(max(5.5, 4.6 * len(spaces)), 3.9), dpi=100, squeeze=False)
    grid = np.linspace(0, summary["budget"], 401)
    for ax, s in zip(axes[0], spaces):
        ws = ws_name(s["workspace"])
        for a in summary["algorithms"]:
            rel = np.array([step_values([(c["evaluations"], c["relative"]) for c in curves
                                         if c["workspace"] == ws and c["algorithm"] == a
                                         and c["pattern"] == r["pattern"]], grid) for r in s["patterns"]])
            mean, lo, hi = bootstrap_interval(rel)
            ax.plot(grid, mean, color=COLOURS[a], lw=2, label=f"{LABELS[a]}: {s['found'][a]}/{s['of']}")
            ax.fill_between(grid, lo, hi, color=COLOURS[a], alpha=0.25, lw=0)
        ax.set_title(f"{ws} ({s['n_bodies']:,} bodies)", fontsize=10)
        ax.set_xlabel("evaluations")
        ax.set_ylim(0, 1.05)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    axes[0][0].set_ylabel("best performance / optimum")
    fig.suptitle(f"Algorithm check (S5.4-5.5, Fig. S17)\nmean of {len(summary['patterns'])} actuation patterns, "
                 f"{int(INTERVAL * 100)} % bootstrap interval, {summary['seconds']:g} s evaluations", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)

