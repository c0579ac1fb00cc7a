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
from pipeline.evolve import afpo, pgpe
from pipeline.io import atomic_path, write_csv_atomic, write_json_atomic, write_text_atomic
from pipeline.lattice import largest_component
from pipeline.sim import load_environment, simulate

log = logging.getLogger("xenoloop.algorithm_check")
ALGORITHMS = ("afpo", "pgpe", "pgpe-restart")
#: the thesis's results (S5.4, S5.5): workspace -> algorithm -> (patterns
#: solved, of, within evaluations; None where the thesis gives no budget)
PAPER: dict[tuple[int, int, int], dict[str, tuple[int, int, int | None]]] = {
    (2, 2, 2): {"afpo": (5, 5, 9129), "pgpe": (2, 5, 10000), "pgpe-restart": (4, 5, 10000)},
    (3, 2, 2): {"afpo": (5, 5, 4284), "pgpe": (0, 5, None), "pgpe-restart": (1, 5, None)},
    (3, 3, 2): {"afpo": (5, 5, 113628), "pgpe": (0, 5, 140000), "pgpe-restart": (0, 5, 140000)},
}
PAPER_EVALUATIONS = {ws: v["afpo"][2] for ws, v in PAPER.items()}  # S5.4: AFPO solved all five within
#: Fig. S17's curve colours (EA green, SGD blue, SGDre orange)
COLOURS = {"afpo": "tab:green", "pgpe": "tab:blue", "pgpe-restart": "tab:orange"}
LABELS = {"afpo": "AFPO (EA)", "pgpe": "PGPE (SGD)", "pgpe-restart": "PGPE + restarts (SGDre)"}
#: the 68 % bootstrapped interval of Fig. S17 (+-1 sd for a normal mean)
INTERVAL = 0.68
N_BOOTSTRAP = 1000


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


#: designs per simulate() call while enumerating (memory bound; results do
#: not depend on it: a design scores the same alone or in a batch)
SCORE_CHUNK = 20000


def score_designs(bodies: np.ndarray, phase: np.ndarray, env, seconds, settle, simulate_fn=simulate) -> np.ndarray:
    """Every design's S5.2 performance; an unstable run scores 0."""
    out = []
    for a in range(0, len(bodies), SCORE_CHUNK):
        designs = [Design(id=f"e{i}", body=b, phase=phase) for i, b in enumerate(bodies[a:a + SCORE_CHUNK], a)]
        res = simulate_fn(designs, env, seconds=seconds, settle=settle)
        out += [float(r.displacement) if (r.stable and np.isfinite(r.displacement)) else 0.0 for r in res]
    return np.array(out)


@dataclass
class SearchResult:
    found: bool
    evaluations_needed: int | None
    best: float
    curve: list[tuple[int, float]]       # (evaluations so far, best score so far) per generation
    generations: int
    restarts: int = 0
    distinct: int = 0                    # distinct designs among the counted evaluations


class _Counter:
    """Counts valid evaluations up to the budget and notes when the optimum
    was first evaluated (the same bookkeeping for every algorithm)."""

    def __init__(self, optimum: float, budget: int, tol: float):
        self.optimum, self.budget, self.tol = optimum, budget, tol
        self.evals, self.best, self.needed = 0, -np.inf, None
        self.curve: list[tuple[int, float]] = []
        self.seen: set[bytes] = set()

    def score(self, table: dict[bytes, float], body: np.ndarray, valid: bool) -> tuple[float, bool]:
        """(score, counted)."""
        key = body.tobytes()
        s = table.get(key, 0.0) if valid else 0.0
        if not valid or self.evals >= self.budget:
            return s, False
        self.evals += 1
        self.seen.add(key)
        self.best = max(self.best, s)
        if self.needed is None and s >= self.optimum - self.tol:
            self.needed = self.evals
        return s, True

    def done(self) -> bool:
        return self.needed is not None or self.evals >= self.budget


def afpo_search(table: dict[bytes, float], phase: np.ndarray, optimum: float, budget: int, seed: int,
                population: int = 50, tol: float = 1e-12) -> SearchResult:
    """AFPO (S5.1) with a direct encoding; evaluation = enumerated score."""
    enc = DirectEncoding(phase=phase, validity=Validity(min_fill=0.0, min_contractile=1))
    params = afpo.Params(population_size=population, n_random=1,
                         objectives=(afpo.Objective("displacement", "max"), afpo.Objective("age", "min")))
    state = afpo.init(params)
    c = _Counter(optimum, budget, tol)
    gen = 0
    while not c.done():
        rng = afpo.generation_rng(seed, gen)
        cands, state = afpo.ask(rng, state, params, enc)
        scores = []
        for cand in cands:
            ph = enc.express(cand.genotype)
            body, valid = ph.body, enc.invalid_reason(ph) is None
            s, _ = c.score(table, body, valid)
            scores.append(afpo.Score(s, int(np.count_nonzero(body)),
                                     int(np.count_nonzero(body == CONTRACTILE)), valid))
        state, _ = afpo.tell(rng, cands, scores, state, params)
        c.curve.append((c.evals, float(c.best)))
        gen += 1
    return SearchResult(c.needed is not None, c.needed, float(c.best), c.curve, gen, 0, len(c.seen))


