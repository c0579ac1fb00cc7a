"""What the tissue looks like when cautery begins, per build method
(thesis 7.4 "Realizability Generator", S8.2, Fig. S6, Fig. S18, Video S2).

* **stacked** tissue layers: the healed stack - a ventral animal cap, the
  presumptive heart tissue in the centre where the design is contractile, a
  dorsal animal cap (7.4: "Presumptive heart tissue was then placed between
  two Notch ICD injected animal caps"; S8.2: "with the cardiomyocyte layers
  in the center"), healed 1 h and raised until shaping.
* **dissociated** cells: the spherical re-aggregate of cells placed by
  design location in the 1 mm well (7.4: "the spherical re-aggregate"; S8.2).

Either way the shaping plan carves the design out of a rounded body at least
as large as the smallest sphere that holds the design (Fig. S18: "carved in
vivo from a 10000 cell sphere").
"""

from __future__ import annotations

from dataclasses import dataclass

from pipeline.protocol.scale import MaterialBudget
from pipeline.protocol.schedule import Step


@dataclass(frozen=True)
class ShapingStart:
    """The tissue at the start of shaping for one build method."""

    method: str
    name: str                  # "healed stack" | "re-aggregate"
    description: str
    diameter_um: float         # at least this across (the smallest sphere holding the design)
    cells: int
    start_h: float | None      # when shaping begins (h from injection), from the schedule
    source: str


def shaping_start(method: str, budget: MaterialBudget, schedule: list[Step]) -> ShapingStart:
    """The start of shaping of ``method`` (module docstring)."""
    d = budget.donors
    step = next((s for s in schedule if s.id == "shaping"), None)
    t = None if step is None else step.start_h
    size = f"rounded, at least {budget.aggregate_diameter_um:.0f} µm across (≈{budget.aggregate_cells} cells)"
    if method == "stacked":
        n = d.heart_fields_per_organism
        hf = (f"{n} presumptive heart field{'s' if n > 1 else ''} in the centre where the design is contractile"
              if n else "no cardiac tissue")
        return ShapingStart(
            method, "healed stack",
            f"the healed stack: {d.caps_per_organism} animal caps (ventral and dorsal epidermis) with {hf}, "
            f"{size}", budget.aggregate_diameter_um, budget.aggregate_cells, t,
            '7.4: "Presumptive heart tissue was then placed between two Notch ICD injected animal caps"; '
            'S8.2: "layers of tissue were stacked on top of one another, with the cardiomyocyte layers in the '
            'center"; Fig. S6 C-D')
    return ShapingStart(
        method, "re-aggregate",
        f"the spherical re-aggregate of {d.epidermis_cells} epidermis and {d.cardiac_cells} cardiac cells "
        f"placed by design location, {size}", budget.aggregate_diameter_um, budget.aggregate_cells, t,
        '7.4: "After 24H at 14°C, the spherical re-aggregate ..."; S8.2: "Dissociated cells were then '
        'transferred to a 1mm depression and the tissues were layered according to the desired in silico design"')
