"""``xenoloop task``: replay a cycle's champions in their S10 task's scene
(thesis S10.1-S10.4; docs/tasks.md).

``xenoloop task [--task manipulation|transport|expulsion|aggregation] --out DIR
[--config FILE] [--settings JSON] [--env ENV] [--seconds S] [--settle S]
[--history RUN/history.csv ...] DESIGN_OR_DIR...`` writes ``DIR/{task}.csv`` (each champion's score, stable,
error, the object's start and end), ``DIR/scenes/*.scene.json`` (rerun any
of them with ``xenoloop simulate``), ``DIR/trajectories/*.npz`` (every
component, 10 frames/s), ``DIR/{task}.png`` (score over generations from
the histories; the object's path) and ``DIR/summary.json``. For
aggregation the five fastest champions (cycled when fewer) are simulated
together amid the 15x15 debris lattice (S10.4) and scored by the
aggregation measure. The task, evaluation and settle times and the
environment come as every stage's settings do (docs/settings.md): the
generator section's ``task``, ``task_seconds`` (``--seconds``) and ``settle``
and the top-level ``environment``, layered defaults < ``--config`` <
``--settings`` < flags; ``task_seconds`` null (the default) is the thesis's
evaluation time of the task, whatever the generator's own ``seconds``.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from pipeline import settings as _settings
from pipeline.design import load_design
from pipeline.evolve.config import IGNORE, OPTIONS, SHARED
from pipeline.sim import load_environment
from pipeline.tasks import TASKS
from pipeline.tasks.evaluate import task_seconds
from pipeline.tasks.report import replay

log = logging.getLogger("xenoloop.tasks")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("task", help="replay champions in their S10 task's scene; scores, scenes, figure",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("designs", nargs="+", type=Path, help="design files or folders of *.design.json")
    p.add_argument("--task", default=None, choices=[t for t in TASKS if t != "locomotion"],
                   help="the S10 task (default: the settings' generator.task)")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--env", default=None, help="land | water | ENV.yaml (default: the settings', else water)")
    p.add_argument("--seconds", type=float, default=None,
                   help="evaluation time (s); default the settings' generator.task_seconds, else the thesis's")
    p.add_argument("--settle", type=float, default=None,
                   help="settle time (s); default the settings' generator.settle, else the environment's")
    _settings.add_arguments(p, "generator: section (task, task_seconds, settle)")
    p.add_argument("--history", type=Path, nargs="*", default=[], help="runs' history.csv for the score plot")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    files = []
    for p in args.designs:
        files += sorted(p.glob("*.design.json")) if p.is_dir() else [p]
    if not files:
        log.error("xenoloop task: no design files in %s", ", ".join(map(str, args.designs)))
        return 1
    st = _settings.Settings.layered(
        "generator", OPTIONS, shared=SHARED, ignore=IGNORE, config=args.config, settings=args.settings,
        flags={"task": args.task, "task_seconds": args.seconds, "settle": args.settle, "environment": args.env})
    task = st.values["task"]
    if task == "locomotion":
        log.error("xenoloop task: no S10 task given (--task, or generator.task in the settings)")
        return 2
    seconds = task_seconds(task, st.values["task_seconds"])
    designs = [load_design(f) for f in files]
    env = load_environment(st.values["environment"])
    s = replay(task, designs, env, args.out, seconds, st.values["settle"], histories=args.history)
    log.info("task %s: %d design(s), best score %.4g -> %s", task, len(designs), s["best"],
             Path(args.out) / f"{task}.csv")
    return 0
