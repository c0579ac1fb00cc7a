"""``xenoloop evolve``: one independent evolutionary trial (thesis S4, S5.1),
and ``xenoloop champions``: gather run champions for the robustness filter.
(``xenoloop upscale`` lives in ``stages/upscale.py``.)

Each command's ``--help`` text is its own (``EVOLVE_HELP``,
``CHAMPIONS_HELP`` below).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from pipeline import settings as _settings
from pipeline.evolve.champions import gather_champions
from pipeline.evolve.config import IGNORE, OPTIONS, SHARED, applied_records, config_of, generator_keys
from pipeline.tasks import SCENE_TASKS, TASKS
from pipeline.settings import ENVIRONMENT
from pipeline.evolve.run import load_warm_start, run_evolution
from pipeline.sim import load_environment

log = logging.getLogger("xenoloop.evolve")

EVOLVE_HELP = """\
One independent evolutionary trial (thesis S4, S5.1).

``xenoloop evolve --seed N --out DIR [--config FILE] [--generations G]
[--population P] [--env land|water|ENV.yaml] [--seconds S] [--cycle C]
[--constraints constraints.yaml]`` evolves CPPN genomes with AFPO and writes
``DIR/champion.design.json`` (genome in ``extra.genome``; provenance cycle,
run = seed, seed, generation, fitness, config), ``DIR/history.csv``,
``DIR/fitness.png`` and ``DIR/checkpoint/checkpoint.json`` (every
``checkpoint_every`` generations). Killed and started again with the same
arguments it resumes; started with a larger ``--generations`` it continues;
either way the result equals an uninterrupted run.

``generator.algorithm: pgpe | pgpe-restart`` runs the policy-gradient
baseline instead (S5.5, Fig. S16; ``pipeline/evolve/pgpe_run.py``): same
outputs, a direct design (no genome) and ``checkpoint/pgpe.json``.

