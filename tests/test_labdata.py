"""Lab data loses nothing silently (thesis S9; lab_data/README.md): unknown
metadata keys are errors naming file, line and the closest known key,
unlisted pictures are warned about by name, and a missing or empty lab
folder stops the transfer stage with a non-zero exit."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from stages.cli import main
from pipeline.design import load_design
from pipeline.labdata.loader import LabFileError, load_cycle, organism_folders
from pipeline.virtual_lab.images import fluorescence_picture

ROOT = Path(__file__).resolve().parents[1]
BLOB = ROOT / "examples/designs/blob-example.design.json"
QUICK = {"transfer": {"runs": 0, "pose_grid": {"step": 20}, "smooth_sigma_s": 1.0, "overlays": False}}


@pytest.fixture(scope="module")
def picture():
    img, _ = fluorescence_picture(load_design(BLOB).body, np.random.default_rng(3))
    return img


def _write(folder: Path, text: str, picture, pictures=("a.png",)) -> Path:
    (folder / "images").mkdir(parents=True, exist_ok=True)
    for name in pictures:
        cv2.imwrite(str(folder / "images" / name), np.ascontiguousarray(picture[..., ::-1]))
    (folder / "metadata.yaml").write_text(text)
    return folder


def _transfer(lab: Path, out: Path, capsys) -> tuple[int, str]:
    rc = main(["transfer", str(lab), "--designs", str(BLOB), "--out", str(out), "--settings", json.dumps(QUICK)])
    return rc, capsys.readouterr().err


def test_misspelt_top_level_key_names_file_line_and_closest_key(tmp_path, picture):
    _write(tmp_path / "c" / "org", "design_id: blob-example\ndate: x\nimagse:\n  - file: images/a.png\n", picture)
    data = load_cycle(tmp_path / "c", ["blob-example"])
    assert data.organisms == []
    (e,) = data.errors
    assert e.path.endswith("org/metadata.yaml") and e.field == "line 3"
    assert "'imagse'" in str(e) and "closest known key: 'images'" in str(e)


def test_unknown_entry_key_drops_that_entry_only(tmp_path, picture):
    text = ("design_id: blob-example\nimages:\n  - file: images/a.png\n  - file: images/b.png\n"
            '    "um_per_px ": 2.0\n')
    _write(tmp_path / "c" / "org", text, picture, pictures=("a.png", "b.png"))
    data = load_cycle(tmp_path / "c", ["blob-example"])
    (org,) = data.organisms
    assert [i.name for i in org.images] == ["a.png"]
    (e,) = data.errors
    assert e.field == "line 5" and "closest known key: 'um_per_px'" in str(e) and "images[1]" in str(e)
    assert org.warnings == []          # b.png is listed (its entry was bad, and says so)


def test_unlisted_pictures_are_warned_about_by_name(tmp_path, picture, capsys, caplog):
    lab = tmp_path / "cycle1"
    _write(lab / "org", "design_id: blob-example\nimages:\n  - file: images/a.png\n", picture,
           pictures=("a.png", "forgotten.png"))
    (lab / "org" / "tracks").mkdir()
    (lab / "org" / "tracks" / "run9.csv").write_text("t_s,x_um,y_um\n0,0,0\n1,1,1\n")
    (org,) = load_cycle(lab, ["blob-example"]).organisms
    assert [w.split(":")[0] for w in org.warnings] == [str(lab / "org/images/forgotten.png"),
                                                       str(lab / "org/tracks/run9.csv")]
    rc, err = _transfer(lab, tmp_path / "out", capsys)
    assert rc == 0
    logged = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    assert sum("forgotten.png" in m for m in logged) == 1 and sum("run9.csv" in m for m in logged) == 1
    report = (tmp_path / "out" / "report.md").read_text()
    assert "not listed in metadata.yaml" in report and "forgotten.png" in report and "run9.csv" in report


@pytest.mark.parametrize("make", ["missing", "empty", "only-a-file", "all-unreadable"])
def test_missing_or_empty_lab_folder_exits_non_zero_and_writes_nothing(tmp_path, capsys, make):
    lab = tmp_path / "cycle1"
    if make != "missing":
        lab.mkdir()
    if make == "only-a-file":
        (lab / "notes.txt").write_text("x")
    if make == "all-unreadable":
        (lab / "org").mkdir()
        (lab / "org" / "metadata.yaml").write_text("design_id: blob-example\nimagse: []\n")
    out = tmp_path / "out"
    rc, err = _transfer(lab, out, capsys)
    assert rc == 1 and str(lab) in err
    assert not (out / "constraints.yaml").exists()
    if make != "all-unreadable":
        with pytest.raises(LabFileError):
            organism_folders(lab)


def test_template_written_by_the_protocol_stage_has_only_known_keys(tmp_path):
    from pipeline.labdata.loader import TOP_KEYS, IMAGE_ENTRY_KEYS, TRACK_ENTRY_KEYS, unknown_keys
    from pipeline.protocol.constants import load_constants
    from pipeline.protocol.imaging_plan import imaging_plan

    plan = imaging_plan("c1-r052", 1, load_constants(ROOT / "protocols"))
    meta = plan.metadata(plan.organisms[0])
    assert unknown_keys(meta, TOP_KEYS, Path("m.yaml"), {}) == []
    for e in meta["images"]:
        assert unknown_keys(e, IMAGE_ENTRY_KEYS, Path("m.yaml"), {}) == []
    for e in meta["tracks"]:
        assert unknown_keys(e, TRACK_ENTRY_KEYS, Path("m.yaml"), {}) == []
    assert yaml.safe_load(yaml.safe_dump(meta)) == meta


def test_non_utf8_track_names_the_track_and_line(tmp_path):
    from pipeline.labdata.loader import read_track

    p = tmp_path / "t.csv"
    p.write_bytes(b"t_s,x_um,y_um\n0,0,0\n1,1,1 \xb5m\n")
    with pytest.raises(LabFileError) as ei:
        read_track(p)
    assert ei.value.path == str(p) and ei.value.field == "line 3" and "not UTF-8" in str(ei.value)


def test_transfer_says_on_stderr_which_organism_a_typo_skipped(tmp_path, picture, capsys, caplog):
    lab = tmp_path / "cycle1"
    _write(lab / "good", "design_id: blob-example\nimages:\n  - file: images/a.png\n", picture)
    _write(lab / "typo", "design_id: blob-example\nimagse:\n  - file: images/a.png\n", picture)
    rc, _ = _transfer(lab, tmp_path / "out", capsys)
    assert rc == 0
    errs = [r.getMessage() for r in caplog.records if r.levelname == "ERROR"]
    assert any("typo/metadata.yaml: line 2: unknown key 'imagse'" in m and "'images'" in m for m in errs)
    assert "imagse" in (tmp_path / "out" / "report.md").read_text()
    rows = (tmp_path / "out" / "structure.csv").read_text().splitlines()
    assert len(rows) == 2 and rows[1].startswith("good,")
