"""`xenoloop simulate`: JSON per design, batching,
trajectories, clear errors for bad files."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stages.cli import main

ROOT = Path(__file__).parents[1]
BAR = ROOT / "examples/designs/bar422-wave.design.json"


def test_simulate_prints_one_json_object(simulate_cli, capsys, tmp_path):
    code, rows = simulate_cli(BAR, "--seconds", "0.5", "--settle", "0.2")
    assert code == 0 and len(rows) == 1
    r = rows[0]
    for key in ("displacement", "com_start", "com_end", "contact_fraction", "steps", "dt", "stable"):
        assert key in r
    assert r["dt"] == 0.0032 and r["steps"] == round(0.2 / 0.0032) + round(0.5 / 0.0032)
    assert r["stable"] is True
    d = np.hypot(r["com_end"][0] - r["com_start"][0], r["com_end"][1] - r["com_start"][1])
    assert abs(d - r["displacement"]) < 1e-12


def test_several_files_are_one_batch_in_input_order(simulate_cli, capsys, tmp_path):
    blob = ROOT / "examples/designs/blob-example.design.json"
    code, rows = simulate_cli(blob, BAR, "--seconds", "0.3", "--settle", "0.1")
    assert [r["id"] for r in rows] == ["blob-example", "bar422-wave"]
    code1, single = simulate_cli(BAR, "--seconds", "0.3", "--settle", "0.1")
    assert single[0]["displacement"] == rows[1]["displacement"]


def test_bad_file_reported_and_others_still_simulated(simulate_cli, capsys, tmp_path):
    bad = tmp_path / "bad.design.json"
    bad.write_text('{"format": "xenoloop.design/1", "id": "x", "body": [[[7]]], "phase": [[[0]]]}')
    code, rows = simulate_cli(bad, BAR, "--seconds", "0.2", "--settle", "0.1")
    assert code == 1
    assert rows[0]["stable"] is False and "body" in rows[0]["error"] and str(bad) in rows[0]["error"]
    assert rows[1]["stable"] is True


def test_trajectory_file(simulate_cli, capsys, tmp_path):
    out = tmp_path / "t.npz"
    code, rows = simulate_cli(BAR, "--seconds", "0.5", "--settle", "0.1", "--env",
                         "land", "--trajectory", out, "--trajectory-rate", "40")
    z = np.load(out)
    T = len(z["t"])
    assert z["com"].shape == (T, 3) and z["pos"].shape == (T, 16, 3)
    assert T == 25  # 0.6 s at 40 Hz, both ends included
    np.testing.assert_allclose(z["com"][-1], rows[0]["com_end"], atol=1e-9)


def test_env_file_and_bad_env_value(simulate_cli, capsys, tmp_path):
    env = tmp_path / "env.yaml"
    env.write_text("base: water\nfreq: 3.0\ncollisions: false\n")
    code, rows = simulate_cli(BAR, "--env", env, "--seconds", "0.2", "--settle", "0.1")
    assert code == 0 and rows[0]["stable"]
    env.write_text("base: water\nfreq: -1\n")
    code = main(["simulate", str(BAR), "--env", str(env)])
    err = capsys.readouterr().err
    assert code == 1 and "freq" in err and str(env) in err
    env.write_text("base: water\nfrequency: 2\n")
    code = main(["simulate", str(BAR), "--env", str(env)])
    assert code == 1 and "frequency" in capsys.readouterr().err


def test_console_script_runs():
    p = subprocess.run([sys.executable, "-m", "stages", "simulate", str(BAR), "--seconds", "0.1",
                        "--settle", "0.05"], capture_output=True, text=True, check=True)
    assert json.loads(p.stdout)["id"] == "bar422-wave"


def test_unsafe_design_id_writes_nothing_outside_the_trajectory_folder(simulate_cli, capsys, tmp_path):
    doc = json.loads(BAR.read_text())
    doc["id"] = "../../escaped"
    bad = tmp_path / "bad.design.json"
    bad.write_text(json.dumps(doc))
    out = tmp_path / "a" / "b" / "traj"
    code, rows = simulate_cli(bad, BAR, "--seconds", "0.1", "--settle", "0.1", "--trajectory", out)
    assert code == 1 and "'id'" in rows[0]["error"] and "not a safe id" in rows[0]["error"]
    assert sorted(p.name for p in out.iterdir()) == ["bar422-wave.trajectory.npz"]
    assert not list(tmp_path.rglob("escaped*"))


def test_trajectory_paths_go_through_the_one_output_rule(tmp_path):
    from stages.simulate import _traj_path

    assert _traj_path(tmp_path / "t_{id}.npz", "c1-r001", 2) == tmp_path / "t_c1-r001.npz"
    assert _traj_path(tmp_path, "c1-r001", 2) == tmp_path / "c1-r001.trajectory.npz"
    for bad in ("../x", "a/../../x"):   # an id made in memory, not loaded from a file
        with pytest.raises(ValueError, match="refusing to write"):
            _traj_path(tmp_path / "{id}.npz", bad, 2)
        with pytest.raises(ValueError, match="refusing to write"):
            _traj_path(tmp_path, bad, 2)
