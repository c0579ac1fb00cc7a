"""From transfer discrepancies to constraints for the next cycle (thesis
Fig. 7.1 "constraints fed back", S6, S7.2, S9).

The rules are this table, not hidden logic. Each rule reads one metric of
the transfer evidence; when the comparison holds, it writes one
constraint: a dotted config key and the value the next cycle should use.
The first four are the paper's own pass-1 -> pass-2 lessons; the last two
come from the structure scores.

====  =========================  ====  =========  ================================  ===========================
rule  metric                     cmp   threshold  constraint (key = value)          lesson
====  =========================  ====  =========  ================================  ===========================
C1    contact_gap                >     0.20       environment = water               S6: organisms always touch
                                                                                    the dish (negative
                                                                                    buoyancy) while designs
                                                                                    bounded through the air
                                                                                    (52.7 % floor contact) ->
                                                                                    aqueous: drag, g = -0.1
B1    behaviour_transfer_p       >=    0.05       generator.phase_mode = random     S6: behaviour did not
                                                                                    transfer under precise
                                                                                    (co-evolved) actuation ->
                                                                                    random phase offsets fixed
                                                                                    per clade
B2    behaviour_transfer_p       >=    0.05       environment = water               S6: ... and 2 Hz actuation
                                                                                    (the water preset's freq)
G1    concavity_fill             >     0.50       build_filter.min_gap_um =         S7.2, Fig. S7: concavities
                                                  current + 1 voxel                 closed in tissue -> wider
                                                                                    minimal gap
M1    contractile_excess         >     0.10       build_filter.passive_threshold    S7.2 B3: too much muscle ->
                                                  = min(current + 0.1, 0.9)         higher passive fraction
S1    structural_error_fraction  >     0.38       protocol.build_method =           S8.2, S9.1: tissue placement
                                                  dissociated                       worse than the paper's 38 %
                                                                                    of the diameter -> the more
                                                                                    precise build method
F1    unbuildable_share          >     0.50       generator.build_constraints =     S7.2: most run champions
                                                  current + the conditionals        failed the build filter ->
                                                  the champions failed              evolve under those
                                                                                    conditionals (build-aware
                                                                                    generator)
====  =========================  ====  =========  ================================  ===========================

Metrics (computed by ``stages/transfer.py``):

``contact_gap``                vivo floor-contact fraction (metadata
                               ``contact_fraction``; 1.0 assumed from S6's
                               observation when not given) minus the mean
                               in-silico contact fraction, upright runs
``behaviour_transfer_p``       the larger BH-adjusted p of the heading test
                               and the in-vivo upright-vs-inverted test
``concavity_fill``             mean over pictures (with a concavity of at
                               least 3 % of the frame) of the share of the
                               silico silhouette's concavity (convex hull
                               minus silhouette) covered by tissue in vivo
``contractile_excess``         mean over pictures of (vivo - silico)
                               contractile share of the tissue pixels
``structural_error_fraction``  mean structural error / organism diameter
``unbuildable_share``          share of the cycle's judged champions that
                               fail any of B1-B3 in ``build_filter.csv``
                               (:func:`build_filter_evidence`; the failed
                               conditionals travel in the evidence)

Cycle N+1 reads cycle N's ``constraints.yaml`` (the workflow makes it an
input of those jobs): the generator its ``environment`` and ``generator.*``
keys (``stages/evolve.py --constraints``), the build filter its
``build_filter.*`` keys and the protocol stage its ``protocol.*`` keys
(``--constraints`` of each; :mod:`pipeline.settings`). Each applies only its
own keys, reports the others as not applied, and ranks the constraints
above the config and below command-line flags.

A person edits ``constraints.yaml`` or vetoes a constraint with
``enabled: false`` before the next cycle runs. Decisions that must survive
a rerun of the transfer stage go in ``lab_data/cycle{N}/constraints.review.yaml``
(``{constraints: [{id, enabled, value}]}``); the stage copies them over
and marks those constraints ``reviewed: true``.
"""

from __future__ import annotations

import copy
import operator
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import yaml

from pipeline.filters.build_filter import BuildFilterConfig
from pipeline.io import write_text_atomic

#: the build filter's defaults (one place: its dataclass), for a config that leaves them out
_BF = BuildFilterConfig()

