"""``xenoloop protocol``: PDF + CSV files a lab can follow (thesis 7.4, S8)."""

import csv
import shutil
import subprocess

import numpy as np
import pytest
import yaml

from stages.cli import main as cli
from pipeline.design import make_design
from pipeline.protocol.imaging_plan import LAB_DATA_FORMAT, TRACK_COLUMNS

POPPLER = shutil.which("pdfinfo") and shutil.which("pdftotext") and shutil.which("pdfimages")
needs_poppler = pytest.mark.skipif(not POPPLER, reason="poppler-utils not installed")


def buildable():
    """8x6x5 organism: ventral epidermis, cardiac core in z 1-2, dorsal
    epidermis with a 2-voxel slot (187.5 µm at 93.75 µm per voxel)."""
    b = np.zeros((8, 6, 5), np.int8)
    b[:, :, :] = 1
    b[2:6, 1:4, 1:3] = 2
    b[3:5, :, 3:5] = 0
    return make_design(b, id="c1-r007", provenance={"cycle": 1, "run": 7, "seed": 7, "fitness": 1.23})


def _run(tmp_path, design, *extra):
    """Run the CLI in tmp_path with relative paths (the design path is printed
    on the front page, so byte-identity needs identical arguments)."""
    import os
    design.save(tmp_path / f"{design.id}.design.json")
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        rc = cli(["protocol", f"{design.id}.design.json", "--out", "out", *extra])
    finally:
        os.chdir(cwd)
    return rc, tmp_path / "out"


def _text(pdf):
    return subprocess.run(["pdftotext", "-layout", str(pdf), "-"], capture_output=True, text=True,
                          check=True).stdout


def _pages(pdf):
    info = subprocess.run(["pdfinfo", str(pdf)], capture_output=True, text=True, check=True).stdout
    return int(next(l.split()[1] for l in info.splitlines() if l.startswith("Pages:")))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("proto")
    rc, out = _run(tmp, buildable())
    assert rc == 0
    return out


@needs_poppler
def test_pdf_pages_text_and_pictures(built):
    pdf = built / "protocol.pdf"
    assert _pages(pdf) >= 8
    text = _text(pdf)
    for s in ("Realizability protocol", "c1-r007", "Scale and material budget", "Layering (a): stacked tissue",
              "Layering (b): dissociated cells", "Shaping (cautery) plan", "Media, reagents, tools",
              "Imaging and tracking plan", "93.75 µm per voxel", "cardiac in epidermis", "Cut 1. Trim from dorsal (+z)",
              "Heal the stack 1 h at 22 °C", "50.3 mM NaCl", "lab_data/cycle1/", "370 pg", "gentamicin"):
        assert s in text, s
    assert "NOT BUILDABLE" not in text
    # layer table rows: layer 1 ventral epidermis z 0-0, layer 2 cardiac z 1-2
    assert any(l.split()[:3] == ["1", "0–0", "1"] for l in text.splitlines())
    assert any(l.split()[:3] == ["2", "1–2", "2"] for l in text.splitlines())
    # pictures: design render, layer maps, slice maps, one per cut
    imgs = subprocess.run(["pdfimages", "-list", str(pdf)], capture_output=True, text=True,
                          check=True).stdout.splitlines()[2:]
    with open(built / "cuts.csv") as fh:
        n_cuts = len(list(csv.DictReader(fh)))
    assert len(imgs) >= 3 + n_cuts          # design, layer maps, slice maps + one two-view picture per cut


@needs_poppler
def test_stacked_protocol_never_follows_the_dissociated_timeline(built, tmp_path):
    """One method, one timeline: a stacked protocol shapes the healed stack and
    never re-aggregates a sphere; a dissociated one does (S8.2, 7.4)."""
    text = " ".join(_text(built / "protocol.pdf").split())
    assert "from the healed stack" in text and "Re-aggregate into a sphere" not in text
    assert "GFPIII 370 pg" in text and "tdTomato 370 pg" in text and "Notch ICD 370 pg" in text
    rc, out = _run(tmp_path, buildable(), "--build-method", "dissociated")
    assert rc == 0
    text = " ".join(_text(out / "protocol.pdf").split())
    assert "from the spherical re-aggregate" in text and "Re-aggregate into a sphere" in text
    assert "Stack the layers" not in text


