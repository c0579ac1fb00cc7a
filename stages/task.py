"""``xenoloop task``: replay a cycle's champions in their S10 task's scene
(thesis S10.1-S10.4; docs/tasks.md).

``xenoloop task --task manipulation|transport|expulsion|aggregation --out DIR
[--env ENV] [--seconds S] [--settle S] [--history RUN/history.csv ...]
DESIGN_OR_DIR...`` writes ``DIR/{task}.csv`` (each champion's score, stable,
error, the object's start and end), ``DIR/scenes/*.scene.json`` (rerun any
of them with ``xenoloop simulate``), ``DIR/trajectories/*.npz`` (every
component, 10 frames/s), ``DIR/{task}.png`` (score over generations from
the histories; the object's path) and ``DIR/summary.json``. For
aggregation the five fastest champions (cycled when fewer) are simulated
together amid the 15x15 debris lattice (S10.4) and scored by the
aggregation measure. ``--seconds`` defaults to the thesis's evaluation time
of the task.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from pipeline.design import load_design
from pipeline.sim import load_environment
from pipeline.tasks import TASKS
from pipeline.tasks.evaluate import PAPER_SECONDS
from pipeline.tasks.report import replay

log = logging.getLogger("xenoloop.tasks")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("task", help="replay champions in their S10 task's scene; scores, scenes, figure",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("designs", nargs="+", type=Path, help="design files or folders of *.design.json")
    p.add_argument("--task", required=True, choices=[t for t in TASKS if t != "locomotion"])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--env", default="water", help="land | water | ENV.yaml")
    p.add_argument("--seconds", type=float, default=None, help="evaluation time (s); default the thesis's")
    p.add_argument("--settle", type=float, default=None, help="settle time (s); default the environment's")
    p.add_argument("--history", type=Path, nargs="*", default=[], help="runs' history.csv for the score plot")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    files = []
    for p in args.designs:
        files += sorted(p.glob("*.design.json")) if p.is_dir() else [p]
    if not files:
        log.error("xenoloop task: no design files in %s", ", ".join(map(str, args.designs)))
        return 1
    designs = [load_design(f) for f in files]
    env = load_environment(args.env)
    seconds = PAPER_SECONDS[args.task] if args.seconds is None else args.seconds
    s = replay(args.task, designs, env, args.out, seconds, args.settle, histories=args.history)
    log.info("task %s: %d design(s), best score %.4g -> %s", args.task, len(designs), s["best"],
             Path(args.out) / f"{args.task}.csv")
    return 0
