"""The time step: Voxelyze 0.9.92's soft-voxel model, batched over designs
(thesis S3 and chapter 2; Hiller & Lipson 2014; PHYSICS.md sections 2.1-2.11).

Every voxel is a point mass with rotational inertia and an orientation
quaternion; every face-adjacent pair is joined by an Euler-Bernoulli beam.
One step (PHYSICS.md 2.6) is:

1. link forces for all links from the current state (Jacobi order),
2. self-collision forces from start-of-step positions (2.9),
3. per voxel: loads -> drag (2.11) -> floor contact and Coulomb friction
   (2.5) -> semi-implicit Euler update of momentum, position, angular
   momentum and orientation.

All arrays are structure-of-arrays over the flat voxel / link lists of the
whole batch (see :mod:`pipeline.sim.topology`); nothing loops over voxels,
links or designs in Python inside a step.
"""

from __future__ import annotations

import math

import numpy as np
try:  # scipy's compiled kernel behind `csc @ vector`; the wrapper costs more than the product
    from scipy.sparse._sparsetools import csc_matvec as _csc_matvec
except ImportError:  # pragma: no cover - private API moved
    def _csc_matvec(n_row, n_col, indptr, indices, data, x, y):
        import scipy.sparse as _sp
        y += _sp.csc_matrix((data, indices, indptr), shape=(n_row, n_col)) @ x

from pipeline.design import Design
from pipeline.sim._alloc import tune_allocator
from pipeline.sim.api import SimResult, Trajectory
from pipeline.sim.environment import Environment
from pipeline.sim.quaternion import (angle_to_pos_x, from_rotation_vector, mat_t_vec, mat_vec, qmul,
                                     rotate, rotate_inv, rotation_matrix, to_rotation_vector)
from pipeline.sim.topology import Topology, build_topology

#: small-angle hysteresis of a link (PHYSICS.md 2.2 step 4)
SA_BOND_BEND_RAD = 0.05
SA_BOND_EXT_PERC = 0.50
HYSTERESIS_FACTOR = 1.2
#: Voxelyze reports divergence above this axial strain
MAX_STRAIN = 100.0
#: stability checks every this many steps (per design)
CHECK_EVERY = 16


class Constants:
    """Per-material constants (PHYSICS.md 1, 2.1), all from E, rho, nu, L."""

    def __init__(self, env: Environment):
        L, E, rho, nu = env.voxel_size, env.E, env.density, env.poisson
        self.L = L
        self.E = E
        self.nu = nu
        self.m = rho * L ** 3
        self.I = self.m * L * L / 6.0
        self.cM = 2.0 * math.sqrt(self.m * E * L)
        self.cI = 2.0 * math.sqrt(self.I * E * L ** 3)
        self.a1 = E * L
        self.a2 = E * L ** 3 / (12.0 * (1.0 + nu))
        self.b1 = E * L
        self.b2 = E * L * L / 2.0
        self.b3 = E * L ** 3 / 6.0
        self.sA1 = math.sqrt(self.a1)
        self.sB1 = math.sqrt(self.b1)
        self.sB2 = math.sqrt(self.b2 * L / 2.0)
        self.sA2 = math.sqrt(self.a2 * L * L / 6.0)
        self.sB3 = math.sqrt(self.b3 * L * L / 6.0)
        self.k_floor = 2.0 * E * L
        self.k_collision = 2.0 * E * L           # harmonic mean of equal 2EL values
        self.c_collision = env.zeta_collision * self.cM
        self.E_hat = E / ((1.0 - 2.0 * nu) * (1.0 + nu)) if nu else E