def pgpe_search(table: dict[bytes, float], shape: tuple[int, int, int], optimum: float, budget: int, seed: int,
                population: int = 50, restart_every: int | None = None, tol: float = 1e-12) -> SearchResult:
    """PGPE + Adam on the ternary threshold policy (S5.5); ``restart_every``
    evaluations: SGDre. A sample's design is its largest component (S2);
    evaluation = enumerated score, 0 for an invalid design."""
    params = pgpe.Params(population_size=population, restart_every=restart_every)
    state = pgpe.init(int(np.prod(shape)), params)
    validity = Validity(min_fill=0.0, min_contractile=1)
    c = _Counter(optimum, budget, tol)
    cache: dict[bytes, tuple[np.ndarray, bool]] = {}
    gen = 0
    while not c.done():
        x, state = pgpe.ask(pgpe.generation_rng(seed, gen), state, params)
        cells = pgpe.ternary(x, params, shape)
        scores, counted = np.zeros(len(x)), 0
        for i, cl in enumerate(cells):
            key = cl.tobytes()
            if key not in cache:
                body = cl.copy()
                if (cl > 0).any():
                    body[~largest_component(cl > 0)] = EMPTY
                cache[key] = (body, validity.check(body) is None)
            body, valid = cache[key]
            scores[i], was = c.score(table, body, valid)
            counted += was
        state, _ = pgpe.tell(x, scores, state, params, n_evaluations=counted)
        c.curve.append((c.evals, float(c.best)))
        gen += 1
    return SearchResult(c.needed is not None, c.needed, float(c.best), c.curve, gen, state.restarts, len(c.seen))


def search(algorithm: str, table: dict[bytes, float], phase: np.ndarray, optimum: float, budget: int,
           seed: int, population: int = 50, restart_every: int = pgpe.SGDRE_RESTART_EVERY) -> SearchResult:
    """One algorithm of :data:`ALGORITHMS` on one pattern."""
    if algorithm == "afpo":
        return afpo_search(table, phase, optimum, budget, seed, population)
    if algorithm == "pgpe":
        return pgpe_search(table, phase.shape, optimum, budget, seed, population, None)
    if algorithm == "pgpe-restart":
        return pgpe_search(table, phase.shape, optimum, budget, seed, population, restart_every)
    raise ValueError(f"unknown algorithm {algorithm!r}; known: {', '.join(ALGORITHMS)}")


def ws_name(shape: tuple[int, ...]) -> str:
    return "x".join(str(int(s)) for s in shape)


def cached_scores(cache: Path | None, shape: tuple[int, int, int], pattern: int, bodies: np.ndarray, env,
                  seconds, settle, simulate_fn=simulate) -> np.ndarray:
    """Enumerated scores of one pattern, read from / written to ``cache``
    (a directory; None: no cache). The file name fingerprints everything the
    scores depend on: workspace, pattern, environment, evaluation and settle
    times and the designs themselves."""
    if cache is None:
        return score_designs(bodies, pattern_phases(shape, pattern), env, seconds, settle, simulate_fn)
    import hashlib
    import json

    h = hashlib.sha256(json.dumps([env.to_dict(), seconds, settle], default=str, sort_keys=True).encode())
    h.update(bodies.tobytes())
    path = Path(cache) / f"scores_{ws_name(shape)}_p{int(pattern)}_{h.hexdigest()[:16]}.npy"
    if path.exists():
        log.info("%s pattern %d: scores read from %s", ws_name(shape), pattern, path)
        return np.load(path)
    scores = score_designs(bodies, pattern_phases(shape, pattern), env, seconds, settle, simulate_fn)
    Path(cache).mkdir(parents=True, exist_ok=True)
    with atomic_path(path, suffix=".npy") as tmp:
        np.save(tmp, scores)
    return scores


