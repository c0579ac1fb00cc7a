"""Quaternion algebra on structure-of-arrays (docs/physics.md 2.2, 2.6).

A quaternion batch is a tuple ``(w, x, y, z)`` of equal-length float64 arrays,
a vector batch a tuple ``(x, y, z)``. The formulas are Voxelyze's own (Quat3D
in 0.9.92): rotations use ``q v q*`` expanded *without* dividing by |q|^2,
because Voxelyze never renormalises its orientations and its results depend
on that (tiny) drift.
"""

from __future__ import annotations

import numpy as np

Vec = tuple[np.ndarray, np.ndarray, np.ndarray]
Quat = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

#: Quat3D.h thresholds
SLTHRESH_ACOS2SQRT = 2.4e-3   # below: acos(w) ~ sqrt(2 - 2w)
SMALL_ANGLE_RAD = 1.732e-2    # FromAngleToPosX small-angle intercept (|y/x|, |z/x| below it)
DISCARD_ANGLE_RAD = 1e-7      # FromAngleToPosX: theta > PI - this -> 180 deg about y
PI = 3.14159265358979         # Quat3D.h's own (truncated) pi
DBL_EPSILONx24 = 5.328e-15    # FromRotationVector Taylor switch


def qmul(a: Quat, b: Quat) -> Quat:
    """Hamilton product a*b.

    Parameters
    ----------
    a, b : tuple of 4 ndarray
        Quaternions (w, x, y, z), one per array element, as structure of arrays.

    Returns
    -------
    tuple of 4 ndarray
        a*b, elementwise.
    """
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def qmul_conj(a: Quat, b: Quat) -> Quat:
    """conj(a)*b with the conjugation folded into the signs (no negation pass).

    Parameters
    ----------
    a, b : tuple of 4 ndarray
        Quaternions (w, x, y, z), one per array element, as structure of arrays.

    Returns
    -------
    tuple of 4 ndarray
        conj(a)*b, elementwise.
    """
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw + ax * bx + ay * by + az * bz,
            aw * bx - ax * bw - ay * bz + az * by,
            aw * by + ax * bz - ay * bw - az * bx,
            aw * bz - ax * by + ay * bx - az * bw)


def qmul_x0(a: tuple[np.ndarray, np.ndarray, np.ndarray], b: Quat) -> Quat:
    """a*b for a = (w, 0, y, z), the form FromAngleToPosX returns.

    Parameters
    ----------
    a : tuple of 3 ndarray
        (w, y, z) of quaternions whose x part is 0.
    b : tuple of 4 ndarray
        Quaternions (w, x, y, z).

    Returns
    -------
    tuple of 4 ndarray
        a*b, elementwise.
    """
    aw, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ay * by - az * bz,
            aw * bx + ay * bz - az * by,
            aw * by + ay * bw + az * bx,
            aw * bz - ay * bx + az * bw)


def conj(q: Quat) -> Quat:
    """Quaternion conjugate (w, -x, -y, -z).

    Parameters
    ----------
    q : tuple of 4 ndarray
        Quaternions (w, x, y, z), one per array element, as structure of arrays.

    Returns
    -------
    tuple of 4 ndarray
        The conjugates.
    """
    return (q[0], -q[1], -q[2], -q[3])


def rotate(q: Quat, v: Vec) -> Vec:
    """Voxelyze Quat3D::RotateVec3D: q (0, v) q* for (near-)unit q.

    Parameters
    ----------
    q : tuple of 4 ndarray
        Quaternions (w, x, y, z), one per array element, as structure of arrays.
    v : tuple of 3 ndarray
        Vectors (x, y, z).

    Returns
    -------
    tuple of 3 ndarray
        v rotated by q.
    """
    w, x, y, z = q
    fx, fy, fz = v
    tw = fx * x + fy * y + fz * z
    tx = fx * w - fy * z + fz * y
    ty = fx * z + fy * w - fz * x
    tz = -fx * y + fy * x + fz * w
    return (w * tx + x * tw + y * tz - z * ty,
            w * ty - x * tz + y * tw + z * tx,
            w * tz + x * ty - y * tx + z * tw)


