"""Day-by-day build schedule (thesis 7.4 "Realizability Generator", S8.2, S9.1).

The steps, their timing (relative to another step), temperatures and media
come from ``protocols/schedule.yaml``; this module resolves them into absolute
hours from the mRNA injection (t = 0 h, day 0) and sorts them into a timeline.
"""

from __future__ import annotations

from dataclasses import dataclass

from pipeline.protocol.constants import LabConstants


@dataclass(frozen=True)
class Step:
    number: int
    id: str
    title: str
    start_h: float
    duration_h: float | None
    temperature_C: object      # number, text (two cohorts) or None
    stage: str | None
    method: str
    medium: str
    instructions: str
    source: str

    @property
    def day(self) -> int:
        return int(self.start_h // 24)

    @property
    def end_h(self) -> float | None:
        return None if self.duration_h is None else self.start_h + self.duration_h


def build_schedule(c: LabConstants, method: str = "both") -> list[Step]:
    """Timeline sorted by start time (template order breaks ties). ``method``
    keeps steps for one build method (stacked | dissociated) or all."""
    start: dict[str, float] = {}
    for s in c.schedule:
        start[s["id"]] = (start[s["after"]] + float(s["offset_h"])) if "after" in s else float(s["start_h"])
    order = sorted(range(len(c.schedule)), key=lambda i: (start[c.schedule[i]["id"]], i))
    steps = []
    for i in order:
        s = c.schedule[i]
        if method != "both" and s["method"] not in ("both", method):
            continue
        steps.append(Step(len(steps) + 1, s["id"], s["title"], start[s["id"]], s["duration_h"],
                          s["temperature_C"], None if s["stage"] is None else str(s["stage"]),
                          s["method"], s["medium"], s["instructions"], s["source"]))
    return steps