def check_workspace(shape, patterns, budget, algorithms, env, seconds=None, settle=None, population=50,
                    seed=1, restart_every=pgpe.SGDRE_RESTART_EVERY, simulate_fn=simulate,
                    cache: Path | None = None) -> tuple[dict, list[dict], dict[str, np.ndarray], np.ndarray]:
    """Enumerate one workspace and run every algorithm on every pattern.
    Returns (summary, curve rows, scores per pattern, bodies)."""
    shape = tuple(int(s) for s in shape)
    t0 = time.perf_counter()
    bodies = enumerate_designs(shape)
    log.info("workspace %s: %d bodies -> %d distinct designs with a contractile voxel",
             ws_name(shape), 3 ** int(np.prod(shape)), len(bodies))
    per, curves, all_scores = [], [], {}
    for p in patterns:
        phase = pattern_phases(shape, p)
        t = time.perf_counter()
        scores = cached_scores(cache, shape, p, bodies, env, seconds, settle, simulate_fn)
        all_scores[f"pattern{p}"] = scores
        k = int(np.argmax(scores))
        opt = float(scores[k])
        table = {b.tobytes(): float(s) for b, s in zip(bodies, scores)}
        log.info("%s pattern %d: optimum %.6g m (%d voxels), enumerated in %.1f s", ws_name(shape), p, opt,
                 int(np.count_nonzero(bodies[k])), time.perf_counter() - t)
        results = {}
        for alg in algorithms:
            res = search(alg, table, phase, opt, budget, seed, population, restart_every)
            log.info("  %-12s %s", alg, f"found it after {res.evaluations_needed} evaluations" if res.found
                     else f"did not find it within {budget} evaluations (best {res.best / opt:.3f} of optimum)")
            results[alg] = {"found": res.found, "evaluations_needed": res.evaluations_needed,
                            "best_found": res.best, "relative": res.best / opt if opt > 0 else 1.0,
                            "generations": res.generations, "restarts": res.restarts,
                            "distinct_designs": res.distinct}
            for e, b in res.curve:
                curves.append({"workspace": ws_name(shape), "algorithm": alg, "pattern": p, "evaluations": e,
                               "best": b, "relative": b / opt if opt > 0 else 1.0})
        per.append({"pattern": p, "optimum_score": opt, "optimum_body": bodies[k].astype(int).tolist(),
                    "optimum_n_voxels": int(np.count_nonzero(bodies[k])),
                    "n_optimal_designs": int(np.sum(scores >= opt - 1e-12)), "results": results})
    found = {a: sum(r["results"][a]["found"] for r in per) for a in algorithms}
    needed = {a: max((r["results"][a]["evaluations_needed"] for r in per if r["results"][a]["found"]),
                     default=None) for a in algorithms}
    paper = PAPER.get(shape, {})
    summary = {"workspace": list(shape), "n_bodies": 3 ** int(np.prod(shape)), "n_designs": int(len(bodies)),
               "patterns": per, "found": found, "of": len(per), "max_evaluations_needed": needed,
               "paper": {a: {"found": v[0], "of": v[1], "evaluations": v[2]} for a, v in paper.items()},
               "wall_seconds": round(time.perf_counter() - t0, 2)}
    return summary, curves, all_scores, bodies


def run_check(shapes, patterns, budget, out: Path, env_name="water", seconds=None, settle=None,
              population=50, seed=1, algorithms=ALGORITHMS, restart_every=pgpe.SGDRE_RESTART_EVERY,
              simulate_fn=simulate, cache: Path | None = None) -> dict:
    """The whole check over one or more workspaces (module docstring)."""
    if shapes and isinstance(shapes[0], (int, np.integer)):
        shapes = [shapes]
    algorithms = tuple(algorithms)
    for a in algorithms:
        if a not in ALGORITHMS:
            raise ValueError(f"unknown algorithm {a!r}; known: {', '.join(ALGORITHMS)}")
    if any(a.startswith("pgpe") for a in algorithms) and population % 2:
        raise ValueError(f"--population must be even for PGPE (antithetic pairs), got {population}")
    env = load_environment(env_name)
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    spaces, curves = [], []
    for shape in shapes:
        s, c, scores, bodies = check_workspace(shape, patterns, budget, algorithms, env, seconds, settle,
                                               population, seed, restart_every, simulate_fn, cache)
        spaces.append(s)
        curves += c
        with atomic_path(out / f"enumeration_{ws_name(s['workspace'])}.npz", suffix=".npz") as tmp:
            np.savez_compressed(tmp, bodies=bodies, **scores)
    summary = {
        "algorithms": list(algorithms), "workspaces": spaces, "budget": budget, "population": population,
        "seed": seed, "restart_every": restart_every, "patterns": list(patterns), "environment": env.name,
        "seconds": seconds if seconds is not None else env.eval_time,
        "settle": settle if settle is not None else env.settle_time,
        "interval": INTERVAL, "n_bootstrap": N_BOOTSTRAP,
        "wall_seconds": round(time.perf_counter() - t0, 2),
    }
    rows = table_rows(summary)
    write_csv_atomic(out / "curves.csv", ["workspace", "algorithm", "pattern", "evaluations", "best", "relative"],
                     curves)
    write_csv_atomic(out / "table_s17.csv", list(rows[0]) if rows else ["workspace"], rows)
    write_text_atomic(out / "table_s17.md", table_markdown(rows))
    plot_fig_s17(out / "algorithm_check.png", curves, summary)
    write_json_atomic(out / "summary.json", summary, indent=1)
    return summary


