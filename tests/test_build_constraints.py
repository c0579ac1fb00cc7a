"""Build-aware evolution (S5.1 with the build filter's S7.2 conditionals as
constraints): the generator and the build filter judge with the same rules,
a build-constrained generator never hands on a design the filter rejects,
per-cycle seeds, warm starts and the config keys' errors."""

from __future__ import annotations

from dataclasses import dataclass, replace
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest

from pipeline.design import Design, load_design, make_design
from pipeline.encoding.genotype import CPPNEncoding, Validity
from pipeline.evolve import afpo
from pipeline.evolve.config import ConfigError, GeneratorConfig, generator_config, load_config
from pipeline.evolve.run import load_warm_start, make_encoding, make_params, run_evolution
from pipeline.filters.build_filter import (CONDITIONALS, BuildFilterConfig, check_conditionals, first_failed,
                                           judge)
from pipeline.lattice import largest_component
from pipeline.protocol.buildability import check_design, orient_for_layering

ROOT = Path(__file__).resolve().parents[1]
ALL = ("B1", "B2", "B3")
SUBSETS = [s for k in range(1, 4) for s in combinations(ALL, k)]


@dataclass
class FakeResult:
    displacement: float
    stable: bool = True
    error: str | None = None


def _fake_simulate(checked: list | None = None):
    """A fast stand-in for the simulator (rewards contractile cells with a
    positive phase); with ``checked``, it records every design it is asked
    to simulate, i.e. every design the generator scored as valid."""

    def sim(designs, env, seconds=None, settle=None):
        if checked is not None:
            checked.extend(designs)
        return [FakeResult(float((d.phase[d.body == 2] > 0).sum() + 0.01 * d.n_voxels)) for d in designs]

    return sim


CFG = replace(GeneratorConfig(), population=6, generations=3, checkpoint_every=10, seconds=0.5, settle=0.2,
              max_neutral_tries=300, build_constraints=ALL)


def _corpus() -> list[Design]:
    """Shipped designs, random CPPN designs and random polycubes: many pass
    B1-B3 and many fail each conditional."""
    designs = [load_design(p) for p in sorted((ROOT / "tests" / "data" / "voxelyze").glob("*.design.json"))]
    designs += [load_design(p) for p in sorted((ROOT / "examples" / "designs").glob("*.design.json"))]
    rng = np.random.default_rng(13)
    enc = CPPNEncoding(validity=Validity(min_fill=0.0, min_contractile=0))
    for i in range(120):
        designs.append(make_design(enc.express(enc.random(rng)).body, id=f"cppn{i}"))
    for i in range(200):
        shape = tuple(int(v) for v in rng.integers(2, 6, size=3))
        cells = rng.integers(0, 3, size=shape).astype(np.int8)
        cells[rng.random(shape) < 0.3] = 0
        if not (cells > 0).any():
            continue
        cells[~largest_component(cells > 0)] = 0
        designs.append(make_design(cells, id=f"poly{i}"))
    return designs


CORPUS = _corpus()


def test_corpus_covers_every_verdict():
    verdicts = [judge(d) for d in CORPUS]
    assert sum(v.passed for v in verdicts) >= 10
    for name in ALL:
        assert sum(name in v.failed for v in verdicts) >= 10, name


@pytest.mark.parametrize("names", SUBSETS, ids=["+".join(s) for s in SUBSETS])
def test_generator_validity_agrees_with_build_filter_on_corpus(names):
    """For every design of the corpus and every subset of B1-B3, the
    generator's validity rule says 'valid' exactly when the build filter
    passes the design on those conditionals."""
    cfg = BuildFilterConfig()
    validity = Validity(min_fill=0.0, min_contractile=0, build=names, build_rules=cfg)
    for d in CORPUS:
        v = judge(d, cfg)
        filter_ok = not (set(v.failed) & set(names))
        reason = validity.check(d.body)
        assert (reason is None) == filter_ok, (d.id, names, v.failed, reason)
        if reason is not None:   # and it names a conditional the filter failed
            assert reason.split(":")[0].split()[-1] in v.failed


def test_protocol_check_agrees_with_build_filter_on_corpus():
    """The protocol stage's own B1/B3 check is the build filter's (one home
    for the rules): same verdict on every design once it is oriented."""
    for d in CORPUS:
        v = judge(d)
        oriented, _, how = orient_for_layering(d)
        own = check_design(oriented, rotations_tried=how.startswith("no rotation"))
        assert set(own.failed) == set(v.failed) & {"B1", "B3"}, (d.id, own.failed, v.failed)


