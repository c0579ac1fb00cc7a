"""Quaternion kernels of the simulator (docs/physics.md 2.2, 2.6): Voxelyze's
Quat3D semantics, and the fast forms the engine uses checked against the
plain formulas they replace."""

import numpy as np

from pipeline.sim.quaternion import (align_to_x, angle_to_pos_x, conj, from_rotation_vector,
                                     mat_t_vec, qmul, qmul_conj, qmul_x0, rotate, rotate_inv,
                                     rotation_matrix, rotation_matrix_x0, to_rotation_vector)

RNG = np.random.default_rng(7)


def _vecs(n=20000):
    v = RNG.normal(size=(3, n))
    v[1:, : n // 4] *= 0.05            # small turns (large-angle links near +X)
    v[1:, n // 4: n // 3] *= 0.012     # inside Voxelyze's small-angle intercept
    v[1:, n // 3: n // 3 + 50] *= 1e-9
    v[0, -500:] = -np.abs(v[0, -500:])  # pointing back along -X
    v[1:, -500:] *= 1e-3
    v[:, 0] = 0.0
    return tuple(v)


def test_from_angle_to_pos_x_follows_voxelyze_quat3d():
    # small-angle intercept |y/x|, |z/x| < 1.732e-2: y = z/(2x), z = -y/(2x)
    w, x, y, z = angle_to_pos_x((np.array([1.0, 1.0]), np.array([0.01, 0.02]), np.array([0.0, 0.0])))
    assert y[0] == 0.0 and z[0] == -0.005 and w[0] == 1.0 - 0.5 * 0.005 ** 2
    # 0.02 is outside the intercept: the exact rotation
    assert np.isclose(2 * np.arctan2(-z[1], w[1]), np.arctan(0.02), rtol=1e-12)
    # the intercept also catches v along -X (Voxelyze returns ~identity)
    w, _, y, z = angle_to_pos_x((np.array([-1.0]), np.array([1e-3]), np.array([0.0])))
    assert abs(w[0] - 1.0) < 1e-6
    # zero vector: identity
    w, _, y, z = angle_to_pos_x((np.zeros(1), np.zeros(1), np.zeros(1)))
    assert (w[0], y[0], z[0]) == (1.0, 0.0, 0.0)


def test_angle_to_pos_x_takes_v_onto_plus_x():
    v = RNG.normal(size=(3, 1000))
    v[0] = np.abs(v[0]) + 0.1
    q = angle_to_pos_x(tuple(v))
    r = rotate(q, tuple(v))
    n = np.sqrt((v ** 2).sum(0))
    np.testing.assert_allclose(r[0], n, rtol=1e-12)
    np.testing.assert_allclose(np.hypot(r[1], r[2]) / n, 0.0, atol=1e-12)


def test_align_to_x_equals_voxelyze_path():
    v = _vecs()
    n, (w, y, z), r = align_to_x(v)
    q = angle_to_pos_x(v)
    rv = to_rotation_vector(q)
    np.testing.assert_allclose(n, np.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2), rtol=0, atol=0)
    np.testing.assert_allclose(w, q[0], atol=1e-12)
    np.testing.assert_allclose(y, q[2], atol=1e-12)
    np.testing.assert_allclose(z, q[3], atol=1e-12)
    assert np.all(r[0] == 0.0)
    np.testing.assert_allclose(r[1], rv[1], rtol=1e-10, atol=1e-300)
    np.testing.assert_allclose(r[2], rv[2], rtol=1e-10, atol=1e-300)


def test_from_rotation_vector_matches_cos_sin_and_taylor_branch():
    h = RNG.normal(size=(3, 50000)) * np.logspace(-12, -0.5, 50000)
    w, x, y, z = from_rotation_vector(tuple(h))
    m = 0.5 * np.sqrt((h ** 2).sum(0))
    exact_w = np.where(m ** 4 < 5.328e-15, 1.0 - 0.5 * m * m, np.cos(m))
    np.testing.assert_allclose(w, exact_w, rtol=0, atol=4.5e-16)
    np.testing.assert_allclose(x, 0.5 * h[0] * np.sin(m) / m, rtol=1e-14, atol=1e-300)
    # Voxelyze's second-order branch where thetaMag2^2 < 24 eps, to the bit
    t = 0.5 * h
    m2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2]
    tiny = m2 * m2 < 5.328e-15
    assert tiny.sum() > 1000
    assert np.all(w[tiny] == 1.0 - 0.5 * m2[tiny])


def test_products_and_matrices_agree_with_plain_forms():
    a = tuple(RNG.normal(size=(4, 500)))
    b = tuple(RNG.normal(size=(4, 500)))
    v = tuple(RNG.normal(size=(3, 500)))
    np.testing.assert_array_equal(np.array(qmul_conj(a, b)), np.array(qmul(conj(a), b)))
    a0 = (a[0], np.zeros(500), a[2], a[3])
    np.testing.assert_array_equal(np.array(qmul_x0((a[0], a[2], a[3]), b)), np.array(qmul(a0, b)))
    R = rotation_matrix(a)
    np.testing.assert_allclose(np.array(mat_t_vec(R, v)), np.array(rotate_inv(a, v)), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.array(rotation_matrix_x0((a[0], a[2], a[3]))),
                               np.array(rotation_matrix(a0)), rtol=0, atol=1e-15)
    out = tuple(np.empty(500) for _ in range(3))
    mat_t_vec(R, v, out=out)
    np.testing.assert_array_equal(np.array(out), np.array(mat_t_vec(R, v)))
