#!/usr/bin/env python
"""Cost per step of a thesis S10.4 scene: five designs amid a 15x15 lattice
of 2x2x1 debris particles (spacing 3), against the same five designs alone.

Designs: bench_sim.population(5) (seeded 8x8x7 blobs of 200-300 voxels),
placed by pipeline.tasks.scenes.collective_scene on a 3x3 grid of slots
over the debris field; debris particles that would overlap a design are
left out (docs/scenes.md).
Water preset, collisions on. Three cases per backend:

``batch``   the five designs as a population batch (no contacts between
            them: how evolution evaluates designs)
``bodies``  the five designs as one scene (contacts between them)
``debris``  the five designs and the debris field as one scene

Reports the setup time (topology, collision candidates, state) and the
seconds per step (median of --repeats of the process CPU time, one
thread, after a warm-up run that also compiles the numba kernels; CPU time
because a shared machine inflates wall time), voxels, and the
per-step cost of the debris scene relative to the five designs alone.

    python bench/bench_scene.py --steps 300 --repeats 3 --backend all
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

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sim import population  # noqa: E402

from pipeline.sim import load_environment  # noqa: E402
from pipeline.sim.run import make_stepper  # noqa: E402
from pipeline.sim.topology import build_topology  # noqa: E402
from pipeline.sim.scene import scene_from_dict, scene_topology  # noqa: E402
from pipeline.tasks.scenes import collective_scene  # noqa: E402

def scene(designs, debris: bool):
    doc = collective_scene(designs)               # the S10.4 layout (pipeline.tasks.scenes)
    if not debris:
        doc["objects"] = []
    return scene_from_dict(doc)


def measure(topo, env, backend: str, steps: int, repeats: int) -> tuple[float, float]:
    """(setup seconds, seconds per step), CPU time, medians of ``repeats``
    fresh runs after one warm-up run (numba compile / cache load)."""
    setups, per_step = [], []
    for r in range(repeats + 1):
        t0 = time.process_time()
        stepper, _ = make_stepper(topo, env, None, backend, 1)
        stepper.set_samples(set())
        t1 = time.process_time()
        stepper.advance(0, steps)
        t2 = time.process_time()
        if r:
            setups.append(t1 - t0)
            per_step.append((t2 - t1) / steps)
    return statistics.median(setups), statistics.median(per_step)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--backend", choices=["numpy", "numba", "all"], default="all")
    args = ap.parse_args()
    designs = population(5)
    base = load_environment("water")
    env = base.with_(settle_time=0.0, eval_time=args.steps * base.time_step)   # the scene's dt too
    backends = ["numpy", "numba"] if args.backend == "all" else [args.backend]
    cases = {"batch": None, "bodies": scene(designs, False), "debris": scene(designs, True)}
    rows = []
    for be in backends:
        per: dict[str, float] = {}
        for name, sc in cases.items():
            topo = build_topology(designs) if sc is None else scene_topology(sc)
            setup, sec = measure(topo, env, be, args.steps, args.repeats)
            per[name] = sec
            row = {"backend": be, "case": name, "components": topo.n_designs, "voxels": topo.n_voxels,
                   "steps": args.steps, "setup_s": setup, "s_per_step": sec,
                   "voxel_steps_per_s": topo.n_voxels / sec}
            rows.append(row)
            print(json.dumps(row), flush=True)
        print(json.dumps({"backend": be, "debris_over_bodies": per["debris"] / per["bodies"],
                          "debris_over_batch": per["debris"] / per["batch"]}), flush=True)
    print(f"\n{'backend':8} {'case':7} {'voxels':>7} {'setup s':>8} {'ms/step':>9} {'voxel-steps/s':>14}")
    for r in rows:
        print(f"{r['backend']:8} {r['case']:7} {r['voxels']:7d} {r['setup_s']:8.3f} "
              f"{1e3 * r['s_per_step']:9.3f} {r['voxel_steps_per_s']:14.3e}")


if __name__ == "__main__":
    main()
