"""The S10 task scores (pipeline.tasks.scores) on hand-made scenes with a
known answer: a design that cannot reach the object scores ~0, a body
pushing it scores > 0, a filled pouch is invalid, untouched debris has
aggregation ~0 and debris gathered into one pile scores ~1."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from pipeline.design import load_design, make_design
from pipeline.sim import load_environment, simulate_scene
from pipeline.sim.scene import scene_from_dict
from pipeline.tasks.scenes import DEBRIS, collective_scene, manipulation_scene, pouch_cells
from pipeline.tasks.scores import (aggregation, aggregation_of_results, largest_pile, object_displacement,
                                   pouch_mask, pouch_violation, surface_to_volume, task_score)

ROOT = Path(__file__).resolve().parents[1]
BAR = load_design(ROOT / "examples/designs/bar422-wave.design.json")      # 4 x 2 x 2, actuated
WATER = load_environment("water")


def _fake(cid, start, end, stable=True, kind="object"):
    s, e = np.asarray(start, float), np.asarray(end, float)
    r = SimpleNamespace(com_start=s, com_end=e, displacement=float(np.linalg.norm((e - s)[:2])), stable=stable)
    return SimpleNamespace(id=cid, kind=kind, result=r)


def test_far_design_cannot_move_the_object():
    doc = manipulation_scene(BAR, side="+x", gap=8)      # 8 empty cells away, 1 s: out of reach
    res = simulate_scene(scene_from_dict(doc), WATER, seconds=1.0, settle=0.2, backend="numpy")
    d = task_score("manipulation", res)
    assert 0.0 <= d < 1e-6 * WATER.voxel_size


def test_body_pushing_the_object_moves_it():
    """Body and object start in face contact (docs/scenes.md: they push
    apart at once): measured from t = 0 the object moves by a good share of
    a voxel, far above the far design's ~0."""
    doc = manipulation_scene(BAR, side="+x", gap=1)
    doc["objects"][0]["offset"][0] -= 1                  # touch the body's +x face
    res = simulate_scene(scene_from_dict(doc), WATER, seconds=0.5, settle=0.0, backend="numpy")
    assert object_displacement(res, "object") > 0.02 * WATER.voxel_size


def test_unstable_scene_scores_zero():
    res = [_fake("bot", [0, 0, 0], [1, 0, 0], kind="body"), _fake("object", [0, 0, 0], [5, 0, 0], stable=False)]
    assert task_score("manipulation", res) == 0.0
    res[1].result.stable = True
    assert task_score("manipulation", res) == pytest.approx(5.0)
    res[0].result.com_end = np.array([np.nan, 0, 0])
    assert task_score("manipulation", res) == 0.0
    with pytest.raises(KeyError, match="projectile"):
        object_displacement(res[:1] + [_fake("x", [0, 0, 0], [0, 0, 0])], "projectile")


def test_pouch_mask_and_violation():
    shape = (10, 10, 9)
    m = pouch_mask(shape)
    assert m.sum() == 64 and m[pouch_cells(shape)].all()
    full = np.ones(shape, int)
    assert "64 cell(s)" in pouch_violation(full)
    full[m] = 0
    assert pouch_violation(full) is None
    full[5, 5, 0] = 2
    assert pouch_violation(full).startswith("1 cell(s)")


def test_surface_to_volume_known_shapes():
    assert surface_to_volume(np.ones((1, 1, 1))) == 6.0
    assert surface_to_volume(np.ones((2, 2, 2))) == pytest.approx(3.0)          # 24 faces / 8
    assert surface_to_volume(np.ones((4, 4, 4))) == pytest.approx(1.5)
    bar = np.zeros((5, 1, 1))
    bar[:] = 1
    assert surface_to_volume(bar) == pytest.approx(22 / 5)                      # a limb beats a cube
    assert surface_to_volume(np.zeros((2, 2, 2))) == 0.0


def _lattice(g=15, pitch=3.0):
    return np.array([(i * pitch, j * pitch) for i in range(g) for j in range(g)], float)


