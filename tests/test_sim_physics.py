"""The simulator against analytic results and Voxelyze's own unit checks
(docs/physics.md section 5, items 1-6; data in tests/data/voxelyze)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pipeline.design import make_design
from pipeline.sim import load_environment, simulate
from pipeline.sim.engine import Constants
from pipeline.sim.run import run_batch

# every check here runs on both backends
pytestmark = pytest.mark.usefixtures("each_backend")

DATA = Path(__file__).parent / "data" / "voxelyze"
UNIT = json.loads((DATA / "unit_checks.voxelyze.json").read_text())


def rel(a, b):
    return abs(a - b) / abs(b)


# --- 1. constants -----------------------------------------------------------
def test_constants_and_recommended_dt():
    water, land = load_environment("water"), load_environment("land")
    c = Constants(water)
    L, E, rho = 0.05, 5e6, 1e6
    m = rho * L ** 3
    I = m * L * L / 6
    expected = {"m": m, "I": I, "cM": 2 * math.sqrt(m * E * L), "cI": 2 * math.sqrt(I * E * L ** 3),
                "a1": E * L, "a2": E * L ** 3 / 12, "b1": E * L, "b2": E * L ** 2 / 2,
                "b3": E * L ** 3 / 6, "k_floor": 2 * E * L, "k_collision": 2 * E * L,
                "c_collision": 0.8 * 2 * math.sqrt(m * E * L)}
    for k, v in expected.items():
        assert rel(getattr(c, k), v) < 1e-12, k
    # docs/physics.md 2.7: 0.9 x recommended
    assert rel(0.9 * water.recommended_dt, 3.2029e-3) < 1e-4
    assert rel(land.time_step, 4.5296e-4) < 1e-4
    ref = json.loads((DATA / "rand443_water.voxelyze.json").read_text())
    assert rel(water.recommended_dt, ref["recommended_dt"]) < 1e-6
    # published step counts (thesis S3: 312 + 3125 water; docs/physics.md: 883 + 6623 land)
    assert (water.time_step, water.settle_steps, water.eval_steps) == (0.0032, 312, 3125)
    assert (land.settle_steps, land.eval_steps) == (883, 6623)


# --- 2. cantilever ------------------------------------------------------------
def _cantilever_tip(E, dt, steps, n=10):
    d = make_design(np.ones((n, 1, 1), int))
    d.fixed = [(0, 0, 0)]
    env = load_environment("land").with_(density=1000.0, E=E, gravity=-9.80665, floor=False,
                                         collisions=False, drag={"enabled": False}, dt=dt,
                                         settle_time=0.0, eval_time=steps * dt)
    out = {}
    run_batch([d], env, observer=lambda k, st: out.__setitem__("x", st.x.copy()))
    return out["x"][2, -1]


def _eb_point_loads(n, L, E, rho, g):
    P, l, I = rho * L ** 3 * g, (n - 1) * L, L ** 4 / 12
    return -sum(P * (k * L) ** 2 * (3 * l - k * L) / (6 * E * I) for k in range(1, n))


def test_cantilever_linear_matches_euler_bernoulli_and_voxelyze():
    ref = UNIT["cantilever"]
    tip = _cantilever_tip(1e7, ref["dt"], 5000)
    assert rel(tip, ref["tip_dz"]) < 5e-3
    eb = _eb_point_loads(10, 0.01, 1e7, 1000, 9.80665)
    assert rel(eb, ref["eb_point_loads_dz"]) < 1e-5
    assert rel(tip, eb) < 5e-3
    # the uniform-load formula is NOT what the lattice reproduces (+-10-15 %)
    assert rel(tip, ref["eb_uniform_9L_dz"]) > 0.1


def test_cantilever_geometric_nonlinearity_E1e6():
    ref = UNIT["cantilever_E1e6"]
    tip = _cantilever_tip(1e6, ref["dt"], 3500)
    assert rel(tip, ref["tip_dz"]) < 1e-2
    # 12 % deflection: the lattice is stiffer than linear EB, as Voxelyze
    assert abs(tip) < abs(ref["eb_point_loads_dz"])


@pytest.mark.slow
def test_cantilever_n20_to_steady_state():
    ref = UNIT["cantilever_n20"]
    tip = _cantilever_tip(1e7, ref["dt"], 120000, n=20)
    assert rel(tip, ref["tip_dz"]) < 5e-3


# --- 3. free fall and discrete rebound ----------------------------------------
def _drop(rho, zeta_c, dt, steps):
    d = make_design(np.ones((1, 1, 1), int))
    env = load_environment("land").with_(density=rho, E=1e7, gravity=-9.80665, zeta_global=0.0,
                                         zeta_collision=zeta_c, collisions=False, dt=dt,
                                         settle_time=0.0, eval_time=steps * dt)
    z, vz, pen = [], [], []

    def obs(k, st):
        if k == 0:
            st.x[2] += 0.05            # release with the centre at z = 0.05 m
        z.append(st.x[2, 0])
        vz.append(st.p[2, 0] / st.c.m)
        pen.append(0.5 * (st.s[0] - 0.01) - st.x[2, 0])
    run_batch([d], env, observer=obs)
    return np.array(z), np.array(vz), np.array(pen), env


def _bounce_observables(vz, pen, dt):
    contact = pen >= 0
    k1 = int(np.argmax(contact))              # first state in contact
    t_imp = k1 * dt
    v_imp = vz[k1 - 1]
    k_out = k1 + int(np.argmax(~contact[k1:]))
    duration = (k_out - k1) * dt
    v_reb = vz[k_out]
    return t_imp, v_imp, duration, abs(v_reb / v_imp)


@pytest.mark.parametrize("case,rho,zc,steps", [
    ("freefall_rho1e6", 1e6, 0.8, 400),
    pytest.param("freefall", 1000.0, 0.8, 7300, marks=pytest.mark.slow),
    pytest.param("freefall_nodamp", 1000.0, 0.0, 7300, marks=pytest.mark.slow),
])
def test_free_fall_impact_and_discrete_rebound(case, rho, zc, steps):
    ref = UNIT[case]
    z, vz, pen, env = _drop(rho, zc, ref["dt"], steps)
    t_imp, v_imp, dur, cor = _bounce_observables(vz, pen, ref["dt"])
    assert abs(t_imp - ref["t_impact"]) <= ref["dt"] * 1.0001
    assert rel(v_imp, ref["v_impact"]) < 5e-3
    assert abs(cor - ref["cor"]) < 0.01
    # the discrete rebound differs from the continuous spring-dashpot value
    if zc:
        assert abs(cor - ref["cor_analytic"]) > 0.01


def test_resting_penetration_is_mg_over_k():
    ref = UNIT["freefall_rho1e6"]
    z, vz, pen, env = _drop(1e6, 0.8, ref["dt"], 2000)
    m, k = 1e6 * 1e-6, 2 * 1e7 * 0.01
    assert rel(-z[-1], m * 9.80665 / k) < 1e-2
    assert rel(z[-1], ref["final_z"]) < 1e-2


# --- 4. static and kinetic friction -------------------------------------------
def _slide(push_fraction, v0, steps=400):
    """One voxel resting on the floor, pushed along +x by a constant force
    push_fraction * mu_s * m * g, or launched at v0."""
    d = make_design(np.ones((1, 1, 1), int))
    env = load_environment("land").with_(zeta_global=0.0, collisions=False, settle_time=0.0,
                                         eval_time=steps * 4.5296e-4, dt=4.5296e-4)
    m = env.mass
    # start at the resting penetration so the normal force is m g from step 0
    z_rest = -m * 9.81 / (2 * env.E * env.voxel_size)
    F = np.zeros((3, 1))
    F[0, 0] = push_fraction * env.mu_static * m * 9.81
    xs, vs = [], []

    def obs(k, st):
        if k == 0:
            st.x[2, 0] = z_rest
            st.p[0, 0] = v0 * m
            st.static[0] = v0 == 0
        xs.append(st.x[0, 0])
        vs.append(st.p[0, 0] / m)
    run_batch([d], env, observer=obs, external_force=F if push_fraction else None)
    return np.array(xs), np.array(vs), env


def test_static_friction_holds_below_threshold():
    xs, vs, env = _slide(0.9, 0.0)
    assert np.all(xs == 0.0) and np.all(vs == 0.0)


def test_static_friction_breaks_above_threshold():
    xs, vs, env = _slide(1.1, 0.0)
    assert xs[-1] > 1e-4 and vs[-1] > 0


def test_kinetic_friction_decelerates_at_mu_k_g():
    xs, vs, env = _slide(0.0, 0.5, steps=150)
    dt = env.time_step
    acc = np.diff(vs[10:100]) / dt
    assert np.all(vs[:100] > 0)
    assert rel(-acc.mean(), env.mu_kinetic * 9.81) < 1e-2
    # ... and it comes to rest (the work-energy stop test) and stays there
    xs, vs, env = _slide(0.0, 0.05, steps=150)
    assert vs[-1] == 0.0 and xs[-1] == xs[-20]


# --- 5. breathing cube: see test_sim_reference.py (cube2_breathe drifts < 1 % L)

# --- 6. stability at 0.9 x recommended -------------------------------------------
def test_stable_at_recommended_step_with_full_actuation(example_design):
    d = example_design("blob-example")
    env = load_environment("water").with_(dt=None, dt_frac=0.9, settle_time=0.0,
                                          eval_time=3437 * 0.9 * load_environment("water").recommended_dt,
                                          actuation_from_t0=True)
    r = simulate([d], env)[0]
    assert r.steps == 3437 and r.stable
    assert 0 < r.displacement < 2.0     # it moves, and no explosion


def test_divergence_is_detected_and_isolated(example_design):
    good = example_design("bar422-wave")
    env = load_environment("land").with_(eval_time=0.3)
    bad_env = env.with_(dt=8 * env.time_step, allow_unstable_dt=True)   # deliberately oversized
    # a step 8x too large explodes: reported, scored 0, never NaN
    r = simulate([good], bad_env)[0]
    assert not r.stable and r.displacement == 0.0 and "unstable" in r.error
    assert all(math.isfinite(v) for v in r.com_end)
