"""The compiled backend gives the reference backend's physics.

numba vs numpy on the Voxelyze reference cases and on random batches (land
and water, collisions on and off, a clamped cantilever, a floor bounce, a
push against static friction, Poisson): every voxel position of every
recorded frame within 1e-9 L, and displacements within 1e-9 relative. The
two are not bit-identical: NumPy's own SIMD arccos differs from libm's acos,
which the compiled kernel calls, in the last bit on ~9 % of arguments on
AVX-512 machines. Nothing else differs (the compiled kernel fuses no
multiply-adds), so observed differences are 1e-16 .. 3e-13 L, also on a
land case whose floor chatter amplifies any rounding difference (docs/
simulator.md, "Agreement"). Within the compiled backend, results are
bit-identical for any thread count and batch composition, and a link or a
voxel gets the same doubles from the scalar pass as from the vector loops.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from pipeline.design import load_design, make_design
from pipeline.sim import load_environment, simulate
from pipeline.sim import backend as sim_backend
from pipeline.sim.run import run_batch

pytest.importorskip("numba")

DATA = Path(__file__).parent / "data" / "voxelyze"
TOL = 1e-9


def blobs(n, seed=7, shape=(6, 6, 5)):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        f = ndimage.gaussian_filter(rng.standard_normal(shape), 1.1)
        body = (f > np.quantile(f, 0.45)).astype(int)
        occ = body > 0
        body[occ] = np.where(rng.random(occ.sum()) < 0.5, 2, 1)
        d = make_design(body, rng.uniform(-np.pi / 2, np.pi / 2, shape), id=f"blob{len(out)}")
        if d.n_voxels >= 40:
            out.append(d)
    return out


def both(designs, env, rate=20.0, **kw):
    ref = run_batch(designs, env, record=rate, backend="numpy", **kw)
    new = run_batch(designs, env, record=rate, backend="numba", **kw)
    return ref, new


def assert_agree(ref, new, L):
    for a, b in zip(ref, new):
        assert b.backend == "numba" and a.backend == "numpy"
        assert a.stable == b.stable, (a.id, a.error, b.error)
        assert a.error == b.error
        pa, pb = a.trajectory.pos, b.trajectory.pos
        assert pa.shape == pb.shape
        assert np.abs(pa - pb).max() <= TOL * L, (a.id, np.abs(pa - pb).max() / L)
        if a.displacement > 1e-3 * L:
            assert abs(a.displacement - b.displacement) <= TOL * a.displacement, a.id
        assert a.contact_fraction == b.contact_fraction


CASES = sorted(p.name[: -len(".design.json")] for p in DATA.glob("*.design.json"))


@pytest.mark.parametrize("name,collisions", [(n, False) for n in CASES]
                         + [(n, True) for n in CASES if n in ("rand443_land", "rand443_water")])
def test_voxelyze_reference_cases_agree(voxelyze_case, name, collisions):
    d, env, _ = voxelyze_case(name)
    env = env.with_(collisions=collisions)
    assert_agree(*both([d], env), env.voxel_size)


@pytest.mark.parametrize("preset", ["land", "water"])
@pytest.mark.parametrize("collisions", [False, True])
def test_random_batches_agree(preset, collisions):
    env = load_environment(preset).with_(collisions=collisions, settle_time=0.1, eval_time=0.6)
    assert_agree(*both(blobs(5), env), env.voxel_size)


def test_random_land_batch_with_default_settle_agrees():
    # the land preset's own 0.4 s settle, where bodies come to rest on the floor
    env = load_environment("land").with_(eval_time=0.6)
    assert_agree(*both(blobs(5), env), env.voxel_size)


# --- a land case that amplifies rounding -----------------------------------------
# bar422-wave (a y-symmetric 4 x 2 x 2 bar) on land: at step 0 its floor voxels at
# x = 2, 3 break static friction (N = 0 there, and 0.03 - 0.02 != 0.01 leaves 1.7e-13 N
# of link force), then slide with a horizontal velocity that reverses every step (a
# cycle that the work-energy stop test does not end), and the y-antisymmetric part
# of that motion grows x1.33 per step from rounding noise in either backend. Any
# difference in per-step rounding between the backends is amplified; with no FMA
# in the compiled kernel only acos differs, and the two stay within ~1e-14 L.
# docs/simulator.md, "Agreement", has the numbers.
BAR = Path(__file__).resolve().parents[1] / "examples" / "designs" / "bar422-wave.design.json"


def _copy_reference_state(ref, new):
    """Put the NumPy engine's full state (one design) into the compiled backend's."""
    for name in ("x", "p", "q", "h", "s", "hs"):
        getattr(new, name)[...] = getattr(ref, name)
    new.static[:] = ref.static
    new.large[:] = ref.large_mask
    new.Zp[:] = ref.Zp              # this step's bond-damping terms, (8, links) in both
    new.t1p[:] = ref.t1_prev.T
    new.first[0] = ref.first
    new.Dprev[0] = ref.D_prev


def test_land_bar_every_step_agrees_from_the_reference_state():
    # From the reference's state at every step, one compiled step gives the same
    # state to rounding and takes every discrete decision (floor contact, static
    # friction, large-angle mode, ToRotationVector's |w| >= 1) the same way: the
    # departure of the next test is amplified rounding, not a formula difference.
    from pipeline.sim.run import make_stepper
    from pipeline.sim.topology import build_topology
    env = load_environment("land")
    topo = build_topology([load_design(BAR)])
    ref_step, ref = make_stepper(topo, env, backend="numpy")
    new_step, new = make_stepper(topo, env, backend="numba")
    assert (new.lneg == topo.neg).all() and (new.lpos == topo.pos).all()
    L, worst, large_seen = env.voxel_size, 0.0, 0
    for k in range(env.settle_steps + 300):       # the settle phase and 0.14 s of actuation
        _copy_reference_state(ref, new)
        ref_step.advance(k, k + 1)
        new_step.advance(k, k + 1)
        worst = max(worst, np.abs(ref.x - new.x).max() / L)
        assert np.abs(ref.q - new.q).max() <= 1e-14, k
        assert (ref.static == new.static).all() and (ref.large_mask == new.large).all(), k
        large_seen = max(large_seen, int(ref.large_mask.sum()))
    assert worst <= 1e-14, worst                   # observed 9e-16 L
    assert large_seen > 0                          # the actuated steps use large-angle links


@pytest.mark.parametrize("preset,seconds", [("land", 1.0), ("water", 3.0)])
def test_bar_agrees_although_the_model_amplifies_rounding(preset, seconds):
    # Observed: 6.5e-15 L on land (1 s), 1.3e-14 L in water (3 s); with FMA contraction
    # in the compiled kernel (an earlier release) the land run parted by 2.1e-6 L. The
    # model itself amplifies rounding here: a one-ulp nudge of one voxel's y moves the
    # land run by 0.27 L and its displacement by 2 % (checked below), so agreement to
    # 1e-9 says that the backends round alike, step after step.
    env = load_environment(preset).with_(eval_time=seconds)
    d = load_design(BAR)
    ref, new = both([d], env, rate=200.0)
    a, b = ref[0], new[0]
    assert a.stable and b.stable
    dpos = np.abs(a.trajectory.pos - b.trajectory.pos).max(axis=(1, 2)) / env.voxel_size
    assert dpos.max() <= TOL, dpos.max()
    assert abs(a.displacement - b.displacement) <= TOL * a.displacement
    assert a.contact_fraction == b.contact_fraction

    def nudge(k, st):                # one ulp (1.7e-18 m) on voxel (0, 1, 0)'s y at t = 0
        if k == 0:
            st.x[1, 2] = np.nextafter(st.x[1, 2], 1.0)
    nudged = run_batch([d], env, record=200.0, backend="numba", observer=nudge)[0]
    self_sens = np.abs(nudged.trajectory.pos - b.trajectory.pos).max() / env.voxel_size
    assert self_sens > 1e6 * max(dpos.max(), 1e-15), self_sens


def test_soft_body_with_large_angle_links_agrees():
    # soft (E = 1e5) and fully actuated from t0: many links switch between
    # small and large mode, which the hysteresis and theta1 terms handle
    env = load_environment("land").with_(E=1e5, dt=None, collisions=True, settle_time=0.0,
                                         eval_time=0.8, actuation_from_t0=True)
    d = make_design(np.full((4, 4, 3), 2), np.zeros((4, 4, 3)), id="soft")
    counts = []
    from pipeline.sim.numba_engine import NumbaState
    from pipeline.sim.topology import build_topology
    st = NumbaState(build_topology([d]), env)
    for k in range(0, env.settle_steps + env.eval_steps, 50):
        st.advance(k, k + 50)
        counts.append(int(st.large.sum()))
    assert max(counts) > 0, "the case must exercise large-angle mode"
    assert_agree(*both([d], env), env.voxel_size)


def test_clamped_cantilever_and_poisson_agree():
    d = make_design(np.ones((8, 1, 1), int), id="beam")
    d.fixed = [(0, 0, 0)]
    env = load_environment("land").with_(density=1000.0, E=1e6, floor=False, collisions=False,
                                         drag={"enabled": False}, dt=None, settle_time=0.0,
                                         eval_time=0.05, poisson=0.3)
    assert_agree(*both([d, blobs(1)[0]], env, rate=500.0), env.voxel_size)


def test_floor_bounce_and_static_friction_agree():
    one = make_design(np.ones((1, 1, 1), int), id="cube")
    env = load_environment("land").with_(zeta_global=0.0, collisions=False, settle_time=0.0, eval_time=0.3)
    m = env.mass
    F = np.zeros((3, 1))
    F[0, 0] = 0.9 * env.mu_static * m * 9.81        # held by static friction
    F2 = F.copy()
    F2[0, 0] = 1.5 * env.mu_static * m * 9.81       # breaks free and slides

    def lift(k, st):
        if k == 0:
            st.x[2, 0] += 0.02
    for force in (None, F, F2):
        ref, new = both([one], env, rate=200.0, observer=lift, external_force=force)
        assert_agree(ref, new, env.voxel_size)
    assert new[0].displacement > 0.001


def test_unstable_designs_are_caught_the_same_way():
    env = load_environment("land").with_(dt=4e-3, allow_unstable_dt=True, collisions=False, settle_time=0.0,
                                         eval_time=0.2)
    designs = blobs(2)
    ref, new = both(designs, env)
    assert not any(r.stable for r in ref)
    # a diverging run amplifies rounding, so only the verdicts and the frozen
    # final state (the design reset to rest) can agree
    for a, b in zip(ref, new):
        assert (a.stable, a.error, a.displacement) == (b.stable, b.error, b.displacement) == (False, a.error, 0.0)
        np.testing.assert_array_equal(a.trajectory.pos[-1], b.trajectory.pos[-1])
        np.testing.assert_array_equal(a.trajectory.pos[-1], a.trajectory.pos[0])


def _exact(results):
    return [(r.displacement, r.com_end, r.contact_fraction, r.stable, r.trajectory.pos.tobytes())
            for r in results]


def test_threads_and_batch_composition_do_not_change_a_single_double():
    env = load_environment("water").with_(settle_time=0.2, eval_time=0.5)
    ds = blobs(5, seed=3)
    one = _exact(run_batch(ds, env, record=10.0, backend="numba", threads=1))
    for threads in (2, 3, 8):
        assert _exact(run_batch(ds, env, record=10.0, backend="numba", threads=threads)) == one
    alone = [_exact(run_batch([d], env, record=10.0, backend="numba", threads=2))[0] for d in ds]
    assert alone == one
    # and in another order, inside a bigger batch
    mixed = _exact(run_batch(ds[::-1] + blobs(2, seed=9), env, record=10.0, backend="numba", threads=2))
    assert mixed[:5][::-1] == one


def test_compiled_candidate_pairs_are_the_sparse_products_pairs(monkeypatch):
    from pipeline.sim import collisions
    from pipeline.sim.numba_engine import candidate_pairs
    from pipeline.sim.topology import build_topology
    two_parts = np.zeros((6, 6, 5), int)
    two_parts[:2, :2, :2] = 1
    two_parts[4:, 4:, 3:] = 2                                  # not connected to the first part
    line = np.zeros((6, 6, 5), int)
    line[:, 0, 0] = 1                                          # ends 5 links apart: no pair
    topo = build_topology(blobs(6, seed=11) + [make_design(two_parts, id="two"), make_design(line, id="line")])
    for hops in (5, 2):
        monkeypatch.setattr(collisions, "EXCLUDE_HOPS", hops)
        ref = collisions.candidate_pairs(topo)
        got = candidate_pairs(topo, hops)
        assert len(ref[0]) > 0
        for a, b in zip(ref, got):
            np.testing.assert_array_equal(a, b)


def test_threads_take_every_design_once_largest_first():
    import threading
    import time
    from pipeline.sim.numba_engine import run_largest_first
    sizes = np.array([300, 20, 250, 250, 10, 90, 5])
    for n in (1, 2, 3, 7, 20):
        seen, threads = [], set()

        def work(b):
            seen.append(b)
            threads.add(threading.get_ident())
            time.sleep(0.002 * (b % 3))    # uneven work: threads finish designs out of step

        run_largest_first(sizes, n, work)
        assert sorted(seen) == list(range(len(sizes)))
        assert len(threads) <= min(n, len(sizes))
        if n == 1:
            assert seen == [0, 2, 3, 5, 1, 4, 6]          # largest first, ties in index order

    def fail(b):
        if b == 5:
            raise ValueError("design 5")
    with pytest.raises(ValueError, match="design 5"):
        run_largest_first(sizes, 2, fail)


# --- choosing a backend -------------------------------------------------------
def test_auto_prefers_numba_and_falls_back_to_numpy_with_one_warning(monkeypatch, capsys):
    assert sim_backend.resolve("auto").backend == "numba"
    monkeypatch.setattr(sim_backend, "numba_available", lambda: False)
    monkeypatch.setattr(sim_backend, "_warned", False)
    assert sim_backend.resolve("auto").backend == "numpy"
    assert sim_backend.resolve("auto").backend == "numpy"
    err = capsys.readouterr().err
    assert err.count("numba is not installed") == 1
    with pytest.raises(sim_backend.BackendError, match="numba is not installed"):
        sim_backend.resolve("numba")
    r = simulate(blobs(1)[0], load_environment("water").with_(settle_time=0.0, eval_time=0.05))
    assert r[0].backend == "numpy"


@pytest.mark.parametrize("backend,threads,match", [("nmuba", None, "expected one of"),
                                                   ("numba", 0, "whole number"),
                                                   ("numba", True, "whole number")])
def test_bad_backend_settings_are_named(backend, threads, match):
    with pytest.raises(sim_backend.BackendError, match=match):
        sim_backend.resolve(backend, threads)


def test_threads_default_to_the_cpus_this_process_may_use(monkeypatch):
    monkeypatch.setattr(sim_backend.os, "sched_getaffinity", lambda pid: {0, 3, 5})
    assert sim_backend.resolve("numba").threads == 3
    assert sim_backend.resolve("numba", 2).threads == 2
    assert sim_backend.resolve("numpy", 4).threads == 1


def test_cli_backend_flag_reaches_the_simulator(tmp_path, capsys):
    from stages.cli import main
    d = blobs(1)[0]
    path = tmp_path / "b.design.json"
    d.save(path)
    try:
        for be in ("numpy", "numba"):
            assert main(["simulate", str(path), "--seconds", "0.1", "--backend", be, "--threads", "1"]) == 0
            out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
            assert out["backend"] == be and out["stable"]
        assert main(["simulate", str(path), "--threads", "0"]) == 1
        err = capsys.readouterr().err
        assert "--threads" in err and ">= 1" in err
    finally:
        sim_backend.configure(None, None)


def _moving_link_state():
    """A blob in motion in water, with large-angle links, and its link-pass constants."""
    import math
    from pipeline.sim import numba_kernels as K
    from pipeline.sim.numba_engine import NumbaState
    from pipeline.sim.topology import build_topology
    env = load_environment("water").with_(settle_time=0.0, eval_time=0.5, actuation_from_t0=True)
    st = NumbaState(build_topology(blobs(1, seed=5)), env)
    st.advance(0, 120)                          # moving, with large-angle links
    assert 0 < st.large.sum() < len(st.large)
    hD = math.sqrt(st.prm[K.P_M]) * st.prm[K.P_ZINT] / st.dt
    return K, st, hD


LINK_STATE = ("large", "t1p", "Zp", "strain", "loads")


def test_vector_link_loops_give_a_link_the_same_doubles_in_any_lane():
    # The compiled link pass computes most links in an auto-vectorised loop
    # (8 links per instruction, a scalar remainder), most of the links that were
    # large-angle last step in a second one over their indices, and redoes the
    # rest with the scalar pass: a link's result must not depend on which lane or
    # remainder position it falls in. Splitting a design's links at every offset
    # 1..8 moves each link to another lane of both loops; every output stays
    # bit-identical.
    K, st, hD = _moving_link_state()
    start = {k: getattr(st, k).copy() for k in LINK_STATE}
    n = len(st.lneg)
    redo = np.zeros((3, n), np.int64)
    lbuf = np.zeros((23, n))

    def run(cuts):
        for k, v in start.items():
            getattr(st, k)[...] = v
        for lo, hi in zip(cuts[:-1], cuts[1:]):
            K._link_pass_split(lo, hi, False, hD, hD, st.x, st.q, st.hs, st.lneg, st.lpos, st.laxis,
                               st.large, st.t1p, st.Zp, st.strain, st.loads, st.prm, False, st.ev, redo, lbuf)
        return [getattr(st, k).tobytes() for k in LINK_STATE]

    whole = run([0, n])
    for off in range(1, 9):
        assert run([0, off, n]) == whole, off


def test_vector_link_loops_cover_most_links_and_give_the_scalar_pass_doubles():
    # _small_links and _large_links take the scalar _link_pass's formulas, rounded
    # alike (no FMA anywhere): the split pass gives every link's loads, damping
    # terms, theta1, strain and mode exactly as the scalar pass over all links, and
    # the large-angle vector loop covers most of the links that stay large.
    K, st, hD = _moving_link_state()
    start = {k: getattr(st, k).copy() for k in LINK_STATE}
    n = len(st.lneg)
    cand = np.flatnonzero(st.large).astype(np.int64)
    lbuf = np.zeros((23, n))
    ok = np.zeros(n, np.int64)
    K._large_links(len(cand), cand, hD, st.x, st.q, st.hs, st.lneg, st.lpos, st.laxis,
                   *[st.Zp[r] for r in range(8)], st.t1p, st.prm, *[lbuf[r] for r in range(23)], ok)
    assert ok[:len(cand)].mean() > 0.5, ok[:len(cand)].mean()
    K._link_pass(0, n, False, hD, hD, st.x, st.q, st.hs, st.lneg, st.lpos, st.laxis, st.large, st.t1p,
                 st.Zp, st.strain, st.loads, st.prm, False, st.ev, np.arange(n, dtype=np.int64))
    scalar = [getattr(st, k).tobytes() for k in LINK_STATE]
    for k, v in start.items():
        getattr(st, k)[...] = v
    K._link_pass_split(0, n, False, hD, hD, st.x, st.q, st.hs, st.lneg, st.lpos, st.laxis, st.large,
                       st.t1p, st.Zp, st.strain, st.loads, st.prm, False, st.ev,
                       np.zeros((3, n), np.int64), lbuf)
    assert [getattr(st, k).tobytes() for k in LINK_STATE] == scalar


def test_vector_voxel_loop_gives_a_voxel_the_same_doubles_in_any_lane():
    # The same for the voxel pass (_voxel_pass_split: the vectorised loop, then
    # the scalar pass for the flagged voxels), with drag, floor contact and a
    # held voxel (which the vector loop flags): splitting the voxels at every
    # offset 1..8 moves each voxel to another lane; every output stays the same.
    from pipeline.sim import numba_kernels as K
    from pipeline.sim.numba_engine import NumbaState
    from pipeline.sim.topology import build_topology
    env = load_environment("water").with_(settle_time=0.0, eval_time=0.5, actuation_from_t0=True)
    st = NumbaState(build_topology(blobs(1, seed=5)), env)
    st.advance(0, 120)
    st.hold[3] = True
    names = ("x", "p", "q", "h", "static")
    start = {k: getattr(st, k).copy() for k in names}
    n = st.x.shape[1]
    redo = np.zeros(n, np.int64)
    lsum = np.zeros((6, n))

    def run(cuts):
        for k, v in start.items():
            getattr(st, k)[...] = v
        for v0, v1 in zip(cuts[:-1], cuts[1:]):
            K._voxel_pass_split(v0, v1, st.dt, st.x, st.p, st.q, st.h, st.s, st.hs, st.static,
                                st.hold, st.pos0, st.slot, st.loads, st.drag_A, st.drag_B, st.ext,
                                False, False, st.accI, st.accJ, True, True, st.prm, redo, lsum)
        return [getattr(st, k).tobytes() for k in names]

    whole = run([0, n])
    assert np.array_equal(st.x[:, 3], st.pos0[:, 3])          # the held voxel, redone by the scalar pass
    for off in range(1, 9):
        assert run([0, off, n]) == whole, off
    # and the scalar pass over every voxel gives the same doubles (no FMA anywhere)
    for k, v in start.items():
        getattr(st, k)[...] = v
    K._voxel_pass(0, n, st.dt, st.x, st.p, st.q, st.h, st.s, st.hs, st.static, st.hold, st.pos0, st.slot,
                  st.loads, st.drag_A, st.drag_B, st.ext, False, False, st.accI, st.accJ, True, True, st.prm,
                  np.arange(n, dtype=np.int64))
    assert [getattr(st, k).tobytes() for k in names] == whole
