"""Robustness filter (thesis S7.1): phase noise on contractile voxels, one
simulator batch, ranking by the median noisy displacement."""

import csv
import math
from types import SimpleNamespace

import numpy as np
import pytest

from stages.cli import main as cli
from pipeline.design import CONTRACTILE as C, PASSIVE as P, make_design
from pipeline.filters.robustness import (RobustnessConfig, evaluate_robustness, noisy_copies,
                                         noisy_phase, parse_sigma)

HALF_PI = math.pi / 2
SHORT = {"seconds": 0.4, "settle": 0.1}  # keep simulations tiny


def mixed_design(id="mixed", seed=0, shape=(4, 3, 2)):
    """Passive and contractile cells plus empty ones, phases set everywhere."""
    rng = np.random.default_rng(seed)
    body = np.full(shape, P, np.int8)
    body[1:3, :, 0] = C
    body[0, 0, 1] = 0
    body[-1, -1, -1] = C
    phase = rng.uniform(-HALF_PI, HALF_PI, shape)
    return make_design(body, phase, id=id)


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# ---------------------------------------------------------------- sigma
@pytest.mark.parametrize("text,value", [("0.4pi", 0.4 * math.pi), ("0.4*pi", 0.4 * math.pi),
                                        ("0.4π", 0.4 * math.pi), ("pi/4", math.pi / 4),
                                        ("1.25", 1.25), (0.5, 0.5), ("0", 0.0), ("pi", math.pi)])
def test_parse_sigma(text, value):
    assert parse_sigma(text) == pytest.approx(value)


@pytest.mark.parametrize("bad", ["-0.4pi", "two", "pi*2", "nan"])
def test_parse_sigma_rejects(bad):
    with pytest.raises(ValueError):
        parse_sigma(bad)


# ---------------------------------------------------------------- noise
def test_noise_touches_only_contractile_cells():
    d = mixed_design()
    cfg = RobustnessConfig(copies=5)
    for copy in noisy_copies(d, cfg):
        changed = copy.phase != d.phase
        assert not (changed & (d.body != C)).any()      # passive and empty untouched
        assert changed[d.body == C].all()                # every muscle cell perturbed
        np.testing.assert_array_equal(copy.body, d.body)


def test_noise_rule_is_seed_k_over_the_whole_lattice():
    """Documented rule: copy k adds sigma * default_rng(k).standard_normal(
    body.shape) to the contractile cells, then clips to [-pi/2, pi/2]."""
    d = mixed_design()
    cfg = RobustnessConfig(copies=3, sigma=0.4 * math.pi)
    for k, copy in zip((1, 2, 3), noisy_copies(d, cfg)):
        assert copy.id == f"mixed+noise{k:02d}"
        expect = np.clip(d.phase + 0.4 * math.pi * np.random.default_rng(k).standard_normal(d.body.shape),
                         -HALF_PI, HALF_PI)
        m = d.body == C
        np.testing.assert_array_equal(copy.phase[m], expect[m])


def test_noise_is_deterministic_and_independent_of_other_designs():
    a, b = mixed_design("a", 0), mixed_design("b", 1)
    cfg = RobustnessConfig(copies=4)
    first = [c.phase for c in noisy_copies(a, cfg)]
    noisy_copies(b, cfg)  # drawing for another design changes nothing
    again = [c.phase for c in noisy_copies(a, cfg)]
    for x, y in zip(first, again):
        np.testing.assert_array_equal(x, y)
    # common mode: same lattice -> same noise field in copy k (common random numbers)
    na = noisy_phase(a, 2, RobustnessConfig(clip=False)) - a.phase
    nb = noisy_phase(b, 2, RobustnessConfig(clip=False)) - b.phase
    m = a.body == C
    np.testing.assert_allclose(na[m], nb[m], rtol=0, atol=1e-12)
    # design mode: the id enters the seed
    da = noisy_phase(a, 2, RobustnessConfig(clip=False, seed_mode="design")) - a.phase
    db = noisy_phase(b, 2, RobustnessConfig(clip=False, seed_mode="design")) - b.phase
    assert not np.allclose(da[m], db[m])
    np.testing.assert_array_equal(
        da, noisy_phase(a, 2, RobustnessConfig(clip=False, seed_mode="design")) - a.phase)


