#!/usr/bin/env python
"""Interleaved A/B of two versions of the compiled kernel module, in one process.

On a shared, noisy host two benchmark runs made minutes apart can differ by
+-25 % for the same code, so a kernel change is judged here: both kernel
files (e.g. ``git show main:pipeline/sim/numba_kernels.py > /tmp/old.py``
and the working copy) are loaded side by side, each drives its own
:class:`pipeline.sim.numba_engine.NumbaState` over the bench population
(``bench_sim.population``: 51 blobs of ~250 voxels), and timings of
``--steps`` steps alternate A, B, B, A, ... so that both see the same
host. Reports process-time throughput (min and median) of each, the ratio
of the minima and the median of the paired ratios, and the state hash of
each after ``--hash-steps`` steps (equal hashes: the change keeps every
double).

    python bench/ab_kernels.py /tmp/old.py pipeline/sim/numba_kernels.py
    python bench/ab_kernels.py OLD.py NEW.py --preset land --collisions --repeats 16

A kernel from before the field-major ``Zp``/``loads`` layout (no
``_small_links``) is given link-major arrays of its own.
"""

from __future__ import annotations

import argparse
import atexit
import hashlib
import importlib.util
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

# A kernel file loaded here under another module name must not write the
# package's Numba cache (a cached entry names its module; the package would
# then fail to load it), so this process compiles into a cache of its own.
os.environ["NUMBA_CACHE_DIR"] = _CACHE = tempfile.mkdtemp(prefix="ab_kernels_numba_")
atexit.register(shutil.rmtree, _CACHE, ignore_errors=True)

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sim import population  # noqa: E402

import pipeline.sim.numba_engine as NE  # noqa: E402
from pipeline.sim import load_environment  # noqa: E402
from pipeline.sim.topology import build_topology  # noqa: E402


def load_kernel(path: str, name: str):
    """The kernel module at ``path``, imported under ``name``."""
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"{path}: not a Python file")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def state_for(kernel, topo, env, steps: int):
    """A NumbaState stepped by ``kernel`` for ``steps`` steps."""
    NE.K = kernel
    st = NE.NumbaState(topo, env)
    if not hasattr(kernel, "_small_links"):          # the link-major layout of older kernels
        st.Zp = np.zeros((st.Zp.shape[1], 8))
        st.loads = np.zeros((st.loads.shape[1], 12))
    st.advance(0, steps)
    return st


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a", help="kernel file A (the baseline)")
    ap.add_argument("b", help="kernel file B (the change)")
    ap.add_argument("--preset", choices=["water", "land"], default="water")
    ap.add_argument("--collisions", action="store_true")
    ap.add_argument("--steps", type=int, default=100, help="steps per timing")
    ap.add_argument("--repeats", type=int, default=12, help="timings of each kernel")
    ap.add_argument("--hash-steps", type=int, default=1500)
    a = ap.parse_args(argv)
    kernels = [load_kernel(a.a, "kernel_a"), load_kernel(a.b, "kernel_b")]
    env = load_environment(a.preset).with_(settle_time=0.0, eval_time=3437 * 0.0032, actuation_from_t0=True,
                                           collisions=a.collisions)
    topo = build_topology(population(51))
    finals = [state_for(k, topo, env, a.hash_steps) for k in kernels]
    hashes = [hashlib.sha1(s.x.tobytes() + s.q.tobytes() + s.p.tobytes()).hexdigest()[:12] for s in finals]
    print(f"state hash after {a.hash_steps} steps: A {hashes[0]}  B {hashes[1]}  "
          f"max |x_A - x_B| {np.abs(finals[0].x - finals[1].x).max():.3e} m")
    states = [state_for(k, topo, env, 300) for k in kernels]    # in motion: large-angle links, contacts
    k = [300, 300]
    times: list[list[float]] = [[], []]
    for r in range(a.repeats):
        for i in ((0, 1) if r % 2 == 0 else (1, 0)):
            NE.K = kernels[i]
            t = time.process_time()
            states[i].advance(k[i], k[i] + a.steps)
            times[i].append(time.process_time() - t)
            k[i] += a.steps
    rate = lambda t: topo.n_voxels * a.steps / t  # noqa: E731
    paired = [ta / tb for ta, tb in zip(*times)]
    for name, ts in zip("AB", times):
        print(f"{name}: {rate(min(ts)):.3e} voxel-steps/s (min), {rate(statistics.median(ts)):.3e} (median)")
    print(f"B / A speed: ratio of minima {min(times[0]) / min(times[1]):.3f}, "
          f"median of paired ratios {statistics.median(paired):.3f} ({a.repeats} pairs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