def test_thresholds_travel_with_the_rules():
    """A stricter B3 threshold in the build filter's config is the
    generator's too."""
    body = np.ones((4, 4, 4), np.int8)
    body[:, :, :1] = 2                                    # 75 % passive
    assert Validity(0.0, 0, ("B3",), BuildFilterConfig()).check(body) is None
    reason = Validity(0.0, 0, ("B3",), BuildFilterConfig(passive_threshold=0.8)).check(body)
    assert reason is not None and reason.startswith("build constraint B3")
    assert first_failed(body, ("B3",), BuildFilterConfig(passive_threshold=0.8)).name == "B3"
    assert [c.name for c in check_conditionals(body, ("B3", "B1"))] == ["B1", "B3"]
    with pytest.raises(ValueError, match="unknown build conditional"):
        first_failed(body, ("B4",))


@pytest.fixture(scope="module")
def constrained():
    """The encoding of a build-constrained generator and a few random
    individuals it drew (each redrawn until valid, S4.1)."""
    enc = make_encoding(CFG)
    rng = np.random.default_rng(2020)
    parents = [enc.random(rng) for _ in range(3)]
    assert all(enc.invalid_reason(enc.express(g)) is None for g in parents)
    return enc, parents


def _mutation_chain(enc, parent, seed, n=3):
    """(body, valid?) of a chain of n mutations from ``parent``."""
    rng = np.random.default_rng(seed)
    g, out = parent, []
    for _ in range(n):
        g = enc.mutate(g, rng)
        ph = enc.express(g)
        out.append((ph.body, enc.invalid_reason(ph) is None))
    return out


@pytest.mark.parametrize("seed", range(1, 41))
def test_build_constrained_variation_never_yields_a_rejected_design(constrained, seed):
    """Property over 40 seeds: every child a build-constrained generator's
    mutation (S4.1) accepts as valid -- the only ones it simulates -- passes
    the build filter, along a chain of mutations. (A child still invalid
    after max_neutral_tries is scored invalid and never simulated.)"""
    enc, parents = constrained
    for body, valid in _mutation_chain(enc, parents[seed % len(parents)], seed):
        if valid:
            v = judge(make_design(body, id=f"s{seed}"))
            assert v.passed, (seed, v.reason)


def test_build_constrained_variation_is_not_vacuous(constrained):
    """Most of those children are valid, and so were tested above."""
    enc, parents = constrained
    valid = [ok for seed in range(1, 11) for _, ok in _mutation_chain(enc, parents[seed % len(parents)], seed)]
    assert sum(valid) >= len(valid) // 2


@pytest.mark.parametrize("seed", range(1, 5))
def test_build_constrained_run_never_produces_a_rejected_design(seed, tmp_path):
    """The same over whole runs: every design a run simulates (it scored
    them valid) and its champion pass the build filter."""
    checked: list[Design] = []
    res = run_evolution(replace(CFG, base_seed=1000 * seed), 1, tmp_path, simulate_fn=_fake_simulate(checked))
    assert len(checked) >= CFG.population
    for d in checked + [res.champion]:
        v = judge(d)
        assert v.passed, (seed, d.id, v.reason)


def test_unconstrained_generator_does_produce_rejected_designs(tmp_path):
    """The property above is not vacuous: without build constraints the same
    runs simulate designs the build filter rejects."""
    checked: list[Design] = []
    for seed in range(1, 3):
        run_evolution(replace(CFG, base_seed=1000 * seed, build_constraints=()), 1, tmp_path / str(seed),
                      simulate_fn=_fake_simulate(checked))
    assert sum(not judge(d).passed for d in checked) > len(checked) // 2


def test_objective_mode_counts_failures_and_prefers_buildable_champions(tmp_path):
    cfg = replace(CFG, build_mode="objective", generations=4)
    params = make_params(cfg)
    assert [o.name for o in params.objectives][-1] == "build_failures"
    assert make_encoding(cfg).validity.build == ()          # not a validity rule in this mode
    checked: list[Design] = []
    res = run_evolution(cfg, 2, tmp_path, simulate_fn=_fake_simulate(checked))
    failures = [len(judge(d).failed) for d in checked]
    assert max(failures) > 0                                  # unbuildable designs are simulated
    best = res.state.best
    assert best.build_failures == len(judge(res.champion).failed)
    assert best.build_failures == min(failures)               # the champion fails the fewest
    assert res.champion.extra["scores"]["generator"]["build_failures"] == best.build_failures


