"""Constraints fed back to the next cycle (thesis Fig. 7.1, S6)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from pipeline.feedback.constraints import (RULES, Evidence, apply_constraints, apply_review, derive_constraints,
                                           read_constraints, write_constraints, write_next_config)

CONFIG = {"environment": "land", "generator": {"phase_mode": "cppn", "runs": 4},
          "build_filter": {"min_gap_um": 100.0, "body_length_um": 850.0, "passive_threshold": 0.5},
          "protocol": {}}


def _pass1_evidence():
    """The paper's pass 1: designs touched the floor 52.7 % of the time
    while organisms always touch (S6); behaviour did not transfer."""
    orgs = ["o1", "o2"]
    return {"contact_gap": Evidence("contact_gap", 1.0 - 0.527, orgs),
            "behaviour_transfer_p": Evidence("behaviour_transfer_p", 0.4, orgs),
            "concavity_fill": Evidence("concavity_fill", 0.8, orgs),
            "contractile_excess": Evidence("contractile_excess", 0.2, orgs),
            "structural_error_fraction": Evidence("structural_error_fraction", 0.5, orgs),
            # the build filter's verdicts of the cycle (S7.2): every champion failed B3, one B1
            "unbuildable_share": Evidence("unbuildable_share", 1.0, extra={"failed": {"B1": 1, "B2": 0, "B3": 4}})}


def test_pass1_lessons_become_pass2_constraints():
    cons, quiet = derive_constraints(_pass1_evidence(), CONFIG)
    got = {c["key"]: c["value"] for c in cons}
    assert got["environment"] == "water"
    assert got["generator.phase_mode"] == "random"
    assert got["build_filter.min_gap_um"] == pytest.approx(100.0 + 850.0 / 8)
    assert got["build_filter.passive_threshold"] == pytest.approx(0.6)
    assert got["protocol.build_method"] == "dissociated"
    assert got["generator.build_constraints"] == ["B1", "B3"]
    assert {c["rule"] for c in cons} == {r.id for r in RULES} and not quiet
    c1 = next(c for c in cons if c["rule"] == "C1")
    assert c1["evidence"] == {"metric": "contact_gap", "value": pytest.approx(0.473), "threshold": 0.2,
                              "comparison": ">", "organisms": ["o1", "o2"]}
    assert c1["enabled"] is True and c1["current"] == "land"


def test_build_filter_verdicts_are_evidence_for_generator_constraints(tmp_path):
    """Rule F1: most champions failing B1-B3 in build_filter.csv -> evolve
    under the conditionals they failed; the evidence names them. When the
    generator already has them, the constraint says "no change"."""
    from pipeline.feedback.constraints import build_filter_evidence

    p = tmp_path / "build_filter.csv"
    p.write_text("id,run,rank,B1,B2,B3,failed,reason,error\n"
                 "c1-r001,1,1,pass,pass,fail,B3,x,\nc1-r002,2,2,fail,pass,fail,\"B1, B3\",y,\n"
                 "c1-r003,3,3,pass,pass,pass,,,\nc1-r004,4,4,pass,pass,fail,B3,z,\nbad,5,,,,,,,broken file\n")
    ev = build_filter_evidence(p)
    assert ev.value == pytest.approx(0.75) and ev.extra["failed"] == {"B1": 1, "B2": 0, "B3": 3}
    assert "B3 failed by 3/4 (c1-r001, c1-r002, c1-r004)" in ev.detail
    cons, _ = derive_constraints({"unbuildable_share": ev}, CONFIG)
    (f1,) = cons
    assert f1["key"] == "generator.build_constraints" and f1["value"] == ["B1", "B3"]
    assert f1["current"] == [] and f1["status"] == "change" and "B3 failed by 3/4" in f1["evidence"]["detail"]
    cfg = {**CONFIG, "generator": {**CONFIG["generator"], "build_constraints": ["B1", "B2", "B3"]}}
    (f1,) = derive_constraints({"unbuildable_share": ev}, cfg)[0]
    assert f1["value"] == ["B1", "B2", "B3"] and f1["already_satisfied"] and f1["status"] == "no change"
    assert build_filter_evidence(tmp_path / "missing.csv").value is None


def test_quiet_rules_and_missing_evidence():
    ev = {"contact_gap": Evidence("contact_gap", 0.05), "behaviour_transfer_p": Evidence("behaviour_transfer_p", 0.001),
          "concavity_fill": Evidence("concavity_fill", None, detail="no concavities")}
    cons, quiet = derive_constraints(ev, CONFIG)
    assert cons == []
    why = {q["rule"]: q["why"] for q in quiet}
    assert why["C1"].startswith("not triggered") and why["B1"].startswith("not triggered")
    assert why["G1"].startswith("not evaluated") and why["M1"].startswith("not evaluated")


def test_review_veto_and_apply(tmp_path):
    cons, quiet = derive_constraints(_pass1_evidence(), CONFIG)
    apply_review(cons, {"constraints": [{"id": "wider-minimal-gap", "enabled": False, "note": "shaped early"},
                                        {"id": "more-passive-tissue", "value": 0.55}]})
    path = tmp_path / "constraints.yaml"
    write_constraints(path, cons, quiet, cycle=1)
    text = path.read_text()
    assert text.startswith("# Constraints for the next design-manufacture cycle")
    doc = yaml.safe_load(text)
    assert doc["cycle"] == 1 and doc["next_cycle"] == 2
    new, report = apply_constraints(CONFIG, read_constraints(path))
    assert new["environment"] == "water" and new["generator"]["phase_mode"] == "random"
    assert new["build_filter"]["min_gap_um"] == 100.0            # vetoed
    assert new["build_filter"]["passive_threshold"] == 0.55      # edited by a person
    assert new["protocol"]["build_method"] == "dissociated"
    assert CONFIG["environment"] == "land"                       # input untouched
    assert any(r["why"] == "disabled (vetoed)" for r in report if not r["applied"])
    out = tmp_path / "next.yaml"
    write_next_config(CONFIG, path, out)
    assert yaml.safe_load(out.read_text())["generator"]["phase_mode"] == "random"
    with pytest.raises(ValueError, match="enabled"):
        apply_review(cons, {"constraints": [{"id": "x", "enabled": "no"}]})


def test_generator_reads_the_constraints_file(tmp_path):
    """The file is in the form the generator's config reads (stages/evolve)."""
    from pipeline.evolve.config import apply_constraints as gen_apply, generator_config

    cons, quiet = derive_constraints(_pass1_evidence(), CONFIG)
    path = tmp_path / "constraints.yaml"
    write_constraints(path, cons, quiet, cycle=1)
    cfg = generator_config({"phase_mode": "cppn", "environment": "land"}, "test")
    new, applied = gen_apply(cfg, path)
    assert new.phase_mode == "random" and new.environment == "water"
    assert new.build_constraints == ("B1", "B3") and new.build_filter.passive_threshold == pytest.approx(0.6)
    done = {a.key for a in applied if a.applied}
    assert done == {"environment", "generator.phase_mode", "generator.build_constraints",
                    "build_filter.min_gap_um", "build_filter.passive_threshold"}
    # C1 and B2 both ask for water: the second changes nothing and says so
    env = [a.status for a in applied if a.key == "environment"]
    assert env == ["applied", "no change"]


def test_evidence_text_reads_the_evidence_derive_constraints_writes():
    from pipeline.feedback.constraints import evidence_text
    ev = {"metric": "structural_error_fraction", "value": 0.4712, "threshold": 0.38, "comparison": ">",
          "organisms": ["o1", "o2", "o3", "o4", "o5"]}
    assert evidence_text(ev) == "structural_error_fraction = 0.4712 > 0.38 (5 organisms: o1, o2, o3, o4, …)"
    assert evidence_text(ev, organisms=False) == "structural_error_fraction = 0.4712 > 0.38"
    assert evidence_text(None) == "" and evidence_text("by hand") == "by hand"