def test_aggregation_untouched_is_zero_and_one_pile_is_one():
    start = _lattice()
    a = aggregation(start, start.copy(), width=2.0, pitch=3.0)
    assert a["aggregation"] == 0.0 and a["largest_pile_start"] == pytest.approx(1 / 225)
    pile = _lattice(pitch=2.0)                  # every particle touching its neighbours: one block
    b = aggregation(start, pile, width=2.0, pitch=3.0)
    assert b["aggregation"] == pytest.approx(1.0) and b["largest_pile_end"] == 1.0
    rng = np.random.default_rng(0)
    scattered = start * 2.0 + rng.normal(0, 0.1, start.shape)
    assert aggregation(start, scattered, width=2.0, pitch=3.0)["aggregation"] < -1.0
    pairs = start.copy()                        # half-way: particles pushed together in pairs
    pairs[::2, 0] += 1.0
    c = aggregation(start, pairs, 2.0, 3.0)
    assert 0.0 < c["aggregation"] < 1.0 and c["largest_pile_end"] < 0.05


def test_largest_pile_counts_chains():
    xy = np.array([[0, 0], [2, 0], [4, 0], [10, 10], [12, 10]], float)
    assert largest_pile(xy, 2.5) == pytest.approx(3 / 5)


def test_aggregation_of_a_field_nobody_touches_is_about_zero():
    """The S11 control: debris alone does not self-aggregate. A small field
    (3x3 particles) far from one design, simulated briefly, scores ~0."""
    deb = {"shape": DEBRIS["shape"], "grid": [3, 3], "spacing": DEBRIS["spacing"]}
    doc = collective_scene([BAR], debris=deb)
    doc["bodies"][0]["offset"] = [40, 40, 0]
    res = simulate_scene(scene_from_dict(doc), WATER, seconds=0.5, settle=0.2, backend="numpy")
    a = aggregation_of_results(res, WATER.voxel_size)
    assert a["particles"] == 9 and abs(a["aggregation"]) < 1e-3
    assert task_score("aggregation", res, WATER.voxel_size) == pytest.approx(a["aggregation"])
    with pytest.raises(ValueError, match="voxel_size"):
        task_score("aggregation", res)


def test_pouch_mask_in_the_encoding_keeps_every_design_valid():
    """S10.2: the mask is applied to the CPPN output, so every expressed
    design leaves the pouch empty; the genome carries the mask, so
    re-expression (and upscaling) from the design file keeps it."""
    from pipeline.encoding.genotype import CPPNEncoding, Validity, design_from_genotype, genotype_from_dict
    shape = (10, 10, 9)
    cells = tuple(map(tuple, np.argwhere(pouch_mask(shape))))
    enc = CPPNEncoding(lattice=shape, empty_cells=cells, validity=Validity(min_fill=0.3))
    rng = np.random.default_rng(3)
    for _ in range(5):
        g = enc.random(rng)
        ph = enc.express(g)
        assert pouch_violation(ph.body) is None and ph.body.any()
        g = enc.mutate(g, rng)
        assert pouch_violation(enc.express(g).body) is None
    d = design_from_genotype(enc, g, "t")
    enc2, g2 = genotype_from_dict(d.extra["genome"])
    assert enc2.empty_cells == cells and np.array_equal(enc2.express(g2).body, d.body)
    fine = enc2.express(g2, upscale=2).body
    assert not fine[pouch_mask(shape).repeat(2, 0).repeat(2, 1).repeat(2, 2)].any()
    plain = CPPNEncoding(lattice=shape)
    assert "empty_cells" not in plain.to_dict(g)          # unmasked genomes are written as before


def test_an_all_muscle_thrower_fails_the_build_filter_on_b3():
    """S10.3: the throwers were 100 % muscle and failed the build filter;
    here conditional B3 (mostly passive) rejects any such design."""
    from pipeline.design import CONTRACTILE
    from pipeline.filters.build_filter import judge
    body = np.zeros((8, 8, 7), int)
    body[1:7, 1:7, 0:3] = CONTRACTILE
    body[0:8, 3:5, 0:2] = CONTRACTILE                       # limbs
    v = judge(make_design(body, id="thrower"))
    assert not v.passed and "B3" in v.failed
