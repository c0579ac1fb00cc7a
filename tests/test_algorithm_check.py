"""Algorithm check (thesis S5.4, S5.5, Fig. S17): enumeration of a tiny
workspace; AFPO and PGPE (with and without restarts) on the same patterns
and budgets."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from stages.cli import main as cli_main
from pipeline.lattice import is_face_connected
from pipeline.algorithm_check import (PAPER, afpo_search, bootstrap_interval, enumerate_designs,
                                     pattern_phases, pgpe_search, run_check, step_values)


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


def rugged_table(shape=(2, 2, 2), pattern=1):
    bodies = enumerate_designs(shape)
    phase = pattern_phases(shape, pattern)
    scores = np.array([r.displacement for r in rugged_simulate(
        [type("D", (), {"body": b, "phase": phase})() for b in bodies], None)])
    return {b.tobytes(): float(x) for b, x in zip(bodies, scores)}, phase, scores


def test_afpo_finds_optimum_for_most_patterns_within_paper_budget(tmp_path):
    s = run_check((2, 2, 2), [1, 2, 3, 4, 5], 9129, tmp_path, simulate_fn=rugged_simulate)
    (w,) = s["workspaces"]
    assert w["n_designs"] == 5305 and w["paper"]["afpo"]["evaluations"] == 9129
    assert w["found"]["afpo"] >= 4
    for r in w["patterns"]:
        res = r["results"]["afpo"]
        if res["found"]:
            assert res["evaluations_needed"] <= 9129 and res["best_found"] == pytest.approx(r["optimum_score"])
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["workspaces"][0]["found"] == w["found"]
    assert (tmp_path / "algorithm_check.png").stat().st_size > 1000
    assert (tmp_path / "curves.csv").read_text().startswith("workspace,algorithm,pattern,evaluations,best,relative")


def test_all_algorithms_same_patterns_and_budget(tmp_path):
    s = run_check([(2, 2, 1), (1, 2, 2)], [1, 2, 3], 600, tmp_path, simulate_fn=rugged_simulate)
    assert s["algorithms"] == ["afpo", "pgpe", "pgpe-restart"] and len(s["workspaces"]) == 2
    for w in s["workspaces"]:
        assert [r["pattern"] for r in w["patterns"]] == [1, 2, 3]
        for r in w["patterns"]:
            for a, res in r["results"].items():
                assert res["best_found"] <= r["optimum_score"] + 1e-12
                assert res["found"] == (res["best_found"] >= r["optimum_score"] - 1e-12)
                if res["found"]:
                    assert res["evaluations_needed"] <= 600
    rows = (tmp_path / "table_s17.csv").read_text().splitlines()
    assert rows[0].startswith("workspace,algorithm,found,of,budget") and len(rows) == 1 + 2 * 3
    md = (tmp_path / "table_s17.md").read_text()
    assert md.count("\n") == 2 + 6 and "| 2x2x1 | pgpe-restart |" in md
    assert (tmp_path / "enumeration_2x2x1.npz").exists() and (tmp_path / "enumeration_1x2x2.npz").exists()


def test_paper_numbers_in_the_table(tmp_path):
    assert PAPER[(2, 2, 2)]["pgpe"][:2] == (2, 5) and PAPER[(2, 2, 2)]["pgpe-restart"][:2] == (4, 5)
    assert PAPER[(3, 2, 2)]["pgpe"][0] == 0 and PAPER[(3, 2, 2)]["pgpe-restart"][0] == 1
    assert PAPER[(3, 3, 2)]["pgpe"] == (0, 5, 140000)
    s = run_check((2, 2, 2), [1], 200, tmp_path, simulate_fn=rugged_simulate, algorithms=["pgpe"])
    md = (tmp_path / "table_s17.md").read_text()
    assert "| 2x2x2 | pgpe | " in md and "| 2/5 | 10000 |" in md
    assert s["workspaces"][0]["found"].keys() == {"pgpe"}


def test_pgpe_budget_and_restarts():
    table, phase, scores = rugged_table()
    unreachable = scores.max() * 10
    plain = pgpe_search(table, phase.shape, unreachable, 3000, seed=1)
    re = pgpe_search(table, phase.shape, unreachable, 3000, seed=1, restart_every=1000)
    assert not plain.found and plain.curve[-1][0] == 3000 and plain.restarts == 0
    assert not re.found and re.curve[-1][0] == 3000 and re.restarts == 2     # after 1000 and 2000
    # deterministic
    again = pgpe_search(table, phase.shape, unreachable, 3000, seed=1, restart_every=1000)
    assert again.curve == re.curve
    # the optimum is reachable: the search stops on it and says when
    res = pgpe_search(table, phase.shape, scores.max(), 20000, seed=1, restart_every=1000)
    assert res.found and res.best == pytest.approx(scores.max())
    assert res.curve[-2][0] < res.evaluations_needed <= res.curve[-1][0]


def test_pgpe_converges_prematurely_where_restarts_help():
    """S5.5: plain PGPE converges and keeps re-sampling a few designs;
    restarting every 1000 evaluations keeps exploring (distinct designs
    among 10,000 evaluations, optimum made unreachable)."""
    for p in (1, 2):
        table, phase, scores = rugged_table(pattern=p)
        plain = pgpe_search(table, phase.shape, scores.max() * 10, 10000, seed=1)
        re = pgpe_search(table, phase.shape, scores.max() * 10, 10000, seed=1, restart_every=1000)
        assert plain.distinct < 0.15 * 10000
        assert re.distinct > 3 * plain.distinct and re.restarts == 9


def test_bootstrap_interval_is_one_standard_error():
    v = np.random.default_rng(2).standard_normal((400, 3)) + np.array([0.0, 1.0, 5.0])
    mean, lo, hi = bootstrap_interval(v)
    se = v.std(axis=0, ddof=1) / np.sqrt(400)
    np.testing.assert_allclose(hi - lo, 2 * se, rtol=0.15)
    assert np.all(lo < mean) and np.all(mean < hi)
    m1, l1, h1 = bootstrap_interval(v[:1])
    np.testing.assert_array_equal(l1, m1)
    np.testing.assert_array_equal(step_values([(10, 0.5), (20, 1.0)], np.array([0, 10, 15, 20, 99])),
                                  [0, 0.5, 0.5, 1.0, 1.0])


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
    (w,) = json.loads((tmp_path / "summary.json").read_text())["workspaces"]
    assert w["n_designs"] == 59 and w["found"]["afpo"] == 2
    assert set(w["found"]) == {"afpo", "pgpe", "pgpe-restart"}
    assert all(r["optimum_score"] > 0 for r in w["patterns"])


@pytest.mark.slow
def test_full_scale_2x2x2_paper_budget(tmp_path):
    """S5.4-5.5 at paper settings (10 s evaluations): ~5e8 voxel-steps."""
    s = run_check((2, 2, 2), [1, 2, 3, 4, 5], 10000, tmp_path)
    found = s["workspaces"][0]["found"]
    # S5.4-5.5: AFPO solves (nearly) all; plain PGPE fewer (thesis 2/5); restarts help (4/5)
    assert found["afpo"] >= 4
    assert found["pgpe"] < found["afpo"] and found["pgpe-restart"] > found["pgpe"]


def test_cache_reuses_enumerated_scores(tmp_path):
    calls = []

    def counting(designs, env, seconds=None, settle=None):
        calls.append(len(designs))
        return rugged_simulate(designs, env)

    a = run_check((2, 2, 1), [1, 2], 300, tmp_path / "a", simulate_fn=counting, cache=tmp_path / "c")
    n = len(calls)
    b = run_check((2, 2, 1), [1, 2], 300, tmp_path / "b", simulate_fn=counting, cache=tmp_path / "c")
    assert n == 2 and len(calls) == n                       # nothing simulated the second time
    assert a["workspaces"][0]["patterns"] == b["workspaces"][0]["patterns"]
    run_check((2, 2, 1), [1], 300, tmp_path / "d", simulate_fn=counting, cache=tmp_path / "c", seconds=0.5)
    assert len(calls) == n + 1                              # other settings: simulated again