FORMAT = "xenoloop.constraints/1"
_CMP = {">": operator.gt, ">=": operator.ge, "<": operator.lt, "<=": operator.le}


@dataclass(frozen=True)
class Rule:
    id: str
    constraint_id: str
    metric: str
    cmp: str
    threshold: float
    key: str
    value: Callable[[Mapping[str, Any], "Evidence"], Any]   # (config, evidence) -> value
    rationale: str
    describe_value: str


def _get(cfg: Mapping[str, Any], dotted: str, default: Any = None) -> Any:
    cur: Any = cfg
    for part in dotted.split("."):
        if not isinstance(cur, Mapping) or part not in cur:
            return default
        cur = cur[part]
    return cur


def _voxel_um(cfg: Mapping[str, Any]) -> float:
    return float(_get(cfg, "build_filter.body_length_um", None) or _BF.body_length_um) / 8.0


RULES: tuple[Rule, ...] = (
    Rule("C1", "aqueous-environment", "contact_gap", ">", 0.20, "environment", lambda c, ev: "water",
         "Built organisms keep their ventral surface on the dish (negative buoyancy, S6) while the "
         "designs spend time off the floor: simulate in water (drag on exposed faces, buoyant "
         "gravity -0.1 m/s^2).", "water"),
    Rule("B1", "random-phase-per-clade", "behaviour_transfer_p", ">=", 0.05, "generator.phase_mode",
         lambda c, ev: "random",
         "Behaviour did not transfer under precisely tuned actuation (S6): give each new random "
         "individual random phase offsets U(-pi/2, pi/2), inherited unchanged by its clade.", "random"),
    Rule("B2", "actuation-2hz", "behaviour_transfer_p", ">=", 0.05, "environment", lambda c, ev: "water",
         "Cardiac tissue cannot follow fast precise gaits (S6): actuate at 2 Hz (the water "
         "environment's frequency).", "water"),
    Rule("G1", "wider-minimal-gap", "concavity_fill", ">", 0.50, "build_filter.min_gap_um",
         lambda c, ev: round(float(_get(c, "build_filter.min_gap_um", None) or _BF.min_gap_um) + _voxel_um(c), 3),
         "Concavities of the design closed in tissue (S7.2, Fig. S7): require wider gaps "
         "(current minimal gap + one voxel).", "current + 1 voxel"),
    Rule("M1", "more-passive-tissue", "contractile_excess", ">", 0.10, "build_filter.passive_threshold",
         lambda c, ev: round(min(float(_get(c, "build_filter.passive_threshold", None) or _BF.passive_threshold) + 0.1, 0.9), 3),
         "Cardiac tissue covers more of the built organism than designed (S7.2 B3: muscle is "
         "metabolically expensive, keep room for payloads): raise the passive fraction.",
         "min(current + 0.1, 0.9)"),
    Rule("S1", "precise-build-method", "structural_error_fraction", ">", 0.38, "protocol.build_method",
         lambda c, ev: "dissociated",
         "Structural error exceeds the paper's 38 % of the body diameter (S9.1): build with dissociated "
         "cells placed by design location (S8.2), slower but more precise than stacked layers.",
         "dissociated"),
    Rule("F1", "build-aware-generator", "unbuildable_share", ">", 0.50, "generator.build_constraints",
         lambda c, ev: _with_failed(_get(c, "generator.build_constraints", []), ev),
         "Most run champions failed the build filter (S7.2), so the lab was offered nothing it can build: "
         "let the generator evolve only designs that pass the conditionals they failed, judged by the "
         "build filter's own rules.", "current + the conditionals the champions failed"),
)

CONDITIONAL_NAMES = ("B1", "B2", "B3")


def _with_failed(current: Any, ev: "Evidence") -> list[str]:
    have = set(current or [])
    have |= {k for k, n in (ev.extra.get("failed") or {}).items() if n}
    return [k for k in CONDITIONAL_NAMES if k in have]


@dataclass
class Evidence:
    """One metric measured by the transfer stage."""

    metric: str
    value: float | None
    organisms: list[str] = field(default_factory=list)
    detail: str = ""
    extra: dict = field(default_factory=dict)      # metric-specific facts a rule's value may use


