"""The six Voxelyze 0.9.92 reference cases (docs/physics.md 5.7; data in
tests/data/voxelyze): the centre-of-mass trajectory every 50 steps, the
planar displacement, and the collisions-on variants. A plain float64
implementation of docs/physics.md reproduces them to ~1e-6, so the tolerances
are tight: a 1 % disagreement is a real difference in the model."""

import numpy as np
import pytest

from pipeline.sim.run import com as _com, run_batch

# the Voxelyze reference on both backends
pytestmark = pytest.mark.usefixtures("each_backend")

LAND_CASES = ["cube2_breathe", "cube2_antiphase", "bar422_wave", "rand443_land"]


def _run(voxelyze_case, names, collisions=False):
    cases = [voxelyze_case(n) for n in names]
    env = cases[0][1].with_(collisions=collisions)
    assert all(c[1].with_(collisions=collisions, name=env.name) == env for c in cases)
    samples = {}
    want = {int(s[0]) for s in cases[0][2]["com_samples_step_x_y_z"]}

    def obs(k, st):
        if k in want:
            samples[k] = _com(st)
    res = run_batch([c[0] for c in cases], env, observer=obs)
    return cases, res, samples


@pytest.fixture(scope="module")
def land_batch(each_backend, voxelyze_case):
    # the four land cases share every parameter: one batch
    return _run(voxelyze_case, LAND_CASES)


@pytest.mark.parametrize("i,name", list(enumerate(LAND_CASES)))
def test_land_cases_match_voxelyze(land_batch, i, name):
    cases, res, samples = land_batch
    d, env, ref = cases[i]
    r = res[i]
    assert r.settle_steps == ref["settle_steps"] and r.steps - r.settle_steps == ref["eval_steps"]
    assert len(d.voxel_indices()) == ref["n_voxels"]
    L = env.voxel_size
    # whole CoM trajectory within 1e-5 voxel lengths
    err = max(np.abs(samples[int(s[0])][i] - np.array(s[1:])).max() for s in ref["com_samples_step_x_y_z"])
    assert err < 1e-5 * L, err / L
    np.testing.assert_allclose(r.com_start, ref["com_after_settle"], atol=1e-6 * L)
    np.testing.assert_allclose(r.com_end, ref["com_final"], atol=1e-6 * L)
    assert abs(r.displacement - ref["planar_displacement"]) <= 1e-4 * ref["planar_displacement"] + 1e-7 * L
    if name == "cube2_breathe":       # docs/physics.md 5.5: in-phase cube drifts < 1 % L
        assert r.displacement < 0.01 * L


def test_water_case_matches_voxelyze(voxelyze_case):
    cases, res, samples = _run(voxelyze_case, ["rand443_water"])
    d, env, ref = cases[0]
    L = env.voxel_size
    err = max(np.abs(samples[int(s[0])][0] - np.array(s[1:])).max() for s in ref["com_samples_step_x_y_z"])
    assert err < 1e-5 * L
    assert abs(res[0].displacement / ref["planar_displacement"] - 1) < 1e-5
    np.testing.assert_allclose(res[0].displacement_xy, ref["displacement_xy"], rtol=1e-5)


@pytest.mark.parametrize("name", ["rand443_water", "rand443_land"])
def test_collisions_on_match_voxelyze(voxelyze_case, name):
    cases, res, _ = _run(voxelyze_case, [name], collisions=True)
    ref = cases[0][2]["with_collisions"]
    # collisions move these bodies by 5-70 %: the match shows the model is right
    assert abs(res[0].displacement / ref["planar_displacement"] - 1) < 1e-5
    np.testing.assert_allclose(res[0].displacement_xy, ref["displacement_xy"], rtol=1e-4)


def test_poisson_case_matches_voxelyze(voxelyze_case):
    cases, res, _ = _run(voxelyze_case, ["rand443_land_nu035"])
    d, env, ref = cases[0]
    assert env.poisson == 0.35
    assert abs(res[0].displacement / ref["planar_displacement"] - 1) < 1e-4