def rotate_inv(q: Quat, v: Vec) -> Vec:
    """Voxelyze Quat3D::RotateVec3DInv: q* (0, v) q.

    Parameters
    ----------
    q : tuple of 4 ndarray
        Quaternions (w, x, y, z), one per array element, as structure of arrays.
    v : tuple of 3 ndarray
        Vectors (x, y, z).

    Returns
    -------
    tuple of 3 ndarray
        v rotated by the inverse of q.
    """
    w, x, y, z = q
    fx, fy, fz = v
    tw = x * fx + y * fy + z * fz
    tx = w * fx - y * fz + z * fy
    ty = w * fy + x * fz - z * fx
    tz = w * fz - x * fy + y * fx
    return (tw * x + tx * w + ty * z - tz * y,
            tw * y - tx * z + ty * w + tz * x,
            tw * z + tx * y - ty * x + tz * w)


def to_rotation_vector(q: Quat) -> Vec:
    """Quat3D::ToRotationVector (docs/physics.md 2.2 step 5). The acos branch is
    evaluated only where it is used (near-identity rotations dominate).
    2 sqrt((2 - 2w)/S) is computed as sqrt(8 (1 - w)/S), the same double
    (scaling by powers of two commutes with rounding), and |w| >= 1 as
    S <= 0, which is the same set.

    Parameters
    ----------
    q : tuple of 4 ndarray
        Quaternions (w, x, y, z), one per array element, as structure of arrays.

    Returns
    -------
    tuple of 3 ndarray
        Rotation vectors (rad), 0 where |w| >= 1.
    """
    w, x, y, z = q
    S = w * w
    np.subtract(1.0, S, out=S)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = 1.0 - w
        f *= 8.0
        f /= S
        np.sqrt(f, out=f)
        big = np.flatnonzero(S >= SLTHRESH_ACOS2SQRT)
        if big.size:
            wb = w[big]
            f[big] = 2.0 * np.arccos(wb) / np.sqrt(S[big])
        edge = np.flatnonzero(S <= 0.0)
        if edge.size:
            f[edge] = 0.0
    return (x * f, y * f, z * f)


def from_rotation_vector(r: Vec) -> Quat:
    """Quat3D::FromRotationVector: quaternion of rotation vector r.

    Voxelyze uses a 2nd-order Taylor branch where theta^4 is below
    24 DBL_EPSILON and cos/sin otherwise. Per-step voxel rotations are small,
    so for m^2 < 2.5e-4 (m the half angle) cos m and sin(m)/m are evaluated
    as their Taylor series to m^6 (truncation < 1e-19 relative, i.e. the
    same doubles up to rounding) - NumPy's sin/cos cost ~30x a multiply.
    Both exceptions are evaluated on their (small) subsets only.

    Parameters
    ----------
    r : tuple of 3 ndarray
        Rotation vectors (rad).

    Returns
    -------
    tuple of 4 ndarray
        Unit quaternions (w, x, y, z).
    """
    tx, ty, tz = r[0] * 0.5, r[1] * 0.5, r[2] * 0.5
    m2 = tx * tx + ty * ty + tz * tz
    w = 1.0 + m2 * (-0.5 + m2 * (1.0 / 24.0 + m2 * (-1.0 / 720.0)))
    s = 1.0 + m2 * (-1.0 / 6.0 + m2 * (1.0 / 120.0 + m2 * (-1.0 / 5040.0)))
    t2 = np.flatnonzero(m2 * m2 < DBL_EPSILONx24)
    if t2.size:
        mt = m2[t2]
        w[t2] = 1.0 - 0.5 * mt
        s[t2] = 1.0 - mt * (1.0 / 6.0)
    big = np.flatnonzero(m2 >= 2.5e-4)
    if big.size:
        m = np.sqrt(m2[big])
        w[big] = np.cos(m)
        s[big] = np.sin(m) / m
    return (w, tx * s, ty * s, tz * s)


