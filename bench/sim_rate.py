#!/usr/bin/env python
"""One row of bench_sim.py (no baselines), for comparing two checkouts.

Times ``simulate()`` of the bench population (bench_sim.population: 51 blobs
of ~250 voxels, water, 3437 steps from t = 0) on the compiled backend with
the package found in ``--tree`` (default: this checkout), and prints the
voxel-steps per second of each run, their median and a hash of the
displacements. Run it alternately on two checkouts, e.g.

    git worktree add /tmp/old <revision>
    for r in 1 2 3; do for t in /tmp/old .; do python bench/sim_rate.py --tree $t; done; done

so that both see the same host (bench/RESULTS.md: this host varies by
+-25 % within minutes). The old checkout needs no copy of this file.
"""

from __future__ import annotations

import argparse
import hashlib
import statistics
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tree", default=str(Path(__file__).resolve().parents[1]), help="checkout to time")
    ap.add_argument("--steps", type=int, default=3437)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--collisions", action="store_true")
    a = ap.parse_args(argv)
    tree = Path(a.tree).resolve()
    sys.path[:0] = [str(tree), str(tree / "bench"), str(Path(__file__).resolve().parent)]
    from bench_sim import population
    from pipeline.sim import load_environment
    from pipeline.sim.api import simulate
    from pipeline.sim.numba_engine import warm_up
    warm = warm_up()
    pop = population(51)
    env = load_environment("water").with_(settle_time=0.0, eval_time=a.steps * 0.0032, actuation_from_t0=True,
                                          collisions=a.collisions)
    nv = sum(d.n_voxels for d in pop)
    times, res = [], []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        res = simulate(pop, env, backend="numba", threads=a.threads)
        times.append(time.perf_counter() - t0)
    digest = hashlib.sha1(repr([r.displacement for r in res]).encode()).hexdigest()[:12]
    rates = " ".join(f"{nv * a.steps / t:.3e}" for t in times)
    print(f"{tree}: compile or cache load {warm:.2f} s; voxel-steps/s {rates}; "
          f"median {nv * a.steps / statistics.median(times):.3e}; displacements {digest}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