class PoissonEffects:
    """Volume effects for nu != 0 (Voxelyze 0.9.92; PHYSICS.md 2.10; not used
    by the published runs, which had nu = 0)."""

    def __init__(self, topo: Topology, c: "Constants"):
        import scipy.sparse as sp
        N, Lk = topo.n_voxels, len(topo.neg)
        self.c = c
        self.N = N
        cols = np.arange(Lk)
        self.axis_of = np.zeros(Lk, np.int64)
        for a, sl in enumerate(topo.axis_slices):
            self.axis_of[sl] = a
        self.inc = []          # per axis: (N, L) incidence of that axis's links
        self.count = np.zeros((3, N))
        for a, sl in enumerate(topo.axis_slices):
            sel = cols[sl]
            data = np.ones(2 * len(sel))
            rows = np.concatenate([topo.neg[sel], topo.pos[sel]])
            cc = np.concatenate([sel, sel])
            m = sp.csr_matrix((data, (rows, cc)), shape=(N, Lk))
            m.sort_indices()
            self.inc.append(m)
            self.count[a] = np.asarray(m.sum(axis=1)).ravel()
        fixed = topo.fixed.astype(float)
        # an axis is "in tension" with two links, or one link plus a fixed end
        self.tension = (self.count == 2) | ((self.count == 1) & (fixed[None, :] > 0))
        self.all_tension = self.tension.all(0)
        self.neg, self.pos = topo.neg, topo.pos
        # transverse axes of each link axis
        tb = np.array([1, 0, 0])
        tc = np.array([2, 2, 1])
        self.tb, self.tc = tb[self.axis_of], tc[self.axis_of]

    def voxel_strains(self, prev_strain: np.ndarray) -> np.ndarray:
        nu = self.c.nu
        eps = np.zeros((3, self.N))
        for a in range(3):
            s = self.inc[a] @ prev_strain
            with np.errstate(invalid="ignore", divide="ignore"):
                eps[a] = np.where(self.count[a] > 0, s / self.count[a], 0.0)
        tsum = (eps * self.tension).sum(0)
        lateral = (1.0 + tsum) ** (-nu) - 1.0
        repl = ~self.tension & ~self.all_tension[None, :]
        return np.where(repl, lateral[None, :], eps)

    def axial_force(self, prev_strain: np.ndarray, strain: np.ndarray) -> np.ndarray:
        """sigma A_t with sigma = E_hat((1 - nu) eps + nu S_t)."""
        c = self.c
        ev = self.voxel_strains(prev_strain)
        L2 = c.L * c.L
        eb_n, ec_n = ev[self.tb, self.neg], ev[self.tc, self.neg]
        eb_p, ec_p = ev[self.tb, self.pos], ev[self.tc, self.pos]
        At = 0.5 * L2 * ((1 + eb_n) * (1 + ec_n) + (1 + eb_p) * (1 + ec_p))
        St = 0.5 * ((eb_n + ec_n) + (eb_p + ec_p))
        return c.E_hat * ((1.0 - c.nu) * strain + c.nu * St) * At


