"""The robustness filter's tables (thesis S7.1, Fig. S4A): one row per
design in rank order (designs that could not be read last, with their
error) and one row per noisy copy. Floats are written with ``repr`` so the
table round-trips exactly. The file layout is the ``xenoloop robustness``
command's (``stages/robustness.py``)."""

from __future__ import annotations

from typing import Sequence

from pipeline.filters.inputs import DesignSlot, design_run
from pipeline.filters.robustness import RobustnessConfig, RobustnessScore

#: the columns of robustness.csv and of the per-copy table, in order
COLUMNS = ["id", "run", "rank", "median", "mean", "std", "min", "max", "noise_free",
           "stable_copies", "copies", "sigma", "seed_mode", "seconds", "task", "file", "error"]
COPY_COLUMNS = ["id", "run", "rank", "seed", "displacement", "stable"]


def _fmt(v: float) -> str:
    return repr(float(v))


def robustness_rows(slots: Sequence[DesignSlot], good: Sequence[DesignSlot], scores: Sequence[RobustnessScore],
                    cfg: RobustnessConfig, seconds: float, task: str = "locomotion"
                    ) -> tuple[list[DesignSlot], dict[int, RobustnessScore], list[dict], list[dict]]:
    """The rows of both tables from every slot read and the scores of the
    readable ones (``good``, in the same order as ``scores``); ``task``: whose
    score they are (locomotion, or a scene task, thesis S10). Returns the
    readable slots in rank order, their scores by ``id(slot)``, the design
    rows and the per-copy rows.

    Parameters
    ----------
    slots : sequence of DesignSlot
        Every design file read, readable or not.
    good : sequence of DesignSlot
        The readable ones, in the order of ``scores``.
    scores : sequence of RobustnessScore
        Their robustness scores.
    cfg : RobustnessConfig
        Copies, sigma and seed mode written in every row.
    seconds : float
        Evaluation time written in every row.

    Returns
    -------
    ranked : list of DesignSlot
        The readable slots in rank order.
    by_slot : dict of int to RobustnessScore
        Their scores, keyed by ``id(slot)``.
    rows : list of dict
        robustness.csv's rows (:data:`COLUMNS`), unreadable designs last.
    copy_rows : list of dict
        The per-copy rows (:data:`COPY_COLUMNS`).
    """
    by_slot = {id(s): sc for s, sc in zip(good, scores)}
    rows, copy_rows = [], []
    ranked = sorted(good, key=lambda s: by_slot[id(s)].rank)
    for s in ranked:
        sc = by_slot[id(s)]
        run = design_run(s.design)
        rows.append({"id": sc.id, "run": run, "rank": sc.rank, "median": _fmt(sc.median),
                     "mean": _fmt(sc.mean), "std": _fmt(sc.std), "min": _fmt(sc.min),
                     "max": _fmt(sc.max), "noise_free": _fmt(sc.noise_free),
                     "stable_copies": sc.stable_copies, "copies": cfg.copies,
                     "sigma": _fmt(cfg.sigma), "seed_mode": cfg.seed_mode,
                     "seconds": _fmt(seconds), "task": task, "file": str(s.path), "error": ""})
        for seed, v, st in zip(sc.seeds, sc.scores, sc.stable):
            copy_rows.append({"id": sc.id, "run": run, "rank": sc.rank, "seed": seed,
                              "displacement": _fmt(v), "stable": str(st).lower()})
    for s in slots:
        if not s.ok:
            rows.append({"id": s.id, "run": design_run(None, s.id), "rank": "", "copies": cfg.copies,
                         "sigma": _fmt(cfg.sigma), "seed_mode": cfg.seed_mode,
                         "seconds": _fmt(seconds), "task": task, "file": str(s.path), "error": s.error})
    return ranked, by_slot, rows, copy_rows
