"""The transferability filter as a stage (thesis S9): strict lab data,
bad files reported while the rest is scored, outputs, CLI, workflow."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from PIL import Image

from pipeline.design import load_design
from pipeline.labdata.loader import LabFileError, load_cycle, read_image, read_track
from pipeline.virtual_lab.images import fluorescence_picture

ROOT = Path(__file__).resolve().parents[1]
BLOB = ROOT / "examples/designs/blob-example.design.json"
QUICK = {"environment": "water",
         "build_filter": {"min_gap_um": 100.0, "body_length_um": 850.0, "passive_threshold": 0.5},
         "transfer": {"runs": 0, "pose_grid": {"step": 20}, "smooth_sigma_s": 1.0}}


def _png(path: Path, rgb: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.ascontiguousarray(rgb[..., ::-1]) if rgb.ndim == 3 else rgb)


def _track_csv(path: Path, n=40, fps=10.0, vx=2.0, header="t_s,x_um,y_um", t_override=None):
    path.parent.mkdir(parents=True, exist_ok=True)
    t = np.arange(n) / fps if t_override is None else np.asarray(t_override)
    rows = [header] + [f"{a:.3f},{vx * a:.3f},{0.1 * a:.3f}" for a in t]
    path.write_text("\n".join(rows) + "\n")


def _organism(root: Path, name: str, design_id: str, images: list, tracks: list, **extra) -> Path:
    folder = root / name
    folder.mkdir(parents=True, exist_ok=True)
    meta = {"design_id": design_id, "date": "test", "notes": "SYNTHETIC test", "images": images,
            "tracks": tracks, **extra}
    (folder / "metadata.yaml").write_text(yaml.safe_dump(meta))
    return folder


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A lab cycle with one good organism, and every kind of bad file."""
    root = tmp_path_factory.mktemp("lab") / "cycle1"
    blob = load_design(BLOB)
    good_img, truth = fluorescence_picture(blob.body, np.random.default_rng(7))
    scale = (850 / 8) / truth.px_per_voxel
    # good organism (pictures + tracks), plus a bad picture and a bad track
    g = root / "good"
    _png(g / "images/a.png", good_img)
    _png(g / "images/fitc.png", good_img[..., 1])
    _png(g / "images/tritc.png", good_img[..., 0])
    (g / "images/corrupt.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(200)))
    (g / "images/empty.png").write_bytes(b"")
    _png(g / "images/black.png", np.zeros((60, 60, 3), np.uint8))
    _png(g / "images/grey.png", good_img.max(axis=2))
    Image.new("1", (8000, 6000)).save(g / "images/huge.png")       # 48 Mpx, a few kB on disk
    _track_csv(g / "tracks/up1.csv")
    _track_csv(g / "tracks/up2.csv", vx=3.0)
    _track_csv(g / "tracks/inv1.csv", vx=0.2)
    _track_csv(g / "tracks/backwards.csv", t_override=[0.0, 0.1, 0.2, 0.15, 0.3])
    _track_csv(g / "tracks/nocols.csv", header="time,x,y")
    _organism(root, "good", "blob-example",
              images=[{"file": "images/a.png", "orientation": "dorsal", "um_per_px": scale},
                      {"channels": "fitc+tritc", "fitc": "images/fitc.png", "tritc": "images/tritc.png",
                       "orientation": "dorsal", "um_per_px": scale},
                      {"file": "images/corrupt.png"}, {"file": "images/empty.png"},
                      {"file": "images/black.png"}, {"file": "images/grey.png"}, {"file": "images/huge.png"}],
              tracks=[{"file": "tracks/up1.csv", "orientation": "upright", "fps": 10, "trial": 1},
                      {"file": "tracks/up2.csv", "orientation": "upright", "fps": 10, "trial": 2},
                      {"file": "tracks/inv1.csv", "orientation": "inverted", "fps": 10},
                      {"file": "tracks/backwards.csv", "orientation": "upright"},
                      {"file": "tracks/nocols.csv", "orientation": "upright"}])
    # an organism naming a design nobody gave us
    u = root / "unknown"
    _png(u / "images/a.png", good_img)
    _organism(root, "unknown", "c9-r999", images=[{"file": "images/a.png"}], tracks=[])
    # broken YAML
    (root / "broken").mkdir()
    (root / "broken/metadata.yaml").write_text("design_id: [unclosed\n")
    return root


def test_loader_is_strict_and_names_the_file(lab):
    data = load_cycle(lab, ["blob-example"])
    assert [o.name for o in data.organisms] == ["good"]
    org = data.organisms[0]
    assert [i.name for i in org.images] == ["a.png", "fitc.png"]
    assert [t.name for t in org.tracks] == ["up1.csv", "up2.csv", "inv1.csv"]
    msgs = {Path(e.path).name: str(e) for e in data.errors}
    assert "corrupt" in msgs["corrupt.png"]
    assert "empty" in msgs["empty.png"]
    assert "all black" in msgs["black.png"]
    assert "single-channel" in msgs["grey.png"]
    assert "absurdly large" in msgs["huge.png"]
    assert "not strictly increasing" in msgs["backwards.csv"]
    assert "t_s" in msgs["nocols.csv"]
    meta_errors = [e for e in data.errors if e.path.endswith("metadata.yaml")]
    assert any("unknown design 'c9-r999'" in str(e) and "/unknown/" in e.path for e in meta_errors)
    assert any("invalid YAML" in str(e) and "line " in str(e) and "/broken/" in e.path for e in meta_errors)
    for e in data.errors:
        assert str(e).startswith(e.path)  # every message names its file first


def test_two_channel_files_equal_the_composite(lab):
    a = read_image(lab / "good/images/a.png")
    b = read_image(lab / "good/images/fitc.png", "fitc+tritc", fitc=lab / "good/images/fitc.png",
                   tritc=lab / "good/images/tritc.png")
    assert np.allclose(a[..., :2], b[..., :2])


def test_track_pixels_need_a_scale(tmp_path):
    p = tmp_path / "px.csv"
    p.write_text("t_s,x_px,y_px\n0,0,0\n1,10,0\n2,,\n3,30,0\n")
    with pytest.raises(LabFileError, match="um_per_px"):
        read_track(p)
    t, x, y = read_track(p, um_per_px=2.0)
    assert t.tolist() == [0, 1, 3] and x.tolist() == [0, 20, 60]   # blank row = lost frame, dropped
    q = tmp_path / "etho.csv"   # semicolons, extra columns, "-" for lost frames, a comment
    q.write_text("# exported\nt_s;area;x_um;y_um\n0;5;1.5;2\n0.5;5;-;-\n1;5;2.5;3\n")
    t, x, y = read_track(q)
    assert t.tolist() == [0, 1] and x.tolist() == [1.5, 2.5] and y.tolist() == [2, 3]
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,x_um,y_um\n0,1,1\n1,abc,2\n")
    with pytest.raises(LabFileError, match="x_um.*line 3.*not a number"):
        read_track(bad)


def test_transfer_scores_the_rest_and_reports_bad_files(lab, tmp_path):
    from stages.cli import main

    out = tmp_path / "out"
    rc = main(["transfer", str(lab), "--designs", str(ROOT / "examples/designs"), "--out", str(out),
               "--settings", json.dumps(QUICK)])
    assert rc == 0
    rows = list(__import__("csv").DictReader(open(out / "structure.csv")))
    assert [(r["organism"], r["image"]) for r in rows] == [("good", "a.png"), ("good", "fitc.png")]
    for r in rows:
        assert r["design"] == r["best_candidate"] == "blob-example"
        assert float(r["structural_error_um"]) < 200
    errors = json.loads((out / "errors.json").read_text())
    names = sorted(Path(e["file"]).name for e in errors)
    assert names == sorted(["corrupt.png", "empty.png", "black.png", "grey.png", "huge.png", "backwards.csv",
                            "nocols.csv", "metadata.yaml", "metadata.yaml"])
    report = (out / "report.md").read_text()
    assert "huge.png" in report and "unknown design" in report
    beh = list(__import__("csv").DictReader(open(out / "behaviour.csv")))
    assert [b["track"] for b in beh] == ["up1.csv", "up2.csv", "inv1.csv"]
    # smoothed with sigma = 1 s = 10 frames (mode nearest), then end minus start
    from scipy.ndimage import gaussian_filter1d
    t = np.arange(40) / 10.0
    xs, ys = gaussian_filter1d(2.0 * t, 10.0, mode="nearest"), gaussian_filter1d(0.1 * t, 10.0, mode="nearest")
    assert float(beh[0]["displacement_um"]) == pytest.approx(math.hypot(xs[-1] - xs[0], ys[-1] - ys[0]), abs=2e-3)
    assert float(beh[0]["heading_deg"]) == pytest.approx(math.degrees(math.atan2(0.1, 2.0)), abs=0.01)
    stats = json.loads((out / "stats.json").read_text())
    tests = stats["designs"]["blob-example"]["tests"]
    assert [t["name"] for t in tests] == ["heading in vivo vs in silico", "displacement upright vs inverted, in vivo",
                                         "displacement upright vs inverted, in silico"]
    vivo = tests[1]
    assert vivo["n"] == 2                       # the single inverted run pairs with both upright runs
    assert "wilcoxon" in vivo["test"]
    doc = yaml.safe_load((out / "constraints.yaml").read_text())
    assert doc["format"] == "xenoloop.constraints/1" and doc["cycle"] == 1
    nxt = yaml.safe_load((out / "next_cycle.yaml").read_text())
    assert nxt["build_filter"]["body_length_um"] == 850.0 and nxt["environment"] == "water"
    assert (out / "overlays/good/a.png").exists() and (out / "plots/fig74_blob-example.png").exists()


def test_score_structure_command_ranks_candidates(tmp_path, capsys):
    from stages.cli import main

    blob = load_design(BLOB)
    img, truth = fluorescence_picture(blob.body, np.random.default_rng(11))
    p = tmp_path / "pic.png"
    _png(p, img)
    rc = main(["score-structure", str(p), "--design", str(ROOT / "examples/designs/bar422-wave.design.json"),
               "--design", str(BLOB), "--um-per-px", str((850 / 8) / truth.px_per_voxel), "--step", "20"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["image"] == str(p)
    assert [s["design"] for s in doc["scores"]] == ["blob-example", "bar422-wave"]
    s = doc["scores"][0]
    assert set(s) >= {"design", "structural_error_um", "error_fraction", "pose", "hausdorff_um", "iou"}
    assert set(s["pose"]) == {"elevation", "azimuth", "rotation"}
    assert set(s["hausdorff_um"]) == {"passive", "contractile"}
    assert s["structural_error_um"] == pytest.approx(max(s["hausdorff_um"].values()), abs=1e-3)
    # a bad picture is a clear error, not a crash
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png")
    assert main(["score-structure", str(bad), "--design", str(BLOB)]) == 1
    assert "bad.png" in json.loads(capsys.readouterr().out)["error"]


def test_virtual_lab_and_full_transfer_with_simulation(tmp_path):
    from stages.cli import main

    lab = tmp_path / "lab_data/cycle1"
    assert main(["virtual-lab", str(BLOB), "--out", str(lab), "--organisms", "2", "--seed", "5", "--images", "1",
                 "--upright-tracks", "1", "--inverted-tracks", "1", "--track-seconds", "1", "--fps", "5"]) == 0
    meta = yaml.safe_load((lab / "org01/metadata.yaml").read_text())
    assert "SYNTHETIC" in meta["notes"] and "seed 5" in meta["notes"]
    cfg = json.loads(json.dumps(QUICK))
    cfg["transfer"].update({"runs": 2, "seconds": 0.5})
    out = tmp_path / "out"
    assert main(["transfer", str(lab), "--designs", str(BLOB), "--out", str(out), "--settings", json.dumps(cfg)]) == 0
    silico = list(__import__("csv").DictReader(open(out / "silico.csv")))
    assert len(silico) == 4 and {r["orientation"] for r in silico} == {"upright", "inverted"}
    stats = json.loads((out / "stats.json").read_text())
    assert stats["designs"]["blob-example"]["tests"][2]["n"] == 2
    assert json.loads((out / "errors.json").read_text()) == []


def test_snakemake_dry_run_schedules_per_organism_jobs(tmp_path):
    if shutil.which("snakemake") is None:
        pytest.skip("snakemake not installed")
    wd = tmp_path / "wd"
    wd.mkdir()
    for name in ("config", "examples"):
        (wd / name).symlink_to(ROOT / name)
    lab = wd / "lab_data/cycle1"
    blob = load_design(BLOB)
    img, _ = fluorescence_picture(blob.body, np.random.default_rng(3))
    for org in ("o1", "o2"):
        _png(lab / org / "images/a.png", img)
        _track_csv(lab / org / "tracks/u.csv")
        _organism(lab, org, "blob-example", images=[{"file": "images/a.png"}],
                  tracks=[{"file": "tracks/u.csv", "orientation": "upright"}])
    cmd = [sys.executable, "-m", "snakemake", "results/cycle1/transfer/stats.json", "-n", "--snakefile",
           str(ROOT / "Snakefile"), "--directory", str(wd), "--cores", "1",
           "--config", "transfer={from_build_filter: false, designs: [examples/designs]}"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    text = r.stdout + r.stderr
    assert "transfer_structure" in text and "transfer_silico" in text
    assert "organisms/o1/structure.json" in text and "organisms/o2/structure.json" in text
    assert "silico/blob-example.json" in text
    import re
    jobs = dict(re.findall(r"^(\w+)\s+(\d+)$", text, re.M))      # the "Job stats" table
    assert jobs == {"transfer_silico": "1", "transfer_structure": "2", "transfer": "1", "total": "4"}


def test_built_wrong_organism_matches_the_wrong_build_better(tmp_path):
    """Scoring against several candidates tells which one was built: an
    organism with its cardiac tissue layered too deep (the paper's anomaly)
    matches a 'cardiac deeper' candidate better than its own design."""
    from pipeline.imaging.structure import PoseGrid, score_picture
    from pipeline.virtual_lab.images import layer_cardiac_deeper

    blob = load_design(BLOB)
    deeper = blob.with_body(layer_cardiac_deeper(blob.body), id="cardiac-deeper")
    cache: dict = {}
    wins = 0
    for seed in range(3):
        img, truth = fluorescence_picture(deeper.body, np.random.default_rng(40 + seed))
        _, scores = score_picture(img, [blob, deeper], um_per_px=(850 / 8) / truth.px_per_voxel,
                                  grid=PoseGrid(step=20), cache=cache)
        wins += scores[0].design == "cardiac-deeper"
    assert wins == 3


def test_transfer_is_deterministic(lab, tmp_path):
    from stages.cli import main

    cfg = json.loads(json.dumps(QUICK))
    cfg["transfer"]["pose_grid"] = {"step": 30}
    outs = []
    for k in range(2):
        out = tmp_path / f"out{k}"
        assert main(["transfer", str(lab), "--designs", str(BLOB), "--out", str(out), "--settings", json.dumps(cfg)]) == 0
        outs.append(out)
    for name in ("structure.csv", "behaviour.csv", "stats.json", "constraints.yaml", "errors.json",
                 "overlays/good/a.png"):
        a = (outs[0] / name).read_bytes()
        b = (outs[1] / name).read_bytes().replace(b"out1", b"out0")
        assert a == b, name


@pytest.mark.slow
def test_snakemake_rescores_only_the_organism_with_new_pictures(tmp_path):
    """Run the transfer rules for real, drop a new picture into one
    organism, and check that only that organism and the gather are redone."""
    import re

    wd = tmp_path / "wd"
    wd.mkdir()
    for name in ("examples",):
        (wd / name).symlink_to(ROOT / name)
    (wd / "config").mkdir()
    cfg = yaml.safe_load((ROOT / "config/config.yaml").read_text())
    cfg["transfer"].update({"runs": 2, "seconds": 0.5, "from_build_filter": False, "designs": ["examples/designs"],
                            "pose_grid": {"step": 30}})
    (wd / "config/config.yaml").write_text(yaml.safe_dump(cfg))
    lab = wd / "lab_data/cycle1"
    blob = load_design(BLOB)
    img, _ = fluorescence_picture(blob.body, np.random.default_rng(3))
    for org in ("o1", "o2"):
        _png(lab / org / "images/a.png", img)
        _track_csv(lab / org / "tracks/u.csv")
        _organism(lab, org, "blob-example", images=[{"file": "images/a.png"}],
                  tracks=[{"file": "tracks/u.csv", "orientation": "upright"}])
    base = [sys.executable, "-m", "snakemake", "results/cycle1/transfer/stats.json", "--snakefile",
            str(ROOT / "Snakefile"), "--directory", str(wd), "--cores", "2"]
    r = subprocess.run(base, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (wd / "results/cycle1/transfer/constraints.yaml").exists()
    r = subprocess.run(base + ["-n"], capture_output=True, text=True, timeout=120)
    assert "Nothing to be done" in r.stdout + r.stderr
    # the lab sends a second picture of o2
    img2, _ = fluorescence_picture(blob.body, np.random.default_rng(4))
    _png(lab / "o2/images/b.png", img2)
    _organism(lab, "o2", "blob-example", images=[{"file": "images/a.png"}, {"file": "images/b.png"}],
              tracks=[{"file": "tracks/u.csv", "orientation": "upright"}])
    r = subprocess.run(base + ["-n"], capture_output=True, text=True, timeout=120)
    text = r.stdout + r.stderr
    jobs = dict(re.findall(r"^(\w+)\s+(\d+)$", text, re.M))
    assert jobs == {"transfer_structure": "1", "transfer": "1", "total": "2"}, text
    assert "output: results/cycle1/transfer/organisms/o2/structure.json" in text
    assert "output: results/cycle1/transfer/organisms/o1/structure.json" not in text


@pytest.mark.slow
def test_paper_scale_silico_runs():
    """S9.1 at full scale: 25 noisy runs x 2 orientations x 60 s (18750 steps
    after 312 settle steps), about 2.4e8 voxel-steps."""
    from pipeline.behaviour.silico import simulate_behaviour
    from pipeline.behaviour.stats import displacement_test

    sb = simulate_behaviour(load_design(BLOB), runs=25, seconds=60.0, seed=0)
    up, down = sb.of("upright"), sb.of("inverted")
    assert len(up) == len(down) == 25 and all(r.stable for r in sb.runs)
    t = displacement_test("silico", [r.displacement_um for r in up], [r.displacement_um for r in down])
    assert t.n == 25 and t.p is not None


def test_16_bit_tiff_composite_and_channel_pair(tmp_path):
    rgb = np.zeros((50, 60, 3), np.uint16)
    rgb[10:30, 10:40, 1] = 40000          # FITC
    rgb[20:40, 30:50, 0] = 20000          # TRITC
    cv2.imwrite(str(tmp_path / "c.tif"), rgb[..., ::-1])
    a = read_image(tmp_path / "c.tif")
    assert a.dtype == np.float32 and a[15, 15, 1] == pytest.approx(40000 / 65535) and a[35, 45, 0] == pytest.approx(20000 / 65535)
    cv2.imwrite(str(tmp_path / "g.tif"), rgb[..., 1])
    cv2.imwrite(str(tmp_path / "r.tif"), rgb[..., 0])
    b = read_image(tmp_path / "g.tif", "fitc+tritc", fitc=tmp_path / "g.tif", tritc=tmp_path / "r.tif")
    assert np.array_equal(a[..., :2], b[..., :2])
    cv2.imwrite(str(tmp_path / "small.tif"), rgb[5:45, 5:55, 0])
    with pytest.raises(LabFileError, match="does not match"):
        read_image(tmp_path / "g.tif", "fitc+tritc", fitc=tmp_path / "g.tif", tritc=tmp_path / "small.tif")


def test_reads_the_protocol_stage_templates_once_filled(tmp_path):
    """The realizability stage writes metadata templates (imaging plan); once
    the lab saves the planned files they load without errors, and planned
    files never saved are reported, not fatal."""
    imaging_plan = pytest.importorskip("pipeline.protocol.imaging_plan")
    from pipeline.protocol.constants import load_constants

    plan = imaging_plan.imaging_plan("blob-example", 1, load_constants(ROOT / "protocols"))
    imaging_plan.write_lab_templates(plan, tmp_path)
    root = tmp_path / "cycle1"
    blob = load_design(BLOB)
    img, _ = fluorescence_picture(blob.body, np.random.default_rng(2))
    org = plan.organisms[0]
    meta = yaml.safe_load((root / org / "metadata.yaml").read_text())
    for k, im in enumerate(meta["images"]):
        if k == 0:   # this orientation: only the composite was saved
            _png(root / org / im["file"], img)
        else:
            _png(root / org / im["fitc"], img[..., 1])
            _png(root / org / im["tritc"], img[..., 0])
    for tr in meta["tracks"]:
        _track_csv(root / org / tr["file"])
    data = load_cycle(root, ["blob-example"])
    got = next(o for o in data.organisms if o.name == org)
    assert len(got.images) == len(meta["images"]) and len(got.tracks) == len(meta["tracks"])
    assert not [e for e in data.errors if f"/{org}/" in e.path]
    others = [e for e in data.errors if f"/{org}/" not in e.path]
    assert others and all("does not exist" in str(e) for e in others)


def test_score_structure_pose_grid_presets_and_mirror_flag(tmp_path, capsys):
    from stages.cli import main

    blob = load_design(BLOB)
    img, truth = fluorescence_picture(blob.body, np.random.default_rng(11))
    p = tmp_path / "pic.png"
    _png(p, np.rot90(img).copy())
    um = str((850 / 8) / truth.px_per_voxel)
    runs = {}
    for name, extra in (("all", []), ("paper", ["--pose-grid", "paper"]), ("mirror", ["--mirror"])):
        assert main(["score-structure", str(p), "--design", str(BLOB), "--um-per-px", um, "--step", "30",
                     *extra]) == 0
        runs[name] = json.loads(capsys.readouterr().out)["scores"][0]
    assert runs["paper"]["pose"]["rotation"] <= 30 < runs["all"]["pose"]["rotation"]
    assert runs["all"]["structural_error_um"] < runs["paper"]["structural_error_um"]
    assert "mirrored" in runs["mirror"]["pose"] and "mirrored" not in runs["all"]["pose"]
    assert isinstance(runs["paper"]["pose_on_edge"], list)