def build_filter_evidence(path: Any) -> Evidence:
    """The build filter's verdicts of one cycle (``build_filter.csv``, Fig.
    S4) as evidence for the next cycle's generator constraints (rule F1):
    ``unbuildable_share`` = share of the judged champions failing any of
    B1-B3; ``extra['failed']`` counts the champions failing each. A missing
    or unreadable table is no evidence (value None)."""
    import csv
    import re

    try:
        with open(path, newline="") as fh:
            rows = [r for r in csv.DictReader(fh) if not (r.get("error") or "").strip()]
    except (OSError, csv.Error) as exc:
        return Evidence("unbuildable_share", None, detail=f"{path}: {exc}")
    if not rows:
        return Evidence("unbuildable_share", None, detail=f"{path}: no judged design")
    failed = {k: [r.get("id", "?") for r in rows if k in re.findall(r"B[123]", r.get("failed") or "")]
              for k in CONDITIONAL_NAMES}
    bad = [r.get("id", "?") for r in rows if re.findall(r"B[123]", r.get("failed") or "")]
    detail = "; ".join(f"{k} failed by {len(v)}/{len(rows)}" + (f" ({', '.join(v[:4])}{', ...' if len(v) > 4 else ''})"
                                                               if v else "") for k, v in failed.items())
    return Evidence("unbuildable_share", len(bad) / len(rows), organisms=[],
                    detail=f"build filter {path}: {detail}",
                    extra={"failed": {k: len(v) for k, v in failed.items()}, "judged": len(rows), "designs": bad})

def derive_constraints(evidence: Mapping[str, Evidence], config: Mapping[str, Any],
                       rules: Sequence[Rule] = RULES) -> tuple[list[dict], list[dict]]:
    """Evaluate the rule table; returns (constraints, rules not triggered or
    not evaluable)."""
    out, quiet = [], []
    for r in rules:
        ev = evidence.get(r.metric)
        if ev is None or ev.value is None:
            quiet.append({"rule": r.id, "metric": r.metric, "value": None, "threshold": r.threshold,
                          "why": "not evaluated: no data" + (f" ({ev.detail})" if ev and ev.detail else "")})
            continue
        v = float(ev.value)
        if not _CMP[r.cmp](v, r.threshold):
            quiet.append({"rule": r.id, "metric": r.metric, "value": round(v, 6), "threshold": r.threshold,
                          "why": f"not triggered: {v:.4g} {r.cmp} {r.threshold} is false"})
            continue
        value = r.value(config, ev)
        current = _get(config, r.key)
        if r.key == "generator.build_constraints" and current is None:
            current = []                     # unset = the thesis's unconstrained search
        evidence_d = {"metric": r.metric, "value": round(v, 6), "threshold": r.threshold,
                      "comparison": r.cmp, "organisms": sorted(ev.organisms)}
        if ev.detail:
            evidence_d["detail"] = ev.detail
        same = current == value
        out.append({"id": r.constraint_id, "rule": r.id, "key": r.key, "value": value,
                    "current": current, "already_satisfied": same,
                    "status": "no change" if same else "change",
                    "evidence": evidence_d, "rationale": r.rationale, "enabled": True})
    return out, quiet


def evidence_text(ev: Any, organisms: bool = True) -> str:
    """One line for a constraint's ``evidence`` as :func:`derive_constraints`
    writes it: "metric = value cmp threshold (n organisms: ...)"."""
    if not isinstance(ev, Mapping):
        return "" if ev is None else str(ev)
    text = ""
    if "metric" in ev and "value" in ev:
        v = ev["value"]
        text = f"{ev['metric']} = {v:.4g}" if isinstance(v, (int, float)) else f"{ev['metric']} = {v}"
        if "comparison" in ev and "threshold" in ev:
            text += f" {ev['comparison']} {ev['threshold']}"
    orgs = (ev.get("organisms") or []) if organisms else []
    if orgs:
        text += (f" ({len(orgs)} organism{'s' if len(orgs) != 1 else ''}: {', '.join(map(str, orgs[:4]))}"
                 f"{', …' if len(orgs) > 4 else ''})")
    return text.strip()


