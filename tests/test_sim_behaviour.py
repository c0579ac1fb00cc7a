"""Whole-body behaviour of the simulator: symmetry, water, batching,
determinism."""

import math

import numpy as np
import pytest

from pipeline.design import make_design
from pipeline.lattice import rotate_grid
from pipeline.sim import load_environment, simulate
from pipeline.sim.run import run_batch

# every check here runs on both backends
pytestmark = pytest.mark.usefixtures("each_backend")

RZ90 = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]])
MIRROR_X = np.diag([-1, 1, 1])


def wave_bar(direction=1):
    """4x2x2 contractile bar with a travelling phase wave along x."""
    body = np.full((4, 2, 2), 2)
    phase = np.zeros(body.shape)
    for x in range(4):
        phase[x] = direction * x * np.pi / 2
    return make_design(body, phase, id=f"bar{direction:+d}")


def transformed(d, R, id):
    return d.with_body(rotate_grid(d.body, R), rotate_grid(d.phase, R), id=id)


@pytest.fixture(scope="module")
def water_short():
    return load_environment("water").with_(eval_time=3.0, collisions=False)


@pytest.fixture(scope="module")
def bars(water_short, each_backend):
    d = wave_bar()
    return simulate([d, transformed(d, MIRROR_X, "mirror")], water_short)


def test_asymmetric_design_moves(bars, water_short):
    r = bars[0]
    assert r.stable and r.displacement > 0.05 * water_short.voxel_size


def test_mirror_image_moves_the_opposite_way(bars):
    a, m = bars[0], bars[1]
    ax, ay = a.displacement_xy
    mx, my = m.displacement_xy
    assert abs(ax) > 3 * abs(ay) and abs(mx) > 3 * abs(my)   # it travels along its axis
    assert np.sign(mx) == -np.sign(ax)
    # Voxelyze's beams are referenced to their Neg voxel, so mirroring (which
    # swaps Neg and Pos of every x link) is exact only to second order in
    # strain x rotation; this bouncing all-muscle bar amplifies that to ~10 %
    assert abs(m.displacement / a.displacement - 1) < 0.25


def test_rotating_the_design_rotates_its_trajectory(example_design):
    """A 90-degree turn about z turns the trajectory by 90 degrees. (It also
    swaps Neg/Pos of the y links, so - as in Voxelyze - agreement is to
    second order: ~1 % here, growing slowly with time.)"""
    d = example_design("blob-example")
    env = load_environment("water").with_(eval_time=1.0)
    a, r = simulate([d, transformed(d, RZ90, "rot90")], env)
    v = np.array(a.displacement_xy)
    expected = np.array([-v[1], v[0]])
    got = np.array(r.displacement_xy)
    assert a.displacement > 0.1 * env.voxel_size
    assert abs(r.displacement / a.displacement - 1) < 0.02
    cosang = expected @ got / (np.linalg.norm(expected) * np.linalg.norm(got))
    assert math.degrees(math.acos(min(1.0, cosang))) < 2.0


def test_swapping_axes_is_exact_without_floor():
    """Relabelling x<->z (Neg/Pos order kept) in free space is exact."""
    d = make_design(np.random.default_rng(1).integers(1, 3, size=(3, 2, 2)),
                    np.random.default_rng(2).uniform(-1.5, 1.5, size=(3, 2, 2)))
    S = np.array([[0, 0, 1], [0, 1, 0], [1, 0, 0]])
    env = load_environment("water").with_(eval_time=0.5, floor=False, gravity=0.0, collisions=False)
    a, b = simulate([d, transformed(d, S, "swap")], env, record=10)
    pa, pb = a.trajectory.pos, b.trajectory.pos
    # voxel k of a sits at lattice (i,j,l); in b at (l,j,i): compare by lattice cell
    ia, ib = d.voxel_indices(), transformed(d, S, "swap").voxel_indices()
    order = [int(np.flatnonzero((ib == c[::-1]).all(1))[0]) for c in ia]
    np.testing.assert_allclose(pa[..., ::-1], pb[:, order, :], atol=1e-12)


