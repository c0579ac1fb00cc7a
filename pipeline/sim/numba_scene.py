"""Scenes on the compiled backend (thesis S10; docs/scenes.md).

A scene couples its components through contacts, so its designs cannot be
stepped independently over a range of steps as a population is. Each step
is instead: one compiled call that applies this step's actuation and
computes the contact forces between components from the start-of-step
state (:func:`inter_contacts`, as :class:`pipeline.sim.contacts.InterContacts`
and the collision model of :mod:`pipeline.sim.collisions`), written into the
external-force array; then the unchanged per-design kernel
(:func:`pipeline.sim.numba_kernels.advance`) advances every design by that
one step, once per material with that material's parameter vector (a
component has one material). The pair list is the NumPy engine's
(:func:`pipeline.sim.contacts.grid_pairs`), rebuilt on the same rule: when
:func:`inter_contacts` reports that a surface voxel has moved more than
``REBUILD_MOVE`` L since the last rebuild, with the list radius of
:func:`pipeline.sim.contacts.list_radius`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pipeline.sim import numba_kernels as K
from pipeline.sim.contacts import InterContacts, grid_pairs

_JIT = K._JIT      # the kernels' compile settings (no FMA contraction: see there)


@njit(**_JIT)
def inter_contacts(k, flg, prm, act, cos_ph, sin_ph, s, x, p, surf, ref, mr2,
                   pi, pj, mvox, kvox, cvox, ext0, use_ext0, ext):
    """Step k's actuation (as advance applies it) and the contact forces of
    the listed pairs into ext (3, N) (on top of ext0 when use_ext0).
    Returns False, changing nothing but s, when the list must be rebuilt.

    Parameters
    ----------
    k : int
        The step about to be taken.
    flg, prm : ndarray
        The backend's flag and parameter vectors (:mod:`pipeline.sim.numba_kernels`).
    act : ndarray of bool, shape (N,)
        Which voxels are actuated.
    cos_ph, sin_ph : ndarray, shape (N,)
        Cosine and sine of each voxel's phase offset.
    s : ndarray, shape (N,)
        Voxel sizes; set to this step's actuated sizes (in place).
    x, p : ndarray, shape (3, N)
        Positions and momenta at the start of the step.
    surf : ndarray of int
        Surface voxels watched for the rebuild rule.
    ref : ndarray, shape (3, len(surf))
        Their positions at the last rebuild.
    mr2 : float
        Squared move (REBUILD_MOVE L)^2 that calls for a rebuild.
    pi, pj : ndarray of int
        The listed pairs between different components.
    mvox, kvox, cvox : ndarray, shape (N,)
        Mass, contact stiffness (2EL) and contact damping per voxel.
    ext0 : ndarray, shape (3, N) or (3, 1)
        Constant external force, added when ``use_ext0``.
    use_ext0 : bool
        Whether ``ext0`` is a real (3, N) force.
    ext : ndarray, shape (3, N)
        Output: the external force of this step (overwritten).

    Returns
    -------
    bool
        True when ``ext`` holds this step's forces; False when a surface voxel
        moved past the rebuild distance and the pair list must be rebuilt.
    """
    L, amp = prm[K.P_L], prm[K.P_AMP]
    if flg[K.F_ACT_T0] != 0 or k >= flg[K.F_NSETTLE]:
        wt = 2.0 * np.pi * prm[K.P_FREQ] * (k * prm[K.P_DT])
        sw, cw = math.sin(wt), math.cos(wt)
        for i in range(s.shape[0]):
            if act[i]:
                s[i] = L * (1.0 + amp * (sw * cos_ph[i] + cw * sin_ph[i]))
    for t in range(surf.shape[0]):
        i = surf[t]
        ddx = x[0, i] - ref[0, t]
        ddy = x[1, i] - ref[1, t]
        ddz = x[2, i] - ref[2, t]
        if ddx * ddx + ddy * ddy + ddz * ddz > mr2:
            return False
    N = x.shape[1]
    for i in range(N):
        for a in range(3):
            ext[a, i] = ext0[a, i] if use_ext0 else 0.0
    for t in range(pi.shape[0]):
        i, j = pi[t], pj[t]
        touch, pen, nx, ny, nz = K.contact_normal(x, s, i, j)
        if not touch:
            continue
        vrx = p[0, i] / mvox[i] - p[0, j] / mvox[j]
        vry = p[1, i] / mvox[i] - p[1, j] / mvox[j]
        vrz = p[2, i] / mvox[i] - p[2, j] / mvox[j]
        ki, kj = kvox[i], kvox[j]
        kc = ki if ki == kj else 2.0 * ki * kj / (ki + kj)
        cc = 0.5 * (cvox[i] + cvox[j])
        f = kc * pen + cc * (vrx * nx + vry * ny + vrz * nz)
        ext[0, j] += f * nx
        ext[1, j] += f * ny
        ext[2, j] += f * nz
        ext[0, i] -= f * nx
        ext[1, i] -= f * ny
        ext[2, i] -= f * nz
    return True


class SceneStepper:
    """Drives a :class:`pipeline.sim.numba_engine.NumbaState` whose topology
    is a scene: step by step, contacts between components through the
    external-force slot, one kernel call per material."""

    def __init__(self, st, prm_of: list[np.ndarray], design_mat: np.ndarray, c_vox, ext0) -> None:
        self.st = st
        topo = st.topo
        self.prm_of = prm_of
        self.groups = [np.flatnonzero(design_mat == g).astype(np.int64) for g in range(len(prm_of))]
        self.groups = [(g, d) for g, d in enumerate(self.groups) if d.size]
        N = topo.n_voxels
        self.mvox = np.ascontiguousarray(np.broadcast_to(c_vox.m, (N,)), dtype=np.float64)
        self.kvox = np.ascontiguousarray(np.broadcast_to(c_vox.k_collision, (N,)), dtype=np.float64)
        self.cvox = np.ascontiguousarray(np.broadcast_to(c_vox.c_collision, (N,)), dtype=np.float64)
        self.use_ext0 = ext0 is not None
        self.ext0 = (np.ascontiguousarray(ext0, dtype=np.float64) if ext0 is not None else np.zeros((3, 1)))
        self.inter = InterContacts(topo, st.env.voxel_size, st.env.edge_amplitude)
        self.surf = self.inter.surface.astype(np.int64)
        self.ref = np.zeros((3, len(self.surf)))
        self.mr2 = self.inter.move_r2
        self.pi = self.pj = np.zeros(0, np.int64)
        self.built = False
        st.ext = np.zeros((3, N))
        st.flg[K.F_EXT] = 1
        self.rebuilds = 0

    def _rebuild(self) -> None:
        st = self.st
        self.pi, self.pj = grid_pairs(st.x, self.inter.surface, self.inter.comp, self.inter.radius)
        self.pi = self.pi.astype(np.int64)
        self.pj = self.pj.astype(np.int64)
        self.ref = np.ascontiguousarray(st.x[:, self.surf])
        self.built = True
        self.rebuilds += 1

    def advance(self, k0: int, k1: int) -> None:
        st = self.st
        if not self.built:
            self._rebuild()
        prm0 = self.prm_of[0]
        for k in range(k0, k1):
            while not inter_contacts(k, st.flg, prm0, st.act, st.cos_ph, st.sin_ph, st.s, st.x, st.p,
                                     self.surf, self.ref, self.mr2, self.pi, self.pj, self.mvox, self.kvox,
                                     self.cvox, self.ext0, self.use_ext0, st.ext):
                self._rebuild()
            for g, designs in self.groups:
                st.run_designs(designs, k, k + 1, self.prm_of[g])
