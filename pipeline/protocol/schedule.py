"""Day-by-day build schedule of one build method (thesis 7.4 "Realizability
Generator", S8.2, S9.1).

The steps, their timing (relative to another step), temperatures and media
come from ``protocols/schedule.yaml``; this module keeps the steps of the
chosen build method (stacked tissue layers or dissociated cells, S8.2),
resolves them into absolute hours from the mRNA injection (t = 0 h, day 0)
and sorts them into a timeline. A step's ``{injections}`` placeholder is
filled with the donor cohorts injected at the 4-cell stage (7.4, S9.1).
"""

from __future__ import annotations

from dataclasses import dataclass

from pipeline.protocol.constants import STEP_METHODS, LabConstants, method_steps, step_starts


@dataclass(frozen=True)
class Step:
    number: int
    id: str
    title: str
    start_h: float
    duration_h: float | None
    temperature_C: float | None   # where the tissue sits; None: not given in the thesis
    stage: str | None
    method: str                   # both | stacked | dissociated (which methods share the step)
    medium: str
    instructions: str
    notes: str
    source: str

    @property
    def day(self) -> int:
        return int(self.start_h // 24)

    @property
    def end_h(self) -> float | None:
        return None if self.duration_h is None else self.start_h + self.duration_h


def dose_text(pg: float | None) -> str:
    return "dose not given" if pg is None else f"{pg:g} pg"


def injections_text(cohorts: list[dict]) -> str:
    """The donor cohorts as one instruction sentence per cohort (7.4, S9.1)."""
    parts = []
    for co in cohorts:
        mr = "; ".join(f"{m['name']} {dose_text(m['dose_pg'])}" + (f" - {m['purpose']}" if m["purpose"] else "")
                       for m in co["mrnas"])
        parts.append(f"{co['cohort'][:1].upper()}{co['cohort'][1:]} ({co['donor_tissue']}, "
                     f"{co['tissue']} tissue): {mr}.")
    return " ".join(parts)


def build_schedule(c: LabConstants, method: str) -> list[Step]:
    """The timeline of one build method (``stacked`` | ``dissociated``),
    sorted by start time (template order breaks ties)."""
    if method not in STEP_METHODS:
        raise ValueError(f"build method must be one of {list(STEP_METHODS)}, got {method!r}")
    steps = method_steps(c.schedule, method)
    start = step_starts(steps)
    inj = injections_text(c.injections)
    order = sorted(range(len(steps)), key=lambda i: (start[steps[i]["id"]], i))
    out = []
    for i in order:
        s = steps[i]
        t = s["temperature_C"]
        out.append(Step(len(out) + 1, s["id"], s["title"], start[s["id"]], s["duration_h"],
                        None if t is None else float(t), None if s["stage"] is None else str(s["stage"]),
                        s["method"], s["medium"], s["instructions"].replace("{injections}", inj),
                        s.get("notes", ""), s["source"]))
    return out
