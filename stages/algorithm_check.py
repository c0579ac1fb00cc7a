"""``xenoloop algorithm-check``: does AFPO find the optimum where it is known?
(thesis S5.4, Fig. S17A).

In a tiny workspace (2x2x2 by default: 3^8 = 6561 bodies) every design can
be simulated, so the optimum for a fixed random actuation pattern is known.
For each pattern (per-cell phase offsets U(-pi/2, pi/2) drawn with
``seed = pattern``) this command

1. enumerates all 3^n bodies, reduces each to its design (largest
   face-connected component, S2), keeps the distinct designs with at least
   one contractile voxel and simulates them in big batches;
2. runs AFPO (S5.1) with a direct per-cell encoding (as the published
   Algorithm_Analysis_EA.py does: objectives performance max and age min,
   population 50, one random injection) until it evaluates a design with the
   optimal score or spends ``--budget`` evaluations. The simulator is
   deterministic, so an evaluation during the search is a look-up of the
   enumerated score (identical to re-simulating);
3. reports, per pattern, the optimum design and score, whether AFPO found
   it and after how many evaluations. The paper: all five 2x2x2 optima found
   within 9129 evaluations (179 generations).

Outputs in ``--out``: ``summary.json``, ``curves.csv`` (evaluations, best
score so far relative to the optimum, per pattern), ``algorithm_check.png``
(mean relative performance vs evaluations, Fig. S17A style) and
``enumeration.npz`` (every design's score per pattern).

Cost: the full check (2x2x2, 5 patterns, 10 s) simulates ~5300 designs x 5
patterns x ~5.7 voxels x 3437 steps = 5e8 voxel-steps (minutes to tens of
minutes); ``--seconds`` shortens the evaluation for quick looks.
"""

from __future__ import annotations

import argparse
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.design import CONTRACTILE, EMPTY, Design
from pipeline.encoding.genotype import DirectEncoding, Validity
from pipeline.evolve import afpo
from pipeline.io import atomic_path, write_csv_atomic, write_json_atomic
from pipeline.lattice import largest_component
from pipeline.sim import load_environment, simulate

log = logging.getLogger("xenoloop.algorithm_check")
PAPER_EVALUATIONS = {(2, 2, 2): 9129, (3, 2, 2): 4284, (3, 3, 2): 113628}  # S5.4


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("algorithm-check", help="enumerate a tiny workspace and check AFPO finds the optimum (S5.4)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--workspace", type=int, nargs=3, default=[2, 2, 2], metavar=("X", "Y", "Z"))
    p.add_argument("--patterns", type=int, nargs="+", default=[1, 2, 3, 4, 5],
                   help="actuation patterns = phase seeds (default 1..5)")
    p.add_argument("--budget", type=int, default=20000, help="AFPO evaluations per pattern (default 20000)")
    p.add_argument("--population", type=int, default=50)
    p.add_argument("--seed", type=int, default=1, help="AFPO seed (default 1)")
    p.add_argument("--env", default="water")
    p.add_argument("--seconds", type=float, default=None, help="evaluation time (s); default the env's (10)")
    p.add_argument("--settle", type=float, default=None, help="settle time (s); default the env's (1)")
    p.add_argument("--out", type=Path, required=True)
    p.set_defaults(func=main)


def pattern_phases(shape: tuple[int, int, int], pattern: int) -> np.ndarray:
    """The fixed random actuation pattern: U(-pi/2, pi/2) per cell, seed = pattern."""
    return np.random.default_rng(int(pattern)).uniform(-math.pi / 2, math.pi / 2, size=shape)


