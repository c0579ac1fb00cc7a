"""The S10 task scenes built from designs (pipeline.tasks.scenes): where
the object, pouch, projectile and debris go, and that each is a valid scene."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pipeline.design import load_design, make_design
from pipeline.sim.scene import scene_from_dict, scene_topology
from pipeline.tasks.scenes import (collective_scene, expulsion_scene, manipulation_scene, pouch_cells,
                                   transport_scene)

ROOT = Path(__file__).resolve().parents[1]
BAR = load_design(ROOT / "examples/designs/bar422-wave.design.json")      # 4 x 2 x 2


def _cells(comp):
    return comp.design.voxel_indices() + np.asarray(comp.offset)


def test_manipulation_object_beside_design_with_gap():
    sc = scene_from_dict(manipulation_scene(BAR, side="-x", gap=1, material={"density": 5e5}))
    bot, obj = sc.components
    assert obj.kind == "object" and obj.material.density == 5e5
    c = _cells(obj)
    assert c[:, 0].max() == -2 and c[:, 2].min() == 0        # one empty cell (x = -1) before x = 0
    sc2 = scene_from_dict(manipulation_scene(BAR, side="+y", gap=2))
    c2 = _cells(sc2.components[1])
    assert c2[:, 1].min() == 2 + 2 and c2[:, 0].min() == 1   # centred on x over 4 cells
    with pytest.raises(ValueError, match="gap"):
        manipulation_scene(BAR, gap=0)


def test_transport_object_inside_pouch():
    body = np.ones((10, 10, 9), int)
    px, py, pz = pouch_cells(body.shape)
    assert (px, py, pz) == (slice(3, 7), slice(3, 7), slice(0, 4))
    body[px, py, pz] = 0
    d = make_design(body, id="cup")
    sc = scene_from_dict(transport_scene(d))
    c = _cells(sc.components[1])
    assert c.min(0).tolist() == [4, 4, 0] and c.max(0).tolist() == [5, 5, 1]
    full = make_design(np.ones((10, 10, 9), int), id="full")
    with pytest.raises(ValueError, match="pouch"):
        transport_scene(full)


def test_expulsion_projectile_one_voxel_above_workspace():
    d = make_design(np.ones((8, 8, 7), int), id="w")
    sc = scene_from_dict(expulsion_scene(d))
    c = _cells(sc.components[1])
    assert c[:, 2].min() == 8 and c.min(0)[:2].tolist() == [3, 3]   # top layer is z = 6, gap z = 7


def test_collective_five_copies_among_debris(tmp_path):
    doc = collective_scene([BAR] * 5)
    p = tmp_path / "c.scene.json"
    p.write_text(json.dumps(doc))
    sc = scene_from_dict(json.loads(p.read_text()), source=p)
    bodies = [c for c in sc.components if c.kind == "body"]
    assert [b.id for b in bodies] == [f"bar422-wave.{i}" for i in range(1, 6)]
    debris = [c for c in sc.components if c.kind == "object"]
    assert 200 < len(debris) < 225 and all(c.design.shape == (2, 2, 1) for c in debris)
    # bodies are apart from each other and inside the field
    lo = np.array([_cells(b).min(0) for b in bodies])
    assert len({tuple(v) for v in lo}) == 5
    assert (lo[:, :2] > -22).all() and (lo[:, :2] < 22).all()
    topo = scene_topology(sc)
    assert topo.interacting and topo.n_designs == len(sc.components)
