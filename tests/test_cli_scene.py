"""`xenoloop simulate SCENE.scene.json` (thesis S10; docs/scenes.md): one
JSON line per body and per object, a scene trajectory holding every
component, errors naming file and key; design files alongside keep their output."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pipeline.sim.scene import FORMAT

ROOT = Path(__file__).parents[1]
BAR = ROOT / "examples/designs/bar422-wave.design.json"


def _scene(tmp_path, **extra):
    doc = {"format": FORMAT, "bodies": [{"id": "bot", "design": "bar.design.json", "offset": [0, 0, 0]}],
           "objects": [{"id": "pill", "shape": [2, 2, 2], "offset": [-3, 0, 0], "density": 5e5},
                       {"id": "field", "debris": {"shape": [2, 2, 1], "grid": [2, 2], "spacing": 4},
                        "offset": [8, 8, 0]}], **extra}
    (tmp_path / "bar.design.json").write_text(BAR.read_text())
    p = tmp_path / "push.scene.json"
    p.write_text(json.dumps(doc))
    return p


def test_scene_prints_one_line_per_body_and_object(simulate_cli, capsys, tmp_path):
    p = _scene(tmp_path)
    code, rows = simulate_cli(p, "--seconds", "0.3", "--settle", "0.1", "--backend", "numpy")
    assert code == 0
    assert [r["id"] for r in rows] == ["bot", "pill", "field/0", "field/1", "field/2", "field/3"]
    assert [r["kind"] for r in rows] == ["body", "object"] + ["object"] * 4
    L = 0.05
    assert rows[0]["mass"] == 16 * 1e6 * L ** 3
    assert rows[1]["mass"] == 8 * 5e5 * L ** 3
    assert rows[2]["mass"] == 4 * 1e6 * L ** 3
    for r in rows:
        for key in ("com_start", "com_end", "displacement", "stable"):
            assert key in r
        assert r["scene"] == "push" and r["stable"] is True
        d = np.hypot(r["com_end"][0] - r["com_start"][0], r["com_end"][1] - r["com_start"][1])
        assert abs(d - r["displacement"]) < 1e-12


def test_scene_trajectory_records_every_component(simulate_cli, capsys, tmp_path):
    p = _scene(tmp_path)
    out = tmp_path / "t.npz"
    code, rows = simulate_cli(p, "--seconds", "0.4", "--settle", "0.1", "--backend", "numpy",
                         "--trajectory", out, "--trajectory-rate", "20")
    z = np.load(out)
    T = len(z["t"])
    assert T == 11                                        # 0.5 s at 20 Hz, both ends
    assert list(z["ids"]) == [r["id"] for r in rows]
    assert z["pos"].shape == (T, 16 + 8 + 4 * 4, 3) and z["com"].shape == (T, 6, 3)
    assert z["voxel_offsets"].tolist() == [0, 16, 24, 28, 32, 36, 40]
    assert np.allclose(z["com"][-1, 1], rows[1]["com_end"])
    assert all(r["trajectory"] == str(out) for r in rows)


def test_bad_scene_reports_file_and_key_and_design_still_runs(simulate_cli, capsys, tmp_path):
    bad = tmp_path / "bad.scene.json"
    bad.write_text(json.dumps({"format": FORMAT, "objects": [{"id": "o", "shape": [2, 2]}]}))
    code, rows = simulate_cli(bad, BAR, "--seconds", "0.2", "--settle", "0.1", "--backend", "numpy")
    assert code == 1
    assert rows[0]["stable"] is False and str(bad) in rows[0]["error"]
    assert "objects[0].shape" in rows[0]["error"]
    assert rows[1]["id"] == "bar422-wave" and rows[1]["stable"] is True and "kind" not in rows[1]
