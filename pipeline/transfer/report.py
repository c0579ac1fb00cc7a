"""The transferability filter's ``report.md`` (thesis S9): bad files,
structure (S9.1, Fig. S8), behaviour tests (Fig. 7.4) and the constraints for
the next cycle; and the JSON clean-up of ``stats.json``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.feedback.constraints import evidence_text
from pipeline.io import write_text_atomic
from pipeline.labdata.loader import LabData


def json_safe(o: Any) -> Any:
    """JSON-safe: NaN/inf -> None, numpy -> python."""
    if isinstance(o, dict):
        return {k: json_safe(v) for k, v in o.items() if not str(k).startswith("_")}
    if isinstance(o, (list, tuple)):
        return [json_safe(v) for v in o]
    if isinstance(o, (np.floating, float)):
        f = float(o)
        return f if math.isfinite(f) else None
    if isinstance(o, np.integer):
        return int(o)
    return o


def write_report(path: Path, lab: LabData, structure_rows: list[dict], stats: dict, constraints: list[dict],
                 errors: list[dict], warnings: list[str] = ()) -> None:
    """Write ``report.md``: what was read, what could not be and why, the
    scores, the tests and the constraints."""
    L = ["# Transferability filter report (thesis S9)", "",
         f"Lab folder: `{lab.root}`; organisms read: {len(lab.organisms)}; pictures scored: "
         f"{len(structure_rows)}; tracks: {sum(len(o.tracks) for o in lab.organisms)}.", ""]
    L += ["## Bad files (not used; everything else was scored)", ""]
    if errors:
        L += ["| file | field | problem |", "|---|---|---|"]
        L += [f"| `{e['file']}` | {e['field']} | {e['problem'].replace('|', '/')} |" for e in errors]
    else:
        L.append("None.")
    if warnings:
        L += ["", "## Files not listed in metadata.yaml (not scored)", ""]
        L += [f"- `{w.split(': ', 1)[0]}`" for w in warnings]
    L += ["", "## Structure (S9.1, Fig. S8)", ""]
    if structure_rows:
        errs = [r["structural_error_um"] for r in structure_rows]
        L.append(f"Mean structural error {np.mean(errs):.0f} um over {len(errs)} pictures "
                 f"({100 * np.mean([r['error_fraction'] for r in structure_rows]):.0f} % of the diameter; "
                 f"paper: 323 um, 38 %).")
        edge = [r for r in structure_rows if r["pose_on_edge"]]
        if edge:
            L.append(f"{len(edge)} picture(s) scored best on the edge of the searched perspectives (the true "
                     "one may lie outside; widen `transfer.pose_grid`): "
                     + ", ".join(f"{r['organism']}/{r['image']} ({r['pose_on_edge']})" for r in edge) + ".")
        mism = [r for r in structure_rows if r["best_candidate"] != r["design"]]
        if mism:
            L.append(f"{len(mism)} picture(s) match another candidate design better than the declared one: "
                     + ", ".join(f"{r['organism']}/{r['image']} -> {r['best_candidate']}" for r in mism) + ".")
    L += ["", "## Behaviour (S9.1, Fig. 7.4)", ""]
    for did, st in stats["designs"].items():
        L.append(f"Design `{did}` (organisms: {', '.join(st['organisms'])}):")
        for t in st["tests"]:
            p = "n/a" if t["p"] is None else f"{t['p']:.3g}"
            pb = "n/a" if t["p_bh"] is None else f"{t['p_bh']:.3g}"
            L.append(f"- {t['name']}: `{t['test']}`, n = {t['n']}, p = {p}, BH p = {pb}"
                     + (f" ({t['note']})" if t.get("note") else ""))
        c = st["contact"]
        if c["silico_upright_mean"] is not None:
            L.append(f"- floor contact: silico {100 * c['silico_upright_mean']:.1f} % vs vivo "
                     f"{100 * c['vivo']:.0f} % ({c['vivo_source']})")
        L.append("")
    L += ["## Constraints for the next cycle", ""]
    if constraints:
        L += [f"- `{c['key']}: {c['value']}` ({c['id']}, rule {c['rule']}, "
              f"{evidence_text(c['evidence'], organisms=False)})"
              f"{' VETOED' if not c['enabled'] else (': no change (already in force)' if c.get('already_satisfied') else '')}"
              for c in constraints]
    else:
        L.append("None triggered.")
    write_text_atomic(path, "\n".join(L) + "\n")

