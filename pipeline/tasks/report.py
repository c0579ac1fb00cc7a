"""What ``xenoloop task`` writes for a cycle's champions (docs/tasks.md):
each champion replayed in its task's scene, the scores table, the scene
files and trajectories (``xenoloop.scene/1``, :func:`pipeline.sim.scene.save_scene_trajectory`)
and one figure per task: the champions' score over generations (from the
runs' ``history.csv``) and the object's path (S10.1-S10.3) or the debris
field before and after with the bodies' paths (S10.4, Figs. S10, S12-S14).
"""

from __future__ import annotations

import csv
import json
import logging
from pathlib import Path
from typing import Sequence

import numpy as np

from pipeline.design import Design
from pipeline.io import write_csv_atomic, write_json_atomic
from pipeline.sim.scene import save_scene_trajectory
from pipeline.tasks import SCENE_TASKS, TASKS
from pipeline.tasks.evaluate import TaskSimulator, collective_evaluation, task_scene

log = logging.getLogger("xenoloop.tasks")

#: frames per second recorded for the replays (the viewer's 30 Hz would make large files for 30 s scenes)
RECORD_HZ = 10.0
COLUMNS = ["id", "task", "score", "stable", "error", "object_start", "object_end", "seconds", "scene",
           "trajectory"]


def rank_designs(designs: Sequence[Design]) -> list[Design]:
    """The fastest first: by the generator's fitness (provenance), then id."""
    return sorted(designs, key=lambda d: (-float(d.provenance.get("fitness") or 0.0), d.id))


def read_histories(paths: Sequence[str | Path]) -> dict[str, list[tuple[int, float]]]:
    """(generation, champion score) per run from the runs' ``history.csv``."""
    out = {}
    for p in map(Path, paths):
        with p.open() as fh:
            rows = list(csv.DictReader(fh))
        out[p.parent.name] = [(int(r["generation"]), float(r["champion_performance"])) for r in rows]
    return out


def replay(task: str, designs: Sequence[Design], env, out: str | Path, seconds: float, settle: float | None = None,
           histories: Sequence[str | Path] = (), backend: str | None = None) -> dict:
    """Replay the designs for ``task`` and write the outputs under ``out``
    (module docstring); returns the summary written to ``summary.json``."""
    if task not in TASKS or task == "locomotion":
        raise ValueError(f"xenoloop task: task must be one of {[t for t in TASKS if t != 'locomotion']}, got {task!r}")
    out = Path(out)
    (out / "scenes").mkdir(parents=True, exist_ok=True)
    (out / "trajectories").mkdir(parents=True, exist_ok=True)
    designs = rank_designs(designs)
    rows, paths = [], {}
    if task in SCENE_TASKS:
        sim = TaskSimulator(task, backend=backend, record=RECORD_HZ)
        results = sim(designs, env, seconds=seconds, settle=settle)
        for d, r, res in zip(designs, results, sim.last_results):
            stem = f"{d.id}.{task}"
            (out / "scenes" / f"{stem}.scene.json").write_text(json.dumps(task_scene(task, d)))
            traj = ""
            if res is not None:
                save_scene_trajectory(out / "trajectories" / f"{stem}.npz", res)
                traj = f"trajectories/{stem}.npz"
            if r.object_path is not None:
                paths[d.id] = r.object_path[:, :2] / env.voxel_size
            rows.append({**r.to_dict(), "seconds": seconds, "scene": f"scenes/{stem}.scene.json", "trajectory": traj})
        summary = {"task": task, "seconds": seconds, "designs": [r["id"] for r in rows],
                   "best": max((r["score"] for r in rows), default=0.0)}
    else:
        scores, doc, res = collective_evaluation(designs, env, seconds=seconds, settle=settle, backend=backend,
                                                 record=RECORD_HZ)
        (out / "scenes" / "collective.scene.json").write_text(json.dumps(doc))
        save_scene_trajectory(out / "trajectories" / "collective.npz", res)
        for c in res:
            if c.kind == "body":
                paths[c.id] = np.asarray(c.result.trajectory.com)[:, :2] / env.voxel_size
        debris = [(np.asarray(c.result.com_start[:2]), np.asarray(c.result.com_end[:2])) for c in res
                  if c.kind == "object"]
        rows.append({"id": "collective", "task": task, "score": scores["aggregation"], "stable": scores["stable"],
                     "error": None, "object_start": None, "object_end": None, "seconds": seconds,
                     "scene": "scenes/collective.scene.json", "trajectory": "trajectories/collective.npz"})
        summary = {**scores, "best": scores["aggregation"]}
    write_csv_atomic(out / f"{task}.csv", COLUMNS, [{k: _cell(r.get(k)) for k in COLUMNS} for r in rows])
    write_json_atomic(out / "summary.json", summary)
    plot_task(out / f"{task}.png", task, read_histories(histories), paths,
              debris if task == "aggregation" else None, env.voxel_size, summary)
    return summary


def _cell(v):
    if isinstance(v, (list, tuple)):
        return " ".join(f"{x:.6g}" for x in v)
    if isinstance(v, float):
        return f"{v:.6g}"
    return "" if v is None else v


def plot_task(path: Path, task: str, histories: dict, paths: dict, debris, voxel: float, summary: dict) -> Path:
    """Left: each run's champion score over generations; right: the object's
    path in voxel lengths (S10.1-S10.3) or the debris before (grey) and after
    (yellow) with the bodies' paths (S10.4)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5))
    for run, h in sorted(histories.items()):
        if h:
            g, s = zip(*h)
            a.plot(g, s, lw=1.5, label=run)
    a.set_xlabel("generation")
    a.set_ylabel("champion displacement (m), evolved for locomotion" if task == "aggregation"
                 else f"champion {task} score (m)")
    a.set_title("champion score over generations" if histories else "no run histories given")
    if histories:
        a.legend(fontsize=7)
    if debris is not None:
        st = np.array([d[0] for d in debris]) / voxel
        en = np.array([d[1] for d in debris]) / voxel
        b.scatter(st[:, 0], st[:, 1], s=6, c="0.75", label="debris at start")
        b.scatter(en[:, 0], en[:, 1], s=6, c="gold", label="debris at end")
    for name, xy in sorted(paths.items()):      # run order, as the histories (same colours)
        b.plot(xy[:, 0], xy[:, 1], lw=1.2, label=name)
        b.plot(xy[-1, 0], xy[-1, 1], "o", ms=3, color=b.lines[-1].get_color())
    b.set_aspect("equal", adjustable="datalim")
    b.set_xlabel("x (voxel lengths)")
    b.set_ylabel("y (voxel lengths)")
    what = {"manipulation": "object", "transport": "pill", "expulsion": "projectile"}.get(task, "bodies")
    b.set_title(f"{what} path, {summary.get('seconds', 0):g} s; best score {summary.get('best', 0):.3g}")
    b.legend(fontsize=7)
    fig.suptitle(f"task {task} (thesis S10, docs/tasks.md)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