def enumerate_designs(shape: tuple[int, int, int], min_contractile: int = 1) -> np.ndarray:
    """All distinct designs of the workspace: every body of 3^n reduced to
    its largest face-connected component, with >= ``min_contractile``
    contractile voxels, in order of first appearance. (D, X, Y, Z) int8."""
    n = int(np.prod(shape))
    if n > 14:
        raise ValueError(f"workspace {shape} has 3^{n} bodies: too many to enumerate")
    codes = np.arange(3 ** n)
    cells = ((codes[:, None] // 3 ** np.arange(n)) % 3).astype(np.int8).reshape(-1, *shape)
    seen: dict[bytes, np.ndarray] = {}
    for b in cells:
        m = b > 0
        if not m.any():
            continue
        d = np.where(largest_component(m), b, EMPTY).astype(np.int8)
        if int(np.count_nonzero(d == CONTRACTILE)) >= min_contractile:
            seen.setdefault(d.tobytes(), d)
    return np.stack(list(seen.values()))


def score_designs(bodies: np.ndarray, phase: np.ndarray, env, seconds, settle, simulate_fn=simulate) -> np.ndarray:
    designs = [Design(id=f"e{i}", body=b, phase=phase) for i, b in enumerate(bodies)]
    res = simulate_fn(designs, env, seconds=seconds, settle=settle)
    return np.array([float(r.displacement) if (r.stable and np.isfinite(r.displacement)) else 0.0 for r in res])


@dataclass
class SearchResult:
    found: bool
    evaluations_needed: int | None
    best: float
    curve: list[tuple[int, float]]       # (evaluations so far, best score so far) per generation
    generations: int


def afpo_search(table: dict[bytes, float], phase: np.ndarray, optimum: float, budget: int, seed: int,
                population: int = 50, tol: float = 1e-12) -> SearchResult:
    """AFPO (S5.1) with a direct encoding; evaluation = enumerated score."""
    enc = DirectEncoding(phase=phase, validity=Validity(min_fill=0.0, min_contractile=1))
    params = afpo.Params(population_size=population, n_random=1,
                         objectives=(afpo.Objective("displacement", "max"), afpo.Objective("age", "min")))
    state = afpo.init(params)
    evals, best, needed = 0, -np.inf, None
    curve: list[tuple[int, float]] = []
    gen = 0
    while evals < budget:
        rng = afpo.generation_rng(seed, gen)
        cands, state = afpo.ask(rng, state, params, enc)
        scores = []
        for c in cands:
            ph = enc.express(c.genotype)
            body, valid = ph.body, enc.invalid_reason(ph) is None
            s = table.get(body.tobytes(), 0.0) if valid else 0.0
            if valid and evals < budget:
                evals += 1
                if s > best:
                    best = s
                if needed is None and s >= optimum - tol:
                    needed = evals
            scores.append(afpo.Score(s, int(np.count_nonzero(body)),
                                     int(np.count_nonzero(body == CONTRACTILE)), valid))
        state, _ = afpo.tell(rng, cands, scores, state, params)
        curve.append((evals, float(best)))
        gen += 1
        if needed is not None:
            break
    return SearchResult(needed is not None, needed, float(best), curve, gen)


def run_check(shape, patterns, budget, out: Path, env_name="water", seconds=None, settle=None,
              population=50, seed=1, simulate_fn=simulate) -> dict:
    shape = tuple(int(s) for s in shape)
    env = load_environment(env_name)
    t0 = time.perf_counter()
    bodies = enumerate_designs(shape)
    log.info("workspace %s: %d bodies -> %d distinct designs with a contractile voxel",
             shape, 3 ** int(np.prod(shape)), len(bodies))
    per, curves, all_scores = [], [], {}
    for p in patterns:
        phase = pattern_phases(shape, p)
        t = time.perf_counter()
        scores = score_designs(bodies, phase, env, seconds, settle, simulate_fn)
        all_scores[f"pattern{p}"] = scores
        k = int(np.argmax(scores))
        opt = float(scores[k])
        table = {b.tobytes(): float(s) for b, s in zip(bodies, scores)}
        res = afpo_search(table, phase, opt, budget, seed, population)
        log.info("pattern %d: optimum %.6g m (%d voxels) enumerated in %.1f s; AFPO %s%s", p, opt,
                 int(np.count_nonzero(bodies[k])), time.perf_counter() - t,
                 "found it after " if res.found else "did not find it within ",
                 f"{res.evaluations_needed} evaluations" if res.found else f"{budget} evaluations")
        per.append({"pattern": p, "optimum_score": opt, "optimum_body": bodies[k].astype(int).tolist(),
                    "optimum_n_voxels": int(np.count_nonzero(bodies[k])),
                    "n_optimal_designs": int(np.sum(scores >= opt - 1e-12)),
                    "found": res.found, "evaluations_needed": res.evaluations_needed,
                    "best_found": res.best, "generations": res.generations})
        for e, b in res.curve:
            curves.append({"pattern": p, "evaluations": e, "best": b, "relative": b / opt if opt > 0 else 1.0})
    found = [r for r in per if r["found"]]
    summary = {
        "workspace": list(shape), "n_bodies": 3 ** int(np.prod(shape)), "n_designs": int(len(bodies)),
        "patterns": per, "found": len(found), "of": len(per),
        "max_evaluations_needed": max((r["evaluations_needed"] for r in found), default=None),
        "paper_evaluations": PAPER_EVALUATIONS.get(shape),
        "budget": budget, "population": population, "afpo_seed": seed, "environment": env.name,
        "seconds": seconds if seconds is not None else env.eval_time,
        "settle": settle if settle is not None else env.settle_time,
        "wall_seconds": round(time.perf_counter() - t0, 2),
    }
    out.mkdir(parents=True, exist_ok=True)
    write_csv_atomic(out / "curves.csv", ["pattern", "evaluations", "best", "relative"], curves)
    with atomic_path(out / "enumeration.npz", suffix=".npz") as tmp:
        np.savez_compressed(tmp, bodies=bodies, **all_scores)
    plot_curves(out / "algorithm_check.png", curves, per, summary)
    write_json_atomic(out / "summary.json", summary, indent=1)
    return summary


def plot_curves(path: Path, curves: list[dict], per: list[dict], summary: dict) -> None:
    """Mean best-so-far performance relative to the optimum vs evaluations
    (Fig. S17A, EA curve), with each pattern as a thin line."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=100)
    grid = np.unique([c["evaluations"] for c in curves]) if curves else np.array([0])
    rel = []
    for r in per:
        pts = [(c["evaluations"], c["relative"]) for c in curves if c["pattern"] == r["pattern"]]
        e, v = np.array(pts).T if pts else (np.array([0]), np.array([0.0]))
        ax.step(e, v, where="post", lw=0.8, alpha=0.6, label=f"pattern {r['pattern']}")
        idx = np.searchsorted(e, grid, side="right") - 1
        rel.append(np.where(idx >= 0, v[np.clip(idx, 0, None)], 0.0))
    if rel:
        ax.step(grid, np.mean(rel, axis=0), where="post", color="tab:green", lw=2.2, label="mean (AFPO)")
    if summary.get("paper_evaluations"):
        ax.axvline(summary["paper_evaluations"], color="k", ls=":", lw=1,
                   label=f"paper: all found by {summary['paper_evaluations']}")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best performance / optimum")
    ws = "x".join(str(s) for s in summary["workspace"])
    ax.set_title(f"S5.4 algorithm check, {ws}: {summary['found']}/{summary['of']} optima found")
    ax.set_ylim(0, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def main(args: argparse.Namespace) -> int:
    if args.budget < 1:
        raise ValueError(f"--budget must be >= 1, got {args.budget}")
    if args.population < 2:
        raise ValueError(f"--population must be >= 2, got {args.population}")
    if any(s < 1 for s in args.workspace):
        raise ValueError(f"--workspace must be positive, got {args.workspace}")
    s = run_check(args.workspace, args.patterns, args.budget, args.out, args.env, args.seconds, args.settle,
                  args.population, args.seed)
    log.info("%d/%d optima found; max evaluations needed %s (paper %s) -> %s", s["found"], s["of"],
             s["max_evaluations_needed"], s["paper_evaluations"], args.out / "summary.json")
    return 0
