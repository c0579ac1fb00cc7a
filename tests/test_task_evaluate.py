"""Evaluating a population for an S10 task (pipeline.tasks.evaluate) and
the generator's ``task`` key: config errors, a design whose scene fails or
goes unstable scores 0 without stopping the others, the transport pouch is
empty in every evolved design, expulsion's extra objective, and the
collective (S10.4) evaluation of champions."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pipeline.design import load_design, make_design
from pipeline.evolve.config import ConfigError, GeneratorConfig, generator_config
from pipeline.evolve.run import make_encoding, run_evolution, task_simulate_fn
from pipeline.sim import load_environment, simulate
from pipeline.tasks.evaluate import (TaskSimulator, collective_designs, collective_evaluation,
                                     evaluate_designs)
from pipeline.tasks.scores import pouch_violation

from stages.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[1]
BAR = load_design(ROOT / "examples/designs/bar422-wave.design.json")
WATER = load_environment("water")

TINY = GeneratorConfig(runs=1, generations=1, population=3, n_random=1, lattice=(4, 4, 3), seconds=0.3,
                       settle=0.1, min_fill=0.3, checkpoint_every=1)


def test_task_key_is_validated():
    assert generator_config({"task": "transport"}).task == "transport"
    with pytest.raises(ConfigError, match="generator.task.*must be one of"):
        generator_config({"task": "juggling"}, "x.yaml")
    fp = GeneratorConfig().fingerprint()
    assert "task" not in fp                         # locomotion checkpoints of before resume unchanged
    assert GeneratorConfig(task="expulsion").fingerprint()["task"] == "expulsion"


def test_locomotion_and_aggregation_evolve_designs_alone():
    for task in ("locomotion", "aggregation"):
        assert task_simulate_fn(replace(TINY, task=task), simulate) is simulate
    assert isinstance(task_simulate_fn(replace(TINY, task="manipulation"), simulate), TaskSimulator)


def test_failed_scene_scores_zero_and_others_run():
    full = make_design(np.ones((6, 6, 5), int), id="full")     # fills its pouch: no transport scene
    cup = np.ones((6, 6, 5), int)
    cup[1:5, 1:5, 0:4] = 0
    ok = make_design(cup, id="cup")
    res = evaluate_designs("transport", [full, ok], WATER, seconds=0.2, settle=0.1)
    assert res[0].displacement == 0.0 and not res[0].stable and "pouch" in res[0].error
    assert res[1].stable and res[1].error is None and np.isfinite(res[1].displacement)


def test_transport_run_masks_the_pouch(tmp_path):
    cfg = replace(TINY, task="transport", lattice=(6, 6, 5))
    enc = make_encoding(cfg)
    assert len(enc.empty_cells) == 64
    rng = np.random.default_rng(0)
    for _ in range(4):
        assert pouch_violation(enc.express(enc.random(rng)).body) is None
    res = run_evolution(cfg, 1, tmp_path / "run")
    champ = res.champion
    assert pouch_violation(champ.body) is None
    g = champ.extra["scores"]["generator"]
    assert g["task"] == "transport" and g["score"] == champ.provenance["fitness"]
    again = evaluate_designs("transport", [champ], WATER, seconds=cfg.seconds, settle=cfg.settle)[0]
    assert again.displacement == pytest.approx(g["score"], rel=1e-9, abs=1e-15)   # deterministic
    with pytest.raises(ConfigError, match="lattice"):
        make_encoding(replace(cfg, lattice=(3, 8, 8)))


def test_expulsion_surface_objective_and_manipulation_score(tmp_path):
    obj = (("displacement", "max"), ("age", "min"), ("surface_to_volume", "max"))
    cfg = replace(TINY, task="expulsion", phase_mode="cppn", objectives=obj)
    champ = run_evolution(cfg, 2, tmp_path / "exp").champion
    g = champ.extra["scores"]["generator"]
    assert g["task"] == "expulsion" and g["surface_to_volume"] > 0
    m = run_evolution(replace(TINY, task="manipulation"), 1, tmp_path / "man").champion
    assert m.extra["scores"]["generator"]["task"] == "manipulation"
    with pytest.raises(ConfigError, match="task"):
        run_evolution(replace(TINY, task="manipulation", algorithm="pgpe"), 1, tmp_path / "pg")


def test_collective_evaluation_of_one_champion():
    assert [d.id for d in collective_designs([BAR])] == ["bar422-wave"] * 5
    scores, doc, res = collective_evaluation([BAR], WATER, seconds=0.3, settle=0.1)
    assert len(doc["bodies"]) == 5 and scores["particles"] > 200 and scores["stable"]
    assert abs(scores["aggregation"]) < 0.05 and len(scores["bodies"]) == 5


def test_xenoloop_task_writes_scores_scenes_trajectories_figure(tmp_path):
    import csv

    from pipeline.sim.scene import load_scene
    design = ROOT / "examples/designs/bar422-wave.design.json"
    assert cli_main(["task", str(design), "--task", "manipulation", "--out", str(tmp_path / "m"),
                     "--seconds", "0.4", "--settle", "0.1", "--backend", "numpy"]) == 0
    rows = list(csv.DictReader((tmp_path / "m/manipulation.csv").open()))
    assert len(rows) == 1 and rows[0]["stable"] == "True" and float(rows[0]["score"]) >= 0
    sc = load_scene(tmp_path / "m" / rows[0]["scene"])
    assert [c.kind for c in sc.components] == ["body", "object"]
    npz = np.load(tmp_path / "m" / rows[0]["trajectory"])
    assert list(npz["ids"]) == ["bar422-wave", "object"] and npz["com"].shape[1] == 2
    assert (tmp_path / "m/manipulation.png").stat().st_size > 10_000
    assert cli_main(["task", str(design), "--task", "aggregation", "--out", str(tmp_path / "a"),
                     "--seconds", "0.3", "--settle", "0.1"]) == 0
    assert (tmp_path / "a/trajectories/collective.npz").exists() and (tmp_path / "a/aggregation.png").exists()


def test_recorded_object_path_has_frames():
    r = evaluate_designs("manipulation", [BAR], WATER, seconds=0.5, settle=0.1, record=20.0)[0]
    assert r.object_path is not None and len(r.object_path) >= 10
    assert np.allclose(r.object_path[-1], r.object_end)