def apply_review(constraints: list[dict], review: Mapping[str, Any] | None, source: str = "review") -> list[dict]:
    """Copy a person's decisions ({id, enabled, value}) onto constraints."""
    if not review:
        return constraints
    items = review.get("constraints") if isinstance(review, Mapping) else None
    if not isinstance(items, list):
        raise ValueError(f"{source}: key 'constraints': must be a list of {{id, enabled, value}}")
    by_id = {}
    for i, it in enumerate(items):
        if not isinstance(it, Mapping) or "id" not in it:
            raise ValueError(f"{source}: constraints[{i}]: needs an 'id'")
        if "enabled" in it and not isinstance(it["enabled"], bool):
            raise ValueError(f"{source}: constraints[{i}].enabled: must be true or false")
        by_id[str(it["id"])] = it
    for c in constraints:
        it = by_id.get(c["id"])
        if it is None:
            continue
        if "enabled" in it:
            c["enabled"] = it["enabled"]
        if "value" in it:
            c["value"] = it["value"]
        c["reviewed"] = True
        if it.get("note"):
            c["review_note"] = str(it["note"])
    return constraints


HEADER = """\
# Constraints for the next design-manufacture cycle (thesis Fig. 7.1, S6).
# Written by `xenoloop transfer` from the transferability filter's evidence;
# the rule table is in pipeline/feedback/constraints.py.
# Edit a value, or veto a constraint with `enabled: false`, before the next
# cycle runs; the generator reads `environment` and `generator.*` keys, the
# build filter `build_filter.*`, the protocol stage `protocol.*`.
# `status: no change` marks a constraint whose value is already in force
# (it is reported as "no change" by the stages, never as applied).
# To keep a decision when this file is regenerated, put it in
# lab_data/cycle{N}/constraints.review.yaml.
"""


def write_constraints(path, constraints: list[dict], not_triggered: list[dict], *, cycle: int | None,
                      sources: Mapping[str, Any] | None = None) -> None:
    doc = {"format": FORMAT, "cycle": cycle, "next_cycle": (cycle + 1) if cycle is not None else None,
           "sources": dict(sources or {}), "constraints": constraints, "not_triggered": not_triggered}
    write_text_atomic(path, HEADER + yaml.safe_dump(doc, sort_keys=False, allow_unicode=False, width=100))


def read_constraints(path) -> list[dict]:
    """The constraints of a ``constraints.yaml``; a missing, unreadable or
    invalid file is a :class:`pipeline.io.InputFileError` naming it."""
    from pipeline.io import load_yaml

    data = load_yaml(path)
    if not isinstance(data, dict) or not isinstance(data.get("constraints"), list):
        raise ValueError(f"{path}: key 'constraints': must be a list")
    for i, c in enumerate(data["constraints"]):
        if not isinstance(c, dict) or "key" not in c or "value" not in c:
            raise ValueError(f"{path}: constraints[{i}]: needs 'key' and 'value'")
        if not isinstance(c.get("enabled", True), bool):
            raise ValueError(f"{path}: constraints[{i}].enabled: must be true or false")
    return data["constraints"]


def apply_constraints(config: Mapping[str, Any], constraints: Sequence[Mapping[str, Any]]
                      ) -> tuple[dict, list[dict]]:
    """A copy of ``config`` with every enabled constraint's dotted key set
    to its value; returns (new config, what was applied / skipped)."""
    new = copy.deepcopy(dict(config))
    report = []
    for c in constraints:
        key, value = str(c["key"]), c["value"]
        if not c.get("enabled", True):
            report.append({"id": c.get("id"), "key": key, "applied": False, "why": "disabled (vetoed)"})
            continue
        parts = key.split(".")
        cur = new
        for p in parts[:-1]:
            nxt = cur.get(p)
            if not isinstance(nxt, dict):
                nxt = {} if nxt is None else None
                if nxt is None:
                    raise ValueError(f"constraint {c.get('id')}: key '{key}': '{p}' is not a section")
                cur[p] = nxt
            cur = nxt
        old = cur.get(parts[-1])
        cur[parts[-1]] = value
        report.append({"id": c.get("id"), "key": key, "applied": True, "old": old, "new": value})
    return new, report


def write_next_config(config: Mapping[str, Any], constraints_path, out_path) -> list[dict]:
    """Write the next cycle's config (YAML) with the constraints applied."""
    new, report = apply_constraints(config, read_constraints(constraints_path))
    write_text_atomic(out_path, "# next-cycle config: " + str(constraints_path) + " applied\n"
                      + yaml.safe_dump(new, sort_keys=False))
    return report
