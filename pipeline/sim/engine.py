"""The NumPy backend's time step: Voxelyze 0.9.92's soft-voxel model,
batched over designs (thesis S3 and chapter 2; Hiller & Lipson 2014;
docs/simulator.md). The reference implementation: the compiled backend
(pipeline.sim.numba_kernels) is held to it by tests/test_sim_backends.py.

Every voxel is a point mass with rotational inertia and an orientation
quaternion; every face-adjacent pair is joined by an Euler-Bernoulli beam.
One step (docs/physics.md 2.6) is:

1. link forces for all links from the current state (Jacobi order),
2. self-collision forces from start-of-step positions (2.9),
3. per voxel: loads -> drag (2.11) -> floor contact and Coulomb friction
   (2.5) -> semi-implicit Euler update of momentum, position, angular
   momentum and orientation.

All arrays are structure-of-arrays over the flat voxel / link lists of the
whole batch (see :mod:`pipeline.sim.topology`); nothing loops over voxels,
links or designs in Python inside a step.

At population size every array pass streams from memory (~25 us per pass
over the links of 51 designs), so the step is written to make few passes
(bench/RESULTS.md): the axis relabelling is folded into the gathers and
into one CSR product that sums link-end loads per voxel; bond damping is
linear in (u, theta2), so it is carried as stored terms P(u) - P(u_prev)
rather than as histories and differences; large-angle links (about 10-30 %)
are aligned without trigonometry; floor friction runs on the contact set
only. Each of these gives Voxelyze's doubles up to rounding, and the
reference cases (tests/test_sim_reference.py) hold them to it.
"""

from __future__ import annotations

import math

import numpy as np
try:  # scipy's compiled kernel behind `csc @ vector`; the wrapper costs more than the product
    from scipy.sparse._sparsetools import csr_matvec as _csr_matvec
except ImportError:  # pragma: no cover - private API moved
    def _csr_matvec(n_row, n_col, indptr, indices, data, x, y):
        import scipy.sparse as _sp
        y += _sp.csr_matrix((data, indices, indptr), shape=(n_row, n_col)) @ x

from pipeline.sim._alloc import tune_allocator
from pipeline.sim.environment import Environment
from pipeline.sim.quaternion import (align_to_x, from_rotation_vector, mat_t_vec, mat_vec, qmul,
                                     qmul_conj, qmul_x0, rotate_inv, rotation_matrix,
                                     rotation_matrix_x0, to_rotation_vector)
from pipeline.sim.topology import Topology

#: small-angle hysteresis of a link (docs/physics.md 2.2 step 4)
SA_BOND_BEND_RAD = 0.05
SA_BOND_EXT_PERC = 0.50
HYSTERESIS_FACTOR = 1.2
#: Voxelyze reports divergence above this axial strain
MAX_STRAIN = 100.0
#: stability checks every this many steps (per design)
CHECK_EVERY = 16


class Constants:
    """Per-material constants (docs/physics.md 1, 2.1), all from E, rho, nu, L.

    ``E`` and ``density`` default to the environment's (one material, all
    scalars); a scene passes arrays of them, one entry per voxel or per link
    (thesis S10: objects of their own material), and every constant is then
    an array of the same shape."""

    def __init__(self, env: Environment, E=None, density=None):
        L, nu = env.voxel_size, env.poisson
        E = env.E if E is None else E
        rho = env.density if density is None else density
        sqrt = math.sqrt if np.ndim(E) == 0 and np.ndim(rho) == 0 else np.sqrt
        self.L = L
        self.E = E
        self.nu = nu
        self.m = rho * L ** 3
        self.I = self.m * L * L / 6.0
        self.cM = 2.0 * sqrt(self.m * E * L)
        self.cI = 2.0 * sqrt(self.I * E * L ** 3)
        self.a1 = E * L
        self.a2 = E * L ** 3 / (12.0 * (1.0 + nu))
        self.b1 = E * L
        self.b2 = E * L * L / 2.0
        self.b3 = E * L ** 3 / 6.0
        self.sA1 = sqrt(self.a1)
        self.sB1 = sqrt(self.b1)
        self.sB2 = sqrt(self.b2 * L / 2.0)
        self.sA2 = sqrt(self.a2 * L * L / 6.0)
        self.sB3 = sqrt(self.b3 * L * L / 6.0)
        self.sqrt_m = sqrt(self.m)
        self.k_floor = 2.0 * E * L
        self.k_collision = 2.0 * E * L           # harmonic mean of equal 2EL values
        self.c_collision = env.zeta_collision * self.cM
        self.E_hat = E / ((1.0 - 2.0 * nu) * (1.0 + nu)) if nu else E


