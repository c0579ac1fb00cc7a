"""Frozen, deliberately naive NumPy port of the simulator: the baseline of
bench/bench_sim.py.

The same physics as :mod:`pipeline.sim.engine` - Voxelyze 0.9.92 with
nu = 0 (docs/physics.md 2.1-2.8) plus the per-face quadratic drag of 2.11, no
self-collisions, no Poisson effects - written the way a first port usually
is:

* one design at a time (the caller loops over designs in Python);
* array-of-structures state: positions, linear and angular momentum (N, 3),
  orientations (N, 4) as [w, x, y, z]; per-link (L, 3) / (L, 4) arrays;
* small quaternion helpers on (n, 4) arrays, with Voxelyze's own formulas
  and thresholds (Quat3D.h); rotations are q v q* without dividing by
  |q|^2, because Voxelyze never renormalises;
* np.where for every branch (both sides are evaluated on all links);
* the 90-degree axis relabelling as per-link permutation/sign matrices
  (einsum);
* link loads summed to voxels with np.add.at.

It imports nothing from pipeline.sim.engine or pipeline.sim.quaternion, so
optimising those cannot change the baseline: keep this file frozen. Only
the topology (flat voxel/link lists), the Environment and the Design come
from the package. tests/test_bench_naive.py checks that it gives the same
displacements as pipeline.sim.api.simulate (to 1e-6 relative), i.e. that
the benchmark ratio compares the same work.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.sim.topology import build_topology

# Voxelyze 0.9.92, VX_Link.h: small-angle hysteresis of a link (docs/physics.md 2.2 step 4)
SA_BOND_BEND_RAD = 0.05
SA_BOND_EXT_PERC = 0.50
HYSTERESIS_FACTOR = 1.2
# Voxelyze, Quat3D.h
PI = 3.14159265358979
DBL_EPSILONx24 = 5.328e-15
DISCARD_ANGLE_RAD = 1e-7
# FromAngleToPosX small-angle intercept and its 180-degree case (theta >
# PI - 1e-7 -> (0, 0, 1, 0)), as Voxelyze's Quat3D.h has them. The
# intercept is only reachable by a large-angle link whose turn is below
# ~0.035 rad, i.e. one held in large mode by a stretch > 50 %.
SMALL_ANGLE_RAD = 1.732e-2
SLTHRESH_ACOS2SQRT = 2.4e-3
# divergence tests, as the engine makes them (every CHECK_EVERY steps)
MAX_STRAIN = 100.0
CHECK_EVERY = 16


# ----------------------------------------------------------------------
# quaternions: (n, 4) arrays [w, x, y, z]; vectors: (n, 3) arrays

def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a b, row by row."""
    aw, ax, ay, az = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    bw, bx, by, bz = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=1)