def _coast(env, v0, steps):
    d = make_design(np.ones((1, 1, 1), int))
    vs = []

    def obs(k, st):
        if k == 0:
            st.p[0, 0] = v0 * st.c.m
        vs.append(st.p[0, 0] / st.c.m)
    run_batch([d], env.with_(settle_time=0.0, eval_time=steps * env.time_step), observer=obs)
    return np.array(vs)


def test_water_drag_slows_a_moving_body_as_quadratic_drag():
    env = load_environment("water").with_(floor=False, gravity=0.0, zeta_global=0.0,
                                          collisions=False, actuation_from_t0=True)
    v = _coast(env, 2.0, 300)
    t = np.arange(len(v)) * env.time_step
    # one face (A = L^2) leads: m dv/dt = -C A v^2  ->  v = v0 / (1 + C A v0 t / m)
    CA = env.drag.coefficient * env.voxel_size ** 2
    analytic = 2.0 / (1 + CA * 2.0 * t / env.mass)
    np.testing.assert_allclose(v, analytic, rtol=2e-3)
    nodrag = _coast(env.with_(drag={"enabled": False}), 2.0, 300)
    assert np.all(nodrag == 2.0) and v[-1] < 0.98 * 2.0


def test_buoyant_gravity_settles_slowly(single_voxel):
    d = single_voxel
    water = load_environment("water").with_(collisions=False, zeta_global=0.0, settle_time=0.0,
                                            eval_time=1.0)
    land = load_environment("land").with_(collisions=False, zeta_global=0.0, settle_time=0.0,
                                          eval_time=0.05)
    zs = {}
    for name, env, h in (("water", water, 0.5), ("land", land, 0.5)):
        z = []

        def obs(k, st, z=z, h=h):
            if k == 0:
                st.x[2, 0] = h
            z.append(st.x[2, 0])
        run_batch([d], env, observer=obs)
        zs[name] = (np.array(z), env)
    zw, ew = zs["water"]
    # after 1 s in water it has fallen ~g t^2 / 2 = 5 cm (drag slows it a little)
    fall = zw[0] - zw[-1]
    assert 0.045 < fall < 0.05
    zl, el = zs["land"]
    # on land the same body falls 5 cm in 0.1 s: ~100x faster
    assert (zl[0] - zl[-1]) > 0.01 and fall / 1.0 < (zl[0] - zl[-1]) / 0.05


def test_batch_equals_single_and_runs_are_deterministic():
    rng = np.random.default_rng(3)
    designs = []
    for i in range(3):
        body = rng.integers(0, 3, size=(4, 4, 3))
        body[1:3, 1:3, 0] = 1
        designs.append(make_design(body, rng.uniform(-np.pi / 2, np.pi / 2, body.shape), id=f"r{i}"))
    env = load_environment("water").with_(eval_time=1.5, collisions=True)
    batch = simulate(designs, env)
    again = simulate(designs, env)
    singles = [simulate([d], env)[0] for d in designs]
    tiny_chunks = simulate(designs, env, chunk_voxels=1)
    for b, a, s, t in zip(batch, again, singles, tiny_chunks):
        for r in (a, s, t):
            assert r.displacement == b.displacement       # bit for bit
            assert r.com_end == b.com_end
            assert r.contact_fraction == b.contact_fraction


def test_contact_fraction_and_trajectory_recording(example_design):
    blob = example_design("blob-example")
    d = wave_bar()
    env = load_environment("water").with_(eval_time=1.0, collisions=False)
    rb, r = simulate([blob, d], env, record=20.0)
    # a passive-heavy body stays on the dish more than the bouncing all-muscle bar (S6)
    assert 0.0 <= r.contact_fraction < rb.contact_fraction <= 1.0
    tr = r.trajectory
    T = len(tr.t)
    assert tr.pos.shape == (T, 16, 3) and tr.com.shape == (T, 3)
    # 20 Hz from t = 0, plus the final state
    assert T == int(r.steps * r.dt * 20) + 2 and tr.t[-1] == r.steps * r.dt
    np.testing.assert_allclose(np.diff(tr.t)[:-1], 0.05, atol=r.dt)
    np.testing.assert_allclose(tr.com[-1], r.com_end, atol=1e-12)
    np.testing.assert_allclose(tr.pos[0], d.voxel_indices() * env.voxel_size)