class PoissonEffects:
    """Volume effects for nu != 0 (Voxelyze 0.9.92; docs/physics.md 2.10; not used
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
        self.c = Constants(env)          # per voxel (scalars: one material)
        self.cl = self.c                 # per link
        self.mu_s, self.mu_k = env.mu_static, env.mu_kinetic
        from pipeline.sim.materials import design_materials
        mats = design_materials(topo, env)
        if mats is not None:             # a scene with objects of their own material (S10)
            E, rho, mus, muk = mats
            dv, dl = topo.design_of, topo.link_design
            self.c = Constants(env, E[dv], rho[dv])
            self.cl = Constants(env, E[dl], rho[dl])
            self.mu_s, self.mu_k = mus[dv], muk[dv]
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
        self.hs = np.full(N, 0.5 * L)       # half of it (link rest length = sum of two halves)
        # link state (docs/physics.md 2.2-2.3)
        self.large_mask = np.zeros(Lk, bool)      # links in large-angle mode (start small)
        self.large = np.zeros(0, np.int64)        # ... as indices
        self.t1_prev = np.zeros((2, Lk))          # theta1 (y, z) of last step; its x is always 0
        # bond damping is linear in (u, theta2): Z holds its terms P(u, theta2)
        # of this step, Zp last step's, and the damping force is P(u) - P(u_prev)
        self.Z = np.zeros((8, Lk))
        self.Zp = np.zeros((8, Lk))
        self.D_prev = 0.0
        self.first = True
        self.strain = np.zeros(Lk)
        self.poisson = PoissonEffects(topo, self.cl) if env.poisson else None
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
        self.loads = np.zeros((12, Lk))         # see _relabel_scatter for the row layout
        self.out_loads = np.zeros((6, N))
        self.unstable = np.zeros(topo.n_designs, bool)
        self.unstable_reason: list[str | None] = [None] * topo.n_designs
        self.frozen = np.zeros(N, bool)
        self.hold = topo.fixed.copy()      # voxels reset every step: clamped or frozen (diverged)
        self.hold_any = bool(self.hold.any())
        ex = topo.exposed.astype(float)
        # drag (2.11): the +face acts (along -n) where v.n > 0, the -face
        # (along +n) where v.n < 0; coefficient = A + B sign(v.n) per axis
        self.drag_A = 0.5 * (ex[1::2] - ex[0::2])
        self.drag_B = -0.5 * (ex[0::2] + ex[1::2])

    # ------------------------------------------------------------------
    def link_forces(self, dt_prev: float) -> np.ndarray:
        """docs/physics.md 2.2-2.3: loads of every link end in its voxel's body
        frame, summed per voxel; returns [Fx, Fy, Fz, Mx, My, Mz] (6, N)."""
        c = self.cl
        topo = self.topo
        xe, qe = self._xe, self._qe
        np.negative(xe[0], out=xe[3])
        np.negative(qe[1], out=qe[4])
        xf = xe.reshape(-1)
        qf = qe.reshape(-1)
        d = np.take(xf, self.gv_pos, mode="wrap")            # relabelled x2 - x1
        d -= np.take(xf, self.gv_neg, mode="wrap")
        q1 = np.take(qf, self.gq_neg, mode="wrap")           # relabelled orientations
        q2 = np.take(qf, self.gq_pos, mode="wrap")
        q1t = (q1[0], q1[1], q1[2], q1[3])
        px, py, pz = rotate_inv(q1t, (d[0], d[1], d[2]))    # conj(q~1) d q~1
        a2 = list(qmul_conj(q1t, (q2[0], q2[1], q2[2], q2[3])))
        hs = np.multiply(self.s, 0.5, out=self.hs)
        l0 = np.take(hs, topo.neg, mode="wrap")
        l0 += np.take(hs, topo.pos, mode="wrap")
        # small/large-angle mode with hysteresis (2.2 step 4)
        with np.errstate(divide="ignore", invalid="ignore"):
            turn = np.abs(pz)
            turn += np.abs(py)
            turn /= px
        stretch = px / l0
        stretch -= 1.0
        np.abs(stretch, out=stretch)
        lm = (turn > HYSTERESIS_FACTOR * SA_BOND_BEND_RAD) | (stretch > HYSTERESIS_FACTOR * SA_BOND_EXT_PERC)
        Lp = self.large
        if Lp.size:     # large links stay large unless they re-enter small mode
            lm[Lp] = ~((turn[Lp] < SA_BOND_BEND_RAD) & (stretch[Lp] < SA_BOND_EXT_PERC))
        large = np.flatnonzero(lm)
        if not Lp.size:
            switched = large
        elif not large.size:
            switched = Lp
        else:
            switched = np.flatnonzero(lm != self.large_mask)
        prev_mask = self.large_mask
        self.large_mask, self.large = lm, large
        ux = px - l0
        uy, uz = py, pz
        if large.size:
            # large-angle mode: align d with +X (qa), fold qa into angle2
            n, qa, r1 = align_to_x((px[large], py[large], pz[large]))
            na = qmul_x0(qa, (a2[0][large], a2[1][large], a2[2][large], a2[3][large]))
            for k in range(4):
                a2[k][large] = na[k]
            ux[large] = n - l0[large]
            uy[large] = 0.0
            uz[large] = 0.0
        t2x, t2y, t2z = to_rotation_vector(a2)
        strain = ux / l0
        strain_prev = self.strain
        self.strain = strain  # divergence test (> 100) at check steps; Poisson next step
        # bond damping terms P(u, theta2) (2.3): D = 2 sqrt(m) zeta / dt_prev
        # times the 1/2 of the half increments (forces) or 1/4 (moments)
        hD = c.sqrt_m * self.env.zeta_internal / dt_prev
        kA1, kB1, kB2 = hD * c.sA1, hD * c.sB1, hD * c.sB2
        kA2, kB2m, kB3 = 0.5 * hD * c.sA2, 0.5 * hD * c.sB2, 0.5 * hD * c.sB3
        Z, Zp = self.Z, self.Zp
        np.multiply(ux, kA1, out=Z[0])
        np.multiply(uy, kB1, out=Z[1])
        Z[1] -= kB2 * t2z
        np.multiply(uz, kB1, out=Z[2])
        Z[2] += kB2 * t2y
        np.multiply(t2x, kA2, out=Z[3])
        Bz = kB2m * uz
        By = kB2m * uy
        np.multiply(t2y, -kB3, out=Z[4])
        Z[4] -= Bz
        np.multiply(t2z, -kB3, out=Z[5])
        Z[5] += By
        np.multiply(t2y, -2.0 * kB3, out=Z[6])
        Z[6] -= Bz
        np.multiply(t2z, -2.0 * kB3, out=Z[7])
        Z[7] += By
        # no damping on a link's first step or its mode-switch step: P(u_prev) := P(u)
        if self.first:
            Zp[:] = Z
        else:
            if np.any(hD != self.D_prev):   # P is linear in D: rescale last step's terms
                Zp *= hD / self.D_prev
            if switched.size:
                Zp[:, switched] = Z[:, switched]
        # elastic + damping: f = (K + P) u - P(u_prev), theta1 = 0 (small mode);
        # large links get their theta1 terms below
        b1, b2, b3, a2c = c.b1, c.b2, c.b3, c.a2
        ld = self.loads
        f1x, f1y, f1z = ld[0], ld[1], ld[2]
        m1x, m1y, m1z = ld[6], ld[7], ld[8]
        if self.poisson is not None:
            # volume effects (docs/physics.md 2.10), from last step's strains
            f1x[:] = self.poisson.axial_force(strain_prev, strain)
        else:
            np.multiply(strain, c.E * c.L * c.L, out=f1x)   # nu = 0: sigma = E eps, A = L^2
        f1x += Z[0]
        f1x -= Zp[0]
        np.multiply(uy, b1 + kB1, out=f1y)
        f1y -= (b2 + kB2) * t2z
        f1y -= Zp[1]
        np.multiply(uz, b1 + kB1, out=f1z)
        f1z += (b2 + kB2) * t2y
        f1z -= Zp[2]
        np.multiply(t2x, a2c + kA2, out=m1x)
        m1x -= Zp[3]                                  # and M2x = -M1x
        Az = (-(b2 + kB2m)) * uz
        Ay = (b2 + kB2m) * uy
        np.multiply(t2y, -(b3 + kB3), out=m1y)
        m1y += Az
        m1y -= Zp[4]
        np.multiply(t2z, -(b3 + kB3), out=m1z)
        m1z += Ay
        m1z -= Zp[5]
        m2y = (-2.0 * (b3 + kB3)) * t2y
        m2y += Az
        m2y -= Zp[6]
        m2z = (-2.0 * (b3 + kB3)) * t2z
        m2z += Ay
        m2z -= Zp[7]
        t1p = self.t1_prev
        if large.size or Lp.size:
            # theta1 terms of links large now (elastic, damping) or last step (damping)
            U = large if not Lp.size else Lp if not large.size else np.flatnonzero(lm | prev_mask)
            gy = np.zeros(U.size)
            gz = np.zeros(U.size)
            if large.size:
                at = np.searchsorted(U, large)
                gy[at], gz[at] = r1[1], r1[2]
            b2u, b3u, kB2u, kB3u = (_at(b2, U), _at(b3, U), _at(kB2, U), _at(kB3, U))
            cy_ = b2u * gz
            cz_ = b2u * gy
            my1, mz1 = (2.0 * b3u) * gy, (2.0 * b3u) * gz
            my2, mz2 = b3u * gy, b3u * gz
            if not self.first:
                ey = gy - t1p[0, U]
                ez = gz - t1p[1, U]
                if switched.size:
                    keep = ~(lm[U] ^ prev_mask[U])
                    ey *= keep
                    ez *= keep
                cy_ += kB2u * ez
                cz_ += kB2u * ey
                my1 += (2.0 * kB3u) * ey
                mz1 += (2.0 * kB3u) * ez
                my2 += kB3u * ey
                mz2 += kB3u * ez
            f1y[U] -= cy_
            f1z[U] += cz_
            m1y[U] -= my1
            m1z[U] -= mz1
            m2y[U] -= my2
            m2z[U] -= mz2
            if Lp.size:
                t1p[:, Lp] = 0.0
            if large.size:
                t1p[0, large], t1p[1, large] = r1[1], r1[2]
        self.Z, self.Zp = Zp, Z          # this step's terms are next step's P(u_prev)
        self.D_prev = hD
        self.first = False
        # back to each voxel's body frame (docs/physics.md 2.3 "Back-transform"):
        # F2 = -F1 and M2 rotate by q~2^-1 (rows 3-5 hold -F2; the scatter
        # carries the sign), F1 and M1 of large links by qa^-1
        R2 = rotation_matrix(a2)
        mat_t_vec(R2, (f1x, f1y, f1z), out=(ld[3], ld[4], ld[5]))
        for j in range(3):       # M2 = R2^T (-M1x, M2y, M2z)
            o = ld[9 + j]
            np.multiply(R2[3 + j], m2y, out=o)
            o += R2[6 + j] * m2z
            o -= R2[j] * m1x
        if large.size:
            Ra = rotation_matrix_x0(qa)
            f1l = mat_t_vec(Ra, (f1x[large], f1y[large], f1z[large]))
            m1l = mat_t_vec(Ra, (m1x[large], m1y[large], m1z[large]))
            f1x[large], f1y[large], f1z[large] = f1l
            m1x[large], m1y[large], m1z[large] = m1l
        # one product maps (row, link) to (load, voxel), undoing the axis
        # relabelling on the way (see _relabel_scatter)
        S = self.scatter
        out = self.out_loads
        out.fill(0.0)
        _csr_matvec(S.shape[0], S.shape[1], S.indptr, S.indices, S.data, ld.reshape(-1), out.reshape(-1))
        return out


def _at(v, idx):
    """v[idx] for a per-element constant, v itself for a scalar (one material)."""
    return v if np.ndim(v) == 0 else v[idx]


def _relabel_scatter(topo: Topology):
    """Sparse (6N x 12L) map from link-end loads to voxel body-frame loads
    [Fx, Fy, Fz, Mx, My, Mz][voxel]. The loads are laid out as 12 rows of L
    links in each link's canonical frame: F1 (rows 0-2), -F2 (3-5), M1 (6-8),
    M2 (9-11), i.e. row = 3 (2 type + end) + component. The map folds in the
    inverse axis relabelling (docs/physics.md 2.3: Y: (x,y,z) -> (-y,x,z);
    Z: (x,y,z) -> (-z,y,x)) and the sign of -F2. CSR with sorted columns:
    each voxel's (at most 36) terms are summed in (row, link) order, which
    does not depend on what else is in the batch."""
    import scipy.sparse as sp
    N, Lk = topo.n_voxels, len(topo.neg)
    axis = np.zeros(Lk, np.int64)
    for a, sl in enumerate(topo.axis_slices):
        axis[sl] = a
    # out component and sign for each (axis, in component)
    out_c = np.array([[0, 1, 2], [1, 0, 2], [2, 1, 0]])
    sign = np.array([[1, 1, 1], [1, -1, 1], [1, 1, -1]], float)
    rows, cols, vals = [], [], []
    j = np.arange(Lk)
    for t in range(2):               # force, moment
        for e, ends in enumerate((topo.neg, topo.pos)):
            for c_in in range(3):
                r = 3 * (2 * t + e) + c_in
                rows.append((3 * t + out_c[axis, c_in]) * N + ends)
                cols.append(r * Lk + j)
                vals.append(sign[axis, c_in] * (-1.0 if (t == 0 and e == 1) else 1.0))
    m = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(6 * N, 12 * Lk))
    m.sort_indices()
    return m


def _voxel_update(st: BatchState, loads: np.ndarray, dt: float,
                  extra_force: np.ndarray | None, R: tuple[np.ndarray, ...], v: np.ndarray) -> None:
    """docs/physics.md 2.4-2.6 for every voxel, in Voxelyze's order (timeStep of
    0.9.92): loads -> floor contact and Coulomb friction -> momentum ->
    static-friction stop -> position, angular momentum, orientation."""
    c, env = st.c, st.env
    q = (st.q[0], st.q[1], st.q[2], st.q[3])
    Fx, Fy, Fz = mat_vec(R, (loads[0], loads[1], loads[2]))
    Mx, My, Mz = mat_vec(R, (loads[3], loads[4], loads[5]))
    m, I = c.m, c.I
    minv = 1.0 / m
    zg = env.zeta_global
    if zg:
        k = zg * c.cM
        Fx -= k * v[0]
        Fy -= k * v[1]
        Fz -= k * v[2]
        kr = zg * c.cI / I
        Mx -= kr * st.h[0]
        My -= kr * st.h[1]
        Mz -= kr * st.h[2]
    Fz += m * env.gravity
    if extra_force is not None:          # self-collision and drag
        Fx += extra_force[0]
        Fy += extra_force[1]
        Fz += extra_force[2]
    # floor contact and Coulomb friction (docs/physics.md 2.5), on the contact set
    ci = None
    static = np.zeros(st.topo.n_voxels, bool)
    if env.floor:
        pen = st.hs - 0.5 * c.L
        pen -= st.x[2]
        ci = np.flatnonzero(pen >= 0.0)
        if ci.size:
            sc = st.static[ci]
            Nf = _at(c.k_floor, ci) * pen[ci]
            vxc, vyc = v[0, ci], v[1, ci]
            Fz[ci] += Nf - env.zeta_collision * _at(c.cM, ci) * v[2, ci]
            fxc, fyc = Fx[ci], Fy[ci]
            mu_s_N = _at(st.mu_s, ci) * Nf
            breakout = sc & (fxc * fxc + fyc * fyc > mu_s_N * mu_s_N)
            vh = np.sqrt(vxc * vxc + vyc * vyc)
            with np.errstate(divide="ignore", invalid="ignore"):
                fk = np.where(~sc & (vh > 0), _at(st.mu_k, ci) * Nf / vh, 0.0)
            ffx = -fk * vxc
            ffy = -fk * vyc
            Fx[ci] = fxc + ffx
            Fy[ci] = fyc + ffy
            sc &= ~breakout
    p = st.p
    p[0] += Fx * dt
    p[1] += Fy * dt
    p[2] += Fz * dt
    dxyz = p * (dt * minv)               # translate = linMom * (dt * massInverse)
    if ci is not None and ci.size:
        # work-energy stop test with the friction force only
        pxc, pyc = p[0, ci], p[1, ci]
        sc |= 0.5 * _at(minv, ci) * (pxc * pxc + pyc * pyc) + ffx * dxyz[0, ci] + ffy * dxyz[1, ci] <= 0.0
        z = ci[sc]
        p[0, z] = 0.0
        p[1, z] = 0.0
        dxyz[0, z] = 0.0
        dxyz[1, z] = 0.0
        static[ci] = sc
    st.static = static
    st.x += dxyz
    h = st.h
    h[0] += Mx * dt
    h[1] += My * dt
    h[2] += Mz * dt
    r = h * (dt * (1.0 / I))             # angMom * (dt * momentInertiaInverse)
    dq = from_rotation_vector((r[0], r[1], r[2]))
    nq = qmul(dq, q)
    st.q[0], st.q[1], st.q[2], st.q[3] = nq
    if st.hold_any:
        hold = st.hold
        st.x[:, hold] = st.pos0[:, hold]
        st.p[:, hold] = 0.0
        st.h[:, hold] = 0.0
        st.q[:, hold] = np.array([[1.0], [0.0], [0.0], [0.0]])


def _drag_force(st: BatchState, out: np.ndarray, R: tuple[np.ndarray, ...], v: np.ndarray) -> None:
    """Quadratic drag on every exposed face (docs/physics.md 2.11, per-face form):
    F -= C A (v.n)^2 n where v.n > 0, A = s^2, n = q (+-e_axis) q*. The
    face normals are the columns of the voxel's rotation matrix, which is
    shared with the voxel update of the same step."""
    vn = np.empty_like(v)                # v in body axes: v.n of each axis
    mat_t_vec(R, (v[0], v[1], v[2]), out=(vn[0], vn[1], vn[2]))
    mag = np.sign(vn)                    # which face of each axis leads
    mag *= st.drag_B
    mag += st.drag_A
    CA = st.s * st.s
    CA *= st.env.drag.coefficient
    mag *= CA
    mag *= vn
    mag *= vn
    fx, fy, fz = mat_vec(R, (mag[0], mag[1], mag[2]))
    out[0] += fx
    out[1] += fy
    out[2] += fz


def _per_design_any(flags: np.ndarray, offsets: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros(n, bool)
    nonempty = np.diff(offsets) > 0
    if flags.size:
        red = np.logical_or.reduceat(flags, offsets[:-1][nonempty])
        out[nonempty] = red
    return out


def _check_stability(st: BatchState, dt: float) -> None:
    """Mark designs that diverged (NaN, runaway speed, through the floor,
    strain > 100) and freeze them so they never score (docs/physics.md 2.2, 5)."""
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
    st.Zp[:, lk] = 0.0          # P(u_prev) with u_prev = 0
    st.t1_prev[:, lk] = 0.0
    st.large_mask = st.large_mask & ~lk
    st.large = np.flatnonzero(st.large_mask)


class NumpyStepper:
    """The NumPy backend behind :func:`pipeline.sim.run.run_batch`: one
    :class:`BatchState` and its per-step loop (docs/physics.md 2.6 order)."""

    backend = "numpy"

    def __init__(self, topo: Topology, env: Environment, external_force: np.ndarray | None = None):
        tune_allocator()
        self.state = st = BatchState(topo, env)
        self.dt = env.time_step
        self.n_settle = env.settle_steps
        self.total = env.settle_steps + env.eval_steps
        from pipeline.sim.collisions import Collider
        self.collider = Collider(st) if env.collisions or topo.interacting else None
        self.external_force = external_force
        use_extra = self.collider is not None or env.drag.enabled or external_force is not None
        self.extra = np.zeros((3, topo.n_voxels)) if use_extra else None
        act = topo.actuated
        self.act = act
        ph = topo.phase_cycles[act]
        self.cos_ph, self.sin_ph = np.cos(2.0 * np.pi * ph), np.sin(2.0 * np.pi * ph)
        self.sample_steps: set[int] = set()
        self.contact_hits = np.zeros(topo.n_designs)
        self.unstable = st.unstable

    def set_samples(self, steps) -> None:
        self.sample_steps = set(steps)

    def unstable_reason(self, b: int) -> str | None:
        return self.state.unstable_reason[b]

    def advance(self, k0: int, k1: int) -> None:
        """Steps k0 .. k1 - 1."""
        st, env, topo = self.state, self.state.env, self.state.topo
        dt, act, extra = self.dt, self.act, self.extra
        amp, L = env.edge_amplitude, env.voxel_size
        with np.errstate(all="ignore"):
            for k in range(k0, k1):
                t = k * dt
                # volumetric actuation: s = L (1 + A sin(2 pi (f t + phi)))  (2.8)
                if env.actuation_from_t0 or k >= self.n_settle:
                    if act.any():
                        # sin(wt + 2 pi phi) by angle addition: no per-voxel sin per step
                        wt = 2.0 * np.pi * env.freq * t
                        st.s[act] = L * (1.0 + amp * (math.sin(wt) * self.cos_ph + math.cos(wt) * self.sin_ph))
                if k in self.sample_steps and env.floor:
                    pen = 0.5 * (st.s - L) - st.x[2]
                    self.contact_hits += _per_design_any(pen >= 0.0, topo.offsets, topo.n_designs)
                loads = st.link_forces(dt)
                # start-of-step orientations as matrices: face normals for drag,
                # body-to-world for the link loads
                R = rotation_matrix((st.q[0], st.q[1], st.q[2], st.q[3]))
                v = st.p * (1.0 / st.c.m)     # start-of-step velocity (Voxelyze: linMom * massInverse)
                if extra is not None:
                    if self.external_force is not None:
                        extra[:] = self.external_force
                    else:
                        extra.fill(0.0)
                    if self.collider is not None:
                        self.collider.add_forces(extra)
                    if env.drag.enabled:
                        _drag_force(st, extra, R, v)
                _voxel_update(st, loads, dt, extra, R, v)
                if k % CHECK_EVERY == CHECK_EVERY - 1 or k == self.total - 1:
                    _check_stability(st, dt)
        self.unstable = st.unstable