def test_run_seeds_differ_per_cycle_and_follow_base_seed():
    assert afpo.run_seed(7) == 7                              # S5.1: seed = run number
    assert afpo.run_seed(7, base_seed=100) == 107
    c2 = {afpo.run_seed(r, 2) for r in range(1, 101)}
    assert len(c2) == 100 and not c2 & set(range(1, 101))
    assert afpo.run_seed(3, 2) != afpo.run_seed(3, 3)
    assert afpo.run_seed(3, 2) == afpo.run_seed(3, 2)


def test_cycle_two_run_differs_from_cycle_one(tmp_path):
    a = run_evolution(CFG, 1, tmp_path / "c1", simulate_fn=_fake_simulate())
    b = run_evolution(replace(CFG, cycle=2), 1, tmp_path / "c2", simulate_fn=_fake_simulate())
    again = run_evolution(CFG, 1, tmp_path / "c1b", simulate_fn=_fake_simulate())
    assert a.champion.provenance["seed"] == 1 and b.champion.provenance["seed"] != 1
    assert b.champion.id == "c2-r001" and b.champion.provenance["run"] == 1
    assert not np.array_equal(a.champion.body, b.champion.body)
    assert np.array_equal(a.champion.body, again.champion.body)      # determinism


def test_warm_start_opens_the_first_population(tmp_path):
    first = run_evolution(CFG, 1, tmp_path / "c1", simulate_fn=_fake_simulate())
    warm = load_warm_start([tmp_path / "c1"], CFG)      # a folder holding champion.design.json
    assert len(warm) == 1
    seen: list[Design] = []
    cfg2 = replace(CFG, cycle=2, warm_start=True, generations=0)
    run_evolution(cfg2, 1, tmp_path / "c2", simulate_fn=_fake_simulate(seen), warm_start=warm)
    assert any(np.array_equal(d.body, first.champion.body) for d in seen)
    cold: list[Design] = []
    run_evolution(replace(cfg2, warm_start=False), 1, tmp_path / "c2cold", simulate_fn=_fake_simulate(cold))
    assert not any(np.array_equal(d.body, first.champion.body) for d in cold)


def test_warm_start_champion_invalid_under_new_constraint_is_remutated(tmp_path):
    free = replace(CFG, build_constraints=())
    checked: list[Design] = []
    first = run_evolution(free, 3, tmp_path / "c1", simulate_fn=_fake_simulate())
    assert not judge(first.champion).passed               # the unconstrained champion is not buildable
    warm = load_warm_start([tmp_path / "c1" / "champion.design.json"], free)
    run_evolution(replace(CFG, cycle=2, warm_start=True, generations=0), 3, tmp_path / "c2",
                  simulate_fn=_fake_simulate(checked), warm_start=warm)
    assert all(judge(d).passed for d in checked)
    assert not any(np.array_equal(d.body, first.champion.body) for d in checked)


def test_warm_start_rejects_another_lattice(tmp_path):
    run_evolution(CFG, 1, tmp_path / "c1", simulate_fn=_fake_simulate())
    with pytest.raises(ConfigError, match="lattice"):
        load_warm_start([tmp_path / "c1"], replace(CFG, lattice=(6, 6, 5)))


# -- config ----------------------------------------------------------------------
def test_config_keys_and_defaults():
    assert GeneratorConfig().build_constraints == ()           # the thesis: unconstrained
    cfg = generator_config({"build_constraints": ["B3", "B1"], "base_seed": 5, "warm_start": True,
                            "build_mode": "objective", "build_filter": {"passive_threshold": 0.6,
                                                                        "select": 2, "fallback": "top"}})
    assert cfg.build_constraints == ("B1", "B3") and cfg.base_seed == 5 and cfg.warm_start
    assert cfg.build_filter.passive_threshold == 0.6 and cfg.build_mode == "objective"
    assert generator_config({"build_constraints": []}).build_constraints == ()


def test_workflow_config_hands_build_filter_thresholds_to_the_generator(tmp_path):
    p = tmp_path / "config.yaml"
    p.write_text("generator:\n  build_constraints: [B1, B2, B3]\nbuild_filter:\n  passive_threshold: 0.7\n"
                 "  select: 1\n")
    cfg = load_config(p)
    assert cfg.build_constraints == ALL and cfg.build_filter.passive_threshold == 0.7


