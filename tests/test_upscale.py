"""Scaling designs up (thesis S4.1, S11, Fig. S18): same physical size on
a finer lattice; geometry preserved; the table of behaviour vs resolution."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass

import numpy as np
import pytest
from scipy import ndimage

from stages.cli import main as cli_main
from pipeline.design import load_design, make_design
from pipeline.encoding.genotype import CPPNEncoding, design_from_genotype
from pipeline.sim import load_environment, simulate
from pipeline.upscale import compare_resolutions, scaled_environment, subdivide, surface_voxels, upscale


def genome_designs(n: int, seed: int = 0, lattice=(8, 8, 7)):
    enc = CPPNEncoding(lattice=lattice)
    rng = np.random.default_rng(seed)
    return [design_from_genotype(enc, enc.random(rng), f"g{i}") for i in range(n)]


def test_factor_one_reproduces_the_design_exactly():
    for d in genome_designs(3) + [make_design(np.array([[[1, 2]], [[2, 0]]]), np.full((2, 1, 2), 0.3), id="p")]:
        same = upscale(d, 1)
        assert same.id == d.id and same.shape == d.shape
        np.testing.assert_array_equal(same.body, d.body)
        np.testing.assert_array_equal(same.phase, d.phase)
        assert "upscale" not in same.extra
    env = load_environment("water")
    assert scaled_environment(env, 1) is env


def test_genome_upscaled_x2_keeps_its_volume_within_one_voxel_layer():
    band_struct = np.ones((3, 3, 3), bool)
    for d in genome_designs(12, seed=3):
        big = upscale(d, 2)
        assert big.shape == tuple(2 * s for s in d.shape) and big.extra["upscale_method"] == "genome"
        coarse = d.body > 0
        fine = (big.body > 0).reshape(8, 2, 8, 2, 7, 2).transpose(0, 2, 4, 1, 3, 5).reshape(8, 8, 7, 8)
        # where the fine design disagrees with its coarse cell, that cell lies
        # in the one-voxel layer around the coarse design's surface
        band = ndimage.binary_dilation(coarse, band_struct) & ~ndimage.binary_erosion(coarse, band_struct)
        mismatch = (fine != coarse[..., None]).any(-1)
        assert not (mismatch & ~band).any(), d.id
        # so the occupied volume (coarse-voxel units) differs by less than that layer holds
        v1, v2 = coarse.sum(), (big.body > 0).sum() / 8
        assert abs(v2 - v1) <= band.sum()
        assert abs(v2 - v1) <= 0.5 * v1     # and it is not a different body


def test_subdivide_splits_every_voxel_into_k_cubed():
    d = make_design(np.array([[[1, 2]], [[2, 0]]]), np.array([[[0.1, 0.2]], [[0.3, 0.4]]]), id="p")
    for k in (2, 3):
        s = upscale(d, k, voxel_size=0.05)
        assert s.extra["upscale_method"] == "subdivided" and s.extra["voxel_size"] == pytest.approx(0.05 / k)
        assert s.n_voxels == k ** 3 * d.n_voxels and s.n_contractile == k ** 3 * d.n_contractile
        np.testing.assert_array_equal(s.body[::k, ::k, ::k], d.body)
        np.testing.assert_array_equal(s.phase[k - 1::k, k - 1::k, k - 1::k], d.phase)
    assert surface_voxels(subdivide(d, 3).body) < 27 * d.n_voxels
    with pytest.raises(ValueError, match="positive integer"):
        upscale(d, 0)


def test_scaled_environment_keeps_constants_per_volume():
    for name in ("water", "land"):
        env = load_environment(name)
        e = scaled_environment(env, 3)
        assert e.voxel_size == pytest.approx(env.voxel_size / 3)
        assert (e.E, e.density, e.gravity, e.freq, e.drag, e.mu_static) == \
               (env.E, env.density, env.gravity, env.freq, env.drag, env.mu_static)
        assert e.mass == pytest.approx(env.mass / 27)
        assert e.time_step == pytest.approx(env.time_step / 3)
        assert e.time_step / e.recommended_dt == pytest.approx(env.time_step / env.recommended_dt)
        assert e.eval_steps == pytest.approx(3 * env.eval_steps, abs=1)
        # global damping per volume: zeta / K (or the per-voxel ratio unchanged)
        assert e.zeta_global == pytest.approx(env.zeta_global / 3) and e.zeta_internal == env.zeta_internal
        assert scaled_environment(env, 3, "per-voxel").zeta_global == env.zeta_global
    with pytest.raises(ValueError, match="damping"):
        scaled_environment(env, 2, "per-area")


def test_subdivided_body_has_the_same_physical_size_in_the_simulator():
    env = load_environment("water")
    d = make_design(np.ones((2, 2, 1), np.int8), id="slab")   # passive: no actuation
    (r1,) = simulate([d], env, seconds=0.1, settle=0.3)
    (r2,) = simulate([subdivide(d, 2)], scaled_environment(env, 2), seconds=0.1, settle=0.3)
    # the simulator puts voxel (0, 0, 0)'s centre at the origin: the finer body
    # sits (K - 1)/2 fine voxels further along every axis, and is otherwise the same
    offset = (2 - 1) / 2 * env.voxel_size / 2
    np.testing.assert_allclose(np.subtract(r2.com_start, offset), r1.com_start, atol=0.02 * env.voxel_size)
    assert r2.steps == pytest.approx(2 * r1.steps, abs=2)


@dataclass
class FakeResult:
    displacement: float
    displacement_xy: tuple[float, float]
    contact_fraction: float
    steps: int
    dt: float
    stable: bool = True


def fake_simulate(designs, env, seconds=None, settle=None):
    k = round(0.05 / env.voxel_size)
    return [FakeResult(0.1 * k, (0.0, 0.1 * k) if k == 1 else (0.1 * k, 0.0), 0.5, 100 * k, env.time_step)
            for _ in designs]


def test_compare_resolutions_table():
    d = genome_designs(1, seed=5)[0]
    designs, rows = compare_resolutions(d, load_environment("water"), [3, 2], simulate_fn=fake_simulate)
    assert [r.factor for r in rows] == [1, 2, 3] and [int(x.extra.get("upscale", 1)) for x in designs] == [1, 2, 3]
    assert rows[0].direction_deg == pytest.approx(90) and rows[1].direction_change_deg == pytest.approx(-90)
    assert rows[2].n_voxels == designs[2].n_voxels and rows[2].voxel_size_m == pytest.approx(0.05 / 3)
    assert rows[1].dt_s == pytest.approx(0.0016) and rows[1].steps == 200
    assert all(r.ms_per_step > 0 and r.displacement_body_lengths > 0 for r in rows)


def test_cli_writes_designs_table_and_figure(tmp_path):
    body = np.array([[[2, 1]], [[1, 2]], [[1, 1]]], np.int8)                # 3x1x2, no genome
    make_design(body, np.linspace(-1, 1, 6).reshape(3, 1, 2), id="tiny").save(tmp_path / "tiny.design.json")
    rc = cli_main(["upscale", str(tmp_path / "tiny.design.json"), "--factor", "2", "--seconds", "0.2",
                   "--settle", "0.05", "--out", str(tmp_path / "up"), "--threads", "1"])
    assert rc == 0
    out = tmp_path / "up"
    assert load_design(out / "tiny-x1.design.json").n_voxels == 6
    big = load_design(out / "tiny-x2.design.json")
    assert big.n_voxels == 48 and big.extra["voxel_size"] == pytest.approx(0.025)
    rows = list(csv.DictReader(open(out / "resolution.csv")))
    assert [r["factor"] for r in rows] == ["1", "2"] and all(r["stable"] == "True" for r in rows)
    assert (out / "resolution.md").read_text().count("\n") == 4
    assert (out / "fig_s18.png").stat().st_size > 2000
    assert json.loads((out / "summary.json").read_text())["rows"][1]["n_voxels"] == 48


# --- the upscaling filter (S11): several designs, rank preservation ---------
def test_rank_preservation_is_spearman_against_k1():
    from pipeline.upscale import rank_preservation
    same = {"a": {1: 3.0, 2: 30.0}, "b": {1: 2.0, 2: 20.0}, "c": {1: 1.0, 2: 10.0}}
    assert rank_preservation(same) == {2: pytest.approx(1.0)}
    flipped = {"a": {1: 3.0, 2: 10.0}, "b": {1: 2.0, 2: 20.0}, "c": {1: 1.0, 2: 30.0}}
    assert rank_preservation(flipped) == {2: pytest.approx(-1.0)}
    assert rank_preservation({"a": {1: 1.0, 2: 2.0}, "b": {1: 2.0, 2: 1.0}}) == {2: None}     # too few
    assert rank_preservation({k: {1: 1.0, 3: float(i)} for i, k in enumerate("abc")}) == {3: None}  # ties
    # a design unstable at K = 2 (missing) is left out of that pair
    part = {**same, "d": {1: 0.5}}
    assert rank_preservation(part) == {2: pytest.approx(1.0)}


def test_upscale_filter_keeps_buildable_designs_in_rank_order(tmp_path):
    designs = tmp_path / "designs"
    designs.mkdir()
    ids = []
    for i, n in enumerate((2, 3, 4, 2)):
        body = np.ones((n, 2, 2), int)
        body[0, 0, 0] = 2
        d = make_design(body, np.linspace(-1.0, 1.0, body.size).reshape(body.shape), id=f"d{i}")
        d.save(designs / f"d{i}.design.json")
        ids.append(d.id)
    table = tmp_path / "build_filter.csv"
    with table.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["id", "run", "rank", "B1", "B2", "B3"])
        w.writerow(["d0", 1, 3, "pass", "pass", "pass"])
        w.writerow(["d1", 2, 1, "pass", "pass", "pass"])
        w.writerow(["d2", 3, 2, "pass", "pass", "fail"])     # unbuildable: never upscaled
        w.writerow(["d3", 4, 4, "pass", "pass", "pass"])     # beyond --top
    out = tmp_path / "out"
    rc = cli_main(["upscale", str(designs), "--build-filter", str(table), "--top", "2", "--factor", "2",
                   "--seconds", "0.1", "--settle", "0", "--out", str(out)])
    assert rc == 0
    rows = list(csv.DictReader((out / "ranks.csv").open()))
    assert [r["id"] for r in rows] == ["d1", "d0"]           # rank order, buildable, top 2
    assert (out / "d1" / "resolution.csv").exists() and not (out / "d2").exists()
    assert set(rows[0]) >= {"displacement_x1_m", "displacement_x2_m", "rank_x1", "rank_x2"}
    summary = json.loads((out / "ranks.json").read_text())
    assert summary["spearman"] == {"2": None}                # two designs: rho is not meaningful
    assert "n/a" in (out / "ranks.md").read_text()


def test_upscale_filter_names_a_table_without_the_columns(tmp_path, capsys):
    d = make_design(np.ones((2, 2, 2), int), id="d0")
    d.save(tmp_path / "d0.design.json")
    table = tmp_path / "bf.csv"
    table.write_text("id,rank\nd0,1\n")
    rc = cli_main(["upscale", str(tmp_path / "d0.design.json"), "--build-filter", str(table), "--out",
                   str(tmp_path / "o"), "--no-simulate"])
    assert rc == 1 and "no column 'B1'" in capsys.readouterr().err


def test_workflow_runs_the_upscaling_filter_only_when_asked(tmp_path):
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]

    def planned(*config):
        out = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--cores", "2", "--config",
                              f"workspace={tmp_path}/ws", *config], cwd=root, capture_output=True, text=True,
                             timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
        return "upscale_filter" in out.stdout + out.stderr
    assert not planned()
    assert planned("upscale={top: 3, factors: [2, 3]}")