Settings (docs/settings.md): the ``generator:`` section, the top-level
``environment`` and the ``build_filter:`` thresholds the build constraints
are judged with; lowest first: defaults (the paper's,
``pipeline/evolve/config.py``) < ``--config`` file < ``--settings`` JSON
document (the workflow's) < constraints (``--constraints``) < command-line
flags.
"""

CHAMPIONS_HELP = """\
Gather the champions of finished evolutionary runs (thesis S5.1) for the
robustness filter (S7.1).

``xenoloop champions --cycle N --out DIR [--env ENV] RUN_DIR...`` copies each
run's champion to ``DIR/designs/{id}.design.json`` and writes
``DIR/champions.csv``: its score (``displacement_eval`` over the generator's
``eval_seconds``) beside its displacement when simulated again for the
paper's evaluation time (``displacement_paper`` over ``paper_seconds``:
the environment's default, 10 s, S5.2), all champions in one batch, so a
short quick evaluation that does not carry over shows. ``--paper-seconds 0``
skips that. In a scene task's cycle (the settings' ``generator.task``:
manipulation, transport, expulsion; thesis S10.1-S10.3) the re-simulation
is in the task's scene, scored by the task (``task`` column), over
``generator.task_seconds`` (null: the thesis's time for the task, S10.1:
30 s). A run whose champion is missing or malformed is reported and
skipped; the exit status is then 1.
"""

def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("evolve", help="run one AFPO trial over CPPN genomes (S4, S5.1)",
                       description=EVOLVE_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seed", type=int, required=True,
                   help="run number r (S5.1); its random seed is generator.base_seed + r in cycle 1, "
                        "and one drawn from (base_seed + r, cycle) in a later cycle")
    p.add_argument("--out", type=Path, required=True, help="run directory")
    _settings.add_arguments(p, "generator: section, environment and build_filter:")
    p.add_argument("--generations", type=int, default=None)
    p.add_argument("--population", type=int, default=None)
    p.add_argument("--env", default=None, help="land | water | ENV.yaml")
    p.add_argument("--seconds", type=float, default=None, help="evaluation time (s)")
    p.add_argument("--cycle", type=int, default=None, help="design-manufacture cycle (provenance)")
    p.add_argument("--constraints", type=Path, default=None, help="constraints.yaml from the transfer stage")
    p.add_argument("--warm-start", type=Path, nargs="+", default=None,
                   help="an earlier cycle's champion designs (files or folders) that open the first "
                        "population (used when generator.warm_start is true)")
    p.set_defaults(func=main)

    c = sub.add_parser("champions", help="gather run champions into champions.csv + designs/",
                       description=CHAMPIONS_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    c.add_argument("runs", nargs="+", type=Path, help="run directories (or champion.design.json files)")
    c.add_argument("--out", type=Path, required=True, help="champions directory")
    c.add_argument("--cycle", type=int, default=None)
    c.add_argument("--env", default=None, help="land | water | ENV.yaml for the re-simulation "
                                              f"(default: the settings' environment, else {ENVIRONMENT['environment'].default})")
    _settings.add_arguments(c, "top-level environment, generator.task and generator.task_seconds")
    c.add_argument("--paper-seconds", type=float, default=None,
                   help="evaluation time (s) of the re-simulation; default the environment's (10 s, S5.2), in a "
                        "scene task's cycle generator.task_seconds, else the thesis's for the task; 0 skips it")
    c.add_argument("--task", default=None, choices=TASKS,
                   help="the generator's task (default: the settings' generator.task, else locomotion)")
    c.set_defaults(func=main_champions)


def resolve_config(args: argparse.Namespace):
    """defaults < --config < --settings < --constraints < flags (pipeline/settings.py)."""
    s = _settings.Settings.layered(
        "generator", OPTIONS, shared=SHARED, ignore=IGNORE, config=args.config, settings=args.settings,
        constraints=args.constraints,
        flags={"generations": args.generations, "population": args.population, "environment": args.env,
               "seconds": args.seconds, "cycle": args.cycle})
    applied = applied_records(s)
    for a in applied:
        log.info("%s", a.log_line())
    return config_of(s, str(args.constraints) if args.constraints else None), applied


def main(args: argparse.Namespace) -> int:
    cfg, applied = resolve_config(args)
    env = load_environment(cfg.environment)
    from pipeline.evolve.afpo import run_seed

    log.info("evolve run %d (cycle %d, seed %d) -> %s: %d generations x population %d, env %s, %.2f s evaluation",
             args.seed, cfg.cycle, run_seed(args.seed, cfg.cycle, cfg.base_seed), args.out, cfg.generations,
             cfg.population, env.name, cfg.seconds)
    if cfg.build_constraints:
        log.info("build constraints %s (%s; build filter rules of S7.2)", ", ".join(cfg.build_constraints),
                 cfg.build_mode)
    extra = {}
    if applied:
        extra["constraints"] = [{"id": a.id, "key": a.key, "value": a.value, "status": a.status}
                                for a in applied]
    warm = []
    if cfg.warm_start and args.warm_start:
        warm = load_warm_start(args.warm_start, cfg)
        log.info("warm start: %d champion genome(s) from %s", len(warm), ", ".join(map(str, args.warm_start)))
        extra["warm_start"] = [str(p) for p in args.warm_start]
    elif args.warm_start:
        log.info("--warm-start given but generator.warm_start is false: starting from random individuals")
    res = run_evolution(cfg, args.seed, args.out, env=env, provenance_extra=extra, warm_start=warm)
    log.info("run %d: champion %s fitness %.5f (generation %d) -> %s", args.seed, res.champion.id,
             res.champion.provenance["fitness"], res.champion.provenance["generation"],
             Path(args.out) / "champion.design.json")
    return 0


#: the generator keys ``xenoloop champions`` reads (its other keys are the generator's)
CHAMPION_KEYS, CHAMPION_IGNORE = generator_keys("task", "task_seconds")


def main_champions(args: argparse.Namespace) -> int:
    s = _settings.Settings.layered(
        "", {}, shared={**ENVIRONMENT, **CHAMPION_KEYS}, ignore=CHAMPION_IGNORE,
        config=getattr(args, "config", None), settings=getattr(args, "settings", None),
        flags={"environment": args.env, "generator.task": getattr(args, "task", None)})
    task = s.values["generator.task"]
    seconds = args.paper_seconds
    if seconds is None and task in SCENE_TASKS:
        seconds = s.values["generator.task_seconds"]
    return gather_champions(args.runs, args.out, cycle=args.cycle, env=s.values["environment"],
                            paper_seconds=seconds, task=task)


if __name__ == "__main__":  # `python -m stages.evolve evolve ...`: same commands, without the other stages' imports
    import sys

    _parser = argparse.ArgumentParser(prog="python -m stages.evolve")
    register(_parser.add_subparsers(dest="command"))
    _args = _parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    sys.exit(_args.func(_args))
