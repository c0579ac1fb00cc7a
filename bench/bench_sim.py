#!/usr/bin/env python
"""Simulator throughput benchmark.

Simulates a fixed, seeded population of random 8x8x7 xenobot-like designs
(smooth blobs of about 250 voxels, 40 % contractile, phases U(-pi/2, pi/2))
in the water preset and reports voxel-steps per second
(voxels x steps / wall seconds), median of --repeats runs, for batch sizes
B = 1, 16, 51, 128, with collisions off and on, for each backend asked for
(--backend numpy|numba|all) and, on numba, each thread count (--threads).

Baselines measured in the same run: the frozen naive NumPy kernel
(bench/naive_sim.py) on the first --naive-designs designs, collisions off,
and - with --backend numba - the NumPy engine at the same B, so every
compiled figure has its ratio to the NumPy engine beside it. The naive
baseline is a self-contained plain port of the same physics, written the
way a first port usually is: one design at a time, array-of-structures
arrays, np.where branches, link loads summed to voxels with np.add.at. It
imports nothing from the engine, so engine optimisations cannot move it;
tests/test_bench_naive.py checks that it gives the engine's displacements
(to 1e-6 relative).

The compiled kernel is compiled (or loaded from its cache) before timing;
the compile time is reported on its own line.

    python bench/bench_sim.py --backend numba --batches 51 --collisions off --threads 1 2
    python bench/bench_sim.py --steps 600 --repeats 5      # shorter, both backends

Output: one JSON line per measurement plus a summary table.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy import ndimage  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from pipeline.design import make_design  # noqa: E402
from pipeline.sim import load_environment  # noqa: E402
from pipeline.sim.api import simulate  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import naive_sim  # noqa: E402


def population(n: int, seed: int = 2020):
    """Seeded smooth random blobs on the 8x8x7 workspace, 200-300 voxels."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        f = ndimage.gaussian_filter(rng.standard_normal((8, 8, 7)), 1.2)
        body = (f > np.quantile(f, 0.44)).astype(int)
        occ = body > 0
        body[occ] = np.where(rng.random(occ.sum()) < 0.4, 2, 1)
        d = make_design(body, rng.uniform(-np.pi / 2, np.pi / 2, body.shape), id=f"b{len(out)}")
        if 200 <= d.n_voxels <= 300:
            out.append(d)
    return out


def naive_run(designs, env):
    """The frozen naive baseline (bench/naive_sim.py): the same physics,
    ported plainly - a Python loop over designs, one design at a time, with
    array-of-structures state and np.add.at for the link-to-voxel sums.
    Returns the displacements."""
    return [naive_sim.run_naive(d, env) for d in designs]


def measure(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 16, 51, 128])
    ap.add_argument("--steps", type=int, default=3437, help="steps per run (water pass: 312 + 3125)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--naive-designs", type=int, default=4, help="designs for the naive baseline")
    ap.add_argument("--collisions", choices=["off", "on", "both"], default="both")
    ap.add_argument("--backend", choices=["numpy", "numba", "all"], default="all",
                    help="numba: the compiled backend, with the NumPy engine as the same-run baseline")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="numba thread counts")
    args = ap.parse_args(argv)
    kernels = [("numpy", 1)]
    if args.backend in ("numba", "all"):
        from pipeline.sim.numba_engine import warm_up
        print(json.dumps({"kernel": "numba", "compile_or_cache_load_s": warm_up()}), flush=True)
        kernels += [("numba", t) for t in args.threads]

    pop = population(max(args.batches))
    dt = 0.0032
    base = load_environment("water").with_(settle_time=0.0, eval_time=args.steps * dt,
                                           actuation_from_t0=True)
    modes = {"off": [False], "on": [True], "both": [False, True]}[args.collisions]
    rows = []
    # naive baseline, same run, collisions off
    nd = pop[: args.naive_designs]
    env_off = base.with_(collisions=False)
    nvox = sum(d.n_voxels for d in nd)
    med, ts = measure(lambda: naive_run(nd, env_off), args.repeats)
    naive_rate = nvox * args.steps / med
    rows.append({"kernel": "naive", "B": len(nd), "collisions": False, "voxels": nvox,
                 "steps": args.steps, "median_s": med, "runs_s": ts, "voxel_steps_per_s": naive_rate})
    print(json.dumps(rows[-1]), flush=True)
    for coll in modes:
        env = base.with_(collisions=coll)
        for B in args.batches:
            ds = pop[:B]
            nv = sum(d.n_voxels for d in ds)
            numpy_rate = None
            for backend, threads in kernels:
                med, ts = measure(lambda: simulate(ds, env, backend=backend, threads=threads), args.repeats)
                rate = nv * args.steps / med
                if backend == "numpy":
                    numpy_rate = rate
                rows.append({"kernel": backend, "threads": threads, "B": B, "collisions": coll, "voxels": nv,
                             "steps": args.steps, "median_s": med, "runs_s": ts,
                             "voxel_steps_per_s": rate, "ratio_vs_naive": rate / naive_rate,
                             "ratio_vs_numpy": rate / numpy_rate})
                print(json.dumps(rows[-1]), flush=True)
    print()
    print(f"{'kernel':7} {'thr':>3} {'B':>4} {'coll':>5} {'voxels':>7} {'median s':>9} {'voxel-steps/s':>14} "
          f"{'x naive':>8} {'x numpy':>8}")
    for r in rows:
        print(f"{r['kernel']:7} {r.get('threads', 1):>3} {r['B']:>4} {str(r['collisions']):>5} {r['voxels']:>7} "
              f"{r['median_s']:>9.2f} {r['voxel_steps_per_s']:>14.3e} {r.get('ratio_vs_naive', 1.0):>8.2f} "
              f"{r.get('ratio_vs_numpy', float('nan')):>8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
