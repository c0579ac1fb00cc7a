"""The compiled backend's state and stepping (thesis S3; docs/simulator.md).

:class:`NumbaState` holds a batch in the same structure-of-arrays voxel
layout as :class:`pipeline.sim.engine.BatchState` (``x``, ``p``, ``q``,
``h``, ``s``, ``static`` as (3|4, N) / (N,) float arrays, ``c``, ``topo``),
so observers and the driver read and write either the same way. Links are
re-ordered so that each design's links are contiguous; link state
``t1p``, ``large``, ``strain`` is per link, row-major, while ``Zp`` (8,
links) and ``loads`` (12, links + 1) are one row per field, as the vector
link loop of :mod:`pipeline.sim.numba_kernels` stores them.

Designs are independent, so :meth:`NumbaState.advance` steps them on
``threads`` Python threads through the GIL-free kernel, each thread taking
the next design (largest first) when it has finished one
(:func:`run_largest_first`): the cost of a design per voxel varies by 3x
(large-angle links, contacts, designs frozen as unstable), so groups fixed
by voxel count left one thread waiting. A design's doubles do not depend on
which thread ran it, nor on what else is in the batch.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from pipeline.sim import numba_kernels as K
from pipeline.sim import contacts
from pipeline.sim.collisions import EXCLUDE_HOPS
from pipeline.sim.engine import CHECK_EVERY, Constants, PoissonEffects
from pipeline.sim.environment import Environment
from pipeline.sim.topology import Topology

_REASONS = {K.R_STATE: "non-finite state or runaway speed", K.R_FLOOR: "voxel passed through the floor",
            K.R_STRAIN: "axial strain > 100"}
_pools: dict[int, ThreadPoolExecutor] = {}
_pool_lock = threading.Lock()


def _pool(n: int) -> ThreadPoolExecutor:
    with _pool_lock:
        if n not in _pools:
            _pools[n] = ThreadPoolExecutor(max_workers=n, thread_name_prefix="xenoloop-sim")
        return _pools[n]


def pack_params(c: Constants, env: Environment, dt: float) -> np.ndarray:
    """The constants of one batch as the compiled kernel's parameter vector.

    Parameters
    ----------
    c : Constants
        Per-material constants (docs/physics.md 1, 2.1).
    env : Environment
        Damping, friction, gravity, actuation and drag settings.
    dt : float
        The time step (s).

    Returns
    -------
    ndarray, shape (K.N_PARAMS,)
        Float64 entries at the ``P_*`` indices of
        :mod:`pipeline.sim.numba_kernels`.
    """
    prm = np.zeros(K.N_PARAMS)
    prm[K.P_L], prm[K.P_M], prm[K.P_MINV], prm[K.P_I], prm[K.P_IINV] = c.L, c.m, 1.0 / c.m, c.I, 1.0 / c.I
    prm[K.P_CM], prm[K.P_CI] = c.cM, c.cI
    prm[K.P_A1], prm[K.P_A2], prm[K.P_B1], prm[K.P_B2], prm[K.P_B3] = c.a1, c.a2, c.b1, c.b2, c.b3
    prm[K.P_SA1], prm[K.P_SB1], prm[K.P_SB2], prm[K.P_SA2], prm[K.P_SB3] = c.sA1, c.sB1, c.sB2, c.sA2, c.sB3
    prm[K.P_KFLOOR], prm[K.P_KCOLL], prm[K.P_CCOLL] = c.k_floor, c.k_collision, c.c_collision
    prm[K.P_EHAT], prm[K.P_NU], prm[K.P_E] = c.E_hat, c.nu, c.E
    prm[K.P_DT], prm[K.P_ZINT], prm[K.P_ZGLOB], prm[K.P_ZCOLL] = dt, env.zeta_internal, env.zeta_global, env.zeta_collision
    prm[K.P_MUS], prm[K.P_MUK], prm[K.P_GRAV] = env.mu_static, env.mu_kinetic, env.gravity
    prm[K.P_FREQ], prm[K.P_AMP], prm[K.P_DRAGC] = env.freq, env.edge_amplitude, env.drag.coefficient
    prm[K.P_LISTR2] = (contacts.list_radius(env.edge_amplitude) * c.L) ** 2   # one rule: contacts.py
    prm[K.P_MOVER2] = (contacts.REBUILD_MOVE * c.L) ** 2
    return prm


def candidate_pairs(topo: Topology, hops: int = EXCLUDE_HOPS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """collisions.candidate_pairs (the same pairs in the same order), by a
    compiled breadth-first search per surface voxel instead of sparse matrix
    products: a paper-scale batch's pairs in tens of milliseconds instead of
    ~0.35 s.

    Parameters
    ----------
    topo : Topology
        The batch.
    hops : int
        Pairs joined by a path of at most this many links never collide
        (thesis S3: 5).

    Returns
    -------
    ci, cj, cd : ndarray of int64
        Both voxels (``ci < cj``) and the design of every candidate pair,
        grouped by design.
    """
    N = topo.n_voxels
    ends = np.concatenate([topo.neg, topo.pos]).astype(np.int64)
    other = np.concatenate([topo.pos, topo.neg]).astype(np.int64)
    order = np.argsort(ends, kind="stable")
    adj_idx = np.ascontiguousarray(other[order])
    adj_ptr = np.zeros(N + 1, np.int64)
    np.cumsum(np.bincount(ends, minlength=N), out=adj_ptr[1:])
    offsets = np.asarray(topo.offsets, np.int64)
    surface = np.ascontiguousarray(topo.n_links_of < 6)
    z = np.zeros(0, np.int64)
    n = K._candidate_count_or_fill(offsets, adj_ptr, adj_idx, surface, hops, z, z, z, False)
    ci, cj, cd = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
    K._candidate_count_or_fill(offsets, adj_ptr, adj_idx, surface, hops, ci, cj, cd, True)
    return ci, cj, cd


def run_largest_first(sizes: np.ndarray, n_threads: int, work) -> None:
    """Call ``work(b)`` once for every design b, on ``n_threads`` threads of
    a shared pool, largest ``sizes`` first; each thread takes the next
    design when it has finished one (dynamic scheduling).

    Parameters
    ----------
    sizes : ndarray
        Work estimate per design (voxel counts): only the order uses it.
    n_threads : int
        Threads wanted; clipped to 1..len(sizes). One thread runs in the
        calling thread.
    work : callable
        Called with a design index; an exception is raised here after the
        other threads have finished their current designs.
    """
    order = [int(b) for b in np.argsort(-np.asarray(sizes), kind="stable")]
    n = max(1, min(n_threads, len(order)))
    if n == 1:
        for b in order:
            work(b)
        return
    queue = iter(order)
    lock = threading.Lock()

    def worker() -> None:
        while True:
            with lock:
                b = next(queue, None)
            if b is None:
                return
            work(b)

    futs = [_pool(n).submit(worker) for _ in range(n)]
    for f in futs:
        f.result()


class NumbaState:
    """One batch on the compiled backend."""

    backend = "numba"

    def __init__(self, topo: Topology, env: Environment, external_force: np.ndarray | None = None,
                 threads: int = 1):
        self.topo, self.env = topo, env
        self.c = c = Constants(env)
        N, B = topo.n_voxels, topo.n_designs
        L = env.voxel_size
        self.dt = dt = env.time_step
        self.total = env.settle_steps + env.eval_steps
        # voxel state, the engine's layout
        self.pos0 = np.ascontiguousarray(topo.lattice.T.astype(np.float64) * L)
        self.x = self.pos0.copy()
        self.p = np.zeros((3, N))
        self.q = np.zeros((4, N))
        self.q[0] = 1.0
        self.h = np.zeros((3, N))
        self.s = np.full(N, L)
        self.hs = np.full(N, 0.5 * L)
        self.static = np.ones(N, np.bool_)
        self.hold = topo.fixed.astype(np.bool_).copy()
        self.act = topo.actuated.astype(np.bool_)
        ph = topo.phase_cycles
        self.cos_ph = np.where(self.act, np.cos(2.0 * np.pi * ph), 0.0)
        self.sin_ph = np.where(self.act, np.sin(2.0 * np.pi * ph), 0.0)
        ex = topo.exposed.astype(float)
        self.drag_A = np.ascontiguousarray(0.5 * (ex[1::2] - ex[0::2]))
        self.drag_B = np.ascontiguousarray(-0.5 * (ex[0::2] + ex[1::2]))
        self.ext = (np.ascontiguousarray(external_force, dtype=np.float64) if external_force is not None
                    else np.zeros((3, 1)))
        # links, each design's contiguous (within a design: by axis, then Neg voxel)
        axis = np.zeros(len(topo.neg), np.int64)
        for a, sl in enumerate(topo.axis_slices):
            axis[sl] = a
        order = np.argsort(topo.link_design, kind="stable")
        self.lneg = np.ascontiguousarray(topo.neg[order], dtype=np.int64)
        self.lpos = np.ascontiguousarray(topo.pos[order], dtype=np.int64)
        self.laxis = np.ascontiguousarray(axis[order])
        Lk = len(order)
        self.loff = np.searchsorted(topo.link_design[order], np.arange(B + 1)).astype(np.int64)
        self.voff = np.asarray(topo.offsets, np.int64)
        self.slot = np.full((N, 6), Lk, np.int64)     # Lk: the all-zero load column
        self.slot[self.lneg, self.laxis] = np.arange(Lk)
        self.slot[self.lpos, 3 + self.laxis] = np.arange(Lk)
        self.large = np.zeros(Lk, np.bool_)
        self.t1p = np.zeros((Lk, 2))
        self.Zp = np.zeros((8, Lk))
        self.strain = np.zeros(Lk + 1)                # [Lk] stays 0 (missing links)
        self.loads = np.zeros((12, Lk + 1))             # [:, Lk] stays 0 (missing links)
        # per design
        self.first = np.ones(B, np.bool_)
        self.Dprev = np.zeros(B)
        self.unstable = np.zeros(B, np.bool_)
        self.reason = np.zeros(B, np.int64)
        self.hits = np.zeros(B, np.int64)
        # self-collision (collisions.Collider's broad phase, per design)
        if env.collisions:
            ci, cj, cd = candidate_pairs(topo)
            self.ci, self.cj = ci.astype(np.int64), cj.astype(np.int64)
            self.cand_off = np.searchsorted(cd, np.arange(B + 1)).astype(np.int64)
        else:
            self.ci = self.cj = np.zeros(0, np.int64)
            self.cand_off = np.zeros(B + 1, np.int64)
        self.plist = np.zeros(len(self.ci), np.int64)
        self.plen = np.zeros(B, np.int64)
        self.built = np.zeros(B, np.bool_)
        self.ref_pos = self.x.copy()
        self.surface = (topo.n_links_of < 6).astype(np.bool_)
        self.accI = np.zeros((3, N))
        self.accJ = np.zeros((3, N))
        # Poisson volume effects (nu != 0)
        if env.poisson:
            pe = PoissonEffects(topo, c)
            self.count = np.ascontiguousarray(pe.count)
            self.tension = np.ascontiguousarray(pe.tension, dtype=np.bool_)
            self.all_tension = np.ascontiguousarray(pe.all_tension, dtype=np.bool_)
            self.ev = np.zeros((3, N))
        else:
            self.count, self.ev = np.zeros((3, 1)), np.zeros((3, 1))
            self.tension = np.zeros((3, 1), np.bool_)
            self.all_tension = np.zeros(1, np.bool_)
        self.prm = pack_params(c, env, dt)
        self.flg = np.zeros(K.N_FLAGS, np.int64)
        self.flg[K.F_FLOOR] = env.floor
        self.flg[K.F_DRAG] = env.drag.enabled
        self.flg[K.F_COLL] = env.collisions
        self.flg[K.F_POISSON] = bool(env.poisson)
        self.flg[K.F_EXT] = external_force is not None
        self.flg[K.F_ACT_T0] = env.actuation_from_t0
        self.flg[K.F_NSETTLE], self.flg[K.F_TOTAL], self.flg[K.F_CHECK] = env.settle_steps, self.total, CHECK_EVERY
        self.sample_at = np.zeros(max(self.total, 1), np.bool_)
        self.threads = threads
        self._sizes = np.diff(topo.offsets)
        self._all = np.arange(B, dtype=np.int64)
        self._one = [self._all[b:b + 1] for b in range(B)]
        self.scene = self._scene_stepper(topo, env, dt, external_force)

    def _scene_stepper(self, topo: Topology, env: Environment, dt: float, external_force):
        """Scenes (docs/scenes.md): a parameter vector per material and, when
        components touch each other, the step-by-step driver of
        :mod:`pipeline.sim.numba_scene`; None for a population batch."""
        from pipeline.sim.materials import design_materials
        mats = design_materials(topo, env)
        if mats is None and not topo.interacting:
            return None
        from pipeline.sim.numba_scene import SceneStepper
        if mats is None:
            prm_of, design_mat = [self.prm], np.zeros(topo.n_designs, np.int64)
        else:
            E, rho, mus, muk = mats
            table, design_mat = np.unique(np.stack([E, rho, mus, muk], 1), axis=0, return_inverse=True)
            prm_of = []
            for e, r, ms, mk in table:
                prm = pack_params(Constants(env, float(e), float(r)), env, dt)
                prm[K.P_MUS], prm[K.P_MUK] = ms, mk
                prm_of.append(prm)
            dv = topo.design_of
            self.c = Constants(env, E[dv], rho[dv])    # per voxel, as the NumPy engine's
        return SceneStepper(self, prm_of, np.asarray(design_mat, np.int64).ravel(), self.c, external_force)

    # ------------------------------------------------------------------
    def set_samples(self, steps) -> None:
        self.sample_at[:] = False
        for k in steps:
            self.sample_at[k] = True

    def _run(self, designs: np.ndarray, k0: int, k1: int, prm: np.ndarray | None = None) -> None:
        K.advance(designs, k0, k1, self.flg, self.prm if prm is None else prm, self.sample_at,
                  self.voff, self.loff,
                  self.x, self.p, self.q, self.h, self.s, self.hs, self.static, self.hold, self.pos0,
                  self.act, self.cos_ph, self.sin_ph, self.drag_A, self.drag_B, self.ext,
                  self.slot, self.lneg, self.lpos, self.laxis, self.large, self.t1p, self.Zp,
                  self.strain, self.loads, self.first, self.Dprev, self.unstable, self.reason, self.hits,
                  self.ci, self.cj, self.cand_off, self.plist, self.plen, self.built, self.ref_pos,
                  self.surface, self.accI, self.accJ, self.count, self.tension, self.all_tension, self.ev)

    def advance(self, k0: int, k1: int) -> None:
        """Steps k0 .. k1 - 1 of every design."""
        if k1 <= k0:
            return
        if self.scene is not None:     # components interact: one thread, step by step
            self.scene.advance(k0, k1)
            return
        if self.threads <= 1 or len(self._one) == 1:
            self._run(self._all, k0, k1)
            return
        run_largest_first(self._sizes, self.threads, lambda b: self._run(self._one[b], k0, k1))

    run_designs = _run

    @property
    def contact_hits(self) -> np.ndarray:
        return self.hits.astype(float)

    def unstable_reason(self, b: int) -> str | None:
        return _REASONS.get(int(self.reason[b])) if self.unstable[b] else None


def warm_up() -> float:
    """Compile (or load from the cache) the kernel once; returns seconds.

    Returns
    -------
    float
        Wall-clock seconds the compile or cache load took.
    """
    import time

    from pipeline.design import make_design
    from pipeline.sim.environment import load_environment
    from pipeline.sim.topology import build_topology
    t0 = time.perf_counter()
    body = np.ones((2, 2, 2), int)
    body[0, 0, 0] = 2
    topo = build_topology([make_design(body)])
    env = load_environment("water").with_(settle_time=0.0, eval_time=2 * 0.0032)
    st = NumbaState(topo, env)
    st.advance(0, 1)
    return time.perf_counter() - t0


__all__ = ["NumbaState", "candidate_pairs", "pack_params", "run_largest_first", "warm_up"]
