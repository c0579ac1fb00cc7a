"""Viewer replays of S10 task scenes: the task replay's trajectory (design
+ object, `xenoloop task`) is found by the catalog, loads as the design's
trajectory with the object riding along, and the app draws the object and
moves it with the frame slider."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from pipeline.viewer.catalog import build_catalog
from pipeline.viewer.scene import load_trajectory

from stages.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[1]


def _results(tmp_path) -> Path:
    cyc = tmp_path / "results" / "cycle1"
    (cyc / "champions" / "designs").mkdir(parents=True)
    shutil.copy(ROOT / "examples/designs/bar422-wave.design.json", cyc / "champions/designs/bar422-wave.design.json")
    assert cli_main(["task", str(cyc / "champions/designs"), "--task", "manipulation", "--out", str(cyc / "task"),
                     "--seconds", "0.4", "--settle", "0.1", "--backend", "numpy"]) == 0
    return tmp_path / "results"


def test_task_trajectory_loads_with_its_object(tmp_path):
    root = _results(tmp_path)
    cat = build_catalog([root])
    c = next(c for c in cat.candidates if c.id == "bar422-wave")
    assert "manipulation" in c.trajectories
    tr = load_trajectory(c.trajectories["manipulation"])
    assert tr.pos.shape[1] == c.design.n_voxels and tr.com.shape == (tr.n_frames, 3)
    assert list(tr.others) == ["object"] and tr.others["object"].shape[1:] == (8, 3)
    assert tr.other_kinds == {"object": "object"}


def test_app_draws_and_moves_the_object(tmp_path):
    from pipeline.viewer.app import ViewerApp
    root = _results(tmp_path)
    app = ViewerApp(build_catalog([root]), host="127.0.0.1", port=0, export_dir=tmp_path / "exports")
    app.start()
    try:
        key = next(c.key for c in app.catalog.candidates if c.id == "bar422-wave")
        app.show(key)
        app.g_traj.value = "manipulation"
        app.redraw()
        obj = [h for h in app.main.handles if getattr(h, "name", "").endswith("/others/object")]
        assert len(obj) == 1
        tr = app.main.trajectories["manipulation"]
        last = tr.n_frames - 1
        app._apply_frame(last)
        want = tr.others["object"][last] / app.main.anim.voxel_size
        assert np.allclose(obj[0].points, want, atol=1e-3)
    finally:
        app.stop()


def test_collective_replay_is_the_first_bodys_trajectory(tmp_path):
    """S10.4: the aggregation replay (five copies of the one champion amid the
    debris) is attached to the champion as ``collective``; the other four
    bodies and the debris ride along."""
    cyc = tmp_path / "results" / "cycle1"
    (cyc / "champions" / "designs").mkdir(parents=True)
    shutil.copy(ROOT / "examples/designs/bar422-wave.design.json", cyc / "champions/designs/bar422-wave.design.json")
    assert cli_main(["task", str(cyc / "champions/designs"), "--task", "aggregation", "--out", str(cyc / "task"),
                     "--seconds", "0.3", "--settle", "0.1"]) == 0
    cat = build_catalog([tmp_path / "results"])
    c = next(c for c in cat.candidates if c.id == "bar422-wave")
    assert c.trajectories["collective"] == cyc / "task/trajectories/collective.npz"
    tr = load_trajectory(c.trajectories["collective"])
    assert tr.pos.shape[1] == c.design.n_voxels
    bodies = sorted(k for k, v in tr.other_kinds.items() if v == "body")
    debris = [k for k in tr.others if k.startswith("debris/")]
    assert bodies == ["bar422-wave.2", "bar422-wave.3", "bar422-wave.4", "bar422-wave.5"]
    assert len(debris) > 200 and {tr.other_kinds[k] for k in debris} == {"object"}   # drawn as objects (yellow)