class BatchState:
    """Voxel and link state of one batch, plus preallocated buffers."""

    def __init__(self, topo: Topology, env: Environment):
        self.topo = topo
        self.env = env
        self.c = Constants(env)
        N, Lk = topo.n_voxels, len(topo.neg)
        L = env.voxel_size
        self.pos0 = (topo.lattice.T.astype(np.float64) * L).copy()    # (3, N)
        # x and q are views into arrays with one extra row holding -x (resp.
        # -q_x): the axis relabelling of a gather then needs no sign pass
        self._xe = np.zeros((4, N))
        self._xe[0:3] = self.pos0
        self.x = self._xe[0:3]
        self.p = np.zeros((3, N))
        self._qe = np.zeros((5, N))
        self._qe[0] = 1.0
        self.q = self._qe[0:4]
        self.h = np.zeros((3, N))
        self.static = np.ones(N, bool)      # the flag starts true at reset
        self.s = np.full(N, L)              # current rest edge per voxel
        # link state
        self.small = np.ones(Lk, bool)
        self.u_prev = np.zeros((3, Lk))
        self.t1_prev = np.zeros((3, Lk))
        self.t2_prev = np.zeros((3, Lk))
        self.first = True
        self.strain = np.zeros(Lk)
        self.large_prev = np.zeros(0, np.int64)   # links in large-angle mode last step
        self.large_mask_prev = np.zeros(Lk, bool)
        self.poisson = PoissonEffects(topo, self.c) if env.poisson else None
        # flattened gather indices with the axis relabelling folded in:
        # Y: (x, y, z) -> (y, -x, z); Z: (x, y, z) -> (z, y, -x)
        perm = np.zeros((3, Lk), np.int64)
        xs, ys, zs = topo.axis_slices
        perm[0, xs], perm[1, xs], perm[2, xs] = 0, 1, 2
        perm[0, ys], perm[1, ys], perm[2, ys] = 1, 0, 2
        perm[0, zs], perm[1, zs], perm[2, zs] = 2, 1, 0
        perm[1, ys] = 3   # -x row
        perm[2, zs] = 3
        self.gv_neg = perm * N + topo.neg[None, :]
        self.gv_pos = perm * N + topo.pos[None, :]
        self.gq_neg = np.vstack([topo.neg[None, :], (perm + 1) * N + topo.neg[None, :]])
        self.gq_pos = np.vstack([topo.pos[None, :], (perm + 1) * N + topo.pos[None, :]])
        self.scatter = _relabel_scatter(topo)   # link-end loads -> voxel loads
        self.loads = np.zeros((6, 2 * Lk))
        self.out_loads = np.zeros((6, N))
        self.unstable = np.zeros(topo.n_designs, bool)
        self.unstable_reason: list[str | None] = [None] * topo.n_designs
        self.frozen = np.zeros(N, bool)
        self.hold = topo.fixed.copy()      # voxels reset every step: clamped or frozen (diverged)
        self.hold_any = bool(self.hold.any())
        ex = topo.exposed
        # drag: -1 where the +face is exposed, +1 where the -face is (2.11)
        self.drag_sign = (-ex[0::2].astype(float), ex[1::2].astype(float))

    # ------------------------------------------------------------------
    def link_forces(self, dt_prev: float) -> np.ndarray:
        """PHYSICS.md 2.2-2.3: loads of every link end in its voxel's body
        frame, scattered to voxels; returns [Fx, Fy, Fz, Mx, My, Mz] (N,)."""
        c = self.c
        topo = self.topo
        xe, qe = self._xe, self._qe
        np.negative(xe[0], out=xe[3])
        np.negative(qe[1], out=qe[4])
        xf = xe.reshape(-1)
        qf = qe.reshape(-1)
        d = np.take(xf, self.gv_pos)            # relabelled x2 - x1
        d -= np.take(xf, self.gv_neg)
        q1 = np.take(qf, self.gq_neg)           # relabelled orientations
        q2 = np.take(qf, self.gq_pos)
        ql = (q1[0], -q1[1], -q1[2], -q1[3])    # conj(q~1)
        px, py, pz = rotate(ql, (d[0], d[1], d[2]))
        a2w, a2x, a2y, a2z = qmul(ql, (q2[0], q2[1], q2[2], q2[3]))
        l0 = 0.5 * (np.take(self.s, topo.neg) + np.take(self.s, topo.pos))
        with np.errstate(divide="ignore", invalid="ignore"):
            turn = (np.abs(pz) + np.abs(py)) / px
        stretch = np.abs(1.0 - px / l0)
        small = self.small
        enter = ~small & (turn < SA_BOND_BEND_RAD) & (stretch < SA_BOND_EXT_PERC)
        leave = small & ((turn > HYSTERESIS_FACTOR * SA_BOND_BEND_RAD)
                         | (stretch > HYSTERESIS_FACTOR * SA_BOND_EXT_PERC))
        switched = np.flatnonzero(enter | leave)
        if switched.size:
            small = (small | enter) & ~leave
            self.small = small
        ux = px - l0
        uy, uz = py, pz
        large = np.flatnonzero(~small)
        if large.size:
            # large-angle mode: align d with +X (qa), fold qa into angle2
            vx, vy, vz = px[large], py[large], pz[large]
            qa = angle_to_pos_x((vx, vy, vz))
            na = qmul(qa, (a2w[large], a2x[large], a2y[large], a2z[large]))
            a2w[large], a2x[large], a2y[large], a2z[large] = na
            r1 = to_rotation_vector(qa)
            ux[large] = np.sqrt(vx * vx + vy * vy + vz * vz) - l0[large]
            uy = uy.copy()
            uz = uz.copy()
            uy[large] = 0.0
            uz[large] = 0.0
        t2x, t2y, t2z = to_rotation_vector((a2w, a2x, a2y, a2z))
        strain = ux / l0
        if self.poisson is not None:
            # volume effects (PHYSICS.md 2.10), from last step's strains
            f1x = self.poisson.axial_force(self.strain, strain)
        else:
            f1x = (c.E * c.L * c.L) * strain     # nu = 0: sigma = E eps, A = L^2
        self.strain = strain  # divergence test (> 100) at check steps; Poisson next step
        b1, b2, b3, a2c = c.b1, c.b2, c.b3, c.a2
        # elastic part with theta1 = 0 (small mode); large links corrected below
        f1y = b1 * uy - b2 * t2z
        f1z = b1 * uz + b2 * t2y
        m1x = a2c * t2x
        bu_z = b2 * uz
        bu_y = b2 * uy
        m1y = -bu_z - b3 * t2y
        m1z = bu_y - b3 * t2z
        m2y = -bu_z - (2.0 * b3) * t2y
        m2z = bu_y - (2.0 * b3) * t2z
        if large.size:
            t1x, t1y, t1z = r1
            f1y[large] -= b2 * t1z
            f1z[large] += b2 * t1y
            m1x[large] -= a2c * t1x
            m1y[large] -= (2.0 * b3) * t1y
            m1z[large] -= (2.0 * b3) * t1z
            m2y[large] -= b3 * t1y
            m2z[large] -= b3 * t1z
        m2x = -m1x
        up, t1p, t2p = self.u_prev, self.t1_prev, self.t2_prev
        if not self.first:
            # bond damping on the half increments since the last step (2.3)
            D = 2.0 * math.sqrt(c.m) * self.env.zeta_internal / dt_prev
            dux = ux - up[0]
            duy = uy - up[1]
            duz = uz - up[2]
            d2x = t2x - t2p[0]
            d2y = t2y - t2p[1]
            d2z = t2z - t2p[2]
            # theta1 = 0 on small-angle links: the full pass uses theta2 only,
            # links in large mode now or last step get their theta1 terms below
            s1y, s1z, tw = d2y, d2z, d2x
            e1y, e1z = d2y, d2z
            e2y, e2z = 2.0 * d2y, 2.0 * d2z
            if switched.size:   # no damping on a link's switch step
                for arr in (dux, duy, duz, d2x, d2y, d2z, e2y, e2z):
                    arr[switched] = 0.0
            h = 0.5 * D          # the 1/2 of the half increments
            sA1, sB1, sB2, sA2, sB3 = c.sA1, c.sB1, c.sB2, c.sA2, c.sB3
            f1x += (h * sA1) * dux
            f1y += (h * sB1) * duy - (h * sB2) * s1z
            f1z += (h * sB1) * duz + (h * sB2) * s1y
            hh = 0.5 * h         # moments carry another 1/2
            tors = (hh * sA2) * tw
            m1x += tors
            m2x -= tors
            cz = (hh * sB2) * duz
            cy = (hh * sB2) * duy
            m1y -= cz + (hh * sB3) * e1y
            m1z -= (hh * sB3) * e1z - cy
            m2y -= cz + (hh * sB3) * e2y
            m2z -= (hh * sB3) * e2z - cy
            U = (np.flatnonzero(~small | self.large_mask_prev)
                 if (large.size or self.large_prev.size) else large)
            if U.size:
                d1x = -t1p[0, U]
                d1y = -t1p[1, U]
                d1z = -t1p[2, U]
                if large.size:
                    pos_in_U = np.searchsorted(U, large)
                    d1x[pos_in_U] += t1x
                    d1y[pos_in_U] += t1y
                    d1z[pos_in_U] += t1z
                if switched.size:
                    keep = ~(enter | leave)[U]
                    d1x, d1y, d1z = d1x * keep, d1y * keep, d1z * keep
                f1y[U] -= (h * sB2) * d1z
                f1z[U] += (h * sB2) * d1y
                tc = (hh * sA2) * d1x
                m1x[U] -= tc
                m2x[U] += tc
                m1y[U] -= (hh * sB3) * (2.0 * d1y)
                m1z[U] -= (hh * sB3) * (2.0 * d1z)
                m2y[U] -= (hh * sB3) * d1y
                m2z[U] -= (hh * sB3) * d1z
        self.first = False
        up[0], up[1], up[2] = ux, uy, uz
        t2p[0], t2p[1], t2p[2] = t2x, t2y, t2z
        if self.large_prev.size:
            t1p[:, self.large_prev] = 0.0
        if large.size:
            t1p[0, large], t1p[1, large], t1p[2, large] = t1x, t1y, t1z
        self.large_prev = large
        self.large_mask_prev = ~small
        # back to each voxel's body frame (PHYSICS.md 2.3 "Back-transform");
        # F2 = -F1 in the link frame, so take it before F1 is rotated
        R2 = rotation_matrix((a2w, a2x, a2y, a2z))
        nf = (-f1x, -f1y, -f1z)
        f2x, f2y, f2z = mat_t_vec(R2, nf)
        m2x, m2y, m2z = mat_t_vec(R2, (m2x, m2y, m2z))
        if large.size:
            f1l = rotate_inv(qa, (f1x[large], f1y[large], f1z[large]))
            m1l = rotate_inv(qa, (m1x[large], m1y[large], m1z[large]))
            f1x[large], f1y[large], f1z[large] = f1l
            m1x[large], m1y[large], m1z[large] = m1l
        Lk = len(topo.neg)
        ld = self.loads
        ld[0, :Lk], ld[1, :Lk], ld[2, :Lk] = f1x, f1y, f1z
        ld[0, Lk:], ld[1, Lk:], ld[2, Lk:] = f2x, f2y, f2z
        ld[3, :Lk], ld[4, :Lk], ld[5, :Lk] = m1x, m1y, m1z
        ld[3, Lk:], ld[4, Lk:], ld[5, Lk:] = m2x, m2y, m2z
        # one product per load type maps (component, link end) to (component,
        # voxel), undoing the axis relabelling on the way (see _relabel_scatter)
        S = self.scatter
        out = self.out_loads
        out.fill(0.0)
        for k in (0, 3):
            _csc_matvec(S.shape[0], S.shape[1], S.indptr, S.indices, S.data,
                        ld[k:k + 3].reshape(-1), out[k:k + 3].reshape(-1))
        return out


