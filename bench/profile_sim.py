#!/usr/bin/env python
"""Where the compiled simulator's time goes, and how far it is from memory
bandwidth.

Brings the bench population (bench_sim.population: 51 blobs of ~250 voxels,
water) into motion with the real kernel, then times each phase of the step
on its own over the same state, design by design as the kernel runs them:

- links: the link pass (the vector loop over every link, the vector loop
  over the links that stay large-angle, then the scalar redo of the rest),
- voxels: the voxel pass (load sums, drag, damping, floor, update),
- collisions: the broad-phase check and contact forces,
- full: the whole kernel (``advance``), one thread.

Each figure is the median of --repeats timings, reported in ns per link or
per voxel and step. The phases' sum is compared with the full step (the rest
is actuation, sampling, stability checks). Then it measures this machine's
streaming bandwidth (a large array copy) and the bytes the full step moves
per voxel and step if every array it touches came from memory, to say how
far the kernel is from being memory-bound.

    python bench/profile_sim.py            # 400 steps per timing, 5 repeats
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sim import population  # noqa: E402

from pipeline.sim import load_environment  # noqa: E402
from pipeline.sim import numba_kernels as K  # noqa: E402
from pipeline.sim.numba_engine import NumbaState, warm_up  # noqa: E402
from pipeline.sim.topology import build_topology  # noqa: E402


@njit(cache=False)
def _links(n, st_loff, hD, x, q, hs, lneg, lpos, laxis, large, t1p, Zp, strain, loads, prm, ev):
    nmax = max(1, int(np.max(np.diff(st_loff))))
    redo = np.empty((3, nmax), np.int64)
    lbuf = np.empty((23, nmax))
    for b in range(st_loff.shape[0] - 1):
        for _ in range(n):
            # as advance runs it: the vector loops, then the scalar redo of the rest
            K._link_pass_split(st_loff[b], st_loff[b + 1], False, hD, hD, x, q, hs, lneg, lpos, laxis,
                               large, t1p, Zp, strain, loads, prm, False, ev, redo, lbuf)


@njit(cache=False)
def _voxels(n, voff, dt, x, p, q, h, s, hs, static, hold, pos0, slot, loads, drag_A, drag_B, ext,
            accI, accJ, prm):
    nv = max(1, int(np.max(np.diff(voff))))
    redo = np.empty(nv, np.int64)
    lsum = np.empty((6, nv))
    for b in range(voff.shape[0] - 1):
        for _ in range(n):
            # as advance runs it: link loads summed, the vector loop, the scalar redo of flagged voxels
            K._voxel_pass_split(voff[b], voff[b + 1], dt, x, p, q, h, s, hs, static, hold, pos0, slot,
                                loads, drag_A, drag_B, ext, False, False, accI, accJ, True, True, prm,
                                redo, lsum)


@njit(cache=False)
def _collide(n, B, x, p, s, ci, cj, cand_off, plist, plen, built, ref_pos, surface, voff, prm, accI, accJ):
    hits = 0
    for b in range(B):
        for _ in range(n):
            hits += K._collisions(b, x, p, s, ci, cj, cand_off, plist, plen, built, ref_pos, surface,
                                  voff, prm, accI, accJ)
    return hits


def timed(fn, repeats):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args(argv)
    warm_up()
    pop = population(51)
    env = load_environment("water").with_(settle_time=0.0, eval_time=3437 * 0.0032, actuation_from_t0=True,
                                          collisions=True)
    topo = build_topology(pop)
    st = NumbaState(topo, env)
    st.advance(0, 300)          # in motion: realistic share of large-angle links and contacts
    N, Lk, B, n = topo.n_voxels, len(st.lneg), topo.n_designs, a.steps
    hD = math.sqrt(st.prm[K.P_M]) * st.prm[K.P_ZINT] / st.dt
    saved = {k: getattr(st, k).copy() for k in ("x", "p", "q", "h", "s", "static", "large", "t1p", "Zp",
                                               "strain", "plist", "plen", "built", "ref_pos")}

    def restore():
        for k, v in saved.items():
            getattr(st, k)[...] = v

    def run_links():
        _links(n, st.loff, hD, st.x, st.q, st.hs, st.lneg, st.lpos, st.laxis, st.large, st.t1p, st.Zp,
               st.strain, st.loads, st.prm, st.ev)

    def run_voxels():
        restore()
        _voxels(n, st.voff, st.dt, st.x, st.p, st.q, st.h, st.s, st.hs, st.static, st.hold, st.pos0, st.slot,
                st.loads, st.drag_A, st.drag_B, st.ext, st.accI, st.accJ, st.prm)

    def run_collide():
        return _collide(n, B, st.x, st.p, st.s, st.ci, st.cj, st.cand_off, st.plist, st.plen, st.built,
                        st.ref_pos, st.surface, st.voff, st.prm, st.accI, st.accJ)

    fresh = []                   # set-up and the first 300 steps are not timed
    for _ in range(a.repeats):
        f = NumbaState(topo, env)
        f.advance(0, 300)
        fresh.append(f)

    def run_full():
        fresh.pop().advance(300, 300 + n)

    for f in (run_links, run_voxels, run_collide):   # compile the harnesses
        restore()
        f()
    restore()
    t_links = timed(run_links, a.repeats)
    t_vox = timed(run_voxels, a.repeats)
    restore()
    t_coll = timed(run_collide, a.repeats)
    t_full = timed(run_full, a.repeats)
    per = lambda t, m: 1e9 * t / (n * m)  # noqa: E731
    rows = {
        "voxels": N, "links": Lk, "designs": B, "steps": n,
        "large_angle_share": round(float(saved["large"].mean()), 4),
        "links_ns_per_link": round(per(t_links, Lk), 2),
        "links_ns_per_voxel": round(per(t_links, N), 2),
        "voxels_ns_per_voxel": round(per(t_vox, N), 2),
        "collisions_ns_per_voxel": round(per(t_coll, N), 2),
        "full_ns_per_voxel": round(per(t_full, N), 2),
        "full_voxel_steps_per_s": round(N * n / t_full, 0),
    }
    rows["rest_ns_per_voxel"] = round(rows["full_ns_per_voxel"] - rows["links_ns_per_voxel"]
                                      - rows["voxels_ns_per_voxel"] - rows["collisions_ns_per_voxel"], 2)
    # bytes a step would move if nothing were cached: every per-voxel and
    # per-link array the kernel reads or writes, once per step
    vox_bytes = 8 * (3 + 3 + 4 + 3 + 1 + 1 + 3 + 3 + 1 + 6) + 1 + 1 + 8 * 6
    link_bytes = 8 * (12 + 8 + 2 + 1) + 1 + 3 * 8
    per_voxel_step = vox_bytes + link_bytes * Lk / N
    big = np.ones(64 * 1024 * 1024 // 8)
    dst = np.empty_like(big)
    t_copy = timed(lambda: np.copyto(dst, big), a.repeats)
    bandwidth = 2 * big.nbytes / t_copy          # read + write
    rows["stream_bandwidth_GB_s"] = round(bandwidth / 1e9, 2)
    rows["bytes_per_voxel_step_uncached"] = round(per_voxel_step, 1)
    rows["memory_bound_voxel_steps_per_s"] = round(bandwidth / per_voxel_step, 0)
    rows["kernel_share_of_memory_bound_rate"] = round(rows["full_voxel_steps_per_s"]
                                                      / rows["memory_bound_voxel_steps_per_s"], 3)
    print(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
