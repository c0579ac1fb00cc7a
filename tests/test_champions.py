"""Gathering run champions (thesis S5.1 -> S7.1): pipeline.evolve.champions."""

from __future__ import annotations

import csv

import numpy as np

from pipeline.design import make_design
from pipeline.evolve.champions import CHAMPION_COLUMNS, gather_champions


def _run(tmp_path, name, cycle, run):
    body = np.ones((2, 2, 1), np.int8)
    body[0, 0, 0] = 2
    d = make_design(body, id=f"c{cycle}-r{run:03d}", provenance={"cycle": cycle, "run": run, "seed": run,
                                                                  "generation": 3, "fitness": 0.01 * run})
    folder = tmp_path / name
    folder.mkdir()
    d.save(folder / "champion.design.json")
    return folder


def test_each_champion_keeps_its_own_cycle_and_a_bad_run_is_reported(tmp_path):
    runs = [_run(tmp_path, "a", 2, 1), _run(tmp_path, "b", 1, 0), tmp_path / "missing"]
    out = tmp_path / "champions"
    assert gather_champions(runs, out, paper_seconds=0) == 1          # the missing run: exit status 1
    with open(out / "champions.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == CHAMPION_COLUMNS
    assert [(r["id"], r["cycle"], r["run"]) for r in rows] == [("c1-r000", "1", "0"), ("c2-r001", "2", "1")]
    assert sorted(p.name for p in (out / "designs").iterdir()) == ["c1-r000.design.json", "c2-r001.design.json"]
    assert gather_champions(runs[:2], tmp_path / "c3", cycle=3, paper_seconds=0) == 0
    with open(tmp_path / "c3" / "champions.csv") as f:
        assert {r["cycle"] for r in csv.DictReader(f)} == {"3"}   # --cycle overrides the provenance