def _relabel_scatter(topo: Topology):
    """Sparse (3N x 6L) map from link-end loads, laid out as
    [component][neg ends | pos ends] in each link's canonical frame, to
    voxel body-frame loads [component][voxel]. It folds in the inverse axis
    relabelling (PHYSICS.md 2.3: Y: (x,y,z) -> (-y,x,z); Z: (x,y,z) ->
    (-z,y,x)). CSC, one entry per column: the product streams through the
    loads, and a voxel's terms are summed in column order, which does not
    depend on the rest of the batch."""
    import scipy.sparse as sp
    N, Lk = topo.n_voxels, len(topo.neg)
    ends = np.concatenate([topo.neg, topo.pos])             # voxel of column j (j < 2L)
    axis = np.zeros(Lk, np.int64)
    for a, sl in enumerate(topo.axis_slices):
        axis[sl] = a
    axis2 = np.concatenate([axis, axis])
    # out component and sign for each (axis, in component)
    out_c = np.array([[0, 1, 2], [1, 0, 2], [2, 1, 0]])
    sign = np.array([[1, 1, 1], [1, -1, 1], [1, 1, -1]], float)
    rows, cols, vals = [], [], []
    j = np.arange(2 * Lk)
    for c_in in range(3):
        rows.append(out_c[axis2, c_in] * N + ends)
        cols.append(c_in * 2 * Lk + j)
        vals.append(sign[axis2, c_in])
    m = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(3 * N, 6 * Lk))
    m.sort_indices()
    return m


