"""The benchmark's naive baseline (bench/naive_sim.py) does the same work as
the simulator: on the same designs and environment it gives the same
displacement as pipeline.sim.api.simulate to 1e-6 relative (measured:
~1e-14, i.e. rounding only), so the speed ratio bench/bench_sim.py prints
compares like with like. The bar is far above rounding noise but far below
any physics difference (a wrong damping term or back-transform moves these
displacements by percent)."""

import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.design import load_design
from pipeline.sim.api import simulate

BENCH = Path(__file__).resolve().parents[1] / "bench"
sys.path.insert(0, str(BENCH))
import bench_sim  # noqa: E402
import naive_sim  # noqa: E402

DATA = Path(__file__).parent / "data" / "voxelyze"
RTOL = 1e-6


def _agree(design, env):
    a = naive_sim.run_naive(design, env)
    b = simulate([design], env)[0].displacement
    assert b > 0.0
    rel = abs(a - b) / b
    assert rel < RTOL, (design.id, a, b, rel)
    return rel


@pytest.fixture(scope="module")
def bench_designs():
    return bench_sim.population(2)


@pytest.mark.parametrize("i", [0, 1])
def test_water_bench_designs(bench_designs, short_env, i):
    # the benchmark's own seeded 8x8x7 blobs, water preset (drag, floor), no settling
    _agree(bench_designs[i], short_env("water", 300, collisions=False))


@pytest.mark.parametrize("name", ["bar422_wave", "rand443_land"])
def test_land_preset(short_env, name):
    # land preset with a short settle: actuation switches on after settling
    # and the displacement is measured from there
    _agree(load_design(DATA / f"{name}.design.json"), short_env("land", 250, settle_steps=50, collisions=False))


def test_large_angle_links(monkeypatch, short_env):
    # a soft body collapsing under land gravity: many links in large-angle
    # mode and mode switches, which the preset runs above barely reach
    env = short_env("land", 400, collisions=False, E=1e5, dt=None)
    seen = {"large": 0}
    orig = naive_sim.NaiveState.link_loads

    def counting(self, dt_prev):
        out = orig(self, dt_prev)
        seen["large"] += int((~self.small).sum())
        return out
    monkeypatch.setattr(naive_sim.NaiveState, "link_loads", counting)
    _agree(load_design(DATA / "rand443_land.design.json"), env)
    assert seen["large"] > 1000


def test_naive_is_frozen():
    # the baseline must not follow engine optimisations: it imports neither
    # the engine nor its quaternion module
    import ast
    tree = ast.parse((BENCH / "naive_sim.py").read_text())
    mods = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    mods |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert not mods & {"pipeline.sim.engine", "pipeline.sim.quaternion", "pipeline.sim"}, mods
    assert mods <= {"__future__", "math", "numpy", "pipeline.sim.topology"}, mods


def test_quaternion_helpers():
    rng = np.random.default_rng(0)
    q = rng.standard_normal((50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    v = rng.standard_normal((50, 3))
    r = naive_sim.qrotate(q, v)
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), np.linalg.norm(v, axis=1), rtol=1e-12)
    np.testing.assert_allclose(naive_sim.qrotate(naive_sim.qconj(q), r), v, atol=1e-12)
    # rotation vector and back
    rv = rng.uniform(-1, 1, (50, 3)) * np.array([[1.0]] * 25 + [[1e-3]] * 25)
    q2 = naive_sim.from_rotation_vector(rv)
    np.testing.assert_allclose(naive_sim.rotation_vector(q2), rv, rtol=1e-4, atol=1e-12)
    # FromAngleToPosX takes the vector onto +X
    d = rng.standard_normal((50, 3)) + np.array([2.0, 0, 0])
    qa = naive_sim.from_angle_to_pos_x(d)
    out = naive_sim.qrotate(qa, d)
    np.testing.assert_allclose(out[:, 1:], 0.0, atol=1e-12)
    np.testing.assert_allclose(out[:, 0], np.linalg.norm(d, axis=1), rtol=1e-12)