def rotation_matrix(q: Quat) -> tuple[np.ndarray, ...]:
    """Row-major entries (r00, r01, ..., r22) of the map v -> q v q* as
    Voxelyze's RotateVec3D expands it (no division by |q|^2). The doubled
    products x*(2y) equal 2*(x*y) exactly, so the off-diagonals are the same
    doubles as 2*(xy - wz).

    Parameters
    ----------
    q : tuple of 4 ndarray
        Quaternions (w, x, y, z), one per array element, as structure of arrays.

    Returns
    -------
    tuple of 9 ndarray
        The matrix entries, row-major.
    """
    w, x, y, z = q
    ww, xx, yy, zz = w * w, x * x, y * y, z * z
    x2, y2, z2 = x + x, y + y, z + z
    xy, xz, yz = x * y2, x * z2, y * z2
    wx, wy, wz = w * x2, w * y2, w * z2
    return (ww + xx - yy - zz, xy - wz, xz + wy,
            xy + wz, ww - xx + yy - zz, yz - wx,
            xz - wy, yz + wx, ww - xx - yy + zz)


def mat_vec(R: tuple[np.ndarray, ...], v: Vec) -> Vec:
    """Matrix product R v (the rotation q v q* for R = rotation_matrix(q)).

    Parameters
    ----------
    R : tuple of 9 ndarray
        Row-major matrix entries.
    v : tuple of 3 ndarray
        Vectors (x, y, z).

    Returns
    -------
    tuple of 3 ndarray
        R v, elementwise.
    """
    vx, vy, vz = v
    return (R[0] * vx + R[1] * vy + R[2] * vz,
            R[3] * vx + R[4] * vy + R[5] * vz,
            R[6] * vx + R[7] * vy + R[8] * vz)


def mat_t_vec(R: tuple[np.ndarray, ...], v: Vec, out: Vec | None = None) -> Vec:
    """Transpose product: the inverse rotation q* v q (into ``out`` if given).

    Parameters
    ----------
    R : tuple of 9 ndarray
        Row-major matrix entries.
    v : tuple of 3 ndarray
        Vectors (x, y, z).
    out : tuple of 3 ndarray, optional
        Arrays to write the result into.

    Returns
    -------
    tuple of 3 ndarray
        R^T v (``out`` when given).
    """
    vx, vy, vz = v
    if out is None:
        return (R[0] * vx + R[3] * vy + R[6] * vz,
                R[1] * vx + R[4] * vy + R[7] * vz,
                R[2] * vx + R[5] * vy + R[8] * vz)
    for j in range(3):
        o = out[j]
        np.multiply(R[j], vx, out=o)
        o += R[3 + j] * vy
        o += R[6 + j] * vz
    return out


def rotation_matrix_x0(q: tuple[np.ndarray, np.ndarray, np.ndarray]) -> tuple[np.ndarray, ...]:
    """rotation_matrix of q = (w, 0, y, z), FromAngleToPosX's form.

    Parameters
    ----------
    q : tuple of 3 ndarray
        (w, y, z) of quaternions whose x part is 0.

    Returns
    -------
    tuple of 9 ndarray
        The matrix entries, row-major.
    """
    w, y, z = q
    ww, yy, zz = w * w, y * y, z * z
    y2, z2 = y + y, z + z
    yz, wy, wz = y * z2, w * y2, w * z2
    return (ww - yy - zz, -wz, wy,
            wz, ww + yy - zz, yz,
            -wy, yz, ww - yy + zz)


