"""The gather step of the transferability filter (thesis S9, Fig. 7.1):
from the per-organism structure scores and the per-design silico runs
(reused or computed), the tables, the S9.1 statistics, the evidence, the
constraints for the next cycle, the Fig. 7.4 plots and the report. The file
layout is the ``xenoloop transfer`` command's (``stages/transfer.py``)."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from pipeline.design import Design
from pipeline.feedback.constraints import (apply_review, build_filter_evidence, derive_constraints,
                                           write_constraints, write_next_config)
from pipeline.io import load_json, load_yaml, output_path, write_csv_atomic, write_json_atomic
from pipeline.labdata.loader import LabFileError, load_cycle, organism_folders
from pipeline.transfer.behaviour import (BEHAVIOUR_COLUMNS, SILICO_COLUMNS, behaviour_stats, load_silico,
                                         silico_for, silico_rows)
from pipeline.transfer.config import TransferConfig
from pipeline.transfer.evidence import transfer_evidence
from pipeline.transfer.report import json_safe, write_report
from pipeline.transfer.structure import STRUCTURE_COLUMNS, score_organism, structure_row

log = logging.getLogger("xenoloop.transfer")


def gather(lab_dir: Path, designs: dict[str, Design], design_errors: list[LabFileError], tc: TransferConfig,
           out: Path, cfg: dict, cycle: int | None, review: Path | None, compute_missing: bool = True,
           reuse: bool = True, build_filter: Path | None = None) -> int:
    """Everything from the per-organism and per-design results (reused from
    ``out`` when ``reuse``, else recomputed), then the tables, statistics,
    constraints and report (S9). A lab folder that is missing, holds no
    organism or none that can be read is a :class:`LabFileError`.
    ``build_filter`` (this cycle's build_filter.csv) adds its verdicts to the
    evidence for the next cycle's constraints."""
    from pipeline.behaviour.plot import plot_transfer

    folders = organism_folders(lab_dir)   # missing or empty: an error, not an empty constraints.yaml
    lab = load_cycle(lab_dir, designs.keys())
    if not lab.organisms:
        first = lab.errors[0] if lab.errors else "no metadata.yaml could be read"
        raise LabFileError(lab_dir, "organisms", f"none of its {len(folders)} organism folder(s) could be read "
                                                 f"({len(lab.errors)} error(s); first: {first})")
    errors = [e.to_dict() for e in design_errors] + [e.to_dict() for e in lab.errors]
    warnings = [w for o in lab.organisms for w in o.warnings]
    for w in warnings:
        log.warning("%s", w)
    cache: dict = {}
    structure_rows, struct_all = [], []
    for folder in folders:
        sp = out / "organisms" / folder.name / "structure.json"
        res = load_json(sp) if reuse and sp.exists() else (
            score_organism(folder, designs, tc, out, cache) if compute_missing else None)
        if res is None:
            continue
        for e in res.get("errors", []):
            if e not in errors and not any(e["file"] == x["file"] and e["problem"] == x["problem"] for x in errors):
                errors.append(e)
        for im in res["images"]:
            struct_all.append((res["organism"], im["declared"]))
            structure_rows.append(structure_row(res["organism"], im))
    write_csv_atomic(out / "structure.csv", STRUCTURE_COLUMNS, structure_rows)

    by_design: dict[str, list] = {}
    for org in lab.organisms:
        by_design.setdefault(org.design_id, []).append(org)
    stats: dict[str, Any] = {"lab_dir": str(lab_dir), "smooth_sigma_s": tc.smooth_sigma_s, "designs": {}}
    beh_rows, sil_rows = [], []
    for did, orgs in sorted(by_design.items()):
        sb = load_silico(output_path(out, f"silico/{did}.json"), tc) if reuse else None
        if sb is None and compute_missing and tc.runs > 0:
            sb = silico_for(designs[did], tc, out)
        st, rows = behaviour_stats(did, orgs, sb, tc)
        stats["designs"][did] = st
        beh_rows += rows
        if sb is not None:
            sil_rows += silico_rows(did, sb)
        plot_transfer(output_path(out, f"plots/fig74_{did}.png"),
                      [r.xy_um for r in sb.of("upright")] if sb else [],
                      [r.xy_um for r in sb.of("inverted")] if sb else [],
                      [r["_xy"] for r in rows if r["orientation"] == "upright"],
                      [r["_xy"] for r in rows if r["orientation"] == "inverted"],
                      title=f"{did}: silico ({sb.seconds:.0f} s runs) vs vivo (smoothed sigma {tc.smooth_sigma_s:g} s)"
                      if sb else f"{did}: vivo tracks (no simulation)")
    write_csv_atomic(out / "behaviour.csv", BEHAVIOUR_COLUMNS, beh_rows)
    write_csv_atomic(out / "silico.csv", SILICO_COLUMNS, sil_rows)

    # -- evidence -> constraints
    evidence = transfer_evidence(stats, struct_all)
    if build_filter is not None:   # the cycle's build filter verdicts (S7.2) -> generator constraints
        evidence["unbuildable_share"] = build_filter_evidence(build_filter)
    constraints, quiet = derive_constraints(evidence, cfg)
    rv = None
    if review is not None and review.exists():
        rv = load_yaml(review)
        constraints = apply_review(constraints, rv, str(review))
    stats["evidence"] = {k: {"value": v.value, "organisms": v.organisms, "detail": v.detail}
                         for k, v in evidence.items()}
    write_json_atomic(out / "stats.json", json_safe(stats), indent=1)
    write_constraints(out / "constraints.yaml", constraints, quiet, cycle=cycle,
                      sources={"lab_dir": str(lab_dir), "review": str(review) if rv else None})
    write_next_config({k: cfg.get(k) for k in ("environment", "generator", "build_filter", "protocol")
                       if k in cfg}, out / "constraints.yaml", out / "next_cycle.yaml")
    write_json_atomic(out / "errors.json", errors, indent=1)
    for e in errors:   # not only in report.md: what was skipped is said where the command runs
        log.error("not used: %s: %s: %s", e["file"], e["field"], e["problem"])
    write_report(out / "report.md", lab, structure_rows, stats, constraints, errors, warnings)
    log.info("transfer: %d organisms, %d pictures scored, %d tracks, %d bad files, %d constraints -> %s",
             len(lab.organisms), len(structure_rows), len(beh_rows), len(errors), len(constraints), out)
    return 0