@pytest.mark.parametrize("data,key,problem", [
    ({"build_constraints": ["B4"]}, "generator.build_constraints[0]", "must be one of"),
    ({"build_constraints": "B1"}, "generator.build_constraints", "must be a list"),
    ({"build_constraints": ["B1", "B1"]}, "generator.build_constraints", "repeat"),
    ({"build_mode": "penalty"}, "generator.build_mode", "must be one of"),
    ({"base_seed": -1}, "generator.base_seed", ">= 0"),
    ({"warm_start": "yes"}, "generator.warm_start", "true or false"),
    ({"build_filter": {"passive_treshold": 0.6}}, "generator.build_filter.passive_treshold", "unknown key"),
    ({"build_filter": {"passive_threshold": 1.5}}, "generator.build_filter", "passive_threshold"),
])
def test_bad_build_config_names_file_and_key(data, key, problem):
    with pytest.raises(ConfigError) as exc:
        generator_config(data, "config/config.yaml")
    assert "config/config.yaml" in str(exc.value) and f"key '{key}'" in str(exc.value)
    assert problem in str(exc.value)


def test_conditional_names_are_the_filters():
    assert CONDITIONALS == ALL


# -- cycle 2 learns from cycle 1 ---------------------------------------------------
def test_cycle2_with_shipped_lab_data_differs_and_logs_each_constraint(tmp_path, caplog):
    """Cycle 1's shipped lab data (lab_data/cycle1) and a build filter table
    in which every champion failed B3 (an unconstrained quick run) become
    constraints.yaml; cycle 2's generator reads it, names every constraint
    as applied / no change / not applied, and evolves something else than
    cycle 1 (its own seeds, and B3 as a build constraint)."""
    import json
    import logging

    import yaml

    from stages.cli import main

    bf = tmp_path / "build_filter.csv"
    bf.write_text("id,run,rank,B1,B2,B3,failed,reason,error\n"
                  + "".join(f"c1-r00{i},{i},{i},pass,pass,fail,B3,muscle,\n" for i in range(1, 5)))
    gen = {"population": 4, "generations": 1, "seconds": 0.2, "settle": 0.1, "max_neutral_tries": 50,
           "checkpoint_every": 1, "build_constraints": [], "phase_mode": "random"}
    cfg = {"environment": "water", "generator": gen,
           "build_filter": {"min_gap_um": 100.0, "body_length_um": 850.0, "passive_threshold": 0.5},
           "transfer": {"runs": 2, "seconds": 0.5, "pose_grid": {"step": 20}}}
    out = tmp_path / "transfer"
    assert main(["transfer", str(ROOT / "lab_data" / "cycle1"), "--designs", str(ROOT / "examples" / "designs"),
                 "--out", str(out), "--settings", json.dumps(cfg),
                 "--build-filter", str(bf)]) == 0
    cons = yaml.safe_load((out / "constraints.yaml").read_text())["constraints"]
    f1 = next(c for c in cons if c["rule"] == "F1")
    assert f1["value"] == ["B3"] and f1["status"] == "change" and "B3 failed by 4/4" in f1["evidence"]["detail"]
    report = (out / "report.md").read_text()
    for c in cons:
        if c.get("already_satisfied"):
            assert f"`{c['key']}: {c['value']}`" in report and "no change" in report

    runs = {}
    for cycle in (1, 2):
        args = ["evolve", "--seed", "1", "--cycle", str(cycle), "--out", str(tmp_path / f"c{cycle}"),
                "--settings", json.dumps(cfg)]
        if cycle == 2:
            args += ["--constraints", str(out / "constraints.yaml")]
        caplog.clear()
        with caplog.at_level(logging.INFO):
            assert main(args) == 0
        runs[cycle] = (load_design(tmp_path / f"c{cycle}" / "champion.design.json"), caplog.text)
    (d1, _), (d2, log2) = runs[1], runs[2]
    for c in cons:
        line = next((l for l in log2.splitlines() if f"constraint {c['id']} " in l), None)
        assert line is not None, (c["id"], log2)
        want = "no change" if c.get("already_satisfied") else (
            "applied" if c["key"].startswith(("generator.", "environment", "build_filter.")) else "not applied")
        assert line.rstrip().endswith(want) or f": {want}" in line, line
    assert "constraint build-aware-generator (generator.build_constraints = ['B3']): applied" in log2
    assert d2.provenance["seed"] != d1.provenance["seed"]
    assert not np.array_equal(d2.body, d1.body)
    assert judge(d2).b3.passed                       # cycle 2 evolved under B3


