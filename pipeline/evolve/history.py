"""Per-generation history of a run and its fitness curve (docs/architecture.md: run
results). Columns ``wall_seconds``, ``sim_seconds`` and ``evals_per_second``
are timings; every other column is a deterministic function of the seed and
the configuration."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from pipeline.io import atomic_path, write_csv_atomic


def champion_id(cycle: int, run: int) -> str:
    """The id of run ``run``'s champion in cycle ``cycle`` (thesis S5.1: one
    champion per independent run), e.g. ``c1-r007``; shared by the AFPO and
    the PGPE runs, so it lives with their common outputs.

    Parameters
    ----------
    cycle : int
        Design-manufacture cycle (Fig. 7.1).
    run : int
        Independent run (seed).

    Returns
    -------
    str
        ``c{cycle}-r{run:03d}``.
    """
    return f"c{cycle}-r{run:03d}"


COLUMNS = ["generation", "best_performance", "median_performance", "champion_performance",
           "champion_id", "evaluations", "evaluations_generation", "invalid", "unstable",
           "n_fronts", "front_sizes", "mean_age", "wall_seconds", "sim_seconds", "evals_per_second"]
TIMING_COLUMNS = ("wall_seconds", "sim_seconds", "evals_per_second")


def history_row(metrics: dict, wall: float, sim: float) -> dict:
    """One ``history.csv`` row from :func:`pipeline.evolve.afpo.tell`'s metrics.

    Parameters
    ----------
    metrics : dict
        The generation's metrics.
    wall : float
        Wall-clock seconds of the generation.
    sim : float
        Seconds of it spent simulating.

    Returns
    -------
    dict
        Values for every column of :data:`COLUMNS`.
    """
    n = metrics["evaluations_generation"]
    return {
        "generation": metrics["generation"],
        "best_performance": metrics["best_performance"],
        "median_performance": metrics["median_performance"],
        "champion_performance": metrics["champion_performance"],
        "champion_id": metrics["champion_id"],
        "evaluations": metrics["evaluations"],
        "evaluations_generation": n,
        "invalid": metrics["invalid"],
        "unstable": metrics["unstable"],
        "n_fronts": len(metrics["front_sizes"]),
        "front_sizes": ";".join(str(s) for s in metrics["front_sizes"]),
        "mean_age": round(metrics["mean_age"], 6),
        "wall_seconds": round(wall, 4),
        "sim_seconds": round(sim, 4),
        "evals_per_second": round(n / sim, 3) if sim > 0 else 0.0,
    }


def write_history(path: str | Path, rows: Sequence[dict]) -> Path:
    """Write ``history.csv`` atomically, columns :data:`COLUMNS`.

    Parameters
    ----------
    path : str or Path
        The file.
    rows : sequence of dict
        Rows from :func:`history_row`.

    Returns
    -------
    Path
        The file written.
    """
    return write_csv_atomic(path, COLUMNS, rows)


def plot_fitness(path: str | Path, rows: Sequence[dict], title: str = "") -> Path:
    """Champion (best so far), population best and median performance per
    generation (thesis Fig. 7.2A-C style).

    Parameters
    ----------
    path : str or Path
        The PNG to write.
    rows : sequence of dict
        ``history.csv`` rows.
    title : str
        Figure title.

    Returns
    -------
    Path
        The file written.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = [r["generation"] for r in rows]
    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=100)
    ax.plot(g, [r["champion_performance"] for r in rows], color="tab:red", lw=2, label="champion (best so far)")
    ax.plot(g, [r["best_performance"] for r in rows], color="tab:blue", lw=1, label="population best")
    ax.plot(g, [r["median_performance"] for r in rows], color="tab:gray", lw=1, ls="--", label="population median")
    ax.set_xlabel("generation")
    ax.set_ylabel("displacement (m)")
    ax.set_title(title or "AFPO fitness (S5.1)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return Path(path)
