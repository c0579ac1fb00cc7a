"""Which way of making evolution build-aware evolves better? (thesis S5.1
with the build filter's S7.2 conditionals during the search.)

Runs the quick generator budget of ``config/config.yaml`` (runs,
generations, population, 2 s evaluations) for each mode and base seed:

``none``       the thesis: unconstrained search, the build filter judges later
``validity``   B1-B3 are validity rules: a child failing one is re-mutated,
               a random individual redrawn (``build_mode: validity``)
``objective``  the number of B1-B3 failed is one more AFPO objective (min),
               every design is simulated (``build_mode: objective``)

For every run champion: does it pass B1-B3 (the build filter's own
``judge``), its score (2 s) and its displacement re-simulated for the
paper's 10 s (S5.2), and the run's wall time. Prints a table and writes CSV.

    python bench/bench_build_constraints.py --modes none validity objective --base-seeds 0 100 \
        --csv bench/build_constraints.csv
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from pipeline.evolve.config import load_config
from pipeline.evolve.run import run_evolution
from pipeline.filters.build_filter import judge
from pipeline.sim import load_environment, simulate

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(ROOT / "config" / "config.yaml"))
    ap.add_argument("--modes", nargs="+", default=["none", "validity", "objective"])
    ap.add_argument("--base-seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--runs", type=int, default=None, help="runs per base seed (default: the config's)")
    ap.add_argument("--csv", default=None)
    a = ap.parse_args()
    base = load_config(a.config)
    env = load_environment(base.environment)
    rows = []
    for mode in a.modes:
        cfg = replace(base, build_constraints=()) if mode == "none" else replace(
            base, build_constraints=("B1", "B2", "B3"), build_mode=mode)
        for bs in a.base_seeds:
            for run in range(1, (a.runs or cfg.runs) + 1):
                t0 = time.perf_counter()
                res = run_evolution(replace(cfg, base_seed=bs), run, tempfile.mkdtemp(prefix="bbc-"), env=env)
                wall = time.perf_counter() - t0
                d = res.champion
                v = judge(d)
                r10 = simulate([d], env, seconds=env.eval_time)[0]
                rows.append({"mode": mode, "base_seed": bs, "run": run, "passes_B1_B3": v.passed,
                             "failed": " ".join(v.failed), "displacement_2s_mm": round(1000 * d.provenance["fitness"], 2),
                             "displacement_10s_mm": round(1000 * float(r10.displacement), 2) if r10.stable else None,
                             "passive_fraction": round(d.passive_fraction, 3), "wall_s": round(wall, 1)})
                print(rows[-1], flush=True)
    if a.csv:
        with open(a.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    print("\n| mode | champions passing B1-B3 | median 2 s (mm) | median 10 s (mm) | moving at 10 s (> 5 mm) | "
          "mean wall per run (s) |")
    print("|---|---|---|---|---|---|")
    for mode in a.modes:
        m = [r for r in rows if r["mode"] == mode]
        d2 = [r["displacement_2s_mm"] for r in m]
        d10 = [r["displacement_10s_mm"] or 0.0 for r in m]
        print(f"| {mode} | {sum(r['passes_B1_B3'] for r in m)}/{len(m)} | {np.median(d2):.1f} | {np.median(d10):.1f} | "
              f"{sum(x > 5 for x in d10)}/{len(m)} | {np.mean([r['wall_s'] for r in m]):.0f} |")


if __name__ == "__main__":
    main()
