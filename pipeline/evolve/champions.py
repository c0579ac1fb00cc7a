"""Gathering the champions of finished evolutionary runs (thesis S5.1) for
the robustness filter (S7.1): each run's champion copied into one folder and
``champions.csv``, its generator score beside a re-simulation for the
paper's evaluation time (S5.2), so a short evaluation that does not carry
over shows. For a scene task (thesis S10.1-S10.3) the re-simulation is in
the task's scene and ``displacement_paper`` is the task's score (the
object's displacement) over the thesis's time for the task; the ``task``
column says which (aggregation evolves for locomotion, S10.4). The command
is ``xenoloop champions`` (``stages/evolve.py``)."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Sequence

import numpy as np

from pipeline.design import DesignError, load_design
from pipeline.io import output_path, write_csv_atomic
from pipeline.sim import load_environment

log = logging.getLogger("xenoloop.evolve")

#: the columns of champions.csv, in order
CHAMPION_COLUMNS = ["id", "cycle", "run", "seed", "generation", "fitness", "eval_seconds", "displacement_eval",
                    "task", "paper_seconds", "displacement_paper", "n_voxels", "n_passive", "n_contractile",
                    "passive_fraction", "build_constraints", "design", "source"]


def gather_champions(runs: Sequence[Path], out: Path, cycle: int | None = None, env: str | None = None,
                     paper_seconds: float | None = None, task: str = "locomotion") -> int:
    """Copy each run's champion to ``out/designs/{id}.design.json`` and write
    ``out/champions.csv`` (:data:`CHAMPION_COLUMNS`): its score over the
    generator's evaluation time beside its displacement re-simulated, all
    champions in one batch, for ``paper_seconds`` (None: the environment's
    evaluation time, S5.2; 0: skipped). For a scene task (``task``, thesis
    S10.1-S10.3; :func:`pipeline.tasks.evaluate.scored_task`) each champion
    is re-simulated in its task's scene, scored by the task, for
    ``paper_seconds`` (None: the thesis's time for the task). A missing or
    malformed champion is logged and skipped. Returns 1 if any was, else 0.

    Parameters
    ----------
    runs : sequence of Path
        Run folders (holding ``champion.design.json``) or champion files.
    out : Path
        The ``champions/`` folder.
    cycle : int, optional
        The cycle written in every row; None takes each design's provenance.
    env : str, optional
        The re-simulation's environment (preset or file; default ``water``).
    paper_seconds : float, optional
        The re-simulation's evaluation time (None: the environment's, or the
        thesis's time for a scene task; 0: none).
    task : str
        The generator's goal (``generator.task``); locomotion and
        aggregation re-simulate the champion alone.

    Returns
    -------
    int
        Exit status: 1 if a champion was missing or malformed, else 0.
    """
    from pipeline.tasks.evaluate import scored_task, simulator_for, task_seconds

    scored = scored_task(task)
    rows, designs, failed = [], [], 0
    out = Path(out)
    for r in runs:
        path = r / "champion.design.json" if r.is_dir() or r.suffix != ".json" else r
        try:
            d = load_design(path)
        except DesignError as exc:
            log.error("%s", exc)
            failed += 1
            continue
        prov = d.provenance
        row_cycle = cycle if cycle is not None else prov.get("cycle", 1)
        dest = output_path(out / "designs", f"{d.id}.design.json")
        d.save(dest)
        gen = (d.extra.get("scores") or {}).get("generator") or {}
        conf = prov.get("config") if isinstance(prov.get("config"), dict) else {}
        rows.append({"id": d.id, "cycle": row_cycle, "run": prov.get("run"), "seed": prov.get("seed"),
                     "generation": prov.get("generation"), "fitness": prov.get("fitness"),
                     "eval_seconds": gen.get("seconds", conf.get("seconds")),
                     "displacement_eval": gen.get("displacement", prov.get("fitness")), "task": scored,
                     "n_voxels": d.n_voxels, "n_passive": d.n_passive, "n_contractile": d.n_contractile,
                     "passive_fraction": round(d.passive_fraction, 6),
                     "build_constraints": " ".join(gen.get("build_constraints") or conf.get("build_constraints") or [])
                     or "none", "design": str(dest), "source": str(path)})
        designs.append(d)
    if designs and (paper_seconds is None or paper_seconds > 0):
        environment = load_environment(env or "water")
        if scored == "locomotion":
            seconds = environment.eval_time if paper_seconds is None else float(paper_seconds)
        else:
            seconds = task_seconds(scored, paper_seconds)
        log.info("re-simulating %d champion(s) for %.3g s (the paper's evaluation, S5.2%s) in %s",
                 len(designs), seconds, "" if scored == "locomotion" else f"; {scored} scene, S10", environment.name)
        for row, res in zip(rows, simulator_for(scored)(designs, environment, seconds=seconds)):
            ok = bool(res.stable) and np.isfinite(res.displacement)
            row["paper_seconds"] = seconds
            row["displacement_paper"] = round(float(res.displacement), 6) if ok else "unstable"
            log.info("%s: %.4g m in %s s (score), %s m in %.3g s", row["id"], float(row["displacement_eval"] or 0),
                     row["eval_seconds"], row["displacement_paper"], seconds)
    rows.sort(key=lambda r: (r["run"] if isinstance(r["run"], int) else 10**9, r["id"]))
    write_csv_atomic(out / "champions.csv", CHAMPION_COLUMNS, rows)
    log.info("gathered %d champion(s) into %s (%d failed)", len(rows), out / "champions.csv", failed)
    return 1 if failed else 0