def test_noise_is_clipped_to_the_phase_range():
    d = mixed_design()
    copies = noisy_copies(d, RobustnessConfig(copies=6, sigma=10.0))
    ph = np.concatenate([c.phase[d.body == C] for c in copies])
    assert ph.min() == -HALF_PI and ph.max() == HALF_PI  # big noise piles up at the bounds
    free = noisy_copies(d, RobustnessConfig(copies=6, sigma=10.0, clip=False))
    assert np.abs(np.concatenate([c.phase[d.body == C] for c in free])).max() > HALF_PI


def test_out_of_range_phases_are_not_forced_into_range():
    d = mixed_design()
    m = d.body == C
    ph = d.phase.copy()
    ph[m] = np.linspace(2.0, 4.5, m.sum())  # a travelling wave beyond +pi/2
    d = d.with_phase(ph)
    (same,) = noisy_copies(d, RobustnessConfig(copies=1, sigma=0.0))
    np.testing.assert_array_equal(same.phase, d.phase)
    noisy = np.stack([c.phase[m] for c in noisy_copies(d, RobustnessConfig(copies=20, sigma=1.0))])
    assert (noisy <= ph[m] + 1e-15).all() and noisy.min() >= -HALF_PI  # never further out
    assert (noisy < ph[m]).mean() > 0.3  # negative draws still move them


def test_noise_statistics_match_sigma():
    body = np.full((8, 8, 7), C, np.int8)
    d = make_design(body, np.zeros(body.shape))
    noise = noisy_phase(d, 1, RobustnessConfig(sigma=0.1, clip=False))
    assert noise.std() == pytest.approx(0.1, rel=0.1)
    assert abs(noise.mean()) < 0.02


# ---------------------------------------------------------------- batching and ranking (fake sim)
def _fake_sim(table):
    calls = []

    def sim(designs, env, seconds=None, settle=None):
        calls.append([d.id for d in designs])
        return [SimResult(d.id) for d in designs]

    def SimResult(did):  # noqa: N802
        base, _, tag = did.partition("+")
        disp, stable = table[base](tag)
        return SimpleNamespace(id=did, displacement=disp, stable=stable)

    return sim, calls


def test_all_copies_of_all_designs_go_in_one_batch():
    sim, calls = _fake_sim({"a": lambda t: (1.0, True), "b": lambda t: (2.0, True)})
    evaluate_robustness([mixed_design("a"), mixed_design("b")], RobustnessConfig(copies=3),
                        simulate_fn=sim)
    assert calls == [["a+nominal", "a+noise01", "a+noise02", "a+noise03",
                      "b+nominal", "b+noise01", "b+noise02", "b+noise03"]]


def test_rank_follows_median_not_mean_and_unstable_copies_score_zero():
    seq = {  # copy -> displacement
        "steady": {"noise01": 0.5, "noise02": 0.5, "noise03": 0.5, "nominal": 0.1},
        "lucky": {"noise01": 0.1, "noise02": 0.1, "noise03": 9.0, "nominal": 5.0},  # mean 3.07, median 0.1
        "broken": {"noise01": 7.0, "noise02": 7.0, "noise03": 7.0, "nominal": 7.0},
    }
    table = {k: (lambda t, k=k, v=v: (v[t], k != "broken" or t == "nominal")) for k, v in seq.items()}
    sim, _ = _fake_sim(table)
    scores = evaluate_robustness([mixed_design("lucky"), mixed_design("steady"), mixed_design("broken")],
                                 RobustnessConfig(copies=3), simulate_fn=sim)
    by = {s.id: s for s in scores}
    assert by["steady"].rank == 1 and by["lucky"].rank == 2 and by["broken"].rank == 3
    assert by["lucky"].median == pytest.approx(0.1) and by["lucky"].mean == pytest.approx(9.2 / 3)
    assert by["lucky"].std == pytest.approx(np.std([0.1, 0.1, 9.0], ddof=1))
    assert by["lucky"].min == pytest.approx(0.1) and by["lucky"].noise_free == 5.0
    assert by["broken"].scores == [0.0, 0.0, 0.0] and by["broken"].stable_copies == 0
    assert by["broken"].noise_free == 7.0


