"""The time step compiled with Numba: the same Voxelyze 0.9.92 model as
:mod:`pipeline.sim.engine`, written as fused loops (thesis S3, chapter 2;
docs/simulator.md).

The NumPy engine makes ~45 passes over the links of the whole batch per step
and streams each from memory. Here one call advances a set of designs by a
range of steps, and each design is stepped on its own: its few hundred
voxels and links stay in cache for the whole range, and designs are
independent work items for threads (:mod:`pipeline.sim.numba_engine`). Per
design and step the order is the engine's:

1. actuation (edge lengths), contact sampling,
2. one pass over the design's links: kinematics, small/large-angle mode with
   hysteresis, elastic and bond-damping loads, back-transform,
3. self-collision forces from start-of-step positions,
4. one pass over the design's voxels: link loads summed in the engine's
   order, drag, global damping, gravity, floor contact and friction,
   semi-implicit Euler update,
5. stability checks every ``CHECK_EVERY`` steps.

The link pass (step 2) runs in three parts (_link_pass_split). A
branch-free loop over all of a design's links (_small_links), which LLVM
vectorises with AVX-512 (8 links per instruction, gathers of the link ends'
positions, orientations and sizes), computes the small-angle path of every
link and flags the links that need more: large-angle mode now or last
step, a mode switch, or the acos or zero branch of ToRotationVector (15 %
of the bench designs' links in water, 31 % on land, most of them
large-angle). A second branch-free loop (_large_links) computes the
large-angle path of the flagged links that were large last step, through
their indices, and flags those that switch mode or need acos or
FromAngleToPosX. The scalar pass (_link_pass) redoes what is left, about
4 % of the links in water. The first step, a rescale of the damping terms
and Poisson effects take the scalar pass for the whole design. What
vectorisation needs, and why the code looks as it does: no calls in the
loop (helpers inlined as Numba IR; np.sqrt), every load unconditional and
every store unconditional (a select keeps a flagged link's Zp), unsigned
32-bit link counters (no negative-index wrap-around, provably non-wrapping
addresses), ``noalias`` array arguments (:class:`_NoAliasCompiler`; LLVM
cannot bound gathered addresses for a run-time overlap check), and the
(field, link) layout of ``Zp`` and ``loads`` with each row passed as its
own array (contiguous vector stores; the voxel pass reads ``loads`` one
element at a time either way).

The voxel pass (step 4) is split the same way (_voxel_pass_split): a
scalar loop sums each voxel's link loads into six scratch rows (gathering
them inside the vector loop, 36 gathers per 8 voxels, was slower than the
scalar pass), then the branch-free loop _voxels_vec (the same noalias
pipeline) updates every voxel and flags the ones it does not cover (held,
or the cos/sin branch of the quaternion integration), whose state it
writes back unchanged for _voxel_pass to redo. Self-collision forces enter
the vector loop; external forces (scenes) take _voxel_pass for the whole
design.

The scalar and vector loops take their formulas from the same small
helpers (_link_pose, _damping_terms, _end_loads, _voxel_constants,
_drag_force, _floor_normal, ...), inlined as Numba IR; only the branches
of the scalar passes and the selects of the vector loops are written
twice. Nothing is compiled with FMA contraction: every operation rounds as
written, so a link or voxel gets the same doubles whichever loop computes
it, in any lane (tests/test_sim_backends.py checks both), and a fresh
compile gives a cached one's doubles (with contraction, which code LLVM
emitted for a vector loop and its scalar remainder differed between
compiles, and with it the last bits).

Every expression keeps the engine's operation order, and the link loads are
summed per voxel in the order of the engine's CSR product. The two differ
only in rounding: NumPy uses its own SIMD arccos where this backend calls
the C library's acos (they differ in the last bit on ~9 % of arguments).
tests/test_sim_backends.py bounds the difference at 1e-9 (observed
<= 2e-11 L).

The step loop (_advance_designs) and everything it calls per step run
without Numba's reference counting (``_nrt=False``): with it, each call
and each array slice of the split passes counted references with atomic
instructions, about 10 % of a step. They allocate nothing; advance
allocates their scratch arrays.

All functions are compiled with ``error_model="numpy"`` (a division by zero
gives inf/nan as in NumPy, which the mode test and the stability check rely
on), with no fast-math flag at all (no FMA contraction, no reassociation, no
reciprocal approximations, NaN and inf kept), ``nogil`` so that Python
threads run designs in parallel, and ``cache=True`` so that a machine
compiles once.

Loop counters over voxels, links and pairs, and the indices read from the
index arrays (``lneg``, ``lpos``, ``slot``, ``ci``, ``cj``, ``plist``), are
cast to unsigned integers (``np.uint64``): for a signed index Numba emits
negative-index wraparound code (a shift, a mask with the array's length and
an add per array access), which these kernels never need. The doubles are
the same; the step is about 10 % faster (bench/RESULTS.md).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.core.compiler import Compiler

from pipeline.sim.quaternion import (DBL_EPSILONx24, DISCARD_ANGLE_RAD, PI, SLTHRESH_ACOS2SQRT,
                                     SMALL_ANGLE_RAD)

# No FMA contraction anywhere: every operation rounds as written, as in the
# NumPy engine, so a link or voxel gets the same doubles whichever loop
# computes it (scalar pass, vector loop, any lane of it), and LLVM's choice
# of where to fuse cannot differ between a fresh compile and a cached one.
_JIT = dict(cache=True, nogil=True, error_model="numpy", fastmath=False)
# small helpers inlined as Numba IR: the scalar and vector loops share one
# text of a formula, and the vector loops contain no calls
_INLINE = dict(_JIT, inline="always")

# indices into the float parameter vector (see numba_engine.pack_params)
P_L, P_M, P_MINV, P_I, P_IINV, P_CM, P_CI = 0, 1, 2, 3, 4, 5, 6
P_A1, P_A2, P_B1, P_B2, P_B3 = 7, 8, 9, 10, 11
P_SA1, P_SB1, P_SB2, P_SA2, P_SB3 = 12, 13, 14, 15, 16
P_KFLOOR, P_KCOLL, P_CCOLL, P_EHAT, P_NU, P_E = 17, 18, 19, 20, 21, 22
P_DT, P_ZINT, P_ZGLOB, P_ZCOLL, P_MUS, P_MUK, P_GRAV = 23, 24, 25, 26, 27, 28, 29
P_FREQ, P_AMP, P_DRAGC, P_LISTR2, P_MOVER2 = 30, 31, 32, 33, 34
N_PARAMS = 35
# integer flags
F_FLOOR, F_DRAG, F_COLL, F_POISSON, F_EXT, F_ACT_T0, F_NSETTLE, F_TOTAL, F_CHECK = 0, 1, 2, 3, 4, 5, 6, 7, 8
N_FLAGS = 9

SA_BOND_BEND_RAD = 0.05
SA_BOND_EXT_PERC = 0.50
HYSTERESIS_FACTOR = 1.2
MAX_STRAIN = 100.0
_BEND_HI = HYSTERESIS_FACTOR * SA_BOND_BEND_RAD
_EXT_HI = HYSTERESIS_FACTOR * SA_BOND_EXT_PERC

# unstable reasons (numba_engine maps them to the engine's words)
R_STATE, R_FLOOR, R_STRAIN = 1, 2, 3


@njit(**_INLINE)
def _to_rotation_vector_factor(w):
    """Quat3D::ToRotationVector's scale f (rotation vector = (x, y, z) f),
    as quaternion.to_rotation_vector computes it."""
    S = 1.0 - w * w
    if S <= 0.0:
        return 0.0
    if S >= SLTHRESH_ACOS2SQRT:
        return 2.0 * math.acos(w) / math.sqrt(S)
    return math.sqrt((1.0 - w) * 8.0 / S)


@njit(**_INLINE)
def _rotation_matrix(w, x, y, z):
    """Row-major matrix of v -> q v q* as Voxelyze's RotateVec3D expands it,
    without dividing by |q|^2 (quaternion.rotation_matrix, the same doubles)."""
    ww, xx, yy, zz = w * w, x * x, y * y, z * z
    x2, y2, z2 = x + x, y + y, z + z
    xy, xz, yz = x * y2, x * z2, y * z2
    wx, wy, wz = w * x2, w * y2, w * z2
    return (ww + xx - yy - zz, xy - wz, xz + wy,
            xy + wz, ww - xx + yy - zz, yz - wx,
            xz - wy, yz + wx, ww - xx - yy + zz)


@njit(**_INLINE)
def _mat_vec(R, x, y, z):
    """R v for a row-major 3x3 tuple (quaternion.mat_vec)."""
    return (R[0] * x + R[1] * y + R[2] * z,
            R[3] * x + R[4] * y + R[5] * z,
            R[6] * x + R[7] * y + R[8] * z)


@njit(**_INLINE)
def _mat_t_vec(R, x, y, z):
    """R^T v, the inverse rotation (quaternion.mat_t_vec)."""
    return (R[0] * x + R[3] * y + R[6] * z,
            R[1] * x + R[4] * y + R[7] * z,
            R[2] * x + R[5] * y + R[8] * z)


@njit(**_INLINE)
def _angle_to_pos_x(vx, vy, vz):
    """Quat3D::FromAngleToPosX as quaternion.angle_to_pos_x: (w, y, z)."""
    n = math.sqrt(vx * vx + vy * vy + vz * vz)
    if n == 0.0:
        return 1.0, 0.0, 0.0
    yx = vy / vx
    zx = vz / vx
    if abs(yx) < SMALL_ANGLE_RAD and abs(zx) < SMALL_ANGLE_RAD:
        sy = 0.5 * zx
        sz = -0.5 * yx
        return 1.0 + 0.5 * (-sy * sy - sz * sz), sy, sz
    inv = 1.0 / n
    nx, ny, nz = vx * inv, vy * inv, vz * inv
    theta = math.acos(min(max(nx, -1.0), 1.0))
    if theta > (PI - DISCARD_ANGLE_RAD):
        return 0.0, 1.0, 0.0
    axis_inv = 1.0 / math.sqrt(nz * nz + ny * ny)
    a = 0.5 * theta
    s = math.sin(a)
    return math.cos(a), nz * axis_inv * s, -ny * axis_inv * s


@njit(**_INLINE)
def _relative_pose(dx, dy, dz, q1w, q1x, q1y, q1z, q2w, q2x, q2y, q2z):
    """A link's end 2 seen from end 1 (Voxelyze CVX_Link::updateForces):
    the offset d rotated into end 1's frame, conj(q1) d q1 (RotateVec3DInv),
    and the relative orientation conj(q1) q2; written once for the scalar
    and the vector link loops."""
    tw = q1x * dx + q1y * dy + q1z * dz
    tx = q1w * dx - q1y * dz + q1z * dy
    ty = q1w * dy + q1x * dz - q1z * dx
    tz = q1w * dz - q1x * dy + q1y * dx
    px = tw * q1x + tx * q1w + ty * q1z - tz * q1y
    py = tw * q1y - tx * q1z + ty * q1w + tz * q1x
    pz = tw * q1z + tx * q1y - ty * q1x + tz * q1w
    aw = q1w * q2w + q1x * q2x + q1y * q2y + q1z * q2z
    axq = q1w * q2x - q1x * q2w - q1y * q2z + q1z * q2y
    ayq = q1w * q2y + q1x * q2z - q1y * q2w - q1z * q2x
    azq = q1w * q2z - q1x * q2y + q1y * q2x - q1z * q2w
    return px, py, pz, aw, axq, ayq, azq


@njit(**_INLINE)
def _link_constants(prm, hD):
    """A link pass's constants: L, the beam stiffnesses b1, b2, b3, a2 and
    the bond damping factors kA1, kB1, kB2, kA2, kB2m, kB3 (the stiffnesses
    times D = 2 sqrt(m) zeta / dt and Voxelyze's halves), and E L^2."""
    L = prm[P_L]
    return (L, prm[P_B1], prm[P_B2], prm[P_B3], prm[P_A2],
            hD * prm[P_SA1], hD * prm[P_SB1], hD * prm[P_SB2],
            0.5 * hD * prm[P_SA2], 0.5 * hD * prm[P_SB2], 0.5 * hD * prm[P_SB3], prm[P_E] * L * L)


@njit(**_INLINE)
def _link_pose(x, q, hs, a, b, ax):
    """A link's end 2 seen from end 1 in the link's canonical frame, and its
    rest length l0 = s_a / 2 + s_b / 2: the offset d = x_b - x_a and the
    ends' orientations relabelled by the link's axis (Voxelyze's fixed
    90-degree relabelling: Y: (x, y, z) -> (y, -x, z); Z: (x, y, z) ->
    (z, y, -x)), then _relative_pose. Every load is unconditional, so that in
    the vector loops the relabelling becomes selects."""
    x0a, x1a, x2a = x[0, a], x[1, a], x[2, a]
    x0b, x1b, x2b = x[0, b], x[1, b], x[2, b]
    qaw, qa1, qa2, qa3 = q[0, a], q[1, a], q[2, a], q[3, a]
    qbw, qb1, qb2, qb3 = q[0, b], q[1, b], q[2, b], q[3, b]
    l0 = hs[a] + hs[b]
    if ax == 0:
        dx, dy, dz = x0b - x0a, x1b - x1a, x2b - x2a
        q1x, q1y, q1z, q2x, q2y, q2z = qa1, qa2, qa3, qb1, qb2, qb3
    elif ax == 1:
        dx, dy, dz = x1b - x1a, (-x0b) - (-x0a), x2b - x2a
        q1x, q1y, q1z, q2x, q2y, q2z = qa2, -qa1, qa3, qb2, -qb1, qb3
    else:
        dx, dy, dz = x2b - x2a, x1b - x1a, (-x0b) - (-x0a)
        q1x, q1y, q1z, q2x, q2y, q2z = qa3, qa2, -qa1, qb3, qb2, -qb1
    px, py, pz, aw, axq, ayq, azq = _relative_pose(dx, dy, dz, qaw, q1x, q1y, q1z, qbw, q2x, q2y, q2z)
    return px, py, pz, aw, axq, ayq, azq, l0


@njit(**_INLINE)
def _rotation_vector_short(aw, axq, ayq, azq, S):
    """ToRotationVector of a unit quaternion whose S = 1 - w^2 lies in
    (0, SLTHRESH_ACOS2SQRT): its square-root branch, the branch the vector
    loops cover (np.sqrt vectorises as llvm.sqrt; the same double as
    math.sqrt)."""
    f = np.sqrt((1.0 - aw) * 8.0 / S)
    return axq * f, ayq * f, azq * f


@njit(**_INLINE)
def _damping_terms(ux, uy, uz, t2x, t2y, t2z, kA1, kB1, kB2, kA2, kB2m, kB3):
    """The bond damping terms P(u, theta2) of this step (Voxelyze CVX_Link),
    the eight kept as Zp for the next step's increments."""
    Bz = kB2m * uz
    By = kB2m * uy
    return (ux * kA1, uy * kB1 - kB2 * t2z, uz * kB1 + kB2 * t2y, t2x * kA2,
            t2y * (-kB3) - Bz, t2z * (-kB3) + By, t2y * (-2.0 * kB3) - Bz, t2z * (-2.0 * kB3) + By)


@njit(**_INLINE)
def _end_loads(f_el, z0, uy, uz, t2x, t2y, t2z, p0, p1, p2, p3, p4, p5, p6, p7,
               b1, b2, b3, a2c, kB1, kB2, kA2, kB2m, kB3):
    """Force on end 1 and moments on both ends in the link's frame (Voxelyze
    CVX_Link::updateForces): the elastic beam terms, the axial force
    ``f_el``, and damping as this step's terms (z) minus last step's (p)."""
    f1x = f_el + z0 - p0
    f1y = uy * (b1 + kB1) - (b2 + kB2) * t2z - p1
    f1z = uz * (b1 + kB1) + (b2 + kB2) * t2y - p2
    m1x = t2x * (a2c + kA2) - p3
    Az = (-(b2 + kB2m)) * uz
    Ay = (b2 + kB2m) * uy
    m1y = t2y * (-(b3 + kB3)) + Az - p4
    m1z = t2z * (-(b3 + kB3)) + Ay - p5
    m2y = (-2.0 * (b3 + kB3)) * t2y + Az - p6
    m2z = (-2.0 * (b3 + kB3)) * t2z + Ay - p7
    return f1x, f1y, f1z, m1x, m1y, m1z, m2y, m2z


@njit(**_INLINE)
def _theta1_terms(gy, gz, b2, b3):
    """The elastic loads of a large-angle link's theta1 = (0, gy, gz), the
    rotation of its offset onto +X (Voxelyze CVX_Link): (cy, cz) on F1 and
    the moments' (y, z) parts on end 1 and end 2."""
    return b2 * gz, b2 * gy, (2.0 * b3) * gy, (2.0 * b3) * gz, b3 * gy, b3 * gz


@njit(**_INLINE)
def _theta1_damping(th, ey, ez, kB2, kB3):
    """The theta1 terms with bond damping of theta1's increment (ey, ez)
    since last step added."""
    cy, cz, my1, mz1, my2, mz2 = th
    return (cy + kB2 * ez, cz + kB2 * ey, my1 + (2.0 * kB3) * ey, mz1 + (2.0 * kB3) * ez,
            my2 + kB3 * ey, mz2 + kB3 * ez)


@njit(**_INLINE)
def _less_theta1(f1y, f1z, m1y, m1z, m2y, m2z, th):
    """End loads with the theta1 terms ``th`` taken off (F1y - cy, F1z + cz, ...)."""
    cy, cz, my1, mz1, my2, mz2 = th
    return f1y - cy, f1z + cz, m1y - my1, m1z - mz1, m2y - my2, m2z - mz2


@njit(**_INLINE)
def _end2_loads(aw, axq, ayq, azq, f1x, f1y, f1z, m1x, m2y, m2z):
    """-F2 = R2^T F1 and M2 = R2^T (-M1x, M2y, M2z) in end 2's body frame, R2
    the relative rotation."""
    R = _rotation_matrix(aw, axq, ayq, azq)
    g0, g1, g2 = _mat_t_vec(R, f1x, f1y, f1z)
    return (g0, g1, g2, R[3] * m2y + R[6] * m2z - R[0] * m1x, R[4] * m2y + R[7] * m2z - R[1] * m1x,
            R[5] * m2y + R[8] * m2z - R[2] * m1x)


@njit(**_INLINE)
def _fold_qa(qaw, qay, qaz, aw, axq, ayq, azq):
    """qa * (aw, axq, ayq, azq): the relative orientation with qa, the
    rotation of a large-angle link's offset onto +X, folded in (Voxelyze
    CVX_Link's large-angle branch)."""
    return (qaw * aw - qay * ayq - qaz * azq, qaw * axq + qay * azq - qaz * ayq,
            qaw * ayq + qay * aw + qaz * axq, qaw * azq - qay * axq + qaz * aw)


@njit(**_INLINE)
def _qa_matrix(qaw, qay, qaz):
    """Row-major rotation matrix of qa = (qaw, 0, qay, qaz) (quaternion.
    rotation_matrix_x0); its transpose takes a large link's F1 and M1 from
    the +X-aligned frame back to end 1's."""
    ww, yy, zz = qaw * qaw, qay * qay, qaz * qaz
    y2, z2_ = qay + qay, qaz + qaz
    yz, wy, wz = qay * z2_, qaw * y2, qaw * z2_
    return (ww - yy - zz, -wz, wy, wz, ww + yy - zz, yz, -wy, yz, ww - yy + zz)


@njit(**_JIT)
def _link_pass(lo, hi, first, hD, Dprev, x, q, hs, lneg, lpos, laxis, large, t1p, Zp,
               strain, loads, prm, poisson, ev, sel):
    """Beam forces (Voxelyze CVX_Link) for links sel[lo..hi] (the whole design's
    or the flagged ones, see _link_pass_split): loads of each link end in its voxel's body
    frame, 12 per link (F1, -F2, M1, M2 in the link's canonical frame), and
    the link state for the next step."""
    L, b1, b2, b3, a2c, kA1, kB1, kB2, kA2, kB2m, kB3, EL2 = _link_constants(prm, hD)
    nu = prm[P_NU]
    rescale = (not first) and hD != Dprev
    scale = hD / Dprev if rescale else 1.0
    for t in range(np.uint64(lo), np.uint64(hi)):   # unsigned: no wraparound code
        j = np.uint64(sel[t])
        a = np.uint64(lneg[j])
        b = np.uint64(lpos[j])
        ax = laxis[j]
        px, py, pz, aw, axq, ayq, azq, l0 = _link_pose(x, q, hs, a, b, ax)
        turn = (abs(pz) + abs(py)) / px
        stretch = abs(px / l0 - 1.0)
        was = large[j]
        if was:
            lm = not ((turn < SA_BOND_BEND_RAD) and (stretch < SA_BOND_EXT_PERC))
        else:
            lm = (turn > _BEND_HI) or (stretch > _EXT_HI)
        switched = lm != was
        large[j] = lm
        ux = px - l0
        uy = py
        uz = pz
        gy = 0.0
        gz = 0.0
        qaw = 1.0
        qay = 0.0
        qaz = 0.0
        if lm:
            # large-angle mode: align d with +X (qa), fold qa into angle2
            n = math.sqrt(px * px + py * py + pz * pz)
            inv = 1.0 / n
            nx, ny, nz = px * inv, py * inv, pz * inv
            if (not (nx > -0.9)) or (ny * ny + nz * nz < 1e-3):
                qaw, qay, qaz = _angle_to_pos_x(px, py, pz)
            else:
                qaw = math.sqrt(0.5 + 0.5 * nx)
                hh = 0.5 / qaw
                qay = nz * hh
                qaz = -ny * hh
            fr = _to_rotation_vector_factor(qaw)
            gy = qay * fr
            gz = qaz * fr
            aw, axq, ayq, azq = _fold_qa(qaw, qay, qaz, aw, axq, ayq, azq)
            ux = n - l0
            uy = 0.0
            uz = 0.0
        f = _to_rotation_vector_factor(aw)
        t2x = axq * f
        t2y = ayq * f
        t2z = azq * f
        s_now = ux / l0
        strain[j] = s_now      # last step's strains were read by _voxel_strains
        # bond damping terms P(u, theta2) of this step (Voxelyze CVX_Link)
        z0, z1, z2, z3, z4, z5, z6, z7 = _damping_terms(ux, uy, uz, t2x, t2y, t2z,
                                                        kA1, kB1, kB2, kA2, kB2m, kB3)
        if first or switched:     # no damping on a first or mode-switch step
            p0, p1, p2, p3, p4, p5, p6, p7 = z0, z1, z2, z3, z4, z5, z6, z7
        else:
            p0, p1, p2, p3 = Zp[0, j], Zp[1, j], Zp[2, j], Zp[3, j]
            p4, p5, p6, p7 = Zp[4, j], Zp[5, j], Zp[6, j], Zp[7, j]
            if rescale:
                p0 *= scale
                p1 *= scale
                p2 *= scale
                p3 *= scale
                p4 *= scale
                p5 *= scale
                p6 *= scale
                p7 *= scale
        Zp[0, j], Zp[1, j], Zp[2, j], Zp[3, j] = z0, z1, z2, z3
        Zp[4, j], Zp[5, j], Zp[6, j], Zp[7, j] = z4, z5, z6, z7
        if poisson:
            f1x = _poisson_axial(ev, a, b, ax, s_now, L, nu, prm[P_EHAT])
        else:
            f1x = s_now * EL2
        f1x, f1y, f1z, m1x, m1y, m1z, m2y, m2z = _end_loads(f1x, z0, uy, uz, t2x, t2y, t2z,
                                                            p0, p1, p2, p3, p4, p5, p6, p7,
                                                            b1, b2, b3, a2c, kB1, kB2, kA2, kB2m, kB3)
        if lm or was:
            # theta1 terms of links large now (elastic, damping) or last step (damping)
            th = _theta1_terms(gy, gz, b2, b3)
            if not first:
                ey = gy - t1p[j, 0]
                ez = gz - t1p[j, 1]
                if switched:
                    ey = ey * 0.0
                    ez = ez * 0.0
                th = _theta1_damping(th, ey, ez, kB2, kB3)
            f1y, f1z, m1y, m1z, m2y, m2z = _less_theta1(f1y, f1z, m1y, m1z, m2y, m2z, th)
            t1p[j, 0] = gy          # 0 unless large now
            t1p[j, 1] = gz
        # back to each voxel's body frame: -F2 = R2^T F1, M2 = R2^T (-M1x, M2y, M2z)
        (loads[3, j], loads[4, j], loads[5, j],
         loads[9, j], loads[10, j], loads[11, j]) = _end2_loads(aw, axq, ayq, azq, f1x, f1y, f1z, m1x, m2y, m2z)
        if lm:
            # F1, M1 of a large link by qa^-1 (rotation_matrix_x0 transposed)
            Ra = _qa_matrix(qaw, qay, qaz)
            f1x, f1y, f1z = _mat_t_vec(Ra, f1x, f1y, f1z)
            m1x, m1y, m1z = _mat_t_vec(Ra, m1x, m1y, m1z)
        loads[0, j] = f1x
        loads[1, j] = f1y
        loads[2, j] = f1z
        loads[6, j] = m1x
        loads[7, j] = m1y
        loads[8, j] = m1z


class _NoAliasCompiler(Compiler):
    """Numba's pipeline with every array argument marked ``noalias`` (LLVM's
    restrict): the vector link loop reads voxel state through link indices
    (gathers), whose addresses LLVM cannot bound for a run-time overlap
    check, so without this it keeps the loop scalar. Valid because no two
    arrays passed to a function compiled this way overlap in memory (each is
    its own allocation, or a different row of ``Zp`` or ``loads``)."""

    def __init__(self, typingctx, targetctx, library, args, return_type, flags, locals):
        flags.noalias = True
        super().__init__(typingctx, targetctx, library, args, return_type, flags, locals)


@njit(pipeline_class=_NoAliasCompiler, **_JIT)
def _small_links(n, hD, x, q, hs, lneg, lpos, laxis, large, Z0, Z1, Z2, Z3, Z4, Z5, Z6, Z7, strain,
                 F0, F1, F2, F3, F4, F5, F6, F7, F8, F9, F10, F11, prm, redo):
    """_link_pass for the n links of one design (arrays sliced to them) as one
    branch-free loop that LLVM vectorises (gathers of the link ends' state,
    8 links per AVX-512 instruction): the formulas of _link_pass's
    small-angle path for a link that was and stays small with a small
    relative rotation, on a step that is neither the first nor a rescale and
    without Poisson effects (the caller checks those three). Every link gets
    loads and a strain; ``redo[j] = 1`` flags the links this does not cover
    (large now or last step, a mode switch, the acos or zero branch of
    _to_rotation_vector_factor), whose Zp it leaves as it was, so that
    _link_pass redoes them exactly. Each row of Zp and loads comes as its own
    array: LLVM then needs no run-time overlap checks between them (its
    limit is a handful of pointer pairs). Without FMA contraction (as
    everything here) each vector lane and the scalar remainder round every
    operation alike, whatever code LLVM emits for the loop in a given compile.
    """
    L, b1, b2, b3, a2c, kA1, kB1, kB2, kA2, kB2m, kB3, EL2 = _link_constants(prm, hD)
    # unsigned indices from 0: no negative-index wrap-around selects; a 32-bit
    # counter: LLVM can prove that no address computation wraps
    for j32 in range(np.uint32(n)):
        j = np.uint64(j32)
        a = np.uint64(lneg[j])
        b = np.uint64(lpos[j])
        ax = laxis[j]
        was = large[j]
        p0, p1, p2, p3 = Z0[j], Z1[j], Z2[j], Z3[j]
        p4, p5, p6, p7 = Z4[j], Z5[j], Z6[j], Z7[j]
        px, py, pz, aw, axq, ayq, azq, l0 = _link_pose(x, q, hs, a, b, ax)
        turn = (abs(pz) + abs(py)) / px
        stretch = abs(px / l0 - 1.0)
        lm = (turn > _BEND_HI) | (stretch > _EXT_HI)
        S = 1.0 - aw * aw
        ok = (not was) & (not lm) & (S > 0.0) & (S < SLTHRESH_ACOS2SQRT)
        redo[j] = 0 if ok else 1
        t2x, t2y, t2z = _rotation_vector_short(aw, axq, ayq, azq, S)
        ux = px - l0
        uy = py
        uz = pz
        s_now = ux / l0
        strain[j] = s_now
        z0, z1, z2, z3, z4, z5, z6, z7 = _damping_terms(ux, uy, uz, t2x, t2y, t2z,
                                                        kA1, kB1, kB2, kA2, kB2m, kB3)
        Z0[j] = z0 if ok else p0
        Z1[j] = z1 if ok else p1
        Z2[j] = z2 if ok else p2
        Z3[j] = z3 if ok else p3
        Z4[j] = z4 if ok else p4
        Z5[j] = z5 if ok else p5
        Z6[j] = z6 if ok else p6
        Z7[j] = z7 if ok else p7
        f1x, f1y, f1z, m1x, m1y, m1z, m2y, m2z = _end_loads(s_now * EL2, z0, uy, uz, t2x, t2y, t2z,
                                                            p0, p1, p2, p3, p4, p5, p6, p7,
                                                            b1, b2, b3, a2c, kB1, kB2, kA2, kB2m, kB3)
        F3[j], F4[j], F5[j], F9[j], F10[j], F11[j] = _end2_loads(aw, axq, ayq, azq, f1x, f1y, f1z,
                                                                    m1x, m2y, m2z)
        F0[j] = f1x
        F1[j] = f1y
        F2[j] = f1z
        F6[j] = m1x
        F7[j] = m1y
        F8[j] = m1z


@njit(pipeline_class=_NoAliasCompiler, **_JIT)
def _large_links(n, sel, hD, x, q, hs, lneg, lpos, laxis, Z0, Z1, Z2, Z3, Z4, Z5, Z6, Z7, t1p, prm,
                 W0, W1, W2, W3, W4, W5, W6, W7, Ws, Wt0, Wt1,
                 F0, F1, F2, F3, F4, F5, F6, F7, F8, F9, F10, F11, ok_out):
    """_link_pass's large-angle path for the n links sel[0..n], links that
    were large-angle last step (Voxelyze CVX_Link with the hysteresis of
    SA_BOND_BEND_RAD), as one branch-free loop that LLVM vectorises like
    _small_links: it reads the links' state through ``sel`` (gathers) and
    writes each link's new state to position t of the W (Zp, strain, theta1)
    and F (loads) rows, which the caller copies back (stores through ``sel``
    would keep LLVM from vectorising). It covers a link that stays large,
    whose rotation onto +X takes the short formula (not FromAngleToPosX) and
    whose two rotation vectors take the square-root branch of
    ToRotationVector, on a step that is neither the first nor a rescale,
    without Poisson effects (the caller checks those three); ``ok_out[t] = 0``
    flags the others, for _link_pass."""
    L, b1, b2, b3, a2c, kA1, kB1, kB2, kA2, kB2m, kB3, EL2 = _link_constants(prm, hD)
    for t32 in range(np.uint32(n)):
        t = np.uint64(t32)
        j = np.uint64(sel[t])
        a = np.uint64(lneg[j])
        b = np.uint64(lpos[j])
        ax = laxis[j]
        p0, p1, p2, p3 = Z0[j], Z1[j], Z2[j], Z3[j]
        p4, p5, p6, p7 = Z4[j], Z5[j], Z6[j], Z7[j]
        t1y, t1z = t1p[j, 0], t1p[j, 1]
        px, py, pz, aw, axq, ayq, azq, l0 = _link_pose(x, q, hs, a, b, ax)
        turn = (abs(pz) + abs(py)) / px
        stretch = abs(px / l0 - 1.0)
        lm = not ((turn < SA_BOND_BEND_RAD) & (stretch < SA_BOND_EXT_PERC))
        # align d with +X (qa), folded into angle2
        nrm = np.sqrt(px * px + py * py + pz * pz)
        inv = 1.0 / nrm
        nx, ny, nz = px * inv, py * inv, pz * inv
        short = (nx > -0.9) & (not (ny * ny + nz * nz < 1e-3))
        qaw = np.sqrt(0.5 + 0.5 * nx)
        hh = 0.5 / qaw
        qay = nz * hh
        qaz = -ny * hh
        Sa = 1.0 - qaw * qaw
        _, gy, gz = _rotation_vector_short(qaw, 0.0, qay, qaz, Sa)
        aw, axq, ayq, azq = _fold_qa(qaw, qay, qaz, aw, axq, ayq, azq)
        ux = nrm - l0
        uy = 0.0
        uz = 0.0
        S = 1.0 - aw * aw
        ok = lm & short & (Sa > 0.0) & (Sa < SLTHRESH_ACOS2SQRT) & (S > 0.0) & (S < SLTHRESH_ACOS2SQRT)
        ok_out[t] = 1 if ok else 0
        t2x, t2y, t2z = _rotation_vector_short(aw, axq, ayq, azq, S)
        s_now = ux / l0
        Ws[t] = s_now
        z0, z1, z2, z3, z4, z5, z6, z7 = _damping_terms(ux, uy, uz, t2x, t2y, t2z,
                                                        kA1, kB1, kB2, kA2, kB2m, kB3)
        W0[t], W1[t], W2[t], W3[t] = z0, z1, z2, z3
        W4[t], W5[t], W6[t], W7[t] = z4, z5, z6, z7
        f1x, f1y, f1z, m1x, m1y, m1z, m2y, m2z = _end_loads(s_now * EL2, z0, uy, uz, t2x, t2y, t2z,
                                                            p0, p1, p2, p3, p4, p5, p6, p7,
                                                            b1, b2, b3, a2c, kB1, kB2, kA2, kB2m, kB3)
        # theta1 terms (elastic, and damping from last step's theta1)
        th = _theta1_damping(_theta1_terms(gy, gz, b2, b3), gy - t1y, gz - t1z, kB2, kB3)
        f1y, f1z, m1y, m1z, m2y, m2z = _less_theta1(f1y, f1z, m1y, m1z, m2y, m2z, th)
        Wt0[t] = gy
        Wt1[t] = gz
        # back to each voxel's body frame
        F3[t], F4[t], F5[t], F9[t], F10[t], F11[t] = _end2_loads(aw, axq, ayq, azq, f1x, f1y, f1z,
                                                                    m1x, m2y, m2z)
        # F1, M1 by qa^-1
        Ra = _qa_matrix(qaw, qay, qaz)
        F0[t], F1[t], F2[t] = _mat_t_vec(Ra, f1x, f1y, f1z)
        F6[t], F7[t], F8[t] = _mat_t_vec(Ra, m1x, m1y, m1z)


@njit(_nrt=False, **_JIT)     # no allocation; see _advance_designs
def _link_pass_split(lo, hi, first, hD, Dprev, x, q, hs, lneg, lpos, laxis, large, t1p, Zp,
                     strain, loads, prm, poisson, ev, redo, lbuf):
    """_link_pass for links lo..hi of one design: the vector loop _small_links
    for all links, the vector loop _large_links for the flagged links that
    were large-angle last step, then _link_pass for the links that neither
    covers (in one call, over their indices). ``redo`` is int64 scratch of
    (3, >= hi - lo), ``lbuf`` float64 scratch of (23, >= hi - lo). The
    first step, a rescale of the damping terms and Poisson effects take
    _link_pass for the whole design."""
    flag, cand, rest = redo[0], redo[1], redo[2]
    if first or poisson or hD != Dprev:
        # through an index list as below: one compiled _link_pass, not two
        for i in range(hi - lo):
            rest[i] = lo + i
        _link_pass(0, hi - lo, first, hD, Dprev, x, q, hs, lneg, lpos, laxis, large, t1p, Zp,
                   strain, loads, prm, poisson, ev, rest)
        return
    _small_links(hi - lo, hD, x, q, hs, lneg[lo:hi], lpos[lo:hi], laxis[lo:hi], large[lo:hi],
                 Zp[0, lo:hi], Zp[1, lo:hi], Zp[2, lo:hi], Zp[3, lo:hi],
                 Zp[4, lo:hi], Zp[5, lo:hi], Zp[6, lo:hi], Zp[7, lo:hi], strain[lo:hi],
                 loads[0, lo:hi], loads[1, lo:hi], loads[2, lo:hi], loads[3, lo:hi],
                 loads[4, lo:hi], loads[5, lo:hi], loads[6, lo:hi], loads[7, lo:hi],
                 loads[8, lo:hi], loads[9, lo:hi], loads[10, lo:hi], loads[11, lo:hi], prm, flag)
    # the flagged links' indices, in order: large last step (for _large_links), or not
    # (branch-free: each index is written to both lists, and counted in at most one)
    # typed counters: a literal 0 here makes Numba compile the callees below
    # once more for Literal[int](0) while it infers the loop's types
    nc = np.int64(0)
    nr = np.int64(0)
    for i in range(hi - lo):
        j = lo + i
        f = flag[i]
        w = f & large[j]
        cand[nc] = j
        rest[nr] = j
        nc += w
        nr += f - w
    if nc:
        _large_links(nc, cand, hD, x, q, hs, lneg, lpos, laxis, Zp[0], Zp[1], Zp[2], Zp[3], Zp[4], Zp[5],
                     Zp[6], Zp[7], t1p, prm, lbuf[0], lbuf[1], lbuf[2], lbuf[3], lbuf[4], lbuf[5],
                     lbuf[6], lbuf[7], lbuf[8], lbuf[9], lbuf[10], lbuf[11], lbuf[12], lbuf[13],
                     lbuf[14], lbuf[15], lbuf[16], lbuf[17], lbuf[18], lbuf[19], lbuf[20], lbuf[21],
                     lbuf[22], flag)
        for t in range(nc):
            j = np.uint64(cand[t])
            if flag[t]:
                for r in range(8):
                    Zp[r, j] = lbuf[r, t]
                strain[j] = lbuf[8, t]
                t1p[j, 0] = lbuf[9, t]
                t1p[j, 1] = lbuf[10, t]
                for r in range(12):
                    loads[r, j] = lbuf[11 + r, t]
            else:
                rest[nr] = j
                nr += 1
    _link_pass(0, nr, first, hD, Dprev, x, q, hs, lneg, lpos, laxis, large, t1p, Zp, strain, loads,
               prm, poisson, ev, rest)


@njit(**_JIT)
def _poisson_axial(ev, a, b, ax, s_now, L, nu, E_hat):
    """sigma A_t with sigma = E_hat((1 - nu) eps + nu S_t) (Voxelyze 0.9.92 volume effects)."""
    tb = 1 if ax == 0 else 0
    tc = 1 if ax == 2 else 2
    eb_n, ec_n = ev[tb, a], ev[tc, a]
    eb_p, ec_p = ev[tb, b], ev[tc, b]
    At = 0.5 * (L * L) * ((1 + eb_n) * (1 + ec_n) + (1 + eb_p) * (1 + ec_p))
    St = 0.5 * ((eb_n + ec_n) + (eb_p + ec_p))
    return E_hat * ((1.0 - nu) * s_now + nu * St) * At


@njit(**_JIT)
def _voxel_strains(v0, v1, slot, strain_prev, count, tension, all_tension, nu, ev):
    """Per-voxel strains of each axis from last step's link strains, with
    the lateral strain of free axes (Voxelyze 0.9.92 volume effects)."""
    for i in range(np.uint64(v0), np.uint64(v1)):
        tsum = 0.0
        for ax in range(3):
            # the link where i is the Pos end comes first; a missing link
            # reads the zero past the last link
            s = 0.0 + strain_prev[np.uint64(slot[i, 3 + ax])] + strain_prev[np.uint64(slot[i, ax])]
            e = s / count[ax, i] if count[ax, i] > 0 else 0.0
            ev[ax, i] = e
            tsum += e * (1.0 if tension[ax, i] else 0.0)
        lateral = (1.0 + tsum) ** (-nu) - 1.0
        if not all_tension[i]:
            for ax in range(3):
                if not tension[ax, i]:
                    ev[ax, i] = lateral


# per-voxel link slots: 0-2 = links where the voxel is the Neg end (X, Y, Z),
# 3-5 = the Pos end; a missing link points at the all-zero load column past the
# last link, so the sums need no branches (adding +-0.0 changes no value).
# The engine's CSR product sums, per output component, the Neg terms then
# the Pos terms, each in this (slot axis, input component, sign) order:
#   Fx/Mx: (X, 0, +) (Y, 1, -) (Z, 2, -)
#   Fy/My: (Y, 0, +) (X, 1, +) (Z, 1, +)
#   Fz/Mz: (Z, 0, +) (X, 2, +) (Y, 2, +)
# and -F2 (rows 3-5) enters with one more minus sign.
@njit(**_INLINE)     # one call per voxel otherwise
def _sum_loads(slot, i, loads):
    # unsigned: no negative-index wraparound code
    jx, jy, jz = np.uint64(slot[i, 0]), np.uint64(slot[i, 1]), np.uint64(slot[i, 2])
    kx, ky, kz = np.uint64(slot[i, 3]), np.uint64(slot[i, 4]), np.uint64(slot[i, 5])
    fx = 0.0 + loads[0, jx] - loads[1, jy] - loads[2, jz] - loads[3, kx] + loads[4, ky] + loads[5, kz]
    fy = 0.0 + loads[0, jy] + loads[1, jx] + loads[1, jz] - loads[3, ky] - loads[4, kx] - loads[4, kz]
    fz = 0.0 + loads[0, jz] + loads[2, jx] + loads[2, jy] - loads[3, kz] - loads[5, kx] - loads[5, ky]
    mx = 0.0 + loads[6, jx] - loads[7, jy] - loads[8, jz] + loads[9, kx] - loads[10, ky] - loads[11, kz]
    my = 0.0 + loads[6, jy] + loads[7, jx] + loads[7, jz] + loads[9, ky] + loads[10, kx] + loads[10, kz]
    mz = 0.0 + loads[6, jz] + loads[8, jx] + loads[8, jy] + loads[9, kz] + loads[11, kx] + loads[11, ky]
    return fx, fy, fz, mx, my, mz


@njit(**_JIT)
def contact_normal(x, s, i, j):
    """The contact test of voxels i and j (docs/physics.md 2.9), one home for
    self-collision and contacts between scene components: in contact when
    r0 - d > 0 with r0 = 0.625 (s_i + s_j), tested in float32 as Voxelyze
    does; returns (in contact, r0 - d, unit normal from i to j), d in doubles."""
    r0 = 0.625 * (s[i] + s[j])
    ox = np.float32(x[0, j] - x[0, i])
    oy = np.float32(x[1, j] - x[1, i])
    oz = np.float32(x[2, j] - x[2, i])
    d32 = np.sqrt(ox * ox + oy * oy + oz * oz)
    if not (np.float32(r0) - d32 > np.float32(0.0)):
        return False, 0.0, 0.0, 0.0, 0.0
    dvx = x[0, j] - x[0, i]
    dvy = x[1, j] - x[1, i]
    dvz = x[2, j] - x[2, i]
    d = math.sqrt(dvx * dvx + dvy * dvy + dvz * dvz)
    return True, r0 - d, dvx / d, dvy / d, dvz / d


@njit(_nrt=False, **_JIT)     # no allocation; see _advance_designs
def _collisions(b, x, p, s, ci, cj, cand_off, plist, plen, built, ref_pos, surface, voff,
                prm, accI, accJ):
    """Broad phase refresh and contact forces of one design (Voxelyze CVX_Collision),
    as collisions.Collider: per voxel, the sum over pairs where it is j and
    the sum where it is i, each in pair order (np.bincount's order)."""
    c0, c1 = cand_off[b], cand_off[b + 1]
    v0, v1 = voff[b], voff[b + 1]
    for i in range(np.uint64(v0), np.uint64(v1)):
        accI[0, i] = 0.0
        accI[1, i] = 0.0
        accI[2, i] = 0.0
        accJ[0, i] = 0.0
        accJ[1, i] = 0.0
        accJ[2, i] = 0.0
    if c1 == c0:
        return False
    need = not built[b]
    if not need:
        mr2 = prm[P_MOVER2]
        for i in range(np.uint64(v0), np.uint64(v1)):
            if surface[i]:
                ddx = x[0, i] - ref_pos[0, i]
                ddy = x[1, i] - ref_pos[1, i]
                ddz = x[2, i] - ref_pos[2, i]
                if ddx * ddx + ddy * ddy + ddz * ddz > mr2:
                    need = True
                    break
    if need:
        lr2 = prm[P_LISTR2]
        n = 0
        for k in range(np.uint64(c0), np.uint64(c1)):
            i, j = np.uint64(ci[k]), np.uint64(cj[k])
            ddx = x[0, j] - x[0, i]
            ddy = x[1, j] - x[1, i]
            ddz = x[2, j] - x[2, i]
            if ddx * ddx + ddy * ddy + ddz * ddz < lr2:
                plist[c0 + n] = k
                n += 1
        plen[b] = n
        for i in range(np.uint64(v0), np.uint64(v1)):
            ref_pos[0, i] = x[0, i]
            ref_pos[1, i] = x[1, i]
            ref_pos[2, i] = x[2, i]
        built[b] = True
    m = prm[P_M]
    kc, cc = prm[P_KCOLL], prm[P_CCOLL]
    hit = False
    for t in range(np.uint64(c0), np.uint64(c0 + plen[b])):
        k = np.uint64(plist[t])
        i, j = np.uint64(ci[k]), np.uint64(cj[k])
        touch, pen, nx, ny, nz = contact_normal(x, s, i, j)
        if not touch:
            continue
        hit = True
        vrx = (p[0, i] - p[0, j]) / m
        vry = (p[1, i] - p[1, j]) / m
        vrz = (p[2, i] - p[2, j]) / m
        f = kc * pen + cc * (vrx * nx + vry * ny + vrz * nz)
        fx, fy, fz = f * nx, f * ny, f * nz
        accJ[0, j] += fx
        accJ[1, j] += fy
        accJ[2, j] += fz
        accI[0, i] += fx
        accI[1, i] += fy
        accI[2, i] += fz
    return hit


@njit(**_JIT)
def _reset_voxel(i, x, p, h, q, pos0):
    """A held voxel (clamped, or of a frozen design) at rest where it started."""
    x[0, i], x[1, i], x[2, i] = pos0[0, i], pos0[1, i], pos0[2, i]
    p[0, i] = 0.0
    p[1, i] = 0.0
    p[2, i] = 0.0
    h[0, i] = 0.0
    h[1, i] = 0.0
    h[2, i] = 0.0
    q[0, i], q[1, i], q[2, i], q[3, i] = 1.0, 0.0, 0.0, 0.0


@njit(**_INLINE)
def _voxel_constants(prm, dt):
    """The constants of the voxel update (Voxelyze CVX_Voxel::timeStep) from
    the parameter vector: m, 1/m, cM, zeta_global, zeta_collision, the floor
    stiffness, mu_s, mu_k, gravity, L, the drag coefficient, the global
    damping factors of p and h (kz, kr), dt/m and dt/I."""
    m, minv, I = prm[P_M], prm[P_MINV], prm[P_I]
    cM, cI = prm[P_CM], prm[P_CI]
    zg = prm[P_ZGLOB]
    kz = zg * cM
    kr = zg * cI / I
    return (m, minv, cM, zg, prm[P_ZCOLL], prm[P_KFLOOR], prm[P_MUS], prm[P_MUK], prm[P_GRAV],
            prm[P_L], prm[P_DRAGC], kz, kr, dt * minv, dt * (1.0 / I))


@njit(**_INLINE)
def _drag_force(R, vnx, vny, vnz, sx, sy, sz, s, dragc, ax, ay, az, bx, by, bz):
    """A voxel's fluid drag in the world frame (engine._drag_force): per body
    axis (sign(vn) B + A) C s^2 vn^2 for the body-frame velocity ``vn``, its
    signs ``sx, sy, sz`` (np.sign in the scalar loop, selects in the vector
    loop) and the voxel's drag terms A, B, rotated by ``R``."""
    CA = s * s * dragc
    mx = (sx * bx + ax) * CA * vnx * vnx
    my = (sy * by + ay) * CA * vny * vny
    mz = (sz * bz + az) * CA * vnz * vnz
    return _mat_vec(R, mx, my, mz)


@njit(**_INLINE)
def _floor_normal(hs, L, z, vz, k_floor, zc, cM, mu_s):
    """Floor contact of a voxel (Voxelyze CVX_Voxel::floorForce): the
    penetration of its lower face below z = 0, the spring force k pen, the
    normal force with collision damping and the static friction limit
    mu_s N; the voxel touches the floor when pen >= 0."""
    pen = hs - 0.5 * L
    pen -= z
    Nf = k_floor * pen
    return pen, Nf, Nf - zc * cM * vz, mu_s * Nf


@njit(**_INLINE)
def _euler_step(a, b, c, fa, fb, fc, dt):
    """Semi-implicit Euler update of a momentum (a, b, c) by the force or
    moment (fa, fb, fc) over dt (CVX_Voxel::timeStep)."""
    return a + fa * dt, b + fb * dt, c + fc * dt


@njit(**_INLINE)
def _stops(minv, px, py, ffx, ffy, dx, dy):
    """CVX_Voxel's work-energy stop test for a sliding voxel: the kinetic
    energy of its horizontal momentum plus the friction force's work over
    the step is not positive, so friction brings it to rest."""
    return 0.5 * minv * (px * px + py * py) + ffx * dx + ffy * dy <= 0.0


@njit(**_INLINE)
def _half_rotation(hx, hy, hz, dt_iinv):
    """Half the rotation vector h dt / I of one step and its squared norm,
    the argument of quaternion.from_rotation_vector."""
    tx = hx * dt_iinv * 0.5
    ty = hy * dt_iinv * 0.5
    tz = hz * dt_iinv * 0.5
    return tx, ty, tz, tx * tx + ty * ty + tz * tz


@njit(**_INLINE)
def _dwds_tiny(m2):
    """cos|t| and sin|t|/|t| of a half rotation t with m2 = |t|^2, m2^2 below
    24 DBL_EPSILON: the Taylor series to first order in m2
    (quaternion.from_rotation_vector)."""
    return 1.0 - 0.5 * m2, 1.0 - m2 * (1.0 / 6.0)


@njit(**_INLINE)
def _dwds_series(m2):
    """cos|t| and sin|t|/|t| for m2 = |t|^2 below 2.5e-4: the Taylor series to
    fourth order in m2, as quaternion.from_rotation_vector."""
    return (1.0 + m2 * (-0.5 + m2 * (1.0 / 24.0 + m2 * (-1.0 / 720.0))),
            1.0 + m2 * (-1.0 / 6.0 + m2 * (1.0 / 120.0 + m2 * (-1.0 / 5040.0))))


@njit(**_INLINE)
def _rotate_by(dw, ds, tx, ty, tz, qw, qx, qy, qz):
    """The orientation after one step, dq q with dq = (dw, t ds), the
    quaternion product of CVX_Voxel::timeStep."""
    dqx, dqy, dqz = tx * ds, ty * ds, tz * ds
    return (dw * qw - dqx * qx - dqy * qy - dqz * qz,
            dw * qx + dqx * qw + dqy * qz - dqz * qy,
            dw * qy - dqx * qz + dqy * qw + dqz * qx,
            dw * qz + dqx * qy - dqy * qx + dqz * qw)


@njit(**_JIT)
def _voxel_pass(v0, v1, dt, x, p, q, h, s, hs, static, hold, pos0, slot, loads, drag_A, drag_B,
                ext, use_ext, coll_hit, accI, accJ, floor, drag, prm, sel):
    """Voxel update (Voxelyze CVX_Voxel) for voxels sel[v0..v1] (the whole
    design's or the flagged ones, see _voxel_pass_split) in Voxelyze's order (timeStep of 0.9.92), as
    engine._drag_force and engine._voxel_update."""
    (m, minv, cM, zg, zc, k_floor, mu_s, mu_k, grav, L, dragc, kz, kr, dt_minv,
     dt_iinv) = _voxel_constants(prm, dt)
    for t in range(np.uint64(v0), np.uint64(v1)):   # unsigned: no wraparound code
        i = np.uint64(sel[t])
        qw, qx, qy, qz = q[0, i], q[1, i], q[2, i], q[3, i]
        # rotation matrix of the start-of-step orientation
        R = _rotation_matrix(qw, qx, qy, qz)
        vx = p[0, i] * minv
        vy = p[1, i] * minv
        vz = p[2, i] * minv
        # link loads of this voxel in its body frame (the CSR order, see above)
        lfx, lfy, lfz, lmx, lmy, lmz = _sum_loads(slot, i, loads)
        # extra world-frame force: external, self-collision, drag (in the engine's order)
        if use_ext:
            ex, ey, ez = ext[0, i], ext[1, i], ext[2, i]
        else:
            ex, ey, ez = 0.0, 0.0, 0.0
        if coll_hit:
            ex += accJ[0, i] - accI[0, i]
            ey += accJ[1, i] - accI[1, i]
            ez += accJ[2, i] - accI[2, i]
        if drag:
            vnx, vny, vnz = _mat_t_vec(R, vx, vy, vz)
            gx, gy, gz = _drag_force(R, vnx, vny, vnz, np.sign(vnx), np.sign(vny), np.sign(vnz),
                                     s[i], dragc, drag_A[0, i], drag_A[1, i], drag_A[2, i],
                                     drag_B[0, i], drag_B[1, i], drag_B[2, i])
            ex += gx
            ey += gy
            ez += gz
        Fx, Fy, Fz = _mat_vec(R, lfx, lfy, lfz)
        Mx, My, Mz = _mat_vec(R, lmx, lmy, lmz)
        if zg:
            Fx -= kz * vx
            Fy -= kz * vy
            Fz -= kz * vz
            Mx -= kr * h[0, i]
            My -= kr * h[1, i]
            Mz -= kr * h[2, i]
        Fz += m * grav
        Fx += ex
        Fy += ey
        Fz += ez
        contact = False
        sc = False
        ffx = 0.0
        ffy = 0.0
        if floor:
            pen, Nf, Fn, mu_s_N = _floor_normal(hs[i], L, x[2, i], vz, k_floor, zc, cM, mu_s)
            if pen >= 0.0:
                contact = True
                sc = static[i]
                Fz += Fn
                breakout = sc and (Fx * Fx + Fy * Fy > mu_s_N * mu_s_N)
                vh = math.sqrt(vx * vx + vy * vy)
                fk = mu_k * Nf / vh if ((not sc) and vh > 0) else 0.0
                ffx = -fk * vx
                ffy = -fk * vy
                Fx = Fx + ffx
                Fy = Fy + ffy
                sc = sc and not breakout
        px_, py_, pz_ = _euler_step(p[0, i], p[1, i], p[2, i], Fx, Fy, Fz, dt)
        dx = px_ * dt_minv
        dy = py_ * dt_minv
        dz = pz_ * dt_minv
        if contact:
            sc = sc or _stops(minv, px_, py_, ffx, ffy, dx, dy)
            if sc:
                px_ = 0.0
                py_ = 0.0
                dx = 0.0
                dy = 0.0
        static[i] = sc
        hx, hy, hz = _euler_step(h[0, i], h[1, i], h[2, i], Mx, My, Mz, dt)
        if hold[i]:
            _reset_voxel(i, x, p, h, q, pos0)
            continue
        p[0, i], p[1, i], p[2, i] = px_, py_, pz_
        x[0, i] += dx
        x[1, i] += dy
        x[2, i] += dz
        h[0, i], h[1, i], h[2, i] = hx, hy, hz
        # quaternion.from_rotation_vector of r = h dt / I, then dq * q
        tx, ty, tz, m2 = _half_rotation(hx, hy, hz, dt_iinv)
        if m2 >= 2.5e-4:
            mm = math.sqrt(m2)
            dw = math.cos(mm)
            ds = math.sin(mm) / mm
        elif m2 * m2 < DBL_EPSILONx24:
            dw, ds = _dwds_tiny(m2)
        else:
            dw, ds = _dwds_series(m2)
        q[0, i], q[1, i], q[2, i], q[3, i] = _rotate_by(dw, ds, tx, ty, tz, qw, qx, qy, qz)


@njit(pipeline_class=_NoAliasCompiler, **_JIT)
def _voxels_vec(n, dt, x0, x1, x2, p0, p1, p2, q0, q1, q2, q3, h0, h1, h2, s, hs, static, hold,
                S0, S1, S2, S3, S4, S5, dA0, dA1, dA2, dB0, dB1, dB2, cI0, cI1, cI2, cJ0, cJ1, cJ2,
                coll_hit, floor, drag, prm, redo):
    """_voxel_pass for the n voxels of one design (arrays sliced to them;
    S0..S5 their link loads, summed by the caller) as one branch-free loop
    that LLVM vectorises (8 voxels per AVX-512 instruction), without external
    forces (the caller checks that). Every voxel's new state is computed;
    ``redo[i] = 1`` flags the voxels this does not cover (held voxels, and
    the cos/sin branch of the quaternion integration, a half rotation of at
    least 0.0158 rad in one step), whose state it writes back unchanged, so
    that _voxel_pass redoes them from their start-of-step state; returns how
    many it flagged. The formulas are _voxel_pass's inlined helpers, its
    branches written as selects."""
    (m, minv, cM, zg, zc, k_floor, mu_s, mu_k, grav, L, dragc, kz, kr, dt_minv,
     dt_iinv) = _voxel_constants(prm, dt)
    use_zg = zg != 0.0
    mg = m * grav
    flagged = 0
    for i32 in range(np.uint32(n)):
        i = np.uint64(i32)
        qw, qx, qy, qz = q0[i], q1[i], q2[i], q3[i]
        px0, py0, pz0 = p0[i], p1[i], p2[i]
        xx0, xy0, xz0 = x0[i], x1[i], x2[i]
        hx0, hy0, hz0 = h0[i], h1[i], h2[i]
        st0 = static[i]
        R = _rotation_matrix(qw, qx, qy, qz)
        vx = px0 * minv
        vy = py0 * minv
        vz = pz0 * minv
        lfx, lfy, lfz, lmx, lmy, lmz = S0[i], S1[i], S2[i], S3[i], S4[i], S5[i]
        ex, ey, ez = 0.0, 0.0, 0.0
        if coll_hit:
            ex += cJ0[i] - cI0[i]
            ey += cJ1[i] - cI1[i]
            ez += cJ2[i] - cI2[i]
        if drag:
            vnx, vny, vnz = _mat_t_vec(R, vx, vy, vz)
            # np.sign as selects
            sx = 1.0 if vnx > 0.0 else (-1.0 if vnx < 0.0 else vnx)
            sy = 1.0 if vny > 0.0 else (-1.0 if vny < 0.0 else vny)
            sz = 1.0 if vnz > 0.0 else (-1.0 if vnz < 0.0 else vnz)
            gx, gy, gz = _drag_force(R, vnx, vny, vnz, sx, sy, sz, s[i], dragc,
                                     dA0[i], dA1[i], dA2[i], dB0[i], dB1[i], dB2[i])
            ex += gx
            ey += gy
            ez += gz
        Fx, Fy, Fz = _mat_vec(R, lfx, lfy, lfz)
        Mx, My, Mz = _mat_vec(R, lmx, lmy, lmz)
        Fx = Fx - kz * vx if use_zg else Fx
        Fy = Fy - kz * vy if use_zg else Fy
        Fz = Fz - kz * vz if use_zg else Fz
        Mx = Mx - kr * hx0 if use_zg else Mx
        My = My - kr * hy0 if use_zg else My
        Mz = Mz - kr * hz0 if use_zg else Mz
        Fz += mg
        Fx += ex
        Fy += ey
        Fz += ez
        # floor contact and friction as selects
        pen, Nf, Fn, mu_s_N = _floor_normal(hs[i], L, xz0, vz, k_floor, zc, cM, mu_s)
        contact = floor & (pen >= 0.0)
        sc = contact & st0
        Fzc = Fz + Fn
        breakout = sc & (Fx * Fx + Fy * Fy > mu_s_N * mu_s_N)
        vh = np.sqrt(vx * vx + vy * vy)
        kin = (not sc) & (vh > 0.0)
        fk = mu_k * Nf / (vh if kin else 1.0)
        fk = fk if kin else 0.0
        ffx = -fk * vx
        ffy = -fk * vy
        Fz = Fzc if contact else Fz
        Fx = Fx + ffx if contact else Fx
        Fy = Fy + ffy if contact else Fy
        ffx = ffx if contact else 0.0
        ffy = ffy if contact else 0.0
        sc = sc & (not breakout)
        px_, py_, pz_ = _euler_step(px0, py0, pz0, Fx, Fy, Fz, dt)
        dx = px_ * dt_minv
        dy = py_ * dt_minv
        dz = pz_ * dt_minv
        sc = contact & (sc | _stops(minv, px_, py_, ffx, ffy, dx, dy))
        px_ = 0.0 if sc else px_
        py_ = 0.0 if sc else py_
        dx = 0.0 if sc else dx
        dy = 0.0 if sc else dy
        hx, hy, hz = _euler_step(hx0, hy0, hz0, Mx, My, Mz, dt)
        tx, ty, tz, m2 = _half_rotation(hx, hy, hz, dt_iinv)
        tiny = m2 * m2 < DBL_EPSILONx24
        dw1, ds1 = _dwds_tiny(m2)
        dw2, ds2 = _dwds_series(m2)
        dw = dw1 if tiny else dw2
        ds = ds1 if tiny else ds2
        nqw, nqx, nqy, nqz = _rotate_by(dw, ds, tx, ty, tz, qw, qx, qy, qz)
        ok = (not hold[i]) & (not (m2 >= 2.5e-4))
        redo[i] = 0 if ok else 1
        flagged += 0 if ok else 1
        static[i] = sc if ok else st0
        p0[i] = px_ if ok else px0
        p1[i] = py_ if ok else py0
        p2[i] = pz_ if ok else pz0
        x0[i] = xx0 + dx if ok else xx0
        x1[i] = xy0 + dy if ok else xy0
        x2[i] = xz0 + dz if ok else xz0
        h0[i] = hx if ok else hx0
        h1[i] = hy if ok else hy0
        h2[i] = hz if ok else hz0
        q0[i] = nqw if ok else qw
        q1[i] = nqx if ok else qx
        q2[i] = nqy if ok else qy
        q3[i] = nqz if ok else qz
    return flagged


@njit(_nrt=False, **_JIT)     # no allocation; see _advance_designs
def _voxel_pass_split(v0, v1, dt, x, p, q, h, s, hs, static, hold, pos0, slot, loads, drag_A,
                      drag_B, ext, use_ext, coll_hit, accI, accJ, floor, drag, prm, redo, lsum):
    """_voxel_pass for voxels v0..v1 of one design: the vector loop _voxels_vec
    for all voxels, then _voxel_pass for the voxels that it flags (``redo`` is
    scratch of at least v1 - v0 entries, ``lsum`` of (6, v1 - v0)). Steps
    with external forces take _voxel_pass for the whole design."""
    if use_ext:
        # through an index list as below: one compiled _voxel_pass, not two
        for i in range(v1 - v0):
            redo[i] = v0 + i
        _voxel_pass(0, v1 - v0, dt, x, p, q, h, s, hs, static, hold, pos0, slot, loads, drag_A, drag_B,
                    ext, use_ext, coll_hit, accI, accJ, floor, drag, prm, redo)
        return
    # the link loads of each voxel, summed in a scalar loop (36 gathered loads
    # per voxel are slower as AVX-512 gathers than as scalar loads)
    for t in range(np.uint64(v1 - v0)):
        i = np.uint64(v0) + t
        f0, f1, f2, m0, m1, m2 = _sum_loads(slot, i, loads)
        lsum[0, t], lsum[1, t], lsum[2, t] = f0, f1, f2
        lsum[3, t], lsum[4, t], lsum[5, t] = m0, m1, m2
    flagged = _voxels_vec(v1 - v0, dt, x[0, v0:v1], x[1, v0:v1], x[2, v0:v1], p[0, v0:v1], p[1, v0:v1],
                p[2, v0:v1], q[0, v0:v1], q[1, v0:v1], q[2, v0:v1], q[3, v0:v1], h[0, v0:v1],
                h[1, v0:v1], h[2, v0:v1], s[v0:v1], hs[v0:v1], static[v0:v1], hold[v0:v1],
                lsum[0], lsum[1], lsum[2], lsum[3], lsum[4], lsum[5], drag_A[0, v0:v1],
                drag_A[1, v0:v1], drag_A[2, v0:v1], drag_B[0, v0:v1], drag_B[1, v0:v1], drag_B[2, v0:v1], accI[0, v0:v1], accI[1, v0:v1],
                accI[2, v0:v1], accJ[0, v0:v1], accJ[1, v0:v1], accJ[2, v0:v1], coll_hit, floor, drag,
                prm, redo)
    if flagged == 0:             # the common case: nothing to redo
        return
    m = np.int64(0)      # typed: see _link_pass_split
    for i in range(v1 - v0):
        f = redo[i]
        redo[m] = v0 + i
        m += f
    _voxel_pass(0, m, dt, x, p, q, h, s, hs, static, hold, pos0, slot, loads, drag_A, drag_B,
                ext, use_ext, coll_hit, accI, accJ, floor, drag, prm, redo)


@njit(_nrt=False, **_JIT)     # no allocation; see _advance_designs
def _check_and_freeze(b, v0, v1, lo, hi, dt, floor, x, p, q, h, pos0, strain, Zp, t1p, large,
                      hold, unstable, reason, prm):
    """engine._check_stability for one design: mark it unstable (NaN,
    runaway speed, through the floor, strain > 100) and freeze it."""
    L, m = prm[P_L], prm[P_M]
    speed_lim = 0.5 * L / dt
    lim2 = speed_lim * speed_lim
    m2 = m * m
    why = 0
    for i in range(np.uint64(v0), np.uint64(v1)):
        ok = (np.isfinite(x[0, i]) and np.isfinite(x[1, i]) and np.isfinite(x[2, i])
              and np.isfinite(p[0, i]) and np.isfinite(p[1, i]) and np.isfinite(p[2, i])
              and np.isfinite(q[0, i]) and np.isfinite(q[1, i]) and np.isfinite(q[2, i])
              and np.isfinite(q[3, i]))
        v2 = (p[0, i] * p[0, i] + p[1, i] * p[1, i] + p[2, i] * p[2, i]) / m2
        if not ok or v2 > lim2:
            why = R_STATE
            break
    if why == 0 and floor:
        for i in range(np.uint64(v0), np.uint64(v1)):
            if x[2, i] < -1.5 * L:
                why = R_FLOOR
                break
    if why == 0:
        for j in range(np.uint64(lo), np.uint64(hi)):
            sj = strain[j]
            if not np.isfinite(sj) or sj > MAX_STRAIN:
                why = R_STRAIN
                break
    if why == 0:
        return
    unstable[b] = True
    reason[b] = why
    for i in range(np.uint64(v0), np.uint64(v1)):
        hold[i] = True
        _reset_voxel(i, x, p, h, q, pos0)
    for j in range(np.uint64(lo), np.uint64(hi)):
        for r in range(8):
            Zp[r, j] = 0.0
        t1p[j, 0] = 0.0
        t1p[j, 1] = 0.0
        large[j] = False


@njit(**_JIT)
def advance(designs, k0, k1, flg, prm, sample_at, voff, loff,
            x, p, q, h, s, hs, static, hold, pos0, act, cos_ph, sin_ph, drag_A, drag_B, ext,
            slot, lneg, lpos, laxis, large, t1p, Zp, strain, loads,
            first, Dprev, unstable, reason, hits,
            ci, cj, cand_off, plist, plen, built, ref_pos, surface, accI, accJ,
            count, tension, all_tension, ev):
    """Advance each design in ``designs`` from step k0 to k1 (exclusive)."""
    # the link pass's flags of links to redo, per design (see _link_pass_split)
    nmax = 0
    for bi in range(designs.shape[0]):
        nmax = max(nmax, loff[designs[bi] + 1] - loff[designs[bi]])
    redo = np.empty((3, nmax), np.int64)
    lbuf = np.empty((23, nmax))
    nvmax = 0
    for bi in range(designs.shape[0]):
        nvmax = max(nvmax, voff[designs[bi] + 1] - voff[designs[bi]])
    vredo = np.empty(nvmax, np.int64)
    lsum = np.empty((6, nvmax))
    _advance_designs(designs, k0, k1, flg, prm, sample_at, voff, loff,
                     x, p, q, h, s, hs, static, hold, pos0, act, cos_ph, sin_ph, drag_A, drag_B, ext,
                     slot, lneg, lpos, laxis, large, t1p, Zp, strain, loads,
                     first, Dprev, unstable, reason, hits,
                     ci, cj, cand_off, plist, plen, built, ref_pos, surface, accI, accJ,
                     count, tension, all_tension, ev,
                     redo, lbuf, vredo, lsum)


# Without Numba's reference counting (_nrt=False): with it, every call in the
# step loop (and every array slice the split passes take) increments and
# decrements the arrays' reference counts with atomic instructions, about
# 10 % of a step. Nothing here allocates; the arrays are the caller's.
@njit(_nrt=False, **_JIT)
def _advance_designs(designs, k0, k1, flg, prm, sample_at, voff, loff,
            x, p, q, h, s, hs, static, hold, pos0, act, cos_ph, sin_ph, drag_A, drag_B, ext,
            slot, lneg, lpos, laxis, large, t1p, Zp, strain, loads,
            first, Dprev, unstable, reason, hits,
            ci, cj, cand_off, plist, plen, built, ref_pos, surface, accI, accJ,
            count, tension, all_tension, ev,
                     redo, lbuf, vredo, lsum):
    """advance's step loop, with its scratch arrays: ``redo`` (3, >= links of
    any design) and ``lbuf`` (23, ...) for the link pass, ``vredo`` (>= voxels
    of any design) and ``lsum`` (6, ...) for the voxel pass."""
    floor = flg[F_FLOOR] != 0
    drag = flg[F_DRAG] != 0
    coll = flg[F_COLL] != 0
    poisson = flg[F_POISSON] != 0
    use_ext = flg[F_EXT] != 0
    act_t0 = flg[F_ACT_T0] != 0
    n_settle, total, check_every = flg[F_NSETTLE], flg[F_TOTAL], flg[F_CHECK]
    dt = prm[P_DT]
    L = prm[P_L]
    amp = prm[P_AMP]
    # D = 2 sqrt(m) zeta / dt_prev, times the halves of the increments (Voxelyze CVX_Link)
    hD = math.sqrt(prm[P_M]) * prm[P_ZINT] / dt
    for bi in range(designs.shape[0]):
        b = designs[bi]
        v0, v1 = voff[b], voff[b + 1]
        lo, hi = loff[b], loff[b + 1]
        for k in range(k0, k1):
            t = k * dt
            # volumetric actuation: s = L (1 + A sin(2 pi (f t + phi)))  (thesis S3)
            if act_t0 or k >= n_settle:
                wt = 2.0 * np.pi * prm[P_FREQ] * t
                sw, cw = math.sin(wt), math.cos(wt)
                for i in range(np.uint64(v0), np.uint64(v1)):
                    if act[i]:
                        s[i] = L * (1.0 + amp * (sw * cos_ph[i] + cw * sin_ph[i]))
            if sample_at[k] and floor:
                for i in range(np.uint64(v0), np.uint64(v1)):
                    if 0.5 * (s[i] - L) - x[2, i] >= 0.0:
                        hits[b] += 1
                        break
            if unstable[b]:
                continue            # frozen at rest: nothing else changes
            for i in range(np.uint64(v0), np.uint64(v1)):
                hs[i] = s[i] * 0.5
            if poisson:
                _voxel_strains(v0, v1, slot, strain, count, tension, all_tension, prm[P_NU], ev)
            _link_pass_split(lo, hi, first[b], hD, Dprev[b], x, q, hs, lneg, lpos, laxis, large, t1p,
                             Zp, strain, loads, prm, poisson, ev, redo, lbuf)
            first[b] = False
            Dprev[b] = hD
            hit = False
            if coll:
                hit = _collisions(b, x, p, s, ci, cj, cand_off, plist, plen, built, ref_pos, surface,
                                  voff, prm, accI, accJ)
            _voxel_pass_split(v0, v1, dt, x, p, q, h, s, hs, static, hold, pos0, slot, loads, drag_A,
                              drag_B, ext, use_ext, hit, accI, accJ, floor, drag, prm, vredo, lsum)
            if k % check_every == check_every - 1 or k == total - 1:
                _check_and_freeze(b, v0, v1, lo, hi, dt, floor, x, p, q, h, pos0, strain, Zp, t1p,
                                  large, hold, unstable, reason, prm)


@njit(cache=True)
def _candidate_count_or_fill(offsets, adj_ptr, adj_idx, surface, hops, ci, cj, cd, fill):
    """collisions.candidate_pairs' pairs by a breadth-first search of at most
    ``hops`` links from each surface voxel: per design, surface voxels i < j
    that the search from i does not reach, in the same (i, j) order. Counts
    them, or with ``fill`` also writes them."""
    N = offsets[-1]
    dist = np.full(N, -1, np.int64)
    queue = np.empty(N, np.int64)
    n = 0
    for b in range(offsets.shape[0] - 1):
        lo, hi = offsets[b], offsets[b + 1]
        if hi - lo < 2:
            continue
        for i in range(lo, hi):
            if not surface[i]:
                continue
            # search from i, at most `hops` links
            dist[i] = 0
            queue[0] = i
            head, tail = 0, 1
            while head < tail:
                u = queue[head]
                head += 1
                if dist[u] == hops:
                    continue
                for e in range(adj_ptr[u], adj_ptr[u + 1]):
                    v = adj_idx[e]
                    if dist[v] < 0:
                        dist[v] = dist[u] + 1
                        queue[tail] = v
                        tail += 1
            for j in range(i + 1, hi):
                if surface[j] and dist[j] < 0:
                    if fill:
                        ci[n] = i
                        cj[n] = j
                        cd[n] = b
                    n += 1
            for t in range(tail):
                dist[queue[t]] = -1
    return n