def qconj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def qrotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v rotated by q: q (0, v) q*, grouped as Voxelyze's RotateVec3D
    (q ((0, v) q*)), no division by |q|^2. Rotate by conj(q) for the
    inverse rotation."""
    v4 = np.concatenate([np.zeros((len(v), 1)), v], axis=1)
    return qmul(q, qmul(v4, qconj(q)))[:, 1:]


def rotation_vector(q: np.ndarray) -> np.ndarray:
    """Quat3D::ToRotationVector: 0 where |w| >= 1; (x, y, z) 2 sqrt((2 - 2w)/S)
    where S = 1 - w^2 < 2.4e-3; else (x, y, z) 2 acos(w) / sqrt(S)."""
    w = q[:, 0:1]
    v = q[:, 1:]
    S = 1.0 - w * w
    near = v * 2.0 * np.sqrt((2.0 - 2.0 * w) / S)
    far = v * 2.0 * np.arccos(w) / np.sqrt(S)
    out = np.where(S < SLTHRESH_ACOS2SQRT, near, far)
    return np.where((w >= 1.0) | (w <= -1.0), 0.0, out)


def from_rotation_vector(r: np.ndarray) -> np.ndarray:
    """Quat3D::FromRotationVector: 2nd-order Taylor where theta^4 < 24 eps,
    cos/sin of the half angle otherwise."""
    theta = r / 2.0
    m2 = theta[:, 0] * theta[:, 0] + theta[:, 1] * theta[:, 1] + theta[:, 2] * theta[:, 2]
    m = np.sqrt(m2)
    taylor = m2 * m2 < DBL_EPSILONx24
    w = np.where(taylor, 1.0 - 0.5 * m2, np.cos(m))
    s = np.where(taylor, 1.0 - m2 / 6.0, np.sin(m) / m)
    return np.concatenate([w[:, None], theta * s[:, None]], axis=1)


def from_angle_to_pos_x(v: np.ndarray) -> np.ndarray:
    """Quat3D::FromAngleToPosX: the shortest rotation taking v onto +X
    (identity for v = 0, then the small-angle intercept, then theta >
    PI - 1e-7 mapped to 180 degrees about y, in Voxelyze's order)."""
    vx, vy, vz = v[:, 0], v[:, 1], v[:, 2]
    zero = (vx == 0.0) & (vy == 0.0) & (vz == 0.0)
    y_over_x = vy / vx
    z_over_x = vz / vx
    small = ((y_over_x < SMALL_ANGLE_RAD) & (y_over_x > -SMALL_ANGLE_RAD)
             & (z_over_x < SMALL_ANGLE_RAD) & (z_over_x > -SMALL_ANGLE_RAD))
    sy = 0.5 * z_over_x
    sz = -0.5 * y_over_x
    sw = 1.0 + 0.5 * (-sy * sy - sz * sz)
    # more accurate non-small angle (Vec3D::NormalizeFast, then acos)
    li = 1.0 / np.sqrt(vx * vx + vy * vy + vz * vz)
    nx, ny, nz = vx * li, vy * li, vz * li
    theta = np.arccos(np.clip(nx, -1.0, 1.0))
    flip = theta > PI - DISCARD_ANGLE_RAD
    axis_mag_inv = 1.0 / np.sqrt(nz * nz + ny * ny)
    a = 0.5 * theta
    s = np.sin(a)
    gw = np.cos(a)
    gy = nz * axis_mag_inv * s
    gz = -ny * axis_mag_inv * s
    w = np.where(zero, 1.0, np.where(small, sw, np.where(flip, 0.0, gw)))
    y = np.where(zero, 0.0, np.where(small, sy, np.where(flip, 1.0, gy)))
    z = np.where(zero, 0.0, np.where(small, sz, np.where(flip, 0.0, gz)))
    return np.stack([w, np.zeros_like(w), y, z], axis=1)


# ----------------------------------------------------------------------
# the model

class Constants:
    """docs/physics.md 1 and 2.1 for one material, nu = 0."""

    def __init__(self, env):
        L, E, rho = env.voxel_size, env.E, env.density
        self.L, self.E = L, E
        self.m = rho * L ** 3
        self.I = self.m * L * L / 6.0
        self.cM = 2.0 * math.sqrt(self.m * E * L)
        self.cI = 2.0 * math.sqrt(self.I * E * L ** 3)
        self.a2 = E * L ** 3 / 12.0
        self.b1 = E * L
        self.b2 = E * L * L / 2.0
        self.b3 = E * L ** 3 / 6.0
        self.sA1 = math.sqrt(E * L)
        self.sB1 = math.sqrt(self.b1)
        self.sB2 = math.sqrt(self.b2 * L / 2.0)
        self.sA2 = math.sqrt(self.a2 * L * L / 6.0)
        self.sB3 = math.sqrt(self.b3 * L * L / 6.0)
        self.k_floor = 2.0 * E * L


# relabelling of each link axis onto +X (docs/physics.md 2.2 step 1):
# X: identity; Y: (x, y, z) -> (y, -x, z); Z: (x, y, z) -> (z, y, -x)
_RELABEL = np.array([[[1, 0, 0], [0, 1, 0], [0, 0, 1]],
                     [[0, 1, 0], [-1, 0, 0], [0, 0, 1]],
                     [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]], float)


class NaiveState:
    """State of one design, array-of-structures."""

    def __init__(self, design, env):
        if env.collisions:
            raise ValueError("the naive baseline has no self-collisions: use collisions=False")
        if env.poisson:
            raise ValueError("the naive baseline is nu = 0 only")
        topo = build_topology([design])
        self.env = env
        self.c = Constants(env)
        N = topo.n_voxels
        L = env.voxel_size
        self.N = N
        self.neg, self.pos = topo.neg, topo.pos
        axis = np.zeros(len(topo.neg), np.int64)
        for a, sl in enumerate(topo.axis_slices):
            axis[sl] = a
        self.RV = _RELABEL[axis]                        # (L, 3, 3)
        RQ = np.zeros((len(axis), 4, 4))
        RQ[:, 0, 0] = 1.0
        RQ[:, 1:, 1:] = self.RV
        self.RQ = RQ                                    # (L, 4, 4): same map on the vector part
        self.exposed = topo.exposed.T.copy()            # (N, 6): +x -x +y -y +z -z
        self.actuated = topo.actuated
        self.phase = topo.phase_cycles
        self.fixed = topo.fixed
        self.x0 = topo.lattice.astype(float) * L
        self.x = self.x0.copy()                         # (N, 3)
        self.p = np.zeros((N, 3))
        self.h = np.zeros((N, 3))
        self.q = np.tile([1.0, 0.0, 0.0, 0.0], (N, 1))  # (N, 4)
        self.s = np.full(N, L)                          # current rest edge
        self.static = np.ones(N, bool)                  # floor static-friction flag, true at reset
        nl = len(topo.neg)
        self.small = np.ones(nl, bool)                  # links start in small-angle mode
        self.u_prev = np.zeros((nl, 3))
        self.t1_prev = np.zeros((nl, 3))
        self.t2_prev = np.zeros((nl, 3))
        self.first = True
        self.strain = np.zeros(nl)

    # ------------------------------------------------------------------
    def link_loads(self, dt_prev: float):
        """docs/physics.md 2.2-2.3: every link end's force and moment in its
        voxel's body frame, summed per voxel; returns (F, M), each (N, 3)."""
        c = self.c
        neg, pos = self.neg, self.pos
        # relabelled relative position and orientations
        d = np.einsum("lij,lj->li", self.RV, self.x[pos] - self.x[neg])
        q1 = np.einsum("lij,lj->li", self.RQ, self.q[neg])
        q2 = np.einsum("lij,lj->li", self.RQ, self.q[pos])
        total = qconj(q1)                     # Voxelyze's totalRot
        pos2 = qrotate(total, d)              # conj(q1) d q1
        angle2 = qmul(total, q2)              # relative rotation
        l0 = 0.5 * (self.s[neg] + self.s[pos])
        # small/large-angle mode with hysteresis
        turn = (np.abs(pos2[:, 2]) + np.abs(pos2[:, 1])) / pos2[:, 0]
        stretch = np.abs(1.0 - pos2[:, 0] / l0)
        enter = ~self.small & (turn < SA_BOND_BEND_RAD) & (stretch < SA_BOND_EXT_PERC)
        leave = self.small & ((turn > HYSTERESIS_FACTOR * SA_BOND_BEND_RAD)
                              | (stretch > HYSTERESIS_FACTOR * SA_BOND_EXT_PERC))
        switched = enter | leave
        self.small = (self.small | enter) & ~leave
        large = ~self.small
        Lg = large[:, None]
        # large mode: align pos2 with +X (angle1), fold angle1 into angle2
        angle1 = from_angle_to_pos_x(pos2)
        angle2 = np.where(Lg, qmul(angle1, angle2), angle2)
        length = np.sqrt(pos2[:, 0] ** 2 + pos2[:, 1] ** 2 + pos2[:, 2] ** 2)
        u_small = pos2 - np.stack([l0, np.zeros_like(l0), np.zeros_like(l0)], axis=1)
        u_large = np.stack([length - l0, np.zeros_like(l0), np.zeros_like(l0)], axis=1)
        u = np.where(Lg, u_large, u_small)
        t1 = np.where(Lg, rotation_vector(angle1), 0.0)
        t2 = rotation_vector(angle2)
        strain = u[:, 0] / l0
        self.strain = strain
        stress = c.E * strain                 # nu = 0
        b1, b2, b3, a2 = c.b1, c.b2, c.b3, c.a2
        F1 = np.stack([stress * (c.L * c.L),
                       b1 * u[:, 1] - b2 * (t1[:, 2] + t2[:, 2]),
                       b1 * u[:, 2] + b2 * (t1[:, 1] + t2[:, 1])], axis=1)
        M1 = np.stack([a2 * (t2[:, 0] - t1[:, 0]),
                       -b2 * u[:, 2] - b3 * (2.0 * t1[:, 1] + t2[:, 1]),
                       b2 * u[:, 1] - b3 * (2.0 * t1[:, 2] + t2[:, 2])], axis=1)
        M2 = np.stack([a2 * (t1[:, 0] - t2[:, 0]),
                       -b2 * u[:, 2] - b3 * (t1[:, 1] + 2.0 * t2[:, 1]),
                       b2 * u[:, 1] - b3 * (t1[:, 2] + 2.0 * t2[:, 2])], axis=1)
        # bond damping on the half increments; none on the first step and
        # on a link's mode-switch step
        if not self.first:
            D = 2.0 * math.sqrt(c.m) * self.env.zeta_internal / dt_prev
            du = 0.5 * (u - self.u_prev)
            d1 = 0.5 * (t1 - self.t1_prev)
            d2 = 0.5 * (t2 - self.t2_prev)
            P = np.stack([c.sA1 * du[:, 0],
                          c.sB1 * du[:, 1] - c.sB2 * (d1[:, 2] + d2[:, 2]),
                          c.sB1 * du[:, 2] + c.sB2 * (d1[:, 1] + d2[:, 1])], axis=1)
            Q1 = np.stack([-c.sA2 * (d2[:, 0] - d1[:, 0]),
                           c.sB2 * du[:, 2] + c.sB3 * (2.0 * d1[:, 1] + d2[:, 1]),
                           -c.sB2 * du[:, 1] + c.sB3 * (2.0 * d1[:, 2] + d2[:, 2])], axis=1)
            Q2 = np.stack([c.sA2 * (d2[:, 0] - d1[:, 0]),
                           c.sB2 * du[:, 2] + c.sB3 * (d1[:, 1] + 2.0 * d2[:, 1]),
                           -c.sB2 * du[:, 1] + c.sB3 * (d1[:, 2] + 2.0 * d2[:, 2])], axis=1)
            ok = ~switched[:, None]
            F1 = F1 + np.where(ok, D * P, 0.0)
            M1 = M1 - np.where(ok, 0.5 * D * Q1, 0.0)
            M2 = M2 - np.where(ok, 0.5 * D * Q2, 0.0)
        F2 = -F1
        self.u_prev, self.t1_prev, self.t2_prev = u, t1, t2
        self.first = False
        # back to the voxels' body frames: F1, M1 by angle1^-1 (large mode
        # only), F2, M2 by the final angle2^-1, then undo the relabelling
        F1 = np.where(Lg, qrotate(qconj(angle1), F1), F1)
        M1 = np.where(Lg, qrotate(qconj(angle1), M1), M1)
        F2 = qrotate(qconj(angle2), F2)
        M2 = qrotate(qconj(angle2), M2)
        F1, F2, M1, M2 = (np.einsum("lji,lj->li", self.RV, v) for v in (F1, F2, M1, M2))
        F = np.zeros((self.N, 3))
        M = np.zeros((self.N, 3))
        np.add.at(F, neg, F1)
        np.add.at(F, pos, F2)
        np.add.at(M, neg, M1)
        np.add.at(M, pos, M2)
        return F, M

    def drag(self) -> np.ndarray:
        """docs/physics.md 2.11, per exposed face: F -= C s^2 (v.n)^2 n where
        v.n > 0, n = q (+-e_axis) q*, v = p/m at the start of the step."""
        C = self.env.drag.coefficient
        v = self.p * (1.0 / self.c.m)
        CA = C * self.s * self.s
        out = np.zeros((self.N, 3))
        for a in range(3):
            e = np.zeros((self.N, 3))
            e[:, a] = 1.0
            n = qrotate(self.q, e)                        # the +face normal
            vn = (v * n).sum(axis=1)
            plus = np.where(self.exposed[:, 2 * a] & (vn > 0), -CA * vn * vn, 0.0)
            minus = np.where(self.exposed[:, 2 * a + 1] & (vn < 0), CA * vn * vn, 0.0)
            out += (plus + minus)[:, None] * n
        return out

    def voxel_update(self, F_body: np.ndarray, M_body: np.ndarray, dt: float) -> None:
        """docs/physics.md 2.4-2.6: loads to world, global damping, gravity, drag,
        floor contact and Coulomb friction, semi-implicit Euler."""
        c, env = self.c, self.env
        minv = 1.0 / c.m
        v = self.p * minv
        F = qrotate(self.q, F_body)
        M = qrotate(self.q, M_body)
        F = F - env.zeta_global * c.cM * v
        M = M - env.zeta_global * c.cI * (self.h * (1.0 / c.I))
        F[:, 2] += c.m * env.gravity
        if env.drag.enabled:
            F = F + self.drag()
        ffr = np.zeros((self.N, 2))
        if env.floor:
            pen = 0.5 * self.s - 0.5 * c.L - self.x[:, 2]
            contact = pen >= 0.0
            Nf = c.k_floor * pen
            F[:, 2] += np.where(contact, Nf - env.zeta_collision * c.cM * v[:, 2], 0.0)
            was_static = self.static & contact
            muN = env.mu_static * Nf
            breakout = was_static & (F[:, 0] ** 2 + F[:, 1] ** 2 > muN * muN)
            kinetic = contact & ~self.static
            vh = np.sqrt(v[:, 0] ** 2 + v[:, 1] ** 2)
            vhat = v[:, :2] / vh[:, None]
            ffr = np.where((kinetic & (vh > 0))[:, None], -env.mu_kinetic * Nf[:, None] * vhat, 0.0)
            F[:, :2] += ffr
        else:
            contact = np.zeros(self.N, bool)
            was_static = breakout = contact
        self.p = self.p + F * dt
        delta = self.p * (dt * minv)
        # work-energy stop test with the friction force only
        ke = 0.5 * (self.p[:, 0] ** 2 + self.p[:, 1] ** 2) * minv
        stop = contact & (ke + ffr[:, 0] * delta[:, 0] + ffr[:, 1] * delta[:, 1] <= 0.0)
        self.static = (was_static & ~breakout) | stop
        self.p[self.static, :2] = 0.0
        delta[self.static, :2] = 0.0
        self.x = self.x + delta
        self.h = self.h + M * dt
        dq = from_rotation_vector(self.h * (dt * (1.0 / c.I)))
        self.q = qmul(dq, self.q)
        if self.fixed.any():
            f = self.fixed
            self.x[f] = self.x0[f]
            self.p[f] = 0.0
            self.h[f] = 0.0
            self.q[f] = [1.0, 0.0, 0.0, 0.0]

    def diverged(self, dt: float) -> bool:
        """The engine's stability tests: non-finite state, faster than half
        a voxel per step, through the floor, axial strain > 100."""
        L = self.c.L
        if not (np.isfinite(self.x).all() and np.isfinite(self.p).all() and np.isfinite(self.q).all()):
            return True
        v2 = (self.p * self.p).sum(axis=1) / (self.c.m * self.c.m)
        if (v2 > (0.5 * L / dt) ** 2).any():
            return True
        if self.env.floor and (self.x[:, 2] < -1.5 * L).any():
            return True
        s = self.strain
        return bool((~np.isfinite(s) | (s > MAX_STRAIN)).any())


def run_naive(design, env) -> float:
    """Simulate one design for env's settle + evaluation steps and return
    the planar displacement of its centre of mass from the end of settling
    to the end (SimResult.displacement); 0.0 if it diverged."""
    st = NaiveState(design, env)
    dt = env.time_step
    n_settle, n_eval = env.settle_steps, env.eval_steps
    total = n_settle + n_eval
    L, amp, freq = env.voxel_size, env.edge_amplitude, env.freq
    com_start = st.x.mean(axis=0)
    with np.errstate(all="ignore"):
        for k in range(total):
            if k == n_settle:
                com_start = st.x.mean(axis=0)
            t = k * dt
            # volumetric actuation: s = L (1 + A sin(2 pi f t + 2 pi phase))  (2.8)
            if env.actuation_from_t0 or k >= n_settle:
                st.s = np.where(st.actuated, L * (1.0 + amp * np.sin(2.0 * np.pi * freq * t
                                                                    + 2.0 * np.pi * st.phase)), L)
            F, M = st.link_loads(dt)
            st.voxel_update(F, M, dt)
            if (k % CHECK_EVERY == CHECK_EVERY - 1 or k == total - 1) and st.diverged(dt):
                return 0.0
    dxy = st.x.mean(axis=0)[:2] - com_start[:2]
    return float(np.hypot(dxy[0], dxy[1]))
