"""The rules module (pipeline.build_rules, thesis S7.2, S4.1): each rule on
hand-made designs that break it and nothing else; the filter, the protocol
check, the generator and the feedback rules use these very functions and
defaults; the build record keeps the design file's ``build`` key."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline import build_rules as R
from pipeline.design import CONTRACTILE as C, EMPTY as E, PASSIVE as P, DesignError, load_design, make_design
from pipeline.filters.build_record import NOTE, BuildRecord, build_record, set_build_record


def only_b1() -> np.ndarray:
    """Solid passive cube with a contractile 3-D cross touching all six
    faces: one region per tissue, mostly passive, no gap, but every face
    layer mixes tissues, so no rotation gives single-tissue caps."""
    b = np.full((6, 6, 6), P, np.int8)
    b[:, 2, 2] = C
    b[2, :, 2] = C
    b[2, 2, :] = C
    return b


def only_b2() -> np.ndarray:
    """Passive block with a one-voxel notch cut half-way in (S7.2: gaps must
    be at least two voxels wide)."""
    b = np.full((8, 6, 3), P, np.int8)
    b[3, 0:3, :] = E
    return b


def only_b3() -> np.ndarray:
    """Passive ventral layer under two contractile layers: 1/3 passive."""
    b = np.full((4, 4, 3), C, np.int8)
    b[:, :, 0] = P
    return b


@pytest.mark.parametrize("body,broken", [(only_b1(), "B1"), (only_b2(), "B2"), (only_b3(), "B3")],
                         ids=["only-B1", "only-B2", "only-B3"])
def test_a_design_breaking_one_rule_fails_only_that_rule(body, broken):
    verdicts = {c.name: c for c in R.check_conditionals(body)}
    assert [n for n, c in verdicts.items() if not c.passed] == [broken]
    assert verdicts[broken].reason and all(c.reason == "" for n, c in verdicts.items() if n != broken)
    assert R.first_failed(body).name == broken
    assert R.first_failed(body, [n for n in R.CONDITIONALS if n != broken]) is None


def test_reasons_say_what_is_wrong():
    assert "mixes" in R.b1_contiguous_tissue(only_b1()).reason
    assert "narrow gap" in R.b2_stable_geometry(only_b2()).reason
    assert "33.3%" in R.b3_mostly_passive(only_b3()).reason


def test_b3_threshold_default_is_the_configs():
    half = np.full((2, 2, 2), P, np.int8)
    half[:, :, 1] = C                                   # exactly 50 % passive
    assert R.BuildFilterConfig.passive_threshold == 0.5
    assert not R.b3_mostly_passive(half).passed         # default threshold: strictly more than 50 %
    assert R.b3_mostly_passive(half, 0.4).passed
    assert R.check_conditional("B3", half, R.BuildFilterConfig(passive_threshold=0.4)).passed


def test_unknown_conditional_is_an_error():
    with pytest.raises(ValueError, match="unknown build conditional 'B4'"):
        R.check_conditionals(only_b3(), ["B4"])
    assert R.known_conditionals(["B3", "B1"]) == ("B1", "B3")


# ---------------------------------------------------------------- validity rules (S4.1)
def test_fill_rule():
    b = np.zeros((4, 4, 4), np.int8)
    assert R.fill_problem(b, 0.0) == "fill 0/64 < 0"              # an empty lattice is never valid
    b[:2] = P                                                      # 32 of 64 cells
    assert R.fill_problem(b, 0.5) is None
    assert R.fill_problem(b, 0.51) == "fill 32/64 < 0.51"


def test_actuator_rule():
    b = np.full((3, 3, 3), P, np.int8)
    assert R.actuator_problem(b, 1) == "fewer than 1 contractile voxels"
    b[1, 1, 1] = C
    assert R.actuator_problem(b, 1) is None and R.actuator_problem(b, 2) is not None


def test_validity_checks_fill_then_actuator_then_build_constraints():
    assert R.validity_problem(only_b3(), 0.5, 1) is None
    assert R.validity_problem(only_b3(), 0.5, 1, ("B3",)).startswith("build constraint B3: passive fraction")
    assert R.validity_problem(only_b3(), 0.5, 100, ("B3",)).startswith("fewer than 100")
    assert R.validity_problem(np.zeros((2, 2, 2), np.int8), 0.5, 1, ("B3",)).startswith("fill 0/8")


# ---------------------------------------------------------------- one home
def test_every_user_calls_the_same_rules():
    from pipeline.encoding.genotype import Validity
    from pipeline.evolve import config as evolve_config
    from pipeline.feedback import constraints as feedback
    from pipeline.filters import build_filter
    from pipeline.protocol import buildability

    for name in ("b1_contiguous_tissue", "b2_stable_geometry", "b3_mostly_passive", "check_conditional",
                 "check_conditionals", "first_failed", "build_rotation", "BuildFilterConfig", "CONDITIONALS"):
        assert getattr(build_filter, name) is getattr(R, name)
    assert buildability.check_conditionals is R.check_conditionals
    assert buildability.BuildFilterConfig is R.BuildFilterConfig
    assert evolve_config.BuildFilterConfig is R.BuildFilterConfig and evolve_config.CONDITIONALS is R.CONDITIONALS
    assert feedback.CONDITIONALS is R.CONDITIONALS
    v = Validity(0.5, 1, ("B3",))
    assert v.check(only_b3()) == R.validity_problem(only_b3(), 0.5, 1, ("B3",))


def test_protocol_check_fails_b1_and_b3_by_the_same_rules():
    from pipeline.protocol.buildability import check_design

    assert check_design(make_design(only_b1(), id="x")).failed == ["B1"]
    assert check_design(make_design(only_b3(), id="x")).failed == ["B3"]
    assert check_design(make_design(only_b2(), id="x")).failed == []        # B2 is the build filter's verdict


def test_feedback_defaults_come_from_the_build_filter_config():
    from pipeline.feedback.constraints import RULES, Evidence
    from pipeline.lattice import VOXEL_UM

    rules = {r.id: r for r in RULES}
    ev = Evidence("x", 1.0)
    assert rules["G1"].value({}, ev) == round(R.BuildFilterConfig.min_gap_um + VOXEL_UM, 3)
    assert rules["M1"].value({}, ev) == round(R.BuildFilterConfig.passive_threshold + 0.1, 3)
    assert rules["G1"].value({"build_filter": {"min_gap_um": 50, "body_length_um": 800}}, ev) == 150.0


def test_lab_scale():
    from pipeline.lattice import BODY_LENGTH_UM, VOXEL_UM, voxel_um

    assert BODY_LENGTH_UM == 850.0 and VOXEL_UM == 106.25 and voxel_um(800) == 100.0
    assert R.BuildFilterConfig().body_length_um == BODY_LENGTH_UM


# ---------------------------------------------------------------- build record
OLD_BUILD = {"rotation": [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], "source_id": "c1-r052",
             "source_file": "results/cycle1/champions/designs/c1-r052.design.json", "up": "-x",
             "dorsal": "passive", "ventral": "passive", "note": NOTE}


def _old_file(tmp_path, build):
    """A design file as the build filter wrote it before the record was typed."""
    d = make_design(only_b3(), id="c1-r052")
    p = d.save(tmp_path / "c1-r052.design.json")
    doc = json.loads(p.read_text())
    doc["build"] = build
    p.write_text(json.dumps(doc))
    return p


def test_old_format_file_loads_as_a_record_and_saves_unchanged(tmp_path):
    p = _old_file(tmp_path, OLD_BUILD)
    d = load_design(p)
    rec = build_record(d)
    assert rec.rotation == ((0, 0, 1), (0, 1, 0), (-1, 0, 0)) and rec.up == "-x" and rec.source_id == "c1-r052"
    assert rec.matrix.dtype.kind == "i" and not rec.fallback and rec.forced == ()
    assert rec.to_dict() == OLD_BUILD                               # same JSON shape, same key order
    assert list(rec.to_dict()) == list(OLD_BUILD)
    out = set_build_record(d, rec).save(tmp_path / "again.design.json")
    assert json.loads(out.read_text())["build"] == OLD_BUILD


def test_fallback_records_and_legacy_forced_true(tmp_path):
    forced = dict(OLD_BUILD, forced=["B3"], forced_reason="B3: 33 %", reviewer="kept verbatim")
    rec = BuildRecord.from_dict(forced)
    assert rec.fallback and rec.forced == ("B3",) and rec.other == {"reviewer": "kept verbatim"}
    assert rec.to_dict() == forced
    legacy = BuildRecord.from_dict({"forced": True})
    assert legacy.fallback and legacy.forced == () and legacy.rotation is None
    assert legacy.to_dict() == {"forced": True}
    assert build_record(make_design(only_b3(), id="x")) is None
    d = make_design(only_b3(), id="x")
    d.extra["build"] = {}
    assert build_record(d) is None


@pytest.mark.parametrize("build,key", [({"rotation": [[1, 0], [0, 1]]}, "build.rotation"),
                                       ({"rotation": [[1.5, 0, 0], [0, 1, 0], [0, 0, 1]]}, "build.rotation"),
                                       ({"up": 3}, "build.up"), ({"forced": "B3"}, "build.forced"),
                                       ("yes", "build")])
def test_bad_record_names_file_and_key(tmp_path, build, key):
    d = load_design(_old_file(tmp_path, build))
    with pytest.raises(DesignError, match=rf"c1-r052.design.json: field '{key}': "):
        build_record(d)


def test_orient_for_build_writes_the_record_the_protocol_reads():
    from pipeline.filters.build_filter import judge, orient_for_build
    from pipeline.protocol.buildability import orient_for_layering

    b = np.full((4, 4, 4), P, np.int8)
    b[0, 1:3, 1:3] = C                                  # muscle on the -x face only: caps mix until rotated
    d = make_design(b, id="side")
    v = judge(d)
    assert v.passed and v.rotation is not None
    o = orient_for_build(d, v.rotation)
    rec = build_record(o)
    assert isinstance(rec, BuildRecord) and rec.matrix.tolist() == v.rotation.tolist()
    assert rec.note == NOTE and rec.source_id == "side" and rec.dorsal and rec.ventral
    same, rot, how = orient_for_layering(o)
    assert same is o and rot is None and f"up {rec.up}" in how
