"""The collision broad phase never misses a contact (thesis S3, S10;
pipeline.sim.contacts): the watched pair lists are a speed-up only, so a run
whose lists are rebuilt at every step gives the same doubles as the normal
run - also at the largest edge amplitudes, where expanded voxels touch at
centre distances up to 1.25 L (1 + A), beyond what a fixed 2.5 L list
radius covers between rebuilds."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.design import make_design
from pipeline.sim import contacts
from pipeline.sim.backend import numba_available
from pipeline.sim.environment import EDGE_AMPLITUDE, load_environment
from pipeline.sim.run import run_batch
from pipeline.sim.scene import FORMAT, scene_from_dict, simulate_scene

BACKENDS = ["numpy", pytest.param("numba", marks=pytest.mark.skipif(
    not numba_available(), reason="numba is not installed"))]
AMP = 0.45
# two single contractile voxels 6 L apart, driven head-on at 4 and 2.8 L/s:
# the list is rebuilt each time the faster one has moved 0.5 L, i.e. every
# 0.85 L of approach (6, 5.15, 4.3, 3.45, 2.6 L apart), so at 2.6 L they are
# not listed by a 2.5 L radius, and before the next rebuild (~1.75 L) they
# come within r0 = 0.625 (s1 + s2) <= 1.8125 L while both are expanded
V_A, V_B, GAP = 4.0, -2.8, 6


def _env():
    return load_environment("water").with_(gravity=0.0, floor=False, drag={"enabled": False},
                                           zeta_global=0.0, settle_time=0.0, eval_time=2.0,
                                           edge_amplitude=AMP)


def _rebuild_every_step(monkeypatch):
    """No voxel may move at all before its list is rebuilt."""
    monkeypatch.setattr(contacts, "REBUILD_MOVE", 0.0)


def _fixed_radius(monkeypatch):
    """Today's rule before the fix: 2.5 L whatever the amplitude."""
    monkeypatch.setattr(contacts, "list_radius", lambda amplitude: contacts.LIST_RADIUS)


def test_list_radius_covers_the_largest_contact_distance():
    assert contacts.list_radius(EDGE_AMPLITUDE) == contacts.LIST_RADIUS == 2.5
    assert contacts.list_radius(0.0) == 2.5
    for a in (0.2, 0.3, 0.45, 0.499):
        r0_max = 2 * contacts.R0_PER_EDGE * (1 + a)
        assert contacts.list_radius(a) - 2 * contacts.REBUILD_MOVE > r0_max
    assert contacts.list_radius(0.45) == pytest.approx(2.8125, abs=1e-5)


def _self_collision_run(backend):
    """One design of two disconnected voxels: a self-collision pair."""
    body = np.zeros((GAP + 1, 1, 1), int)
    body[0] = body[GAP] = 2
    d = make_design(body, id="pair", keep_largest=False)
    env = _env()
    L = env.voxel_size
    gap = []

    def obs(k, st):
        if k == 0:
            st.p[0, 0] = V_A * L * st.c.m
            st.p[0, 1] = V_B * L * st.c.m
        gap.append((st.x[0, 1] - st.x[0, 0]) / L)
    (r,) = run_batch([d], env, record=100.0, observer=obs, backend=backend)
    return r.trajectory.pos, min(gap)


def _scene_run(backend):
    """Two one-voxel bodies of a scene: a contact between components."""
    one = {"format": "xenoloop.design/1", "id": "one", "body": [[[2]]], "phase": [[[0.0]]]}
    sc = scene_from_dict({"format": FORMAT, "objects": [],
                          "bodies": [{"id": "a", "design": one, "offset": [0, 0, 0]},
                                     {"id": "b", "design": one, "offset": [GAP, 0, 0]}]})
    env = _env()
    L = env.voxel_size
    gap = []

    def obs(k, st):
        if k == 0:
            st.p[0, 0] = V_A * L * (st.c.m if np.ndim(st.c.m) == 0 else st.c.m[0])
            st.p[0, 1] = V_B * L * (st.c.m if np.ndim(st.c.m) == 0 else st.c.m[1])
        gap.append((st.x[0, 1] - st.x[0, 0]) / L)
    res = simulate_scene(sc, env, backend=backend, record=100.0, observer=obs)
    return np.concatenate([r.result.trajectory.pos for r in res], axis=-1), min(gap)


@pytest.mark.parametrize("run", [_self_collision_run, _scene_run], ids=["self-collision", "scene"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_contacts_at_large_amplitude_do_not_depend_on_list_rebuilds(monkeypatch, backend, run):
    normal, gap = run(backend)
    assert gap < 2 * contacts.R0_PER_EDGE * (1 + AMP)          # they touched, expanded
    assert gap > 1.25                                           # ... beyond unexpanded reach
    with monkeypatch.context() as m:
        _rebuild_every_step(m)
        every, _ = run(backend)
    assert np.array_equal(normal, every)
    # the case is one a fixed 2.5 L radius gets wrong: the pair is unlisted
    # when the contact begins, so the trajectory changes
    with monkeypatch.context() as m:
        _fixed_radius(m)
        fixed, fixed_gap = run(backend)
    assert not np.array_equal(normal, fixed)
    assert fixed_gap < gap



@pytest.mark.skipif(not numba_available(), reason="numba is not installed")
@pytest.mark.parametrize("run", [_self_collision_run, _scene_run], ids=["self-collision", "scene"])
def test_backends_agree_at_large_amplitude(run):
    a, _ = run("numpy")
    b, _ = run("numba")
    assert np.abs(a - b).max() <= 1e-9 * _env().voxel_size
