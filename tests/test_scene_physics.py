"""Physics of scenes (thesis S10; docs/scenes.md): contacts between
separate components against analytic expectations - momentum conservation
in a free collision, rest on the floor, a drop that settles on the floor,
and pushing - on every backend that supports scenes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.sim.backend import numba_available
from pipeline.sim.environment import load_environment
from pipeline.sim.scene import FORMAT, scene_from_dict, simulate_scene

ROOT = Path(__file__).resolve().parents[1]
BAR = str(ROOT / "examples/designs/bar422-wave.design.json")
BACKENDS = ["numpy", pytest.param("numba", marks=pytest.mark.skipif(
    not numba_available(), reason="numba is not installed"))]


def _scene(objects, bodies=()):
    return scene_from_dict({"format": FORMAT, "bodies": list(bodies), "objects": list(objects)})


@pytest.mark.parametrize("backend", BACKENDS)
def test_free_cubes_collide_conserve_momentum_and_separate(backend):
    """Two 2x2x2 cubes of different density (so different masses and contact
    constants), no gravity, floor or drag, no global damping: the total
    momentum stays at its initial value and they come apart after the hit."""
    sc = _scene([{"id": "a", "shape": [2, 2, 2], "offset": [0, 0, 0]},
                 {"id": "b", "shape": [2, 2, 2], "offset": [4, 0, 0], "density": 5e5, "E": 2e6}])
    env = load_environment("water").with_(gravity=0.0, floor=False, drag={"enabled": False},
                                          zeta_global=0.0, settle_time=0.0, eval_time=6.0)
    v0 = 0.05
    P, gap, P_a, P_b = [], [], [], []

    def obs(k, st):
        if k == 0:
            st.p[0, :8] = v0 * st.c.m[:8]
            st.p[0, 8:] = -v0 * st.c.m[8:]
        P.append(st.p.sum(1).copy())
        P_a.append(st.p[0, :8].sum())
        P_b.append(st.p[0, 8:].sum())
        gap.append(st.x[0, 8:].min() - st.x[0, :8].max())
    res = simulate_scene(sc, env, backend=backend, observer=obs)
    P = np.array(P)
    p0 = v0 * (res[0].mass - res[1].mass)
    assert abs(p0) > 0
    assert np.abs(P[:, 0] - p0).max() <= 1e-6 * abs(p0)
    assert np.abs(P[:, 1:]).max() <= 1e-6 * abs(p0)
    gap = np.array(gap) / env.voxel_size
    assert gap.min() < 1.25 - 0.01            # they touched (contact needs d < 1.25 L)...
    assert gap[-1] > 1.5                      # ... and are apart again
    vcm = p0 / (res[0].mass + res[1].mass)
    va = P_a[-1] / res[0].mass - vcm
    vb = P_b[-1] / res[1].mass - vcm
    assert va < 0 < vb                        # each bounced back (centre-of-mass frame)
    assert all(r.result.stable for r in res)


@pytest.mark.parametrize("backend", BACKENDS)
def test_object_on_floor_stays_at_rest(backend):
    sc = _scene([{"id": "box", "shape": [2, 2, 2], "offset": [0, 0, 0]}])
    env = load_environment("water").with_(settle_time=1.0, eval_time=10.0)
    (r,) = simulate_scene(sc, env, backend=backend)
    L = env.voxel_size
    drift = np.subtract(r.result.com_end, r.result.com_start)
    assert np.abs(drift).max() < 1e-6 * L
    assert abs(r.result.com_initial[0] - r.result.com_end[0]) < 1e-6 * L


@pytest.mark.parametrize("backend", BACKENDS)
def test_dropped_object_settles_on_floor(backend):
    """A 2x2x2 object released one voxel above the floor (thesis S10.3's
    projectile) falls, bounces, and comes to rest on the floor - its lower
    layer at z ~ 0 (penetration m g / k_floor), never through it."""
    sc = _scene([{"id": "proj", "shape": [2, 2, 2], "offset": [0, 0, 1]}])
    env = load_environment("land").with_(settle_time=0.0, eval_time=1.0)
    L = env.voxel_size
    zmin, vz = [], []

    def obs(k, st):
        zmin.append(st.x[2].min())
        vz.append(st.p[2].sum() / (8 * st.c.m if np.ndim(st.c.m) == 0 else st.c.m.sum()))
    (r,) = simulate_scene(sc, env, backend=backend, observer=obs)
    zmin = np.array(zmin) / L
    assert zmin[0] == pytest.approx(1.0)
    assert zmin.min() > -0.1                  # never through the floor
    pen = 4 * env.mass * abs(env.gravity) / (2 * env.E * L) / L   # 4 columns of 2 voxels on 4 contacts
    assert zmin[-1] == pytest.approx(-pen, abs=0.02)
    assert r.result.com_end[2] / L == pytest.approx(0.5 - pen, abs=0.02)
    assert abs(vz[-1]) < 1e-3 * L / 1.0
    assert r.result.stable


def _push(backend, amplitude):
    # bar422-wave crawls towards -x (0.2 m in 10 s in water); the box waits
    # two voxels ahead of it (centres 2 L apart: not in contact at rest)
    sc = _scene([{"id": "box", "shape": [2, 2, 2], "offset": [-3, 0, 0]}],
                [{"id": "bot", "design": BAR, "offset": [0, 0, 0]}])
    env = load_environment("water").with_(settle_time=1.0, eval_time=6.0)
    if amplitude is not None:
        env = env.with_(edge_amplitude=amplitude)
    return {r.id: r for r in simulate_scene(sc, env, backend=backend)}, env.voxel_size


@pytest.mark.parametrize("backend", BACKENDS)
def test_body_pushes_object_and_not_without_actuation(backend):
    on, L = _push(backend, None)
    off, _ = _push(backend, 0.0)
    assert on["bot"].result.displacement > 0.5 * L
    assert on["box"].result.displacement > 0.2 * L
    assert on["box"].result.com_end[0] < on["box"].result.com_start[0]     # pushed along -x
    assert off["box"].result.displacement < 1e-6 * L
    assert off["bot"].result.displacement < 1e-6 * L


def test_design_as_one_body_scene_gives_the_design_results():
    from pipeline.design import load_design
    from pipeline.sim.run import run_batch
    from pipeline.sim.scene import scene_of_design
    d = load_design(BAR)
    env = load_environment("water").with_(settle_time=0.2, eval_time=1.0)
    (alone,) = run_batch([d], env, backend="numpy")
    (sc,) = simulate_scene(scene_of_design(d), env, backend="numpy")
    assert sc.result.com_end == alone.com_end and sc.result.displacement == alone.displacement


def test_contacts_do_not_depend_on_when_the_list_is_rebuilt(monkeypatch):
    """The 0.5 L rebuild rule is a broad phase only: rebuilding the list of
    pairs between components at every step gives the same doubles."""
    from pipeline.sim import contacts
    sc = _scene([{"id": "box", "shape": [2, 2, 1], "offset": [-3, 0, 0], "density": 6e5, "E": 3e6}],
                [{"id": "bot", "design": BAR, "offset": [0, 0, 0]}])
    env = load_environment("water").with_(settle_time=0.1, eval_time=4.0)
    ref = simulate_scene(sc, env, backend="numpy", record=10.0)
    monkeypatch.setattr(contacts, "REBUILD_MOVE", 0.0)
    every = simulate_scene(sc, env, backend="numpy", record=10.0)
    assert ref[1].result.displacement > 0.1 * env.voxel_size          # they touched
    for a, b in zip(ref, every):
        assert np.array_equal(a.result.trajectory.pos, b.result.trajectory.pos)