def test_median_ties_are_broken_by_mean_then_noise_free():
    table = {"x": lambda t: ({"noise01": 1.0, "noise02": 1.0, "noise03": 2.0}.get(t, 0.0), True),
             "y": lambda t: ({"noise01": 0.0, "noise02": 1.0, "noise03": 5.0}.get(t, 0.0), True)}
    sim, _ = _fake_sim(table)
    s = evaluate_robustness([mixed_design("x"), mixed_design("y")], RobustnessConfig(copies=3),
                            simulate_fn=sim)
    assert [v.rank for v in s] == [2, 1]  # equal medians; y has the larger mean


# ---------------------------------------------------------------- with the simulator
def test_sigma_zero_copies_equal_the_noise_free_score():
    d = mixed_design()
    (s,) = evaluate_robustness([d], RobustnessConfig(copies=3, sigma=0.0), "water", **SHORT)
    assert s.noise_free > 0
    assert s.scores == [s.noise_free] * 3 and s.std == 0.0


def test_scores_do_not_depend_on_batch_order():
    a, b = mixed_design("a", 0), mixed_design("b", 1, shape=(3, 3, 2))
    cfg = RobustnessConfig(copies=2)
    ab = evaluate_robustness([a, b], cfg, "water", **SHORT)
    ba = evaluate_robustness([b, a], cfg, "water", **SHORT)
    assert ab[0].scores == pytest.approx(ba[1].scores, rel=1e-9, abs=1e-15)
    assert ab[0].noise_free == pytest.approx(ba[1].noise_free, rel=1e-9, abs=1e-15)


def test_stage_ranks_by_median_and_reports_bad_files(tmp_path):
    active = mixed_design("active")
    passive = make_design(np.full((4, 3, 2), P, np.int8), id="passive", provenance={"run": 4})
    files = [passive.save(tmp_path / "passive.design.json"),
             tmp_path / "nope.design.json",
             active.save(tmp_path / "active.design.json")]
    out = tmp_path / "rob" / "robustness.csv"
    rc = cli(["robustness", *map(str, files), "--out", str(out), "--copies", "3", "--sigma", "0.4pi",
              "--seconds", str(SHORT["seconds"]), "--settle", str(SHORT["settle"])])
    assert rc == 0
    rows = read_csv(out)
    assert [r["id"] for r in rows] == ["active", "passive", "nope"]
    assert [r["rank"] for r in rows] == ["1", "2", ""]
    assert "no such file" in rows[2]["error"] and rows[2]["median"] == ""
    assert rows[1]["run"] == "4" and rows[0]["sigma"] == repr(0.4 * math.pi)
    meds = [float(r["median"]) for r in rows[:2]]
    assert meds[0] > meds[1]  # muscle moves; a passive body only settles
    copies = read_csv(tmp_path / "rob" / "robustness_copies.csv")
    act = [float(c["displacement"]) for c in copies if c["id"] == "active"]
    assert [c["seed"] for c in copies if c["id"] == "active"] == ["1", "2", "3"]
    assert float(rows[0]["median"]) == pytest.approx(np.median(act))
    assert float(rows[0]["min"]) == pytest.approx(min(act))
    assert int(rows[0]["stable_copies"]) == 3
    assert (tmp_path / "rob" / "robustness.png").stat().st_size > 1000
