"""The algorithm check (thesis S5.4, S5.5, Fig. S17): on each enumerated
workspace and actuation pattern, every algorithm with the same budget and
seed; how many patterns each solved and after how many evaluations, beside
the thesis's numbers. The file layout is the ``xenoloop algorithm-check``
command's (``stages/algorithm_check.py``)."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np

from pipeline.algorithm_check.enumeration import cached_scores, enumerate_designs, pattern_phases, ws_name
from pipeline.algorithm_check.figure import INTERVAL, N_BOOTSTRAP, plot_fig_s17
from pipeline.algorithm_check.search import ALGORITHMS, search
from pipeline.evolve import pgpe
from pipeline.io import atomic_path, write_csv_atomic, write_json_atomic, write_text_atomic
from pipeline.sim import load_environment, simulate

log = logging.getLogger("xenoloop.algorithm_check")

#: the thesis's results (S5.4, S5.5): workspace -> algorithm -> (patterns
#: solved, of, within evaluations; None where the thesis gives no budget)
PAPER: dict[tuple[int, int, int], dict[str, tuple[int, int, int | None]]] = {
    (2, 2, 2): {"afpo": (5, 5, 9129), "pgpe": (2, 5, 10000), "pgpe-restart": (4, 5, 10000)},
    (3, 2, 2): {"afpo": (5, 5, 4284), "pgpe": (0, 5, None), "pgpe-restart": (1, 5, None)},
    (3, 3, 2): {"afpo": (5, 5, 113628), "pgpe": (0, 5, 140000), "pgpe-restart": (0, 5, 140000)},
}
PAPER_EVALUATIONS = {ws: v["afpo"][2] for ws, v in PAPER.items()}  # S5.4: AFPO solved all five within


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
    """table_s17.md: the rows of :func:`table_rows` as a Markdown table."""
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