def test_csvs_stand_alone_with_units(built):
    with open(built / "layers.csv") as fh:
        rows = list(csv.DictReader(fh))
    stacked = [r for r in rows if r["method"] == "stacked"]
    assert [(r["z_first"], r["z_last"], r["tissue"]) for r in stacked] == [
        ("0", "0", "epidermis"), ("1", "2", "cardiac in epidermis"), ("3", "4", "epidermis")]
    assert stacked[1]["cardiac_x_min_um"] == "187.5" and stacked[1]["cardiac_x_max_um"] == "562.5"
    assert stacked[1]["thickness_um"] == "187.5"
    assert len([r for r in rows if r["method"] == "dissociated"]) == 5
    with open(built / "cuts.csv") as fh:
        cuts = list(csv.DictReader(fh))
    assert cuts and cuts[0]["cut"] == "1"
    assert {"x_min_um", "depth_um", "concavity_um", "volume_um3", "side"} <= set(cuts[0])
    assert {c["side"] for c in cuts} <= {"dorsal", "ventral", "lateral", "enclosed"}
    with open(built / "schedule.csv") as fh:
        sched = list(csv.DictReader(fh))
    assert sched[0]["id"] == "inject" and "temperature_C" in sched[0]
    with open(built / "reagents.csv") as fh:
        reag = list(csv.DictReader(fh))
    assert any(r["catalog_number"] == "MC-2010" for r in reag)


def test_lab_templates_match_the_lab_data_layout(built):
    meta_p = built / "lab_templates" / "cycle1" / "c1-r007-o01" / "metadata.yaml"
    meta = yaml.safe_load(meta_p.read_text())
    assert meta["format"] == LAB_DATA_FORMAT and meta["design_id"] == "c1-r007" and meta["cycle"] == 1
    assert len(meta["images"]) == 4 and meta["images"][0]["channels"] == "fitc+tritc"
    assert [t["orientation"] for t in meta["tracks"]] == ["upright"] * 5 + ["inverted"] * 5
    assert meta["tracks"][0]["file"] == "tracks/c1-r007-o01_upright_run01.csv"
    assert meta["tracks"][0]["fps"] == 30 and meta["tracks"][0]["duration_s"] == 600
    assert len(list((built / "lab_templates" / "cycle1").iterdir())) == 6
    assert (built / "lab_templates" / "track_template.csv").read_text().strip() == ",".join(TRACK_COLUMNS)