def _voxel_update(st: BatchState, loads: np.ndarray, dt: float,
                  extra_force: np.ndarray | None, R: tuple[np.ndarray, ...]) -> np.ndarray:
    """PHYSICS.md 2.4-2.6 for every voxel. Returns the start-of-step floor
    contact mask (penetration >= 0)."""
    c, env = st.c, st.env
    q = (st.q[0], st.q[1], st.q[2], st.q[3])
    Fx, Fy, Fz = mat_vec(R, (loads[0], loads[1], loads[2]))
    Mx, My, Mz = mat_vec(R, (loads[3], loads[4], loads[5]))
    m, I = c.m, c.I
    vx, vy, vz = st.p[0] / m, st.p[1] / m, st.p[2] / m
    zg = env.zeta_global
    if zg:
        k = zg * c.cM
        Fx = Fx - k * vx
        Fy = Fy - k * vy
        Fz = Fz - k * vz
        kr = zg * c.cI / I
        Mx = Mx - kr * st.h[0]
        My = My - kr * st.h[1]
        Mz = Mz - kr * st.h[2]
    Fz = Fz + m * env.gravity
    if extra_force is not None:          # self-collision and drag
        Fx = Fx + extra_force[0]
        Fy = Fy + extra_force[1]
        Fz = Fz + extra_force[2]
    # floor contact and Coulomb friction (PHYSICS.md 2.5)
    if env.floor:
        pen = 0.5 * (st.s - c.L) - st.x[2]
        contact = pen >= 0.0
        Nf = np.where(contact, c.k_floor * pen, 0.0)
        Fz = Fz + np.where(contact, Nf - env.zeta_collision * c.cM * vz, 0.0)
        was_static = st.static & contact
        mu_s_N = env.mu_static * Nf
        breakout = was_static & (Fx * Fx + Fy * Fy > mu_s_N * mu_s_N)
        kinetic = contact & ~st.static
        vh = np.sqrt(vx * vx + vy * vy)
        with np.errstate(divide="ignore", invalid="ignore"):
            fk = np.where(kinetic & (vh > 0), env.mu_kinetic * Nf / vh, 0.0)
        ffx = -fk * vx
        ffy = -fk * vy
        Fx = Fx + ffx
        Fy = Fy + ffy
        static = (st.static & ~breakout) & contact
    else:
        contact = np.zeros(st.topo.n_voxels, bool)
        static = contact
    px = st.p[0] + Fx * dt
    py = st.p[1] + Fy * dt
    pz = st.p[2] + Fz * dt
    f = dt / m
    dx, dy, dz = px * f, py * f, pz * f
    if env.floor:
        # work-energy stop test with the friction force only
        stop = contact & (0.5 * (px * px + py * py) / m + ffx * dx + ffy * dy <= 0.0)
        static = static | stop
        px = np.where(static, 0.0, px)
        py = np.where(static, 0.0, py)
        dx = np.where(static, 0.0, dx)
        dy = np.where(static, 0.0, dy)
    st.static = static
    st.p[0], st.p[1], st.p[2] = px, py, pz
    st.x[0] += dx
    st.x[1] += dy
    st.x[2] += dz
    st.h[0] += Mx * dt
    st.h[1] += My * dt
    st.h[2] += Mz * dt
    r = dt / I
    dq = from_rotation_vector((st.h[0] * r, st.h[1] * r, st.h[2] * r))
    nq = qmul(dq, q)
    st.q[0], st.q[1], st.q[2], st.q[3] = nq
    if st.hold_any:
        hold = st.hold
        st.x[:, hold] = st.pos0[:, hold]
        st.p[:, hold] = 0.0
        st.h[:, hold] = 0.0
        st.q[:, hold] = np.array([[1.0], [0.0], [0.0], [0.0]])
    return contact