def test_workflow_warm_start_feeds_cycle1_champions_to_cycle2_runs(tmp_path, snakemake):
    """generator.warm_start: cycle 2's runs take cycle 1's champions folder
    as an input and pass it as --warm-start; cycle 1's runs take nothing;
    every run gets the build filter's thresholds."""
    import yaml

    champs = tmp_path / "results/cycle1/champions/designs"       # cycle 1 as it ended
    champs.mkdir(parents=True)
    (champs.parent / "champions.csv").write_text("id\n")
    cons = tmp_path / "results/cycle1/transfer/constraints.yaml"
    cons.parent.mkdir(parents=True)
    cons.write_text(yaml.safe_dump({"format": "xenoloop.constraints/1", "cycle": 1, "constraints": []}))
    shells = []
    for cycle in (1, 2):          # one dry run per cycle: cycle 1's runs would renew the champions
        targets = [f"results/cycle{cycle}/generator/run{r}/champion.design.json" for r in (1, 2)]
        p = snakemake("-n", "-p", "--config", "cycles=2", "generator={runs: 2, warm_start: true}",
                      targets=targets, timeout=170)
        out = p.stdout + p.stderr
        assert p.returncode == 0, out[-3000:]
        shells += [l for l in out.splitlines() if "xenoloop evolve " in l]
    c1 = [l for l in shells if "--cycle 1 " in l]
    c2 = [l for l in shells if "--cycle 2 " in l]
    assert len(c1) == 2 and len(c2) == 2, shells
    assert all("--warm-start" not in l for l in c1)
    assert all("--warm-start results/cycle1/champions/designs" in l for l in c2)
    assert all("--constraints results/cycle1/transfer/constraints.yaml" in l for l in c2)
    assert all('"build_filter": {' in l and '"passive_threshold": 0.5' in l for l in shells)


# -- the end-of-run summary ----------------------------------------------------------
def _cycle_files(ws, cycle, failed, selected):
    c = ws / f"cycle{cycle}"
    (c / "champions").mkdir(parents=True)
    (c / "build_filter").mkdir(parents=True)
    (c / "champions" / "champions.csv").write_text(
        "id,fitness,eval_seconds,displacement_eval,paper_seconds,displacement_paper\n"
        + "".join(f"c{cycle}-r00{i},0.03,2.0,0.03{i},10.0,0.1{i}\n" for i in range(1, len(failed) + 1)))
    rows = "".join(f"c{cycle}-r00{i},{i},{i},\"{f}\",{s},\n" for i, (f, s) in enumerate(zip(failed, selected), 1))
    (c / "build_filter" / "build_filter.csv").write_text("id,run,rank,failed,selected,error\n" + rows)
    return c


def test_summary_says_what_was_selected_or_why_not(tmp_path):
    from pipeline.cycle_summary import summarize

    c1 = _cycle_files(tmp_path, 1, ["", "B3", "B1, B3"], ["yes", "", ""])
    (c1 / "protocols" / "c1-r001").mkdir(parents=True)
    (c1 / "protocols" / "c1-r001" / "protocol.pdf").write_bytes(b"%PDF")
    _cycle_files(tmp_path, 2, ["B3", "B3"], ["fallback", ""])
    _cycle_files(tmp_path, 3, ["B2", "B3"], ["", ""])
    text = summarize(tmp_path)
    one, two, three = text.split("cycle 2:")[0], text.split("cycle 2:")[1].split("cycle 3:")[0], text.split("cycle 3:")[1]
    assert "1 of 3 pass B1-B3 (B1 failed by 1, B3 failed by 2)" in one
    assert "selected for build: c1-r001 (robustness rank 1, 31.0 mm in 2.0 s / 110.0 mm in 10 s)" in one
    assert "protocol.pdf" in one
    assert "0 of 2 pass" in two and "FALLBACK, protocol stamped NOT BUILDABLE (B3 failed)" in two
    assert "nothing selected: no champion passes B1-B3" in three
    assert summarize(tmp_path / "none").startswith("xenoloop summary: no cycle results")
