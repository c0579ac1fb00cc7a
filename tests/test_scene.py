"""Scene files (xenoloop.scene/1, thesis S10; docs/scenes.md): loading,
placement, validation errors naming file and key, and assembly into one
topology (components not bonded to each other)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pipeline.design import make_design
from pipeline.sim.contacts import grid_pairs
from pipeline.sim.scene import (FORMAT, SceneError, load_scene, scene_from_dict, scene_topology)

ROOT = Path(__file__).resolve().parents[1]
BAR = str(ROOT / "examples/designs/bar422-wave.design.json")
ISSUE_EXAMPLE = {"format": FORMAT,
                 "bodies": [{"id": "bot", "design": BAR, "offset": [0, 0, 0]}],
                 "objects": [{"id": "pill", "shape": [2, 2, 2], "offset": [5, 0, 0]},
                             {"id": "field", "debris": {"shape": [2, 2, 1], "grid": [15, 15], "spacing": 3},
                              "offset": [-20, -20, 0]}]}


def _write(tmp_path, doc, name="s.scene.json"):
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def test_example_scene_loads_and_assembles():
    sc = scene_from_dict(ISSUE_EXAMPLE)
    ids = [c.id for c in sc.components]
    assert ids[:2] == ["bot", "pill"]
    kinds = {c.id: c.kind for c in sc.components}
    assert kinds["bot"] == "body" and kinds["pill"] == "object"
    # debris particles that would share a cell with the body or the box are left out
    field = [c for c in sc.components if c.id.startswith("field/")]
    assert 0 < len(field) < 225
    topo = scene_topology(sc)
    assert topo.interacting and topo.n_designs == len(sc.components)
    # no link joins two components
    assert (topo.design_of[topo.neg] == topo.design_of[topo.pos]).all()
    # the offset shifts the lattice; a 2x2x1 particle has 4 voxels and 4 links
    k = ids.index("pill")
    lat = topo.lattice[topo.offsets[k]:topo.offsets[k + 1]]
    assert lat.min(0).tolist() == [5, 0, 0] and lat.max(0).tolist() == [6, 1, 1]
    p = ids.index(field[0].id)
    assert topo.offsets[p + 1] - topo.offsets[p] == 4
    assert (topo.link_design == p).sum() == 4


def test_debris_lattice_pitch_and_ids():
    sc = scene_from_dict({"format": FORMAT, "objects": [
        {"id": "f", "debris": {"shape": [2, 2, 1], "grid": [3, 2], "spacing": 3}, "offset": [1, 2, 0]}]})
    assert [c.id for c in sc.components] == [f"f/{n}" for n in range(6)]
    assert [c.offset for c in sc.components] == [(1, 2, 0), (1, 5, 0), (4, 2, 0), (4, 5, 0), (7, 2, 0), (7, 5, 0)]


def test_relative_design_path_rotation_and_inline(tmp_path):
    d = make_design(np.array([[[1]], [[2]], [[2]]]), id="rod")      # 3 x 1 x 1 along x
    d.save(tmp_path / "rod.design.json")
    p = _write(tmp_path, {"format": FORMAT, "bodies": [
        {"design": "rod.design.json", "offset": [0, 0, 0], "rotation": 90},
        {"id": "inl", "design": d.to_dict(), "offset": [5, 0, 0]}]})
    sc = load_scene(p)
    rod, inl = sc.components
    assert rod.id == "rod" and inl.id == "inl"
    assert rod.design.shape == (1, 3, 1)              # turned onto y
    assert inl.design.shape == (3, 1, 1)


def test_material_defaults_and_overrides():
    sc = scene_from_dict({"format": FORMAT, "objects": [
        {"id": "a", "shape": [1, 1, 1]},
        {"id": "b", "shape": [1, 1, 1], "offset": [3, 0, 0], "E": 1e6, "density": 5e5,
         "friction": {"static": 0.2, "kinetic": 0.1}},
        {"id": "c", "shape": [1, 1, 1], "offset": [6, 0, 0], "friction": 0.3}]})
    a, b, c = (x.material for x in sc.components)
    from pipeline.sim.environment import load_environment
    env = load_environment("water")
    assert a.resolve(env) == (env.E, env.density, env.mu_static, env.mu_kinetic)
    assert b.resolve(env) == (1e6, 5e5, 0.2, 0.1)
    assert c.resolve(env)[2:] == (0.3, 0.3)


@pytest.mark.parametrize("doc,key,words", [
    ({"format": "xenoloop.scene/2"}, "format", "unsupported"),
    ({"format": FORMAT, "bodies": [{"design": BAR, "offset": [0, 0]}]}, "bodies[0].offset", "3 integers"),
    ({"format": FORMAT, "bodies": [{"design": BAR, "rotation": 45}]}, "bodies[0].rotation", "one of"),
    ({"format": FORMAT, "bodies": [{"design": "nope.design.json"}]}, "bodies[0].design", "nope"),
    ({"format": FORMAT, "bodies": [{"design": BAR, "ofset": [0, 0, 0]}]}, "bodies[0].ofset", "offset"),
    ({"format": FORMAT, "objects": [{"shape": [2, 2, 2]}]}, "objects[0].id", "missing"),
    ({"format": FORMAT, "objects": [{"id": "o", "shape": [2, 0, 2]}]}, "objects[0].shape", ">= 1"),
    ({"format": FORMAT, "objects": [{"id": "o", "shape": [1, 1, 1], "E": -1}]}, "objects[0].E", "positive"),
    ({"format": FORMAT, "objects": [{"id": "o", "shape": [1, 1, 1], "friction": {"stat": 1}}]},
     "objects[0].friction.stat", "static"),
    ({"format": FORMAT, "objects": [{"id": "o", "debris": {"shape": [2, 2, 1], "grid": [2, 2],
                                                          "spacing": 1}}]}, "objects[0].debris.spacing", ">="),
    ({"format": FORMAT, "objects": [{"id": "o", "shape": [1, 1, 1], "debris": {}}]}, "objects[0]", "exactly one"),
    ({"format": FORMAT, "objects": [{"id": "o", "shape": [2, 2, 2]}, {"id": "o", "shape": [1, 1, 1],
                                                                     "offset": [5, 0, 0]}]}, "id", "twice"),
    ({"format": FORMAT, "bodies": [{"design": BAR}], "objects": [{"id": "o", "shape": [2, 2, 2]}]},
     "objects", "both occupy"),
    ({"format": FORMAT}, "bodies", "no bodies"),
])
def test_errors_name_file_and_key(tmp_path, doc, key, words):
    p = _write(tmp_path, doc)
    with pytest.raises(SceneError) as e:
        load_scene(p)
    msg = str(e.value)
    assert msg.startswith(str(p)) and f"'{key}'" in msg and words in msg, msg


def test_bad_json_names_file(tmp_path):
    p = tmp_path / "bad.scene.json"
    p.write_text("{")
    with pytest.raises(SceneError, match="bad.scene.json: <json>: invalid JSON"):
        load_scene(p)


def test_grid_broad_phase_matches_all_pairs():
    rng = np.random.default_rng(3)
    n = 400
    x = rng.uniform(-6, 6, (3, n))
    comp = rng.integers(0, 7, n)
    cand = np.sort(rng.choice(n, 300, replace=False))
    gi, gj = grid_pairs(x, cand, comp, 2.5)
    d2 = ((x[:, cand, None] - x[:, None, cand]) ** 2).sum(0)
    a, b = np.nonzero(np.triu((d2 < 6.25) & (comp[cand][:, None] != comp[cand][None, :]), 1))
    assert list(zip(gi, gj)) == sorted(zip(cand[a], cand[b]))


def test_rotation_turns_cells_counter_clockwise_and_moves_fixed_cells():
    body = np.zeros((3, 2, 1), int)
    body[:, 0, 0] = 1
    body[2, 1, 0] = 2                     # an L: the contractile cell at (2, 1)
    d = make_design(body, id="ell")
    doc = d.to_dict()
    doc["fixed"] = [[0, 0, 0]]
    sc = scene_from_dict({"format": FORMAT, "bodies": [{"design": doc, "rotation": 90}]})
    r = sc.components[0].design
    # (x, y) -> (-y, x) then shifted back into the lattice: (x, y) -> (Y - 1 - y, x)
    assert r.shape == (2, 3, 1)
    assert r.body[0, 2, 0] == 2 and r.body[1, 0, 0] == 1 and r.body[0, 0, 0] == 0
    assert r.fixed == [(1, 0, 0)]


def test_inline_design_error_names_scene_key():
    with pytest.raises(SceneError) as e:
        scene_from_dict({"format": FORMAT, "bodies": [{"design": {"format": "xenoloop.design/1", "id": "x",
                                                                  "body": [[[7]]], "phase": [[[0]]]}}]},
                        source="s.scene.json")
    assert str(e.value).startswith("s.scene.json: key 'bodies[0].design.body'")


def test_scene_id_must_be_safe():
    with pytest.raises(SceneError, match="key 'id'"):
        scene_from_dict({"format": FORMAT, "id": "../x", "objects": [{"id": "o", "shape": [1, 1, 1]}]})