def test_filled_template_is_read_by_the_lab_data_loader(built, tmp_path):
    """Fill one template as a lab would and read it with the transfer stage's reader."""
    loader = pytest.importorskip("pipeline.labdata.loader")
    cv2 = pytest.importorskip("cv2")
    org = tmp_path / "lab_data" / "cycle1" / "c1-r007-o01"
    shutil.copytree(built / "lab_templates" / "cycle1" / "c1-r007-o01", org)
    meta = yaml.safe_load((org / "metadata.yaml").read_text())
    meta["um_per_px"] = 5.0
    img = np.zeros((40, 40), np.uint8)
    img[10:30, 10:30] = 200
    for e in meta["images"]:
        cv2.imwrite(str(org / e["fitc"]), img)
        cv2.imwrite(str(org / e["tritc"]), img // 2)
    for e in meta["tracks"][:2]:
        (org / e["file"]).write_text("t_s,x_um,y_um\n0,0,0\n1,5,1\n2,10,2\n")
    (org / "metadata.yaml").write_text(yaml.safe_dump(meta))
    o, errors = loader.load_organism(org, known_designs=["c1-r007"])
    assert o is not None and o.design_id == "c1-r007"
    assert len(o.images) == 4
    assert len(o.tracks) == 2 and o.tracks[0].orientation == "upright"
    assert len(errors) == 8          # the 8 tracks not filmed yet are reported, not fatal


@needs_poppler
def test_refused_without_force_and_stamped_with_force(tmp_path, capsys):
    half = np.ones((4, 4, 2), np.int8)
    half[:, :, 1] = 2                               # 50 % passive: fails B3
    d = make_design(half, id="muscle")
    rc, out = _run(tmp_path, d)
    assert rc == 3
    err = capsys.readouterr().err
    assert "refused" in err and "B3" in err and "--force" in err
    assert not out.exists() or not any(out.iterdir())
    rc, out = _run(tmp_path, d, "--force")
    assert rc == 0
    text = _text(out / "protocol.pdf")
    assert "NOT BUILDABLE: B3 FAILED" in text
    assert text.count("NOT BUILDABLE: B3 FAILED") >= _pages(out / "protocol.pdf")   # every page
    assert "Printed with --force." in text


def test_fallback_design_is_printed_stamped_and_says_why(tmp_path):
    half = np.ones((4, 4, 2), np.int8)
    half[:, :, 1] = 2                               # 50 % passive: fails B3
    d = make_design(half, id="fallback")
    d.extra["build"] = {"forced": True}             # as build-filter --fallback top marks it
    rc, out = _run(tmp_path, d)
    assert rc == 0
    text = " ".join(_text(out / "protocol.pdf").split())
    assert "NOT BUILDABLE: B3 FAILED" in text
    assert "passed it on as its fallback" in text and "Printed with --force." not in text


def test_refused_by_build_filter_row(tmp_path, capsys):
    bf = tmp_path / "build_filter.csv"
    bf.write_text("id,run,rank,B1,B2,B3,failed,reason\nc1-r007,7,1,pass,fail,pass,B2,slot 1 voxel wide\n")
    rc, out = _run(tmp_path, buildable(), "--build-filter", str(bf))
    assert rc == 3 and "B2" in capsys.readouterr().err


def test_same_inputs_same_bytes(built, tmp_path):
    rc, out = _run(tmp_path, buildable())
    assert rc == 0
    for f in ("protocol.pdf", "layers.csv", "cuts.csv", "schedule.csv", "reagents.csv"):
        assert (out / f).read_bytes() == (built / f).read_bytes(), f


# -------------------------------------------------- build method (S8.2), from a flag or a constraint
S1 = {"id": "precise-build-method", "rule": "S1", "key": "protocol.build_method", "value": "dissociated",
      "enabled": True,
      "rationale": "Structural error exceeds the paper's 38 % of the body diameter (S9.1): build with "
                   "dissociated cells placed by design location (S8.2).",
      "evidence": {"metric": "structural_error_fraction", "value": 0.47, "threshold": 0.38, "comparison": ">",
                   "organisms": ["c1-r007-o01", "c1-r007-o02"]}}


def _constraints(tmp_path, *items):
    (tmp_path / "constraints.yaml").write_text(yaml.safe_dump(
        {"format": "xenoloop.constraints/1", "cycle": 1, "constraints": list(items)}))
    return "constraints.yaml"                      # relative: _run works in tmp_path


def _front(pdf):
    return " ".join(subprocess.run(["pdftotext", "-f", "1", "-l", "1", str(pdf), "-"], capture_output=True,
                                   text=True, check=True).stdout.split())


def _method_outputs(out):
    meta = yaml.safe_load((out / "lab_templates" / "cycle1" / "c1-r007-o01" / "metadata.yaml").read_text())
    with open(out / "layers.csv") as fh:
        layers = list(csv.DictReader(fh))
    with open(out / "budget.csv") as fh:
        budget = list(csv.DictReader(fh))
    return meta["build_method"], {r["method"] for r in layers if r["chosen"] == "yes"}, budget[0]


@needs_poppler
def test_default_build_method_is_stacked_and_said_so(built):
    front = _front(built / "protocol.pdf")
    assert "Build method: stacked tissue layers — follow section 4" in front
    assert "Why: default" in front
    method, chosen, first = _method_outputs(built)
    assert method == "stacked" and chosen == {"stacked"}
    assert (first["quantity"], first["value"]) == ("build method", "stacked")


@needs_poppler
def test_build_method_flag_dissociated(tmp_path):
    rc, out = _run(tmp_path, buildable(), "--build-method", "dissociated")
    assert rc == 0
    front = _front(out / "protocol.pdf")
    assert "Build method: dissociated cells — follow section 5" in front
    assert "set on the command line (--build-method)" in front
    method, chosen, first = _method_outputs(out)
    assert method == "dissociated" and chosen == {"dissociated"}
    assert (first["quantity"], first["value"]) == ("build method", "dissociated")
    text = " ".join(_text(out / "protocol.pdf").split())
    assert "Layering (b): dissociated cells in a 1 mm well FOLLOW THIS METHOD" in text
    assert "Layering (a): stacked tissue layers Alternative method, for reference only" in text


@needs_poppler
def test_constraint_sets_build_method_and_front_page_says_why(tmp_path):
    cons = _constraints(tmp_path, S1, {"id": "more-passive-tissue", "key": "build_filter.passive_threshold",
                                       "value": 0.6})
    rc, out = _run(tmp_path, buildable(), "--constraints", cons)
    assert rc == 0
    front = _front(out / "protocol.pdf")
    assert "Build method: dissociated cells — follow section 5" in front
    assert "constraint precise-build-method (rule S1, constraints.yaml)" in front
    assert "Structural error exceeds the paper's 38 %" in front                  # its rationale
    assert "structural_error_fraction = 0.47 > 0.38" in front                    # and evidence
    assert "1 constraint for other stages (not read here)" in front
    assert _method_outputs(out)[:2] == ("dissociated", {"dissociated"})
    # same inputs, same bytes (the front page's reason included)
    again = tmp_path / "again"
    again.mkdir()
    _constraints(again, S1, {"id": "more-passive-tissue", "key": "build_filter.passive_threshold", "value": 0.6})
    assert _run(again, buildable(), "--constraints", cons)[0] == 0
    assert (again / "out" / "protocol.pdf").read_bytes() == (out / "protocol.pdf").read_bytes()


def test_method_precedence_config_constraint_flag(tmp_path):
    """config < constraints < flags; a vetoed constraint is not applied."""
    import argparse

    from pipeline.protocol.method import method_choice
    from stages.protocol import resolve_settings

    def choose(*argv):
        p = argparse.ArgumentParser()
        from stages.protocol import register
        register(p.add_subparsers())
        return method_choice(resolve_settings(p.parse_args(["protocol", "d.json", "--out", "o", *argv])))

    cons = str(tmp_path / _constraints(tmp_path, S1))
    assert choose().method == "stacked" and choose().source == "default"
    m = choose("--settings", '{"build_method": "stacked", "force": false}', "--constraints", cons)
    assert (m.method, m.source, m.constraint_id) == ("dissociated", "constraint", "precise-build-method")
    m = choose("--constraints", cons, "--build-method", "stacked")
    assert (m.method, m.source) == ("stacked", "command line") and "overridden by command line" in m.note
    _constraints(tmp_path, {**S1, "enabled": False})
    m = choose("--constraints", cons)
    assert (m.method, m.source) == ("stacked", "default") and "disabled" in m.why()
    m = choose("--settings", '{"build_method": "dissociated"}')
    assert (m.method, m.source) == ("dissociated", "config")


def test_bad_build_method_constraint_names_file_id_and_key(tmp_path, capsys):
    cons = _constraints(tmp_path, {**S1, "value": "glued"})
    rc, out = _run(tmp_path, buildable(), "--constraints", cons)
    err = capsys.readouterr().err
    assert rc == 1 and not out.exists()
    assert "constraints.yaml" in err and "precise-build-method" in err and "'protocol.build_method'" in err
    assert "stacked" in err and "glued" in err


# -------------------------------------------------- front page, maps, imaging page: readable
def test_provenance_reads_as_lines_with_units():
    from pipeline.protocol.provenance import provenance_lines, sig3
    assert [sig3(v) for v in (1.23456, 1234.5, 0.012345, 9.999, 0.5)] == ["1.23", "1230", "0.0123", "10.0", "0.500"]
    prov = {"cycle": 1, "run": 52, "seed": 52, "generation": 880, "generations": 1000, "fitness": 0.0123456,
            "stage": "generator", "environment": "water",
            "config": {"population": 50, "lattice": [8, 8, 7], "seconds": 10.0, "phase_range": [-1.5708, 1.5708],
                       "objectives": [{"name": "displacement", "sense": "max"}]},
            "constraints": [{"id": "more-passive", "key": "build_filter.passive_threshold", "value": 0.6,
                             "applied": True}]}
    lines = dict(provenance_lines(prov))
    assert lines["origin"] == "cycle 1, run 52, seed 52, champion from generation 880 of 1000, written by the generator"
    assert lines["fitness"].startswith("0.0123 m (12.3 mm) net planar displacement") and "over 10.0 s" in lines["fitness"]
    assert "population 50" in lines["generator settings"] and "lattice 8×8×7" in lines["generator settings"]
    assert "phase range -1.57 to 1.57" in lines["generator settings"]
    assert lines["constraints"] == "more-passive (build_filter.passive_threshold = 0.600, applied)"
    for text in lines.values():
        assert not any(ch in text for ch in "{}[]'"), text


@needs_poppler
def test_front_page_is_readable(built):
    front = _front(built / "protocol.pdf")
    assert "fitness 1.23 m net planar displacement" in front
    assert "origin cycle 1, run 7, seed 7" in front
    assert "{" not in front and "provenance." not in front
    # the 3-D picture is printed at least 150 mm wide (its µm labels stay readable)
    lst = subprocess.run(["pdfimages", "-f", "1", "-l", "1", "-list", str(built / "protocol.pdf")],
                         capture_output=True, text=True, check=True).stdout.splitlines()[2:]
    width_mm = max(int(r.split()[3]) / int(r.split()[12]) * 25.4 for r in lst)
    assert width_mm >= 150


def test_tissue_maps_have_a_no_tissue_legend_and_print_at_full_size(tmp_path, monkeypatch):
    from pipeline.protocol import figures
    from pipeline.protocol.layering import stacked_bands
    seen = []
    monkeypatch.setattr(figures.plt, "close", lambda fig: seen.append(fig))
    b = np.ones((4, 4, 3), np.int8)
    b[1:3, 1:3, 1] = 2
    b[0, 0, 2] = 0
    bands = stacked_bands(b, 100.0)
    figures.band_maps(bands, 100.0, tmp_path / "m.png", [str(x.index) for x in bands])
    (fig,) = seen
    labels = [t.get_text() for lg in fig.legends for t in lg.get_texts()]
    assert labels == ["epidermis (passive)", "cardiac (contractile)", "no tissue"]
    sizes = [t.get_fontsize() for ax in fig.axes for t in ax.get_xticklabels() + [ax.xaxis.label, ax.title]]
    assert min(sizes) >= 7                          # points at the printed size (placed at 100 %)
    from pipeline.protocol.pdf import _maps_width
    w_in = fig.get_size_inches()[0]
    assert _maps_width(len(bands)) == pytest.approx(w_in * 25.4)


@needs_poppler
def test_imaging_page_prints_real_file_names(built):
    text = _text(built / "protocol.pdf")
    page = text[text.index("Imaging and tracking plan"):]
    assert "tracks/c1-r007-o01_upright_run01.csv" in page and "c1-r007-o01_inverted_run05.csv" in page
    assert "images/c1-r007-o01_dorsal_FITC.png" in page
    assert "{" not in page and "}" not in page
