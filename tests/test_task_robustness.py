"""The filters of an S10 task cycle score the task, not locomotion (thesis
S7.1, S10): the robustness filter ranks a manipulation cycle's champions by
the object's displacement, a locomotion cycle's by their own; the champions'
re-simulation of a scene task is in its scene; ``generator.task_seconds``
sets the replay's time (null: the thesis's).

Two hand-made designs on the 4x2x2 travelling-wave bar: the *runner* crawls
away from the manipulation object (-x) and is the faster at locomotion; the
*pusher* is the same bar mirrored, crawls towards the object (+x) and pushes
it. sigma = 0 keeps the noisy copies equal to the designs (the noise itself
is tests/test_robustness.py's), so only the score decides."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from pipeline.design import load_design, make_design
from pipeline.evolve.config import GeneratorConfig, generator_keys
from pipeline.filters.robustness import RobustnessConfig, evaluate_robustness
from pipeline.sim import load_environment
from pipeline.tasks.evaluate import PAPER_SECONDS, TaskSimulator, scored_task, simulator_for, task_seconds

from stages.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[1]
BAR = load_design(ROOT / "examples/designs/bar422-wave.design.json")
WATER = load_environment("water")
SECONDS, SETTLE = 3.0, 0.2     # the pusher reaches the object (1 cell away) after about 2 s


def _pair():
    runner = make_design(BAR.body.copy(), BAR.phase.copy(), id="runner")
    pusher = make_design(BAR.body[::-1].copy(), BAR.phase[::-1].copy(), id="pusher")
    return runner, pusher


def test_scored_task_and_its_simulator():
    from pipeline.sim import simulate
    assert [scored_task(t) for t in ("locomotion", "manipulation", "transport", "expulsion", "aggregation")] == \
        ["locomotion", "manipulation", "transport", "expulsion", "locomotion"]   # S10.4 evolves for locomotion
    assert simulator_for("aggregation") is simulate and simulator_for("locomotion") is simulate
    assert isinstance(simulator_for("transport"), TaskSimulator) and simulator_for("transport").task == "transport"
    assert task_seconds("manipulation") == PAPER_SECONDS["manipulation"] == 30.0 and task_seconds("expulsion", 2) == 2.0
    with pytest.raises(ValueError, match="task must be one of"):
        scored_task("juggling")


def test_robustness_ranks_by_the_task_score():
    runner, pusher = _pair()
    cfg = RobustnessConfig(copies=2, sigma=0.0)
    loco = {s.id: s for s in evaluate_robustness([runner, pusher], cfg, WATER, seconds=SECONDS, settle=SETTLE)}
    assert loco["runner"].rank == 1 and loco["runner"].median > 1.05 * loco["pusher"].median > 0
    manip = {s.id: s for s in evaluate_robustness([runner, pusher], cfg, WATER, seconds=SECONDS, settle=SETTLE,
                                                  simulate_fn=simulator_for("manipulation"))}
    assert manip["pusher"].rank == 1 and manip["pusher"].median > 0.005       # > 5 mm of object displacement
    assert manip["runner"].median < 1e-4                                     # it never touches the object
    assert all(manip["pusher"].stable) and manip["pusher"].noise_free_stable


def _designs(tmp_path: Path) -> Path:
    d = tmp_path / "designs"
    d.mkdir()
    for x in _pair():
        x.save(d / f"{x.id}.design.json")
    return d


def test_robustness_stage_reads_generator_task(tmp_path):
    """The workflow's document: the generator section rides along (its other
    keys are ignored), ``task`` picks the score; the table says which."""
    designs = _designs(tmp_path)
    doc = {"environment": "water", "robustness": {"copies": 2, "sigma": 0.0, "seconds": SECONDS, "settle": SETTLE},
           "generator": {"task": "manipulation", "generations": 6, "population": 6, "seconds": 2.0,
                         "lattice": [8, 8, 7]}}
    out = tmp_path / "m" / "robustness.csv"
    assert cli_main(["robustness", str(designs), "--out", str(out), "--settings", json.dumps(doc),
                     "--backend", "numpy"]) == 0
    rows = list(csv.DictReader(out.open()))
    assert [r["id"] for r in rows] == ["pusher", "runner"] and {r["task"] for r in rows} == {"manipulation"}
    assert float(rows[0]["seconds"]) == SECONDS
    # aggregation evolves for locomotion (S10.4): ranked by displacement, the runner first
    doc["generator"]["task"] = "aggregation"
    out = tmp_path / "a" / "robustness.csv"
    assert cli_main(["robustness", str(designs), "--out", str(out), "--settings", json.dumps(doc),
                     "--backend", "numpy"]) == 0
    rows = list(csv.DictReader(out.open()))
    assert [r["id"] for r in rows] == ["runner", "pusher"] and {r["task"] for r in rows} == {"locomotion"}


def test_task_seconds_key():
    assert GeneratorConfig().task_seconds is None
    assert "task_seconds" not in GeneratorConfig(task_seconds=5.0).fingerprint()   # read after evolution
    shared, ignore = generator_keys("task")
    assert list(shared) == ["generator.task"] and "generator.seconds" in ignore and "generator.task" not in ignore
    with pytest.raises(KeyError):
        generator_keys("tsak")
    assert math.isclose(task_seconds("aggregation"), 10.0)


def test_champions_of_a_scene_task_are_resimulated_in_its_scene(tmp_path):
    """``xenoloop champions`` under ``generator.task: manipulation``: the
    re-simulation is the object's displacement in the manipulation scene
    (the pusher moves it, the runner does not), over ``task_seconds``; under
    locomotion both are their own displacement over the environment's 10 s."""
    from pipeline.cycle_summary import _champion_text

    runs = []
    for d in _pair():
        run = tmp_path / d.id
        run.mkdir()
        d.save(run / "champion.design.json")
        runs.append(str(run))
    doc = {"environment": "water", "generator": {"task": "manipulation", "task_seconds": SECONDS, "seconds": 2.0}}
    for task, out in (("manipulation", tmp_path / "m"), ("locomotion", tmp_path / "l")):
        doc["generator"]["task"] = task
        assert cli_main(["champions", *runs, "--out", str(out), "--settings", json.dumps(doc),
                         "--backend", "numpy"]) == 0
    m = {r["id"]: r for r in csv.DictReader((tmp_path / "m/champions.csv").open())}
    loco = {r["id"]: r for r in csv.DictReader((tmp_path / "l/champions.csv").open())}
    assert {r["task"] for r in m.values()} == {"manipulation"} and {r["task"] for r in loco.values()} == {"locomotion"}
    assert float(m["pusher"]["paper_seconds"]) == SECONDS and float(loco["pusher"]["paper_seconds"]) == 10.0
    assert float(m["pusher"]["displacement_paper"]) > 0.005 > float(m["runner"]["displacement_paper"])
    assert min(float(loco[k]["displacement_paper"]) for k in loco) > 0.05   # both crawl 20 cm in 10 s
    assert _champion_text(m["pusher"]).endswith("of manipulation object displacement")
    assert "manipulation" not in _champion_text(loco["pusher"])