def table_rows(summary: dict) -> list[dict]:
    """One row per workspace and algorithm: found here beside the thesis."""
    rows = []
    for s in summary["workspaces"]:
        for a in summary["algorithms"]:
            p = s["paper"].get(a, {})
            rows.append({"workspace": ws_name(s["workspace"]), "algorithm": a, "found": s["found"][a],
                         "of": s["of"], "budget": summary["budget"],
                         "max_evaluations_needed": s["max_evaluations_needed"][a],
                         "mean_relative_at_budget": round(float(np.mean(
                             [r["results"][a]["relative"] for r in s["patterns"]])), 4),
                         "paper_found": p.get("found"), "paper_of": p.get("of"),
                         "paper_evaluations": p.get("evaluations")})
    return rows


def table_markdown(rows: list[dict]) -> str:
    head = ("| workspace | algorithm | found (here) | within | max evaluations needed | mean best/optimum "
            "| thesis found | thesis within |\n|---|---|---|---|---|---|---|---|\n")
    lines = []
    for r in rows:
        need = "-" if r["max_evaluations_needed"] is None else r["max_evaluations_needed"]
        paper = "-" if r["paper_found"] is None else f"{r['paper_found']}/{r['paper_of']}"
        within = "not stated" if r["paper_evaluations"] is None else r["paper_evaluations"]
        lines.append(f"| {r['workspace']} | {r['algorithm']} | {r['found']}/{r['of']} | {r['budget']} | {need} "
                     f"| {r['mean_relative_at_budget']:.3f} | {paper} | {within} |")
    return head + "\n".join(lines) + "\n"


def step_values(curve: list[tuple[int, float]], grid: np.ndarray) -> np.ndarray:
    """Best-so-far (relative) on ``grid`` from a search's (evaluations, value)
    steps: 0 before the first, the last value after the search stopped (it
    stops on the optimum or at the budget)."""
    if not curve:
        return np.zeros(len(grid))
    e, v = np.array(curve, float).T
    idx = np.searchsorted(e, grid, side="right") - 1
    return np.where(idx >= 0, v[np.clip(idx, 0, None)], 0.0)


def bootstrap_interval(values: np.ndarray, level: float = INTERVAL, n_boot: int = N_BOOTSTRAP,
                       seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over rows (patterns) and its bootstrapped percentile interval
    (Fig. S17: 68 %), per column. Deterministic (fixed ``seed``)."""
    v = np.asarray(values, float)
    mean = v.mean(axis=0)
    if len(v) < 2:
        return mean, mean.copy(), mean.copy()
    idx = np.random.default_rng(seed).integers(0, len(v), size=(n_boot, len(v)))
    boots = v[idx].mean(axis=1)
    lo, hi = np.quantile(boots, [(1 - level) / 2, (1 + level) / 2], axis=0)
    return mean, lo, hi


def plot_fig_s17(path: Path, curves: list[dict], summary: dict) -> None:
    """Fig. S17: per workspace, each algorithm's mean best-so-far
    performance relative to the optimum vs evaluations, with a bootstrapped
    68 % interval of the mean over patterns."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spaces = summary["workspaces"]
    fig, axes = plt.subplots(1, len(spaces), figsize=(max(5.5, 4.6 * len(spaces)), 3.9), dpi=100, squeeze=False)
    grid = np.linspace(0, summary["budget"], 401)
    for ax, s in zip(axes[0], spaces):
        ws = ws_name(s["workspace"])
        for a in summary["algorithms"]:
            rel = np.array([step_values([(c["evaluations"], c["relative"]) for c in curves
                                         if c["workspace"] == ws and c["algorithm"] == a
                                         and c["pattern"] == r["pattern"]], grid) for r in s["patterns"]])
            mean, lo, hi = bootstrap_interval(rel)
            ax.plot(grid, mean, color=COLOURS[a], lw=2, label=f"{LABELS[a]}: {s['found'][a]}/{s['of']}")
            ax.fill_between(grid, lo, hi, color=COLOURS[a], alpha=0.25, lw=0)
        ax.set_title(f"{ws} ({s['n_bodies']:,} bodies)", fontsize=10)
        ax.set_xlabel("evaluations")
        ax.set_ylim(0, 1.05)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    axes[0][0].set_ylabel("best performance / optimum")
    fig.suptitle(f"Algorithm check (S5.4-5.5, Fig. S17)\nmean of {len(summary['patterns'])} actuation patterns, "
                 f"{int(INTERVAL * 100)} % bootstrap interval, {summary['seconds']:g} s evaluations", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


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