def angle_to_pos_x(v: Vec) -> Quat:
    """Quat3D::FromAngleToPosX (Voxelyze 0.9.92): shortest rotation taking v
    onto +X, with its small-angle intercept (which also takes v along -X to
    the identity) and its 180-degree case (about y).

    Parameters
    ----------
    v : tuple of 3 ndarray
        Vectors (x, y, z), not necessarily unit.

    Returns
    -------
    tuple of 4 ndarray
        Quaternions (w, x, y, z) taking v onto +X.
    """
    vx, vy, vz = v
    with np.errstate(divide="ignore", invalid="ignore"):
        yx = vy / vx
        zx = vz / vx
        small = (np.abs(yx) < SMALL_ANGLE_RAD) & (np.abs(zx) < SMALL_ANGLE_RAD)
        n = np.sqrt(vx * vx + vy * vy + vz * vz)
        inv = 1.0 / n                       # Vec3D::NormalizeFast
        nx, ny, nz = vx * inv, vy * inv, vz * inv
        theta = np.arccos(np.clip(nx, -1.0, 1.0))
        axis_inv = 1.0 / np.sqrt(nz * nz + ny * ny)
        a = 0.5 * theta
        s = np.sin(a)
        w = np.cos(a)
        y = nz * axis_inv * s
        z = -ny * axis_inv * s
        sy, sz = 0.5 * zx, -0.5 * yx
        sw = 1.0 + 0.5 * (-sy * sy - sz * sz)
        flip = theta > (PI - DISCARD_ANGLE_RAD)
        zero = n == 0
        w = np.where(small, sw, np.where(flip, 0.0, w))
        y = np.where(small, sy, np.where(flip, 1.0, y))
        z = np.where(small, sz, np.where(flip, 0.0, z))
        w = np.where(zero, 1.0, w)
        y = np.where(zero, 0.0, y)
        z = np.where(zero, 0.0, z)
    return (w, np.zeros_like(w), y, z)


def align_to_x(v: Vec) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray], Vec]:
    """Large-angle link kinematics in one pass (docs/physics.md 2.2 step 5):
    |v|, qa = FromAngleToPosX(v) as (w, y, z) (its x part is 0) and
    theta1 = rotvec(qa) as (0, y, z).

    With n = v/|v| and theta = acos(n_x), cos(theta/2) = sqrt((1 + n_x)/2)
    and sin(theta/2)/|n_yz| = 1/(2 cos(theta/2)), so qa needs no
    trigonometry; the result equals Voxelyze's acos/sin/cos path up to
    rounding. Where Voxelyze's acos is ill-conditioned (theta < 0.03 or near
    pi), and for its special cases (|v| = 0, the small-angle intercept,
    which needs |n_yz|^2 < 2 SMALL_ANGLE_RAD^2 < 1e-3), its own formulas are
    used on that subset, so the two agree to ~1e-12 everywhere.

    Parameters
    ----------
    v : tuple of 3 ndarray
        Link offset vectors d (x, y, z) of the large-angle links.

    Returns
    -------
    norm : ndarray
        |v|.
    qa : tuple of 3 ndarray
        (w, y, z) of the rotation taking v onto +X.
    theta1 : tuple of 3 ndarray
        rotvec(qa) as (0, y, z).
    """
    vx, vy, vz = v
    n = np.sqrt(vx * vx + vy * vy + vz * vz)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / n
        nx, ny, nz = vx * inv, vy * inv, vz * inv
        w = np.sqrt(0.5 + 0.5 * nx)
        h = 0.5 / w
        y = nz * h
        z = -ny * h
        special = np.flatnonzero(~(nx > -0.9) | (ny * ny + nz * nz < 1e-3))
    if special.size:
        sw, _, sy, sz = angle_to_pos_x((vx[special], vy[special], vz[special]))
        w[special], y[special], z[special] = sw, sy, sz
    zero = np.zeros_like(w)
    r = to_rotation_vector((w, zero, y, z))
    return n, (w, y, z), r
