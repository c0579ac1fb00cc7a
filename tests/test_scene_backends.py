"""Scenes on the compiled backend agree with the NumPy reference (thesis
S10; docs/scenes.md): a body, a box of its own material and a small debris
field, every voxel of every recorded frame within 1e-9 L (observed <= 1e-13
L), and two free cubes colliding.

The box here is flat (2x2x1): a 2x2x2 block resting on the floor develops a
period-2 rocking of its bottom layer that grows from rounding noise on both
backends alike (the same in a design batch), so the two backends' rounding
shows in it at ~1e-7 L; that is the model's, not the scene code's."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.sim.environment import load_environment
from pipeline.sim.scene import FORMAT, scene_from_dict, simulate_scene

pytest.importorskip("numba")

ROOT = Path(__file__).resolve().parents[1]
BAR = str(ROOT / "examples/designs/bar422-wave.design.json")
TOL = 1e-9


def _scene(box_material):
    return scene_from_dict({"format": FORMAT,
                            "bodies": [{"id": "bot", "design": BAR, "offset": [0, 0, 0]}],
                            "objects": [{"id": "box", "shape": [2, 2, 1], "offset": [-3, 0, 0], **box_material},
                                        {"id": "field", "debris": {"shape": [2, 2, 1], "grid": [2, 2],
                                                                   "spacing": 3}, "offset": [-9, -3, 0]}]})


@pytest.mark.parametrize("preset,box_material,collisions,seconds", [
    ("water", {"density": 6e5, "E": 3e6, "friction": {"static": 0.4, "kinetic": 0.2}}, True, 4.0),
    ("water", {}, False, 4.0),
    ("water", {"density": 2e6, "E": 2e7}, True, 4.0),
    # not land: there bar422-wave alone (a design, no scene) already differs between the
    # backends by ~1e-7 L within 0.2 s
])
def test_scene_backends_agree(preset, box_material, collisions, seconds):
    sc = _scene(box_material)
    env = load_environment(preset).with_(collisions=collisions, settle_time=0.1, eval_time=seconds)
    ref = simulate_scene(sc, env, record=20.0, backend="numpy")
    new = simulate_scene(sc, env, record=20.0, backend="numba")
    L = env.voxel_size
    moved = 0.0
    for a, b in zip(ref, new):
        assert (a.id, a.kind, a.mass) == (b.id, b.kind, b.mass)
        ra, rb = a.result, b.result
        assert ra.backend == "numpy" and rb.backend == "numba"
        assert ra.stable == rb.stable and ra.stable
        pa, pb = ra.trajectory.pos, rb.trajectory.pos
        assert pa.shape == pb.shape
        assert np.abs(pa - pb).max() <= TOL * L, a.id
        assert abs(ra.displacement - rb.displacement) <= TOL * L
        moved = max(moved, ra.displacement)
    # the box was pushed: the contacts between components did something
    assert {r.id: r for r in ref}["box"].result.displacement > 0.1 * L


def test_free_collision_backends_agree():
    sc = scene_from_dict({"format": FORMAT, "objects": [
        {"id": "a", "shape": [2, 2, 2], "offset": [0, 0, 0]},
        {"id": "b", "shape": [2, 2, 2], "offset": [4, 0, 0], "density": 5e5, "E": 2e6}]})
    env = load_environment("water").with_(gravity=0.0, floor=False, drag={"enabled": False},
                                          zeta_global=0.0, settle_time=0.0, eval_time=3.0)

    def push(k, st):
        if k == 0:
            st.p[0, :8] = 0.05 * st.c.m[:8]
            st.p[0, 8:] = -0.05 * st.c.m[8:]
    ref = simulate_scene(sc, env, record=20.0, backend="numpy", observer=push)
    new = simulate_scene(sc, env, record=20.0, backend="numba", observer=push)
    for a, b in zip(ref, new):
        assert np.abs(a.result.trajectory.pos - b.result.trajectory.pos).max() <= TOL * env.voxel_size
