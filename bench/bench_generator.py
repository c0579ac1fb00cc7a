"""Benchmark one generator generation at paper scale (thesis S5.1, S5.3).

One AFPO generation over a population of 50 CPPN designs: 50 mutated
children + 1 random individual (51 evaluations, paper S5.3: "a population of
51 designs") simulated for 1 s settling + 10 s evaluation (312 + 3125 =
3437 steps in water) in one batched ``simulate`` call; then selection and a
checkpoint write. Reports evaluations per second, the projected hours for a
1000-generation run, and the share of wall time spent in the evolution
machinery (mutation, expression, selection, I/O) vs simulation. The paper's
bar: 18-22 wall-clock hours per 1000 generations on 24 threads (S5.3).

    python bench/bench_generator.py                  # full 3437-step generation
    python bench/bench_generator.py --seconds 2      # shorter evaluation
    python bench/bench_generator.py --json out.json
    python bench/bench_generator.py --backend numpy --threads 1   # the reference backend

It also projects the paper profile's 100 runs x 1000 generations on this
machine (runs in sequence, each on --threads threads) and on a node with
--node-cores cores (one single-threaded run per core, the per-run speed
measured here with one thread, so the projection assumes cores as fast as
these).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from dataclasses import replace

import numpy as np

from pipeline.evolve import afpo, checkpoint
from pipeline.evolve.config import GeneratorConfig
from pipeline.evolve.run import Evaluator, make_encoding, make_params
from pipeline.sim import load_environment


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--population", type=int, default=50)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--settle", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", default=None)
    ap.add_argument("--backend", choices=["auto", "numba", "numpy"], default="auto")
    ap.add_argument("--threads", type=int, default=None, help="simulator threads (default: all available)")
    ap.add_argument("--node-cores", type=int, default=32, help="cores of the cluster node to project for")
    a = ap.parse_args()
    from pipeline.sim.backend import configure
    choice = configure(a.backend, a.threads)
    if choice.backend == "numba":
        from pipeline.sim.numba_engine import warm_up
        warm_up()

    cfg = replace(GeneratorConfig(), population=a.population, seconds=a.seconds, settle=a.settle)
    enc, params = make_encoding(cfg), make_params(cfg)
    env = load_environment("water")
    # a parent population with (made-up) scores, as after generation 0
    rng = np.random.default_rng(a.seed)
    t = time.perf_counter()
    parents = []
    for i in range(a.population):
        g = enc.random(rng)
        ph = enc.express(g)
        parents.append(afpo.Individual(i, g, int(rng.integers(0, 20)), None, i, 0, float(rng.random() * 0.05),
                                       int(np.count_nonzero(ph.body)), int(np.count_nonzero(ph.body == 2)),
                                       True, True, True))
    t_init = time.perf_counter() - t
    state = afpo.State(generation=0, population=tuple(parents), next_id=a.population, evaluations=a.population)

    gen_rng = afpo.generation_rng(a.seed, 1)
    t0 = time.perf_counter()
    cands, state = afpo.ask(gen_rng, state, params, enc)           # mutation + random injection
    t1 = time.perf_counter()
    ev = Evaluator(enc, env, cfg.seconds, cfg.settle)
    scores = ev(cands)                                               # expression + ONE simulate call
    t2 = time.perf_counter()
    state, metrics = afpo.tell(gen_rng, cands, scores, state, params)   # selection
    t3 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        checkpoint.save(d, state, [], a.seed, cfg.fingerprint(), enc.to_dict)
    t4 = time.perf_counter()

    n_eval = sum(s.valid for s in scores)
    voxels = sum(s.n_voxels for s in scores if s.valid)
    steps = env.with_(eval_time=cfg.seconds, settle_time=cfg.settle)
    n_steps = steps.settle_steps + steps.eval_steps
    wall = t4 - t0
    machinery = {"mutation": t1 - t0, "expression": ev.expr_seconds, "selection": t3 - t2, "io": t4 - t3}
    mach = sum(machinery.values())
    hours_1000 = 1000 * wall / 3600
    out = {
        "backend": choice.backend, "threads": choice.threads,
        "population": a.population, "evaluations": n_eval, "voxels": voxels, "steps": n_steps,
        "simulation_s": round(ev.sim_seconds, 3), "generation_wall_s": round(wall, 3),
        "evaluations_per_s": round(n_eval / wall, 3),
        "voxel_steps_per_s": round(voxels * n_steps / ev.sim_seconds, 1),
        "projected_hours_per_1000_generations": round(hours_1000, 2),
        "projected_hours_paper_100_runs_here": round(100 * hours_1000, 1),
        "machinery_s": {k: round(v, 4) for k, v in machinery.items()},
        "machinery_share": round(mach / wall, 4),
        "init_population_s": round(t_init, 3),
        "invalid_children": int(sum(not s.valid for s in scores)),
    }
    if choice.backend == "numba" and choice.threads > 1:
        # the per-run time on one thread, for the one-run-per-core projection
        configure(a.backend, 1)
        t5 = time.perf_counter()
        Evaluator(enc, env, cfg.seconds, cfg.settle)(cands)
        one = (time.perf_counter() - t5) + (wall - ev.sim_seconds)
    else:
        one = wall
    out["one_thread_generation_s"] = round(one, 3)
    out[f"projected_hours_paper_100_runs_on_{a.node_cores}_cores"] = round(
        -(-100 // a.node_cores) * 1000 * one / 3600, 1)
    print(json.dumps(out, indent=1))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
