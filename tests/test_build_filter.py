"""Build filter B1-B3 and selection (thesis S7.2, Fig. S4) on hand-made designs."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from stages.cli import main as cli
from pipeline.design import CONTRACTILE as C, PASSIVE as P, load_design, make_design
from pipeline.filters.build_filter import (BuildFilterConfig, axis_gaps, b1_contiguous_tissue,
                                           b2_stable_geometry, b3_mostly_passive, box_narrow_cells,
                                           judge, min_gap_width_voxels, orient_for_build,
                                           single_tissue_caps)
from pipeline.lattice import rotate_grid, rotation_matrices


# ---------------------------------------------------------------- fixtures
def block(shape=(8, 6, 3), tissue=P):
    return np.full(shape, tissue, np.int8)


def sandwich(shape=(6, 6, 4)):
    """Passive shell (dorsal and ventral layers passive) round a contractile
    core: buildable as is."""
    b = block(shape)
    b[1:-1, 1:-1, 1:-1] = C
    return b


def save(tmp_path, body, name, phase=None, **prov):
    d = make_design(body, phase, id=name, provenance=prov)
    return d.save(tmp_path / f"{name}.design.json")


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# ---------------------------------------------------------------- B1
def test_b1_passes_in_given_orientation():
    v = b1_contiguous_tissue(sandwich())
    assert v.passed and v.reason == ""
    assert v.details["rotation"] == np.eye(3, dtype=int).tolist() and v.details["up"] == "+z"


def test_b1_single_tissue_body_passes():
    assert b1_contiguous_tissue(block()).passed


def test_b1_top_and_bottom_may_hold_different_tissues():
    b = block((4, 4, 3))
    b[:, :, 0] = C  # ventral layer all muscle, dorsal layer all epidermis
    v = b1_contiguous_tissue(b)
    assert v.passed and v.details["up"] == "+z"


def test_b1_passes_only_after_rotation():
    b = block((5, 5, 5))
    b[2, 2, :] = C  # muscle column pierces the top and the bottom layer
    assert not single_tissue_caps(b)
    v = b1_contiguous_tissue(b)
    assert v.passed
    rot = np.array(v.details["rotation"])
    assert not np.array_equal(rot, np.eye(3))
    assert abs(rot[2]).tolist() in ([1, 0, 0], [0, 1, 0])  # x or y becomes up, not z
    assert single_tissue_caps(rotate_grid(b, rot))


def test_b1_rotation_found_for_muscle_on_x_faces_only():
    # muscle bar along x touches the two x faces and the top layer; only y works as up
    b = block((5, 5, 5))
    b[:, 2, 4] = C
    v = b1_contiguous_tissue(b)
    assert v.passed and v.details["up"] in ("+y", "-y")


def test_b1_fails_when_every_face_layer_mixes():
    b = block((5, 5, 5))
    b[:, 2, 2] = C
    b[2, :, 2] = C
    b[2, 2, :] = C  # 3-D cross of muscle: every extreme layer holds both tissues
    v = b1_contiguous_tissue(b)
    assert not v.passed and v.details["rotation"] is None
    for layer in ("x=0", "x=4", "y=0", "y=4", "z=0", "z=4"):
        assert layer in v.reason
    assert "mixes 24 passive + 1 contractile" in v.reason
    assert "separate" not in v.reason  # both tissues are one region each


def test_b1_two_separate_passive_regions_fail():
    b = block((4, 4, 3))
    b[:, :, 1] = C  # muscle slab splits the epidermis in two; layers are fine
    v = b1_contiguous_tissue(b)
    assert not v.passed
    assert "passive tissue forms 2 separate face-connected regions" in v.reason
    assert "16 voxels from (0,0,0)" in v.reason and "16 voxels from (0,0,2)" in v.reason
    assert "rotation" not in v.reason  # the layer condition itself holds


def test_b1_two_separate_contractile_regions_fail():
    b = block((7, 3, 3))
    b[1, 1, 1] = C
    b[5, 1, 1] = C
    v = b1_contiguous_tissue(b)
    assert not v.passed and "contractile tissue forms 2 separate" in v.reason


def test_b1_body_in_pieces_fails():
    b = np.zeros((7, 3, 3), np.int8)
    b[:3] = P
    b[4:] = P  # two passive blocks, not touching
    v = b1_contiguous_tissue(b)
    assert not v.passed and "the body is 2 separate face-connected pieces (27, 27 voxels)" in v.reason
    assert "passive tissue forms 2 separate" in v.reason


def test_stage_judges_disconnected_file_as_written(tmp_path):
    b = np.zeros((7, 3, 3), np.int8)
    b[:3] = P
    b[4:6] = P
    f = save(tmp_path, b, "split")  # make_design keeps the largest piece ...
    doc = json.loads(f.read_text())
    doc["body"] = b.tolist()  # ... so write both pieces back into the file
    f.write_text(json.dumps(doc))
    out = tmp_path / "o.csv"
    assert cli(["build-filter", str(f), "--out", str(out)]) == 0
    (row,) = read_csv(out)
    assert row["B1"] == "fail" and "2 separate face-connected pieces (27, 18 voxels)" in row["reason"]


def test_b1_diagonal_contact_is_not_contiguous():
    b = block((4, 4, 4))
    b[1, 1, 1] = C
    b[2, 2, 1] = C  # edge contact only: two regions
    assert "contractile tissue forms 2" in b1_contiguous_tissue(b).reason


# ---------------------------------------------------------------- B2
def test_min_width_two_voxels_for_eight_voxel_bodies():
    w, info = min_gap_width_voxels(block((8, 3, 3)), BuildFilterConfig())
    assert w == 2
    assert info["voxel_um"] == pytest.approx(106.25)
    assert info["min_concavity_voxels"] == pytest.approx(100 / 106.25)


@pytest.mark.parametrize("length,expected", [(2, 2), (4, 2), (8, 2), (12, 2), (13, 3), (16, 3), (22, 4)])
def test_min_width_scales_with_resolution(length, expected):
    assert min_gap_width_voxels(block((length, 2, 2)), BuildFilterConfig())[0] == expected


def test_min_width_override():
    assert min_gap_width_voxels(block(), BuildFilterConfig(min_gap_voxels=3))[0] == 3


def test_b2_solid_block_passes():
    v = b2_stable_geometry(block())
    assert v.passed and v.details["gaps"] == []


def test_b2_one_voxel_slot_fails_with_cells_and_axis():
    b = block((8, 6, 3))
    b[3, 2:, :] = 0  # slot one voxel wide (x = 3) cut from the +y side, through z
    v = b2_stable_geometry(b)
    assert not v.passed
    assert "1 voxel wide along x" in v.reason and "x=3, y=2..5, z=0..2" in v.reason
    cells = {tuple(c) for g in v.details["gaps"] for c in g["cells"]}
    assert cells == {(3, y, z) for y in range(2, 6) for z in range(3)}


def test_b2_one_voxel_notch_fails():
    b = block((8, 6, 3))
    b[5, 0, 2] = 0  # a single-cell notch in the top edge
    v = b2_stable_geometry(b)
    assert not v.passed and "(5,0,2)" in v.reason and "along x" in v.reason


def test_b2_one_voxel_groove_on_top_fails():
    b = block((8, 6, 3))
    b[4, :, 2] = 0
    v = b2_stable_geometry(b)
    assert not v.passed and "1 voxel wide along x" in v.reason


def test_b2_one_voxel_tunnel_fails():
    b = block((8, 5, 5))
    b[:, 2, 2] = 0  # tunnel along x
    v = b2_stable_geometry(b)
    assert not v.passed
    assert "along y" in v.reason and "along z" in v.reason and "x=0..7, y=2, z=2" in v.reason


def test_b2_wide_concavities_pass():
    u = block((8, 6, 3))
    u[3:5, 2:, :] = 0  # U shape: slot two voxels wide
    assert b2_stable_geometry(u).passed
    cup = block((6, 6, 4))
    cup[2:4, 2:4, 2:] = 0  # 2x2 pit open at the top
    assert b2_stable_geometry(cup).passed
    ell = block((8, 8, 3))
    ell[3:, 3:, :] = 0  # L shape
    assert b2_stable_geometry(ell).passed
    wide = block((8, 6, 3))
    wide[2:5, 3:, 2] = 0  # 3-wide shallow step
    assert b2_stable_geometry(wide).passed


def test_b2_slot_at_one_voxel_fails_but_two_voxels_pass_in_a_thin_plate():
    plate = block((8, 6, 1))
    plate[3, 2:, 0] = 0
    assert not b2_stable_geometry(plate).passed
    plate = block((8, 6, 1))
    plate[3:5, 2:, 0] = 0
    assert b2_stable_geometry(plate).passed


def test_b2_upscaled_design_keeps_its_verdict():
    """S11: a 2x finer lattice: a 1-voxel slot becomes 2 voxels (still too
    narrow for a 16-voxel body), a 2-voxel slot becomes 4 (fine)."""
    up = lambda b: np.kron(b, np.ones((2, 2, 2), np.int8))  # noqa: E731
    narrow = block((8, 6, 3))
    narrow[3, 2:, :] = 0
    wide = block((8, 6, 3))
    wide[3:5, 2:, :] = 0
    assert not b2_stable_geometry(up(narrow)).passed
    assert b2_stable_geometry(up(wide)).passed


def test_b2_enclosed_cavity_fails_unless_disabled():
    b = block((8, 6, 6))
    b[3:5, 2:4, 2:4] = 0  # sealed 2x2x2 void: wide, but enclosed
    v = b2_stable_geometry(b)
    assert not v.passed and "enclosed cavity of 8 empty cell(s)" in v.reason
    assert b2_stable_geometry(b, BuildFilterConfig(enclosed_cavities=False)).passed


def test_b2_one_cell_enclosed_cavity_fails_either_way():
    b = block((5, 5, 5))
    b[2, 2, 2] = 0
    assert not b2_stable_geometry(b).passed
    v = b2_stable_geometry(b, BuildFilterConfig(enclosed_cavities=False))
    assert not v.passed and "narrow gap" in v.reason


def _diagonal_crevice():
    """Plate z=0 cut by a diagonal band (x + y in {6, 7}) two cells wide
    along x and y, capped by a full layer z=1: no axis-aligned run is under
    two cells, yet the band is only 2/sqrt(2) = 1.4 voxels wide."""
    b = block((8, 8, 2))
    x, y = np.meshgrid(np.arange(8), np.arange(8), indexing="ij")
    b[..., 0][(x + y == 6) | (x + y == 7)] = 0
    return b


def test_b2_diagonal_crevice_fails_box_rule_only():
    b = _diagonal_crevice()
    assert axis_gaps(b > 0, 2) == []
    v = b2_stable_geometry(b)
    assert not v.passed and "diagonal crevice" in v.reason
    assert b2_stable_geometry(b, BuildFilterConfig(gap_rule="axis")).passed


def test_b2_axis_rule_alone_catches_slots():
    b = block((8, 6, 3))
    b[3, 2:, :] = 0
    assert not b2_stable_geometry(b, BuildFilterConfig(gap_rule="axis")).passed


def test_box_rule_contains_axis_rule():
    rng = np.random.default_rng(0)
    for _ in range(40):
        occ = rng.random((6, 5, 4)) < 0.6
        for w in (2, 3):
            axis = np.zeros(occ.shape, bool)
            for _, _, cells in axis_gaps(occ, w):
                axis[tuple(cells.T)] = True
            box = box_narrow_cells(occ, w)
            assert not (axis & ~box).any()
            assert not (box & occ).any()


# ---------------------------------------------------------------- B3
def test_b3_exactly_half_fails():
    b = block((4, 2, 1))
    b[:2] = C  # 4 of 8 passive
    v = b3_mostly_passive(b)
    assert not v.passed and "50.0% (4 of 8 voxels)" in v.reason


def test_b3_just_over_half_passes():
    b = np.array([P, P, P, C, C], np.int8).reshape(5, 1, 1)
    assert b3_mostly_passive(b).passed
    assert not b3_mostly_passive(b, threshold=0.6).passed  # 60 % is not more than 60 %
    assert b3_mostly_passive(np.array([P, P, P, P, C]).reshape(5, 1, 1), threshold=0.6).passed


def test_b3_all_muscle_fails():
    v = b3_mostly_passive(block(tissue=C))
    assert not v.passed and "0.0%" in v.reason


# ---------------------------------------------------------------- judge / orient
def test_judge_lists_every_failed_conditional():
    b = block((8, 4, 3), C)
    b[3, 1:, :] = 0
    b[:, :, 2] = P
    b[0, 0, 2] = C  # dorsal layer mixes; muscle also reaches every side face
    v = judge(make_design(b))
    assert v.failed == ["B1", "B2", "B3"] and not v.passed
    assert v.reason.startswith("B1: no axis-aligned rotation")
    assert "; B2: narrow gap" in v.reason and "; B3: passive fraction" in v.reason


def test_orient_for_build_rotates_body_and_phase_together():
    b = block((5, 5, 5))
    b[2, 2, :] = C
    ph = np.zeros(b.shape)
    ph[2, 2, :] = np.linspace(-1, 1, 5)
    d = make_design(b, ph, id="col")
    v = judge(d)
    rot = v.rotation
    o = orient_for_build(d, rot)
    np.testing.assert_array_equal(o.body, rotate_grid(b, rot))
    np.testing.assert_array_equal(o.phase, rotate_grid(ph, rot))
    assert o.extra["build"]["rotation"] == rot.tolist() and o.extra["build"]["source_id"] == "col"
    assert single_tissue_caps(o.body)
    # phases of the muscle cells move with them
    assert sorted(o.phase[o.body == C]) == pytest.approx(sorted(ph[b == C]))


# ---------------------------------------------------------------- stage
def _good(tmp_path):
    return save(tmp_path, sandwich(), "good", run=52)


def test_stage_rows_errors_and_selection(tmp_path):
    files = [
        save(tmp_path, block(tissue=C), "muscle", run=2),     # fails B3 (and nothing else)
        tmp_path / "missing.design.json",                     # cannot be read
        _good(tmp_path),                                      # passes: selected
        save(tmp_path, sandwich((8, 6, 4)), "good2", run=7),  # passes, but only k = 1
    ]
    (tmp_path / "broken.design.json").write_text('{"format": "xenoloop.design/1", "id": "b"}')
    empty = json.loads((tmp_path / "good.design.json").read_text())
    empty["body"] = np.zeros((3, 3, 3), int).tolist()
    empty["phase"] = np.zeros((3, 3, 3)).tolist()
    empty["id"] = "empty"
    (tmp_path / "empty.design.json").write_text(json.dumps(empty))
    files += [tmp_path / "broken.design.json", tmp_path / "empty.design.json"]
    out = tmp_path / "bf" / "build_filter.csv"
    sel = tmp_path / "bf" / "selected"
    rc = cli(["build-filter", *map(str, files), "--out", str(out), "--selected-dir", str(sel)])
    assert rc == 0
    rows = read_csv(out)
    assert [r["id"] for r in rows] == ["muscle", "missing", "good", "good2", "broken", "empty"]
    assert [r["rank"] for r in rows] == ["1", "2", "3", "4", "5", "6"]
    m, missing, good, good2, broken, emp = rows
    assert (m["B1"], m["B2"], m["B3"], m["failed"]) == ("pass", "pass", "fail", "B3")
    assert "0.0% (0 of 144 voxels)" in m["reason"]
    assert missing["B1"] == "error" and "no such file" in missing["error"]
    assert "field 'body': missing" in broken["error"]
    assert "no voxels" in emp["error"]
    assert (good["B1"], good["B2"], good["B3"], good["failed"], good["reason"]) == \
        ("pass", "pass", "pass", "", "")
    assert good["run"] == "52" and good["build_up"] == "+z"
    assert json.loads(good["b1_rotation"]) == np.eye(3, dtype=int).tolist()
    assert [r["selected"] for r in rows] == ["no", "no", "yes", "no", "no", "no"]
    assert sorted(p.name for p in sel.iterdir()) == ["good.design.json"]
    chosen = load_design(sel / "good.design.json")
    assert chosen.extra["build"]["source_id"] == "good"
    md = (out.parent / "fig_s4.md").read_text()
    assert "| 3 | 52 | good | None | yes |" in md
    assert (out.parent / "fig_s4.png").stat().st_size > 1000
    details = json.loads(out.with_suffix(".json").read_text())
    assert details["designs"][0]["B3"]["passive"] == 0


def test_stage_follows_robustness_order_and_selects_top_k(tmp_path):
    a = _good(tmp_path)
    b = save(tmp_path, sandwich((8, 6, 4)), "good2", run=7)
    rot_needed = block((5, 5, 5))
    rot_needed[2, 2, :] = C
    c = save(tmp_path, rot_needed, "column", run=9)
    rob = tmp_path / "robustness.csv"
    rob.write_text("id,run,rank,median\ncolumn,9,1,0.3\ngood2,7,2,0.2\ngood,52,3,0.1\n")
    out = tmp_path / "bf.csv"
    sel = tmp_path / "sel"
    sel.mkdir()
    (sel / "stale.design.json").write_text("{}")  # from an earlier run: must go
    assert cli(["build-filter", str(a), str(b), str(c), "--robustness", str(rob), "--out", str(out),
                "--selected-dir", str(sel), "--select", "2"]) == 0
    rows = read_csv(out)
    assert [(r["id"], r["rank"], r["selected"]) for r in rows] == \
        [("column", "1", "yes"), ("good2", "2", "yes"), ("good", "3", "no")]
    assert sorted(p.name for p in sel.iterdir()) == ["column.design.json", "good2.design.json"]
    col = load_design(sel / "column.design.json")
    rot = np.array(col.extra["build"]["rotation"])
    assert rows[0]["build_up"] in ("+x", "-x", "+y", "-y")
    np.testing.assert_array_equal(col.body, rotate_grid(rot_needed, rot))
    assert single_tissue_caps(col.body)


def test_stage_design_directory_input(tmp_path):
    d = tmp_path / "designs"
    d.mkdir()
    save(d, block(tissue=C), "b-muscle")
    save(d, sandwich(), "a-good")
    out = tmp_path / "o.csv"
    assert cli(["build-filter", str(d), "--out", str(out)]) == 0
    assert [r["id"] for r in read_csv(out)] == ["a-good", "b-muscle"]  # sorted by file name


# ---------------------------------------------------------------- workflow
ROOT = Path(__file__).resolve().parents[1]


def _workflow_dir(tmp_path):
    import shutil
    designs = tmp_path / "results" / "cycle1" / "champions" / "designs"
    designs.mkdir(parents=True)
    save(designs, sandwich(), "c1-r001", run=1)
    save(designs, block(tissue=C), "c1-r002", run=2)
    shutil.copytree(ROOT / "examples", tmp_path / "examples")  # rule all globs these
    return tmp_path


BUILD_FILTER_CSV = "results/cycle1/build_filter/build_filter.csv"


def test_workflow_dry_run_chains_robustness_into_build_filter(tmp_path, snakemake):
    _workflow_dir(tmp_path)
    r = snakemake("-n", targets=[BUILD_FILTER_CSV], timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "rule robustness_filter:" in r.stdout and "checkpoint build_filter:" in r.stdout


@pytest.mark.slow
def test_workflow_runs_both_filters(tmp_path, snakemake):
    wd = _workflow_dir(tmp_path)
    r = snakemake("--config", 'robustness={"copies": 2, "seconds": 0.2, "settle": 0.1}',
                  targets=[BUILD_FILTER_CSV], timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = read_csv(wd / "results/cycle1/build_filter/build_filter.csv")
    assert {r["id"]: r["selected"] for r in rows} == {"c1-r001": "yes", "c1-r002": "no"}
    assert (wd / "results/cycle1/build_filter/selected/c1-r001.design.json").exists()
    rob = read_csv(wd / "results/cycle1/robustness/robustness.csv")
    assert [r["copies"] for r in rob] == ["2", "2"]


def test_b1_prefers_epidermis_on_both_caps_when_rotating():
    b = np.zeros((5, 6, 5), np.int8)
    b[:, 1:, :] = P
    b[2, 1, :] = C          # muscle column pierces top and bottom: z fails
    b[2, 0, 2] = C          # a muscle bump is the whole y = 0 layer: y works, one cap muscle
    assert not single_tissue_caps(b)
    v = b1_contiguous_tissue(b)
    assert v.passed and v.details["up"] in ("+x", "-x")  # x works with epidermis on both caps
    assert (v.details["dorsal"], v.details["ventral"]) == ("passive", "passive")
    ys = [r for r in rotation_matrices()
          if abs(r[2, 1]) == 1 and single_tissue_caps(rotate_grid(b, r))]
    assert ys  # y-up orientations exist too; they were passed over
    c = block((4, 4, 4))
    c[:, :, 0] = C          # identity works (muscle floor): kept although caps differ
    v = b1_contiguous_tissue(c)
    assert v.details["up"] == "+z" and (v.details["dorsal"], v.details["ventral"]) == ("passive", "contractile")


def test_b2_reason_lists_at_most_five_regions_but_details_hold_all():
    b = block((8, 8, 3))
    for x in range(0, 8, 2):
        for y in range(0, 8, 2):
            b[x, y, 2] = 0  # 16 separate one-cell pits in the top layer
    b[0, 0, 2] = P
    v = b2_stable_geometry(b)
    assert not v.passed and len(v.details["gaps"]) == 15
    assert "and 10 more (see details)" in v.reason


def test_fallback_top_passes_on_best_failing_design_stamped(tmp_path):
    """--fallback top (the quick config's default): when nothing passes,
    the best-ranked design goes on, marked, and its protocol is stamped."""
    bad = np.full((4, 4, 3), C)          # all muscle: fails B3
    bad[:, :, 0] = P
    f1 = save(tmp_path, bad, "m1")
    f2 = save(tmp_path, bad, "m2")
    out = tmp_path / "bf.csv"
    sel = tmp_path / "sel"
    assert cli(["build-filter", str(f1), str(f2), "--out", str(out), "--selected-dir", str(sel)]) == 0
    assert [r["selected"] for r in read_csv(out)] == ["no", "no"] and not list(sel.glob("*.json"))
    assert cli(["build-filter", str(f1), str(f2), "--out", str(out), "--selected-dir", str(sel),
                "--fallback", "top"]) == 0
    rows = read_csv(out)
    assert [r["selected"] for r in rows] == ["fallback", "no"]
    (picked,) = sel.glob("*.design.json")
    d = load_design(picked)
    assert d.id == "m1" and d.extra["build"]["forced"] == ["B3"]
    # the realizability stage prints it without --force, stamped
    proto = tmp_path / "proto"
    assert cli(["protocol", str(picked), "--out", str(proto), "--build-filter", str(out)]) == 0
    assert (proto / "protocol.pdf").exists()


# ---------------------------------------------------------------- constraints fed back (Fig. 7.1)
def _constraints(tmp_path, *items):
    import yaml
    p = tmp_path / "constraints.yaml"
    p.write_text(yaml.safe_dump({"format": "xenoloop.constraints/1", "cycle": 1, "constraints": list(items)}))
    return p


M1 = {"id": "more-passive-tissue", "rule": "M1", "key": "build_filter.passive_threshold", "value": 0.8,
      "enabled": True}


def test_constraints_raise_passive_threshold_and_are_reported(tmp_path, caplog):
    """The transfer stage's M1 constraint makes a design that passed B3 (78 %
    passive > 50 %) fail it (78 % is not above 80 %); a vetoed G1 and the
    other stages' keys are reported, not applied; config < constraints < flags."""
    f = _good(tmp_path)                                   # 112 of 144 voxels passive
    cons = _constraints(tmp_path, M1,
                        {"id": "wider-minimal-gap", "rule": "G1", "key": "build_filter.min_gap_um",
                         "value": 500.0, "enabled": False},
                        {"id": "precise-build-method", "rule": "S1", "key": "protocol.build_method",
                         "value": "dissociated", "enabled": True},
                        {"id": "aqueous-environment", "rule": "C1", "key": "environment", "value": "water"})
    out = tmp_path / "bf.csv"
    assert cli(["build-filter", str(f), "--out", str(out)]) == 0
    assert read_csv(out)[0]["B3"] == "pass"
    with caplog.at_level("INFO", logger="xenoloop.build_filter"):
        assert cli(["build-filter", str(f), "--out", str(out), "--settings", '{"passive_threshold": 0.5}',
                    "--constraints", str(cons)]) == 0
    row = read_csv(out)[0]
    assert (row["B3"], row["failed"], row["selected"]) == ("fail", "B3", "no")
    assert "not more than 80%" in row["reason"]
    details = json.loads(out.with_suffix(".json").read_text())
    assert details["config"]["passive_threshold"] == 0.8 and details["config"]["min_gap_um"] == 100.0
    assert details["settings"]["passive_threshold"] == {"value": 0.8, "source": "constraint more-passive-tissue"}
    assert details["constraints_file"] == str(cons)
    rep = {r["id"]: r for r in details["constraints"]}
    assert rep["more-passive-tissue"]["applied"] is True
    assert (rep["more-passive-tissue"]["old"], rep["more-passive-tissue"]["new"]) == (0.5, 0.8)
    assert rep["more-passive-tissue"]["key"] == "build_filter.passive_threshold"
    assert rep["wider-minimal-gap"]["applied"] is False and "disabled" in rep["wider-minimal-gap"]["status"]
    assert "protocol stage" in rep["precise-build-method"]["status"]
    assert "generator" in rep["aqueous-environment"]["status"]
    logged = caplog.text
    assert "more-passive-tissue (build_filter.passive_threshold): applied, 0.5 -> 0.8" in logged
    assert "wider-minimal-gap" in logged and "disabled" in logged
    # a flag typed by hand beats the constraint, which is then reported as overridden
    assert cli(["build-filter", str(f), "--out", str(out), "--constraints", str(cons),
                "--passive-threshold", "0.5"]) == 0
    assert read_csv(out)[0]["B3"] == "pass"
    rep = {r["id"]: r for r in json.loads(out.with_suffix(".json").read_text())["constraints"]}
    assert rep["more-passive-tissue"]["applied"] is False
    assert "overridden by command line (--passive-threshold)" in rep["more-passive-tissue"]["status"]


@pytest.mark.parametrize("key, value, problem", [
    ("build_filter.passive_threshold", "lots", "must be a finite number"),
    ("build_filter.passive_threshold", 1.0, "must be < 1"),
    ("build_filter.min_gap_um", -5, "must be > 0"),
    ("build_filter.gap_rule", "diagonal", "must be one of"),
    ("build_filter.min_gap_width", 3, "unknown build_filter option"),
])
def test_bad_constraint_value_names_file_id_and_key(tmp_path, capsys, key, value, problem):
    f = _good(tmp_path)
    cons = _constraints(tmp_path, {"id": "hand-edited", "key": key, "value": value})
    out = tmp_path / "bf.csv"
    assert cli(["build-filter", str(f), "--out", str(out), "--constraints", str(cons)]) == 1
    err = capsys.readouterr().err
    assert str(cons) in err and "hand-edited" in err and f"'{key}'" in err and problem in err, err
    assert not out.exists()
    # a disabled constraint is not read for its value
    cons = _constraints(tmp_path, {"id": "hand-edited", "key": key, "value": value, "enabled": False})
    assert cli(["build-filter", str(f), "--out", str(out), "--constraints", str(cons)]) == 0
    assert read_csv(out)[0]["failed"] == ""
