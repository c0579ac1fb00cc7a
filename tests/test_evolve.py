"""One evolutionary run (S5.1): resume after a kill, extension to more
generations, outputs, config errors, constraints, champions table."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from stages.cli import main as cli_main
from pipeline.design import load_design
from pipeline.encoding.genotype import genotype_from_dict
from pipeline.evolve.config import (ConfigError, GeneratorConfig, apply_constraints,
                                    generator_config, load_config)
from pipeline.evolve.history import TIMING_COLUMNS
from pipeline.evolve.run import run_evolution

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class FakeResult:
    displacement: float
    stable: bool = True
    error: str | None = None


def fake_simulate(designs, env, seconds=None, settle=None):
    """Deterministic stand-in for the simulator: rewards contractile cells
    whose phase is positive and cells high up; fast, so AFPO logic is tested
    on its own."""
    out = []
    for d in designs:
        con = d.body == 2
        z = np.indices(d.body.shape)[2]
        out.append(FakeResult(float((d.phase[con] > 0).sum() + 0.01 * (z * (d.body > 0)).sum())))
    return out


CFG = replace(GeneratorConfig(), population=5, generations=5, checkpoint_every=2, seconds=0.5, settle=0.2,
              max_neutral_tries=200)


def _strip(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def _read_csv(p):
    with open(p) as fh:
        return _strip(list(csv.DictReader(fh)))


def test_resume_after_kill_equals_uninterrupted(tmp_path):
    full = run_evolution(CFG, 3, tmp_path / "full", simulate_fn=fake_simulate)
    # "kill" after generation 3 (last checkpoint at 2), then start again
    part = run_evolution(CFG, 3, tmp_path / "part", simulate_fn=fake_simulate, stop_after=3)
    assert part.champion is None and not (tmp_path / "part" / "champion.design.json").exists()
    again = run_evolution(CFG, 3, tmp_path / "part", simulate_fn=fake_simulate)
    assert again.resumed_from == 2
    a = json.loads((tmp_path / "full" / "champion.design.json").read_text())
    b = json.loads((tmp_path / "part" / "champion.design.json").read_text())
    assert a == b
    assert _read_csv(tmp_path / "full" / "history.csv") == _read_csv(tmp_path / "part" / "history.csv")


def test_extension_equals_run_from_start(tmp_path):
    short = replace(CFG, generations=3)
    run_evolution(short, 4, tmp_path / "ext", simulate_fn=fake_simulate)
    ext = run_evolution(CFG, 4, tmp_path / "ext", simulate_fn=fake_simulate)
    assert ext.resumed_from == 3
    run_evolution(CFG, 4, tmp_path / "ref", simulate_fn=fake_simulate)
    assert (json.loads((tmp_path / "ext" / "champion.design.json").read_text())
            == json.loads((tmp_path / "ref" / "champion.design.json").read_text()))
    assert _read_csv(tmp_path / "ext" / "history.csv") == _read_csv(tmp_path / "ref" / "history.csv")
    # a finished run asked for fewer generations refuses rather than lies
    with pytest.raises(ConfigError, match="beyond --generations"):
        run_evolution(replace(CFG, generations=2), 4, tmp_path / "ext", simulate_fn=fake_simulate)


def test_checkpoint_of_other_config_is_refused(tmp_path):
    run_evolution(replace(CFG, generations=2), 5, tmp_path / "r", simulate_fn=fake_simulate)
    with pytest.raises(ConfigError, match="config.population"):
        run_evolution(replace(CFG, population=7), 5, tmp_path / "r", simulate_fn=fake_simulate)
    with pytest.raises(ConfigError, match="seed"):
        run_evolution(CFG, 6, tmp_path / "r", simulate_fn=fake_simulate)


def test_champion_and_history_contents(tmp_path):
    res = run_evolution(CFG, 7, tmp_path / "r", simulate_fn=fake_simulate)
    d = load_design(tmp_path / "r" / "champion.design.json")
    assert d.id == "c1-r007"
    p = d.provenance
    assert (p["cycle"], p["run"], p["seed"]) == (1, 7, 7) and p["config"]["population"] == 5
    rows = list(csv.DictReader(open(tmp_path / "r" / "history.csv")))
    assert [int(r["generation"]) for r in rows] == list(range(6))
    champ = [float(r["champion_performance"]) for r in rows]
    assert champ == sorted(champ) and p["fitness"] == pytest.approx(champ[-1])
    assert int(rows[0]["evaluations_generation"]) <= 5 and int(rows[1]["evaluations_generation"]) <= 6
    assert all(sum(int(s) for s in r["front_sizes"].split(";")) == (5 if r["generation"] == "0" else 11)
               for r in rows)
    # the genome in the design re-expresses the champion exactly
    enc, g = genotype_from_dict(d.extra["genome"])
    ph = enc.express(g)
    np.testing.assert_array_equal(ph.body, d.body)
    np.testing.assert_array_equal(ph.phase, d.phase)
    assert fake_simulate([d], None)[0].displacement == pytest.approx(p["fitness"])
    assert (tmp_path / "r" / "fitness.png").stat().st_size > 1000


def test_invalid_designs_are_not_simulated(tmp_path):
    seen = []

    def spy(designs, env, seconds=None, settle=None):
        seen.extend(designs)
        return fake_simulate(designs, env)

    cfg = replace(CFG, generations=1, min_fill=0.6)
    run_evolution(cfg, 8, tmp_path / "r", simulate_fn=spy)
    assert seen and all(d.n_voxels >= 0.6 * 448 and d.n_contractile >= 1 for d in seen)


# -- configuration -----------------------------------------------------------
@pytest.mark.parametrize("data,key", [
    ({"population": 1}, "generator.population"),
    ({"population": "fifty"}, "generator.population"),
    ({"generations": -1}, "generator.generations"),
    ({"min_fill": 1.5}, "generator.min_fill"),
    ({"phase_mode": "sine"}, "generator.phase_mode"),
    ({"objectives": [{"name": "displacement", "sense": "up"}]}, "generator.objectives[0].sense"),
    ({"objectives": [{"name": "age", "sense": "min"}]}, "generator.objectives"),
    ({"objectives": [{"name": "speed", "sense": "max"}]}, "generator.objectives[0].name"),
    ({"lattice": [8, 8]}, "generator.lattice"),
    ({"seconds": 0}, "generator.seconds"),
    ({"popsize": 50}, "generator.popsize"),
])
def test_bad_config_values_name_the_key(data, key):
    with pytest.raises(ConfigError) as exc:
        generator_config(data, "config.yaml")
    assert f"key '{key}'" in str(exc.value) and "config.yaml" in str(exc.value)


def test_project_config_and_profiles_load():
    cfg = load_config(ROOT / "config" / "config.yaml")
    assert cfg.population >= 2 and cfg.objectives[0] == ("displacement", "max")
    paper = load_config(ROOT / "config" / "profiles" / "paper.yaml")
    assert (paper.runs, paper.generations, paper.population) == (100, 1000, 50)
    assert paper.min_fill == 0.5 and paper.seconds == 10.0
    assert paper.build_constraints == ()                 # the thesis: unconstrained search (S5.1)
    # quick.yaml is an overlay on config/config.yaml, which alone holds the quick budget
    raw = yaml.safe_load((ROOT / "config" / "profiles" / "quick.yaml").read_text())
    assert not {"runs", "generations", "population"} & set(raw["generator"])
    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    quick = load_config(data={**base, "generator": {**base["generator"], **raw["generator"]}})
    # quick: at most a thousandth of the paper's evaluations
    assert quick.runs * quick.generations * quick.population <= paper.runs * paper.generations * paper.population / 1000
    assert quick.build_constraints == cfg.build_constraints == ("B1", "B2", "B3")


def test_cli_bad_config_exits_1(tmp_path, capsys):
    bad = tmp_path / "c.yaml"
    bad.write_text("generator:\n  population: 0\n")
    rc = cli_main(["evolve", "--seed", "1", "--out", str(tmp_path / "o"), "--config", str(bad)])
    err = capsys.readouterr().err
    assert rc == 1 and "generator.population" in err and str(bad) in err


def test_constraints_applied_to_generator_keys_only(tmp_path):
    """The generator reads environment, generator.* and the build filter's
    rule thresholds (its build constraints are judged with them); a
    constraint whose value is already in force is "no change", not applied."""
    p = tmp_path / "constraints.yaml"
    p.write_text(yaml.safe_dump({"constraints": [
        {"id": "k1", "key": "environment", "value": "land", "evidence": "x", "enabled": True},
        {"id": "k2", "key": "generator.min_fill", "value": 0.25, "evidence": "y", "enabled": True},
        {"id": "k3", "key": "build_filter.min_gap_um", "value": 120, "evidence": "z", "enabled": True},
        {"id": "k4", "key": "generator.phase_mode", "value": "cppn", "evidence": "w", "enabled": False},
        {"id": "k5", "key": "generator.phase_mode", "value": "random", "evidence": "v", "enabled": True},
        {"id": "k6", "key": "build_filter.select", "value": 2, "evidence": "u", "enabled": True},
        {"id": "k7", "key": "protocol.build_method", "value": "dissociated", "evidence": "t"},
    ]}))
    cfg, rep = apply_constraints(GeneratorConfig(), p)
    assert cfg.environment == "land" and cfg.min_fill == 0.25 and cfg.phase_mode == "random"
    assert cfg.build_filter.min_gap_um == 120
    assert [r.status for r in rep] == ["applied", "applied", "applied", "not applied: disabled (enabled: false)",
                                       "no change", "not applied: not a generator key",
                                       "not applied: not a generator key"]
    assert [r.applied for r in rep] == [True, True, True, False, False, False, False]
    assert "k5 (generator.phase_mode = 'random'): no change" in rep[4].log_line()
    p.write_text(yaml.safe_dump({"constraints": [{"id": "bad", "key": "generator.min_fill", "value": 3}]}))
    with pytest.raises(ConfigError, match="bad"):
        apply_constraints(GeneratorConfig(), p)


# -- the command, with the real simulator ---------------------------------------
EVOLVE = [sys.executable, "-m", "stages.evolve", "evolve", "--population", "3", "--seconds", "0.2",
          "--settings", json.dumps({"settle": 0.1, "checkpoint_every": 1, "max_neutral_tries": 100})]


def _run(args, **kw):
    return subprocess.run(EVOLVE + args, cwd=ROOT, capture_output=True, text=True, timeout=300, **kw)


def test_cli_kill_and_resume_equals_uninterrupted(tmp_path):
    ref = _run(["--seed", "2", "--generations", "2", "--out", str(tmp_path / "ref")])
    assert ref.returncode == 0, ref.stderr
    assert "gen 2/2" in ref.stderr and "evals/s" in ref.stderr
    # start, kill as soon as the first checkpoint exists, start again
    out = tmp_path / "killed"
    proc = subprocess.Popen(EVOLVE + ["--seed", "2", "--generations", "2", "--out", str(out)], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while not (out / "checkpoint" / "checkpoint.json").exists() and time.time() - t0 < 120:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    again = _run(["--seed", "2", "--generations", "2", "--out", str(out)])
    assert again.returncode == 0, again.stderr
    a = json.loads((tmp_path / "ref" / "champion.design.json").read_text())
    b = json.loads((out / "champion.design.json").read_text())
    assert a == b
    assert _read_csv(tmp_path / "ref" / "history.csv") == _read_csv(out / "history.csv")

    # gather both runs' champions for the robustness filter
    rc = cli_main(["champions", str(tmp_path / "ref"), str(tmp_path / "missing"), "--out", str(tmp_path / "ch")])
    assert rc == 1                                      # the missing run is reported, the other kept
    rows = list(csv.DictReader(open(tmp_path / "ch" / "champions.csv")))
    assert [r["id"] for r in rows] == ["c1-r002"] and rows[0]["run"] == "2"
    assert load_design(tmp_path / "ch" / "designs" / "c1-r002.design.json").id == "c1-r002"


def test_pass1_phase_cppn_run(tmp_path):
    cfg = replace(CFG, generations=2, phase_mode="cppn", min_fill=0.25, environment="land")
    run_evolution(cfg, 9, tmp_path / "r", simulate_fn=fake_simulate)
    d = load_design(tmp_path / "r" / "champion.design.json")
    g = d.extra["genome"]
    assert g["phase_mode"] == "cppn" and g["phase_genome"]["outputs"] == ["phase"] and g["phase"] is None
    enc, geno = genotype_from_dict(g)
    np.testing.assert_array_equal(enc.express(geno).phase, d.phase)
    assert d.provenance["environment"] == "land"


def test_snakemake_dry_run_lists_runs_and_gather():
    r = subprocess.run(["snakemake", "-n", "--nolock", "--cores", "1", "--forceall",
                        "results/cycle1/champions/champions.csv"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr + r.stdout
    runs = load_config(ROOT / "config" / "config.yaml").runs
    assert f"evolve_run              {runs}" in r.stdout and "gather_champions" in r.stdout


def test_cli_upscale(tmp_path, capsys):
    run_evolution(replace(CFG, generations=1), 10, tmp_path / "r", simulate_fn=fake_simulate)
    src = tmp_path / "r" / "champion.design.json"
    assert cli_main(["upscale", str(src), "--k", "3", "--no-simulate", "--out", str(tmp_path / "big")]) == 0
    d = load_design(src)
    big = load_design(tmp_path / "big" / f"{d.id}-x3.design.json")
    assert big.shape == (24, 24, 21)
    # centre sub-cells reproduce the coarse design (up to the fine lattice's own largest component)
    assert ((big.body[1::3, 1::3, 1::3] > 0) == (d.body > 0)).mean() > 0.95
    plain = tmp_path / "plain.design.json"
    from pipeline.design import make_design
    make_design(d.body, d.phase, id="plain").save(plain)
    # a design without a genome is subdivided (each voxel into K^3)
    assert cli_main(["upscale", str(plain), "--k", "2", "--no-simulate", "--out", str(tmp_path / "x")]) == 0
    assert load_design(tmp_path / "x" / "plain-x2.design.json").n_voxels == 8 * d.n_voxels
