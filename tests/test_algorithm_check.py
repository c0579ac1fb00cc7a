"""Algorithm check (thesis S5.4, Fig. S17A): enumeration of a tiny
workspace, and AFPO finding the enumerated optimum."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from pipeline.cli import main as cli_main
from pipeline.lattice import is_face_connected
from stages.algorithm_check import afpo_search, enumerate_designs, pattern_phases, run_check


@dataclass
class R:
    displacement: float
    stable: bool = True


def rugged_simulate(designs, env, seconds=None, settle=None):
    """Deterministic, non-separable stand-in for the simulator: contractile
    cells pay off by phase, pairs of adjacent contractile cells interact."""
    out = []
    for d in designs:
        con = d.body == 2
        s = np.sin(3 * d.phase[con]).sum() + 0.2 * (d.body == 1).sum()
        s += 0.7 * (con[1:] & con[:-1]).sum() - 0.5 * (con[:, 1:] & con[:, :-1]).sum()
        out.append(R(float(np.exp(0.3 * s))))
    return out


def test_enumeration_counts():
    d = enumerate_designs((2, 2, 2))
    assert d.shape[1:] == (2, 2, 2)
    keys = {b.tobytes() for b in d}
    assert len(keys) == len(d) == 5305                   # distinct designs with a contractile voxel
    assert all(is_face_connected(b > 0) and (b == 2).any() for b in d)
    # 1x1x2: bodies 00..22 -> designs with a contractile voxel: 2., .2, 21, 12, 22, (2 and 0 split) ...
    small = enumerate_designs((1, 1, 2))
    assert len(small) == 5                                # [2,0] [0,2] [2,1] [1,2] [2,2]


def test_pattern_is_seeded_uniform():
    a = pattern_phases((2, 2, 2), 1)
    np.testing.assert_array_equal(a, pattern_phases((2, 2, 2), 1))
    assert not np.array_equal(a, pattern_phases((2, 2, 2), 2))
    assert np.abs(a).max() <= math.pi / 2


def test_afpo_finds_optimum_for_most_patterns_within_paper_budget(tmp_path):
    s = run_check((2, 2, 2), [1, 2, 3, 4, 5], 9129, tmp_path, simulate_fn=rugged_simulate)
    assert s["n_designs"] == 5305 and s["paper_evaluations"] == 9129
    assert s["found"] >= 4
    for r in s["patterns"]:
        if r["found"]:
            assert r["evaluations_needed"] <= 9129 and r["best_found"] == pytest.approx(r["optimum_score"])
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["found"] == s["found"]
    assert (tmp_path / "algorithm_check.png").stat().st_size > 1000
    assert (tmp_path / "curves.csv").read_text().startswith("pattern,evaluations,best,relative")


def test_budget_is_respected():
    bodies = enumerate_designs((2, 2, 2))
    phase = pattern_phases((2, 2, 2), 1)
    scores = np.array([r.displacement for r in rugged_simulate(
        [type("D", (), {"body": b, "phase": phase})() for b in bodies], None)])
    table = {b.tobytes(): float(s) for b, s in zip(bodies, scores)}
    res = afpo_search(table, phase, optimum=scores.max() * 10, budget=300, seed=1)   # unreachable optimum
    assert not res.found and res.curve[-1][0] == 300


def test_cli_real_simulator_tiny_workspace(tmp_path):
    # 2x2x1: 81 bodies, 59 designs; every pattern's optimum is found quickly
    rc = cli_main(["algorithm-check", "--workspace", "2", "2", "1", "--patterns", "1", "2",
                   "--seconds", "0.5", "--settle", "0.2", "--budget", "3000", "--out", str(tmp_path)])
    assert rc == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["n_designs"] == 59 and s["found"] == 2
    assert all(r["optimum_score"] > 0 for r in s["patterns"])


@pytest.mark.slow
def test_full_scale_2x2x2_paper_budget(tmp_path):
    """S5.4 at paper settings (10 s evaluations): ~5e8 voxel-steps."""
    s = run_check((2, 2, 2), [1, 2, 3, 4, 5], 9129, tmp_path)
    assert s["found"] >= 4