def _drag_force(st: BatchState, out: np.ndarray, R: tuple[np.ndarray, ...]) -> None:
    """Quadratic drag on every exposed face (PHYSICS.md 2.11, per-face form):
    F -= C A (v.n)^2 n where v.n > 0, A = s^2, n = q (+-e_axis) q*. The
    face normals are the columns of the voxel's rotation matrix, which is
    shared with the voxel update of the same step."""
    C = st.env.drag.coefficient
    m = st.c.m
    vx, vy, vz = st.p[0] / m, st.p[1] / m, st.p[2] / m
    CA = C * st.s * st.s
    plus, minus = st.drag_sign
    for a in range(3):
        nx, ny, nz = R[a], R[3 + a], R[6 + a]
        vn = vx * nx + vy * ny + vz * nz
        # +face acts where vn > 0 (pushes along -n), -face where vn < 0 (+n)
        coef = np.where(vn > 0, plus[a], minus[a])
        mag = coef * CA * vn * vn
        out[0] += mag * nx
        out[1] += mag * ny
        out[2] += mag * nz


def _per_design_any(flags: np.ndarray, offsets: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros(n, bool)
    nonempty = np.diff(offsets) > 0
    if flags.size:
        red = np.logical_or.reduceat(flags, offsets[:-1][nonempty])
        out[nonempty] = red
    return out


def _com(st: BatchState) -> np.ndarray:
    """(B, 3) centre of mass (plain mean of voxel centres: equal masses)."""
    topo = st.topo
    n = np.diff(topo.offsets).astype(float)
    return np.stack([np.bincount(topo.design_of, weights=st.x[k], minlength=topo.n_designs) / n
                     for k in range(3)], axis=1)


def _check_stability(st: BatchState, dt: float) -> None:
    """Mark designs that diverged (NaN, runaway speed, through the floor,
    strain > 100) and freeze them so they never score (PHYSICS.md 2.2, 5)."""
    topo = st.topo
    L = st.c.L
    speed_lim = 0.5 * L / dt                    # half a voxel per step
    finite = np.isfinite(st.x).all(0) & np.isfinite(st.p).all(0) & np.isfinite(st.q).all(0)
    v2 = (st.p * st.p).sum(0) / (st.c.m * st.c.m)
    bad_v = ~finite | (v2 > speed_lim * speed_lim)
    through = st.x[2] < -1.5 * L if st.env.floor else np.zeros(topo.n_voxels, bool)
    bad = _per_design_any(bad_v, topo.offsets, topo.n_designs)
    bad_floor = _per_design_any(through, topo.offsets, topo.n_designs)
    s = st.strain
    bad_strain = np.zeros(topo.n_designs, bool)
    if s.size:
        sb = ~np.isfinite(s) | (s > MAX_STRAIN)
        if sb.any():
            bad_strain = np.bincount(topo.link_design[sb], minlength=topo.n_designs) > 0
    new = (bad | bad_floor | bad_strain) & ~st.unstable
    if not new.any():
        return
    for b in np.flatnonzero(new):
        why = ("non-finite state or runaway speed" if bad[b] else
               "voxel passed through the floor" if bad_floor[b] else "axial strain > 100")
        st.unstable_reason[b] = why
    st.unstable |= new
    vox = new[topo.design_of]
    st.frozen |= vox
    st.hold = st.topo.fixed | st.frozen
    st.hold_any = True
    st.x[:, vox] = st.pos0[:, vox]
    st.p[:, vox] = 0.0
    st.h[:, vox] = 0.0
    st.q[:, vox] = np.array([[1.0], [0.0], [0.0], [0.0]])
    lk = new[topo.link_design]
    st.u_prev[:, lk] = 0.0
    st.t1_prev[:, lk] = 0.0
    st.t2_prev[:, lk] = 0.0
    st.small[lk] = True


def run_batch(designs: list[Design], env: Environment, record: float | None = None,
              observer=None, external_force: np.ndarray | None = None) -> list[SimResult]:
    """Simulate designs together for settle + evaluation steps (S5.2).

    ``observer(k, state)`` is called before step k (and once after the last
    step with k = total) and may read or set the state (tests use it to set
    initial velocities). ``external_force`` (3, N) is a constant world-frame
    force per voxel (F_ext of PHYSICS.md 2.4; the friction checks use it)."""
    tune_allocator()
    topo = build_topology(designs)
    st = BatchState(topo, env)
    dt = env.time_step
    n_settle, n_eval = env.settle_steps, env.eval_steps
    total = n_settle + n_eval
    B = topo.n_designs
    from pipeline.sim.collisions import Collider
    collider = Collider(st) if env.collisions else None
    use_extra = collider is not None or env.drag.enabled or external_force is not None
    extra = np.zeros((3, topo.n_voxels)) if use_extra else None
    # floor-contact samples at contact_sample_rate over the evaluation period
    n_samples = int(math.floor(env.eval_time * env.contact_sample_rate + 1e-9))
    sample_steps = {n_settle + int(round(j / env.contact_sample_rate / dt)) for j in range(n_samples)}
    sample_steps = {k for k in sample_steps if k < total}
    contact_hits = np.zeros(B)
    n_contact_samples = 0
    rec_steps: list[int] = []
    if record:
        every = 1.0 / (record * dt)
        rec_steps = sorted({int(round(j * every)) for j in range(int(total / every) + 1)
                            if int(round(j * every)) <= total} | {total})  # always the final state
    rec_set = set(rec_steps)
    rec_pos: list[np.ndarray] = []
    act = topo.actuated
    ph = topo.phase_cycles[act]
    cos_ph, sin_ph = np.cos(2.0 * np.pi * ph), np.sin(2.0 * np.pi * ph)
    amp = env.edge_amplitude
    L = env.voxel_size
    com_initial = _com(st)
    com_start = com_initial.copy()
    dt_prev = dt
    with np.errstate(all="ignore"):
        for k in range(total + 1):
            if k in rec_set:
                rec_pos.append(st.x.T.copy())
            if observer is not None:
                observer(k, st)
            if k == n_settle:
                com_start = _com(st)
            if k == total:
                break
            t = k * dt
            # volumetric actuation: s = L (1 + A sin(2 pi (f t + phi)))  (2.8)
            if env.actuation_from_t0 or k >= n_settle:
                if act.any():
                    # sin(wt + 2 pi phi) by angle addition: no per-voxel sin per step
                    wt = 2.0 * np.pi * env.freq * t
                    st.s[act] = L * (1.0 + amp * (math.sin(wt) * cos_ph + math.cos(wt) * sin_ph))
            if k in sample_steps and env.floor:
                pen = 0.5 * (st.s - L) - st.x[2]
                contact_hits += _per_design_any(pen >= 0.0, topo.offsets, B)
                n_contact_samples += 1
            loads = st.link_forces(dt_prev)
            # start-of-step orientations as matrices: face normals for drag,
            # body-to-world for the link loads
            R = rotation_matrix((st.q[0], st.q[1], st.q[2], st.q[3]))
            if extra is not None:
                if external_force is not None:
                    extra[:] = external_force
                else:
                    extra.fill(0.0)
                if collider is not None:
                    collider.add_forces(extra)
                if env.drag.enabled:
                    _drag_force(st, extra, R)
            _voxel_update(st, loads, dt, extra, R)
            dt_prev = dt
            if k % CHECK_EVERY == CHECK_EVERY - 1 or k == total - 1:
                _check_stability(st, dt)
    com_end = _com(st)
    results = []
    for b, d in enumerate(designs):
        ok = not st.unstable[b]
        dxy = (com_end[b, :2] - com_start[b, :2]) if ok else np.zeros(2)
        traj = None
        if record:
            sl = slice(topo.offsets[b], topo.offsets[b + 1])
            pos = np.stack([p[sl] for p in rec_pos]) if rec_pos else np.zeros((0, d.n_voxels, 3))
            traj = Trajectory(t=np.asarray(rec_steps[:len(rec_pos)], float) * dt,
                              com=pos.mean(axis=1), pos=pos)
        results.append(SimResult(
            id=d.id,
            displacement=float(np.hypot(dxy[0], dxy[1])),
            displacement_xy=(float(dxy[0]), float(dxy[1])),
            com_initial=tuple(float(v) for v in com_initial[b]),
            com_start=tuple(float(v) for v in com_start[b]),
            com_end=tuple(float(v) for v in com_end[b]),
            contact_fraction=(float(contact_hits[b] / n_contact_samples) if n_contact_samples else 0.0),
            steps=total, settle_steps=n_settle, dt=dt, stable=ok, n_voxels=d.n_voxels,
            error=None if ok else f"unstable: {st.unstable_reason[b]}",
            trajectory=traj))
    return results
