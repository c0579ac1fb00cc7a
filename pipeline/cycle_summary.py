"""What one design-manufacture cycle delivered, in a few lines (thesis Fig.
7.1, S7): the run champions with their displacement, how many passed the
build filter's B1-B3 (S7.2), the design selected for build and its
protocol -- or why nothing was selected -- and, when the lab's data was in,
the constraints fed to the next cycle with what each did.

Read from the files the stages wrote under ``results/cycle{N}/`` (the
workflow prints it when it finishes; ``xenoloop summary RESULTS`` prints it
again), so a user need not open the CSVs to learn that nothing was
buildable.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field
from pathlib import Path

from pipeline.io import load_mapping


@dataclass
class CycleSummary:
    """The figures of one cycle; ``lines()`` is the printed form."""

    cycle: int
    champions: list[dict] = field(default_factory=list)
    judged: int = 0
    passing: list[str] = field(default_factory=list)
    failures: dict[str, int] = field(default_factory=dict)   # B1/B2/B3 -> champions failing it
    selected: list[dict] = field(default_factory=list)       # build filter rows with selected yes/fallback
    protocols: list[Path] = field(default_factory=list)
    constraints: list[dict] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        out = [f"cycle {self.cycle}:"]
        if self.champions:
            moves = ", ".join(_champion_text(r) for r in self.champions)
            out.append(f"  champions ({len(self.champions)}): {moves}")
        if self.judged:
            fails = ", ".join(f"{k} failed by {v}" for k, v in sorted(self.failures.items()) if v) or "none failed"
            out.append(f"  build filter (S7.2): {len(self.passing)} of {self.judged} pass B1-B3 ({fails})")
        by_id = {r["id"]: r for r in self.champions}
        for row in self.selected:
            did = row.get("id", "")
            champ = by_id.get(did, {})
            stamp = (f" -- FALLBACK, protocol stamped NOT BUILDABLE ({row.get('failed')} failed)"
                     if row.get("selected") == "fallback" else "")
            out.append(f"  selected for build: {did} (robustness rank {row.get('rank')}, "
                       f"{_champion_text(champ, with_id=False) if champ else 'no champion row'}){stamp}")
        if self.judged and not self.selected:
            out.append("  nothing selected: no champion passes B1-B3 and build_filter.fallback is none "
                       "(the thesis's rule); see build_filter/fig_s4.md")
        for p in self.protocols:
            out.append(f"  protocol: {p}")
        if self.constraints:
            parts = [f"{c.get('id')} ({c.get('key')} = {c.get('value')!r}): {constraint_status(c)}"
                     for c in self.constraints]
            out.append("  constraints for the next cycle: " + "; ".join(parts))
        for m in self.missing:
            out.append(f"  not yet written: {m}")
        return out


def constraint_status(c: dict) -> str:
    """'no change' when the constraint's value is already in force, else
    'change' (a vetoed one: 'vetoed')."""
    if not c.get("enabled", True):
        return "vetoed"
    return "no change" if c.get("already_satisfied") or c.get("status") == "no change" else "change"


def _num(v) -> float | None:
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def _champion_text(r: dict, with_id: bool = True) -> str:
    ev, pa = _num(r.get("displacement_eval") or r.get("fitness")), _num(r.get("displacement_paper"))
    text = f"{r.get('id')} " if with_id else ""
    text += f"{1000 * ev:.1f} mm in {r.get('eval_seconds') or '?'} s" if ev is not None else "no score"
    if pa is not None:
        text += f" / {1000 * pa:.1f} mm in {_num(r.get('paper_seconds')) or 10:g} s"
    elif r.get("displacement_paper"):
        text += f" / {r.get('displacement_paper')} at {r.get('paper_seconds')} s"
    task = r.get("task") or "locomotion"
    if task != "locomotion":   # a scene task's score (thesis S10), not the design's own displacement
        from pipeline.tasks.scores import SCORE_LABEL
        text += f" of {task} {SCORE_LABEL.get(task, 'score')}"
    return text


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def summarize_cycle(workspace: str | Path, cycle: int) -> CycleSummary:
    """Read what the stages of ``cycle`` wrote under ``workspace``."""
    c = Path(workspace) / f"cycle{cycle}"
    s = CycleSummary(cycle)
    champ = c / "champions" / "champions.csv"
    if champ.is_file():
        s.champions = _rows(champ)
    else:
        s.missing.append(str(champ))
    bf = c / "build_filter" / "build_filter.csv"
    if bf.is_file():
        rows = [r for r in _rows(bf) if not r.get("error")]
        s.judged = len(rows)
        s.passing = [r["id"] for r in rows if not (r.get("failed") or "").strip() or r.get("failed") == "None"]
        for k in ("B1", "B2", "B3"):
            s.failures[k] = sum(1 for r in rows if k in re.findall(r"B[123]", r.get("failed") or ""))
        s.selected = [r for r in rows if r.get("selected") in ("yes", "fallback")]
        for r in s.selected:
            pdf = c / "protocols" / r["id"] / "protocol.pdf"
            if pdf.is_file():
                s.protocols.append(pdf)
    else:
        s.missing.append(str(bf))
    cons = c / "transfer" / "constraints.yaml"
    if cons.is_file():
        data = load_mapping(cons)
        s.constraints = [x for x in data.get("constraints") or [] if isinstance(x, dict)]
    return s


def summarize(workspace: str | Path, cycles: int | None = None) -> str:
    """The summary of cycles 1..``cycles`` (default: every cycle folder)."""
    ws = Path(workspace)
    if cycles is None:
        found = [int(m.group(1)) for p in ws.glob("cycle*") if (m := re.fullmatch(r"cycle(\d+)", p.name))]
        numbers = sorted(found)
    else:
        numbers = [n for n in range(1, int(cycles) + 1) if (ws / f"cycle{n}").is_dir()]
    if not numbers:
        return f"xenoloop summary: no cycle results under {ws}"
    out = [f"xenoloop summary ({ws}):"]
    for n in numbers:
        out += summarize_cycle(ws, n).lines()
    return "\n".join(out)
