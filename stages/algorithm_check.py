"""``xenoloop algorithm-check``: do AFPO and the policy-gradient baseline
find the optimum where it is known? (thesis S5.4, S5.5, Fig. S17).

In a tiny workspace (2x2x2 by default: 3^8 = 6561 bodies) every design can
be simulated, so the optimum for a fixed random actuation pattern is known.
For each workspace and pattern (per-cell phase offsets U(-pi/2, pi/2) drawn
with ``seed = pattern``) this command

1. enumerates all 3^n bodies, reduces each to its design (largest
   face-connected component, S2), keeps the distinct designs with at least
   one contractile voxel and simulates them in big batches;
2. runs every algorithm of ``--algorithms`` on the same pattern with the
   same ``--budget`` of evaluations and the same seed, until it evaluates a
   design with the optimal score or spends the budget:

   ``afpo``          AFPO (S5.1) with a direct per-cell encoding, as the
                     published Algorithm_Analysis_EA.py (objectives
                     performance max and age min, population 50, one random
                     injection);
   ``pgpe``          PGPE + Adam on the ternary threshold policy (S5.5,
                     ``pipeline.evolve.pgpe``; population 50);
   ``pgpe-restart``  the same, restarted every 1000 evaluations (SGDre).

   The simulator is deterministic, so an evaluation during the search is a
   look-up of the enumerated score (identical to re-simulating). Only valid
   designs (a contractile voxel in the largest component) count as
   evaluations, for every algorithm alike;
3. reports, per workspace, how many patterns each algorithm solved and
   after how many evaluations, beside the thesis's numbers (``PAPER``): in
   2x2x2 AFPO 5/5 within 9129 evaluations, PGPE 2/5 and with restarts 4/5
   in 10,000; in 3x2x2 AFPO 5/5 within 4284, PGPE 0/5 and 1/5; in 3x3x2
   AFPO 5/5 within 113,628, PGPE none in 140,000 (3x3x2 cannot be
   enumerated here: 3^18 bodies).

Outputs in ``--out``: ``summary.json``; ``table_s17.csv`` and
``table_s17.md`` (found per workspace and algorithm, beside the paper);
``curves.csv`` (workspace, algorithm, pattern, evaluations, best score so far
and relative to the optimum); ``algorithm_check.png`` (Fig. S17: mean
performance relative to the optimum vs evaluations with bootstrapped 68 %
intervals of the mean over patterns, one panel per workspace);
``enumeration_<X>x<Y>x<Z>.npz`` (every design's score per pattern).

Cost: enumerating 2x2x2 (5 patterns, 10 s) simulates ~5300 designs x 5
patterns x ~5.7 voxels x 3437 steps = 5e8 voxel-steps (about a minute per
core on the compiled backend); 3x2x2 is ~100x that. ``--seconds`` shortens
the evaluation for quick looks.

The work is done by :mod:`pipeline.algorithm_check`; this module reads the
options and calls it.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from pipeline.algorithm_check import ALGORITHMS, run_check, table_rows
from pipeline.evolve import pgpe

log = logging.getLogger("xenoloop.algorithm_check")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("algorithm-check", help="enumerate tiny workspaces; AFPO vs PGPE vs the optimum (S5.4-5)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--workspace", type=int, nargs=3, action="append", default=None, metavar=("X", "Y", "Z"),
                   help="workspace; repeat for several panels (default 2 2 2)")
    p.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS), choices=ALGORITHMS,
                   help="algorithms to compare (default all three)")
    p.add_argument("--patterns", type=int, nargs="+", default=[1, 2, 3, 4, 5],
                   help="actuation patterns = phase seeds (default 1..5)")
    p.add_argument("--budget", type=int, default=10000,
                   help="evaluations per algorithm and pattern (default 10000, the thesis's 2x2x2 PGPE budget)")
    p.add_argument("--population", type=int, default=50, help="population of every algorithm (default 50)")
    p.add_argument("--restart-every", type=int, default=pgpe.SGDRE_RESTART_EVERY,
                   help="pgpe-restart: evaluations between restarts (default 1000)")
    p.add_argument("--seed", type=int, default=1, help="search seed of every algorithm (default 1)")
    p.add_argument("--env", default=None, help="land | water | ENV.yaml (default: the settings', else water)")
    from pipeline.settings import add_arguments
    add_arguments(p, "top-level environment")
    p.add_argument("--seconds", type=float, default=None, help="evaluation time (s); default the env's (10)")
    p.add_argument("--settle", type=float, default=None, help="settle time (s); default the env's (1)")
    p.add_argument("--cache", type=Path, default=None,
                   help="directory of enumerated scores to reuse (per workspace, pattern and settings)")
    p.add_argument("--out", type=Path, required=True)
    p.set_defaults(func=main)



def main(args: argparse.Namespace) -> int:
    shapes = args.workspace or [[2, 2, 2]]
    if args.budget < 1:
        raise ValueError(f"--budget must be >= 1, got {args.budget}")
    if args.population < 2:
        raise ValueError(f"--population must be >= 2, got {args.population}")
    if args.restart_every < 1:
        raise ValueError(f"--restart-every must be >= 1, got {args.restart_every}")
    for ws in shapes:
        if any(s < 1 for s in ws):
            raise ValueError(f"--workspace must be positive, got {ws}")
    from pipeline.settings import environment_of

    s = run_check(shapes, args.patterns, args.budget, args.out, environment_of(args), args.seconds, args.settle,
                  args.population, args.seed, args.algorithms, args.restart_every, cache=args.cache)
    for r in table_rows(s):
        log.info("%s %-12s %d/%d found within %d evaluations (thesis: %s)", r["workspace"], r["algorithm"],
                 r["found"], r["of"], r["budget"],
                 "-" if r["paper_found"] is None else f"{r['paper_found']}/{r['paper_of']}"
                 + (f" within {r['paper_evaluations']}" if r["paper_evaluations"] else ""))
    log.info("-> %s", args.out / "summary.json")
    return 0
