"""``xenoloop robustness``: the robustness filter (thesis S7.1, Fig. S4A).

    xenoloop robustness DESIGN.json|DIR ... --out robustness.csv
        [--copies 20] [--sigma 0.4pi] [--env water] [--seconds S]

Each design gets ``--copies`` noisy copies (seeds 1..copies) whose
contractile voxels' phase offsets get N(0, sigma^2) noise (clipped to
[-pi/2, pi/2]); all copies of all designs and each design without noise run
as one simulator batch. Designs are ranked by the median noisy score
(see :mod:`pipeline.filters.robustness` for the seeding rule): the planar
displacement (S5.2) for locomotion, and for a scene task (``generator.task:
manipulation | transport | expulsion``, thesis S10.1-S10.3) each copy's
score in the task's scene, so the design handed to the lab is the most
robust at its task (aggregation evolves for locomotion, S10.4, and is
ranked by it). ``--seconds`` null: the environment's evaluation time for
locomotion, the thesis's time for a scene task (S10.1: 30 s).

Writes
  --out        one row per design, rank order (errors last): id, run, rank,
               median, mean, std, min, max, noise_free (metres: the
               score of ``task``), stable_copies, copies, sigma, seed_mode,
               seconds, task (locomotion or the scene task ranked by),
               file, error
  --plot       score distribution per design (Fig. 7.2I style); default: the
               --out path with .png
  --copies-out every noisy copy's score (id, seed, displacement, stable);
               default: <out stem>_copies.csv

Settings (docs/settings.md): the ``robustness:`` section, the generator's
``task`` and the top-level ``environment``, lowest first: defaults (``pipeline/filters/settings.py``,
the paper's) < ``--config FILE`` < ``--settings JSON`` (the workflow's) <
flags.

A design file that fails to load gets a row with ``error`` (file and field)
and no rank; the others are still ranked. Exit status 0 when at least one
design was ranked, 1 when none could be.
"""

from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path

from pipeline import settings as _settings
from pipeline.filters.inputs import load_slots
from pipeline.filters.robustness import SEED_MODES, evaluate_robustness
from pipeline.filters.robustness_table import COLUMNS, COPY_COLUMNS, robustness_rows
from pipeline.evolve.config import generator_keys
from pipeline.tasks import TASKS
from pipeline.filters.settings import ROBUSTNESS_OPTIONS, RobustnessSection
from pipeline.io import write_csv_atomic

log = logging.getLogger("xenoloop.robustness")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robustness", help="robustness filter: rank designs under phase noise (S7.1)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("designs", nargs="+", type=Path,
                   help="*.design.json files or directories holding them")
    p.add_argument("--out", type=Path, required=True, help="robustness CSV to write")
    p.add_argument("--plot", type=Path, default=None, help="score distribution PNG (default: OUT.png)")
    p.add_argument("--copies-out", type=Path, default=None,
                   help="per-copy scores CSV (default: OUT_copies.csv)")
    d = {k: o.default for k, o in ROBUSTNESS_OPTIONS.items()}
    p.add_argument("--copies", type=int, default=None, help=f"noisy copies per design ({d['copies']})")
    p.add_argument("--sigma", default=None,
                   help="noise standard deviation in rad: a number or e.g. 0.4pi, pi/4 (0.4pi)")
    p.add_argument("--seed-mode", choices=SEED_MODES, default=None,
                   help="common: copy k uses seed k for every design (paper, default); design: seed from (k, id)")
    p.add_argument("--first-seed", type=int, default=None, help=f"seed of the first copy ({d['first_seed']})")
    p.add_argument("--clip", action=argparse.BooleanOptionalAction, default=None,
                   help="clip noisy phases to the phase range (default on)")
    p.add_argument("--phase-min", default=None,
                   help="lower bound of valid phase offsets, rad (default -pi/2; write --phase-min=-X)")
    p.add_argument("--phase-max", default=None, help="upper bound of valid phase offsets, rad (pi/2)")
    p.add_argument("--env", default=None, help="land | water | ENV.yaml/json (default: the settings', else water)")
    p.add_argument("--seconds", type=float, default=None, help="evaluation time (s; env default)")
    p.add_argument("--settle", type=float, default=None, help="settle time (s; env default)")
    p.add_argument("--task", default=None, choices=TASKS, help="the generator's task whose score ranks the designs "
                   "(default: the settings' generator.task, else locomotion)")
    _settings.add_arguments(p, "robustness: section, generator.task and environment")
    p.set_defaults(func=main)


#: the generator key read here (its other keys are the generator's)
GENERATOR, GENERATOR_IGNORE = generator_keys("task")


def resolve_settings(args: argparse.Namespace) -> _settings.Settings:
    """defaults < --config < --settings < flags (pipeline/settings.py)."""
    return _settings.Settings.layered(
        "robustness", ROBUSTNESS_OPTIONS, shared={**_settings.ENVIRONMENT, **GENERATOR},
        ignore=GENERATOR_IGNORE, config=args.config, settings=args.settings,
        flags={**{n: getattr(args, n) for n in ROBUSTNESS_OPTIONS}, "environment": args.env,
               "generator.task": getattr(args, "task", None)})


def main(args: argparse.Namespace) -> int:
    from pipeline.sim import load_environment
    from pipeline.tasks.evaluate import scored_task, simulator_for, task_seconds

    s = resolve_settings(args)
    sec = RobustnessSection(**s.section_values("robustness"))
    cfg = sec.config()
    env = load_environment(s.values["environment"])
    task = scored_task(s.values["generator.task"])
    if task == "locomotion":
        seconds = sec.seconds if sec.seconds is not None else env.eval_time
    else:
        seconds = task_seconds(task, sec.seconds)
    log.info("ranking by %s (generator.task %s) over %.3g s", task, s.values["generator.task"], seconds)
    slots = load_slots(args.designs)
    for s in slots:
        log.info("read %s%s", s.path, "" if s.ok else f" (error: {s.error})")
    good = [s for s in slots if s.ok]
    scores = evaluate_robustness([s.design for s in good], cfg, env, seconds=seconds, settle=sec.settle,
                                 simulate_fn=simulator_for(task))
    ranked, by_slot, rows, copy_rows = robustness_rows(slots, good, scores, cfg, seconds, task)

    write_csv_atomic(args.out, COLUMNS, rows)
    copies_out = args.copies_out or args.out.with_name(args.out.stem + "_copies.csv")
    write_csv_atomic(copies_out, COPY_COLUMNS, copy_rows)
    plot = args.plot or args.out.with_suffix(".png")
    from pipeline.filters.figures import plot_robustness
    plot_robustness([(s.design, by_slot[id(s)]) for s in ranked], plot,
                    sigma=cfg.sigma, copies=cfg.copies, seconds=seconds, task=task)
    log.info("wrote %s, %s, %s (%d ranked, %d errors; sigma = %.4f rad = %.3f pi)",
             args.out, copies_out, plot, len(good), len(slots) - len(good), cfg.sigma,
             cfg.sigma / math.pi)
    return 0 if good else 1
