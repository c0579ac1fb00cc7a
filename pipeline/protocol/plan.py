"""Assemble the realizability plan of one design and write its CSVs
(thesis 7.4 "Realizability Generator", S8, Fig. S6, Tables S1-S3).

``make_plan`` computes everything (orientation, buildability, scale and
material budget, both layering plans, the cautery plan, schedule, reagents,
imaging plan); ``write_csvs`` writes the lab-facing tables, each standalone
with units in the column names.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.design import Design
from pipeline.io import write_csv_atomic
from pipeline.protocol.buildability import Verdict, check_design, orient_for_layering, read_build_filter
from pipeline.protocol.constants import LabConstants
from pipeline.protocol.imaging_plan import ImagingPlan, imaging_plan
from pipeline.protocol.layering import (Band, crop_design, dissociated_slices,
                                        footprint_diagonal_um, map_text, stacked_bands)
from pipeline.protocol.scale import MaterialBudget, Scale, cells_per_um3, design_scale, material_budget
from pipeline.protocol.schedule import Step, build_schedule
from pipeline.protocol.shaping import PATCH_AXIS_MIN_OFFSET_VOXELS, Landmarks, ShapingPlan, landmarks, plan_shaping
from pipeline.protocol.start import ShapingStart, shaping_start
from pipeline.protocol.surgery import cut_instruction, tool_text, where_text

log = logging.getLogger("xenoloop.protocol")

#: the two build methods of S8.2, and where the protocol PDF prints each plan
BUILD_METHODS = ("stacked", "dissociated")
METHOD_TITLES = {"stacked": "stacked tissue layers", "dissociated": "dissociated cells"}
METHOD_SECTIONS = {"stacked": "4", "dissociated": "5"}
METHOD_LETTERS = {"stacked": "a", "dissociated": "b"}   # "Layering (a)" / "(b)"


@dataclass(frozen=True)
class MethodChoice:
    """The build method to follow and why (default, config, a constraint fed
    back by the previous cycle's transfer stage, or the command line)."""

    method: str = "stacked"
    source: str = "default"        # default | config | constraint | command line
    detail: str = ""               # e.g. "--settings"
    constraint_id: str = ""
    rule: str = ""
    rationale: str = ""
    evidence: str = ""
    file: str = ""                 # the constraints file
    note: str = ""                 # method constraints that were not applied

    def __post_init__(self) -> None:
        if self.method not in BUILD_METHODS:
            raise ValueError(f"build method must be one of {list(BUILD_METHODS)}, got {self.method!r}")

    @property
    def title(self) -> str:
        return METHOD_TITLES[self.method]

    @property
    def section(self) -> str:
        return METHOD_SECTIONS[self.method]

    @property
    def other(self) -> str:
        return next(m for m in BUILD_METHODS if m != self.method)

    def why_short(self) -> str:
        if self.source == "constraint":
            return f"constraint {self.constraint_id}" + (f" (rule {self.rule})" if self.rule else "")
        if self.source == "default":
            return "default"
        return self.source + (f" ({self.detail})" if self.detail else "")

    def why(self) -> str:
        if self.source == "constraint":
            where = ", ".join(x for x in (f"rule {self.rule}" if self.rule else "", self.file) if x)
            text = (f"constraint {self.constraint_id}" + (f" ({where})" if where else "")
                    + " fed back by the previous cycle's transfer stage.")
            if self.rationale:
                text += " " + self.rationale.strip()
            if self.evidence:
                text += f" Evidence: {self.evidence}."
        elif self.source == "default":
            text = ("default: stacked tissue layers, the thesis's method for movement assays (S8.2: about ten "
                    "times the organisms per unit time, lower accuracy of tissue placement); no setting or "
                    "constraint chose another." if self.method == "stacked" else f"default: {self.title}.")
        elif self.source == "config":
            text = "set in the workflow config (protocol.build_method" + (
                f", {self.detail})." if self.detail else ").")
        else:
            text = "set on the command line (--build-method)."
        if self.note:
            text += f" Note: {self.note}."
        return text


@dataclass
class ProtocolPlan:
    design: Design                 # in build orientation
    body: np.ndarray               # cropped to content, z = 0 ventral
    orientation: str
    rotation: list | None
    verdict: Verdict
    constants: LabConstants
    scale: Scale
    budget: MaterialBudget
    bands: list[Band]
    slices: list[Band]
    shaping: ShapingPlan
    schedule: list[Step]
    reagents: list[dict]
    imaging: ImagingPlan
    cycle: int
    footprint_um: float
    notes: list[str] = field(default_factory=list)
    #: why an unbuildable design's protocol was printed at all (front-page stamp)
    printed_because: str = "Printed with --force."
    method: MethodChoice = field(default_factory=MethodChoice)
    constraints: list[dict] = field(default_factory=list)   # the constraints file, as this stage read it
    start: ShapingStart | None = None    # the tissue when cautery begins (chosen method)
    landmarks: Landmarks | None = None   # centre and +x axis the cuts are placed by

    @property
    def build_method(self) -> str:
        return self.method.method


def make_plan(design: Design, c: LabConstants, build_filter_csv: str | Path | None = None,
              cycle: int | None = None, method: MethodChoice | None = None,
              constraints: list[dict] | None = None) -> ProtocolPlan:
    """Everything the lab needs for one design (see module docstring).
    ``method``: the build method to follow and why (default stacked); both
    layering plans are computed either way."""
    method = method or MethodChoice()
    oriented, R, how = orient_for_layering(design)
    verdict = check_design(oriented, rotations_tried=how.startswith("no rotation"))
    notes: list[str] = []
    if build_filter_csv is not None:
        bf = read_build_filter(build_filter_csv, design.id)
        if bf is None:
            notes.append(f"design {design.id} has no row in {build_filter_csv}; own B1/B3 checks only")
        else:
            for reason in bf.reasons:
                cond, text = reason.split(": ", 1)
                if cond not in verdict.failed:   # our own check already explains it otherwise
                    verdict.add(cond, text + " (build filter)")
            verdict.notes.extend(bf.notes)
    body, _ = crop_design(oriented.body)
    sc = design_scale(body, float(c["scale.body_length_um"]))
    bands = stacked_bands(body, sc.um_per_voxel)
    slices = dissociated_slices(body, sc.um_per_voxel)
    shaping = plan_shaping(body, sc.um_per_voxel, int(c["build.upsample"]),
                           float(c["scale.min_concavity_um"]), float(c["scale.concavity_warn_factor"]))
    budget = material_budget(body, sc, shaping.aggregate.volume_um3, shaping.aggregate.diameter_um,
                             method.method, c)
    cyc = cycle if cycle is not None else design.provenance.get("cycle", 1)
    try:
        cyc = int(cyc)
    except (TypeError, ValueError):
        cyc = 1
    foot = footprint_diagonal_um(body, sc.um_per_voxel)
    if foot > float(c["build.well_diameter_um"]):
        notes.append(f"footprint diagonal {foot:.0f} µm exceeds the {c['build.well_diameter_um']:.0f} µm well "
                     "(S8.2): the dissociated layers will not fit flat; use the stacked method or a larger well"
                     + (" (dissociated is the build method chosen for this protocol)"
                        if method.method == "dissociated" else ""))
    notes.extend(budget.notes)
    schedule = build_schedule(c, method.method)
    return ProtocolPlan(
        design=oriented, body=body, orientation=how, rotation=None if R is None else R.tolist(),
        verdict=verdict, constants=c, scale=sc, budget=budget, bands=bands, slices=slices,
        shaping=shaping, schedule=schedule, reagents=list(c.reagents),
        imaging=imaging_plan(design.id, cyc, c, build_method=method.method), cycle=cyc, footprint_um=foot,
        notes=notes, method=method, constraints=list(constraints or []),
        start=shaping_start(method.method, budget, schedule),
        landmarks=landmarks(shaping, PATCH_AXIS_MIN_OFFSET_VOXELS * sc.um_per_voxel))


def _f(v: float | None, nd: int = 1) -> str:
    return "" if v is None else f"{v:.{nd}f}"


LAYER_COLUMNS = (
    "method", "chosen", "layer", "z_first", "z_last", "thickness_vox", "thickness_um", "z_bottom_um", "z_top_um",
    "tissue", "donor", "passive_voxels", "contractile_voxels", "passive_cells_est", "contractile_cells_est",
    "cardiac_x_min_um", "cardiac_x_max_um", "cardiac_y_min_um", "cardiac_y_max_um", "cardiac_z_min_um",
    "cardiac_z_max_um", "cardiac_centroid_x_um", "cardiac_centroid_y_um", "cardiac_centroid_z_um",
    "heal_after_h", "heal_temperature_C", "top_view_map")


def layer_rows(plan: ProtocolPlan) -> list[dict]:
    cpv = plan.budget.cells_per_voxel
    heal_h, heal_t = plan.constants["build.healing_time_h"], plan.constants["build.healing_temperature_C"]
    rows = []
    for method, items in (("stacked", plan.bands), ("dissociated", plan.slices)):
        for i, b in enumerate(items):
            heal = method == "stacked" and i == len(items) - 1
            cmin, cmax, cc = b.cardiac_min_um, b.cardiac_max_um, b.cardiac_centroid_um
            rows.append({
                "method": method, "chosen": "yes" if method == plan.build_method else "no",
                "layer": b.index, "z_first": b.z_first, "z_last": b.z_last,
                "thickness_vox": b.thickness_vox, "thickness_um": _f(b.thickness_um),
                "z_bottom_um": _f(b.z_bottom_um), "z_top_um": _f(b.z_top_um), "tissue": b.tissue,
                "donor": b.donor, "passive_voxels": b.passive_voxels, "contractile_voxels": b.contractile_voxels,
                "passive_cells_est": int(round(b.passive_voxels * cpv)),
                "contractile_cells_est": int(round(b.contractile_voxels * cpv)),
                "cardiac_x_min_um": _f(cmin and cmin[0]), "cardiac_x_max_um": _f(cmax and cmax[0]),
                "cardiac_y_min_um": _f(cmin and cmin[1]), "cardiac_y_max_um": _f(cmax and cmax[1]),
                "cardiac_z_min_um": _f(cmin and cmin[2]), "cardiac_z_max_um": _f(cmax and cmax[2]),
                "cardiac_centroid_x_um": _f(cc and cc[0]), "cardiac_centroid_y_um": _f(cc and cc[1]),
                "cardiac_centroid_z_um": _f(cc and cc[2]),
                # the stacked layers heal once, all together (7.4); dissociated cells re-aggregate instead
                "heal_after_h": f"{heal_h:g}" if heal else "", "heal_temperature_C": f"{heal_t:g}" if heal else "",
                "top_view_map": map_text(b.map)})
    return rows


CUT_COLUMNS = ("cut", "stage", "side", "approach", "tool", "tool_setting", "plane_axis", "plane_from_centre_um",
               "depth_um", "x_min_um", "x_max_um", "y_min_um", "y_max_um", "z_min_um", "z_max_um",
               "centroid_x_um", "centroid_y_um", "centroid_z_um", "volume_um3", "cells_lattice", "cells_est",
               "concavity_um", "warning", "where", "instruction", "lattice_cell_um")


def cut_rows(plan: ProtocolPlan) -> list[dict]:
    """The cuts in the order the surgeon makes them; positions are µm from
    the aggregate's centre along the marked axes (z up = dorsal)."""
    rho = cells_per_um3(plan.constants)
    out = []
    for c in plan.shaping.cuts:
        tool, setting = tool_text(c, plan.constants)
        out.append({
            "cut": c.number, "stage": c.stage, "side": c.side, "approach": c.approach, "tool": tool,
            "tool_setting": setting, "plane_axis": "xyz"[c.axis] if c.plane_um is not None else "",
            "plane_from_centre_um": _f(c.plane_um), "depth_um": _f(c.depth_um),
            "x_min_um": _f(c.min_um[0]), "x_max_um": _f(c.max_um[0]), "y_min_um": _f(c.min_um[1]),
            "y_max_um": _f(c.max_um[1]), "z_min_um": _f(c.min_um[2]), "z_max_um": _f(c.max_um[2]),
            "centroid_x_um": _f(c.centroid_um[0]), "centroid_y_um": _f(c.centroid_um[1]),
            "centroid_z_um": _f(c.centroid_um[2]), "volume_um3": f"{c.volume_um3:.0f}", "cells_lattice": c.cells,
            "cells_est": int(round(c.volume_um3 * rho)), "concavity_um": _f(c.concavity_um),
            "warning": c.warning, "where": where_text(c), "instruction": cut_instruction(c, plan.constants),
            "lattice_cell_um": _f(plan.shaping.aggregate.cell_um, 3)})
    return out


SCHEDULE_COLUMNS = ("step", "id", "day", "start_h", "end_h", "duration_h", "temperature_C", "stage_NF",
                    "method", "medium", "title", "instructions", "notes", "source")


def schedule_rows(plan: ProtocolPlan) -> list[dict]:
    """The chosen build method's timeline; ``method`` says whether a step is
    that method's own or shared by both (S8.2); ``temperature_C`` is a number
    or empty (not given in the thesis; see ``notes``)."""
    return [{"step": s.number, "id": s.id, "day": s.day, "start_h": f"{s.start_h:g}",
             "end_h": "" if s.end_h is None else f"{s.end_h:g}",
             "duration_h": "" if s.duration_h is None else f"{s.duration_h:g}",
             "temperature_C": "" if s.temperature_C is None else f"{s.temperature_C:g}",
             "stage_NF": s.stage or "", "method": s.method, "medium": s.medium, "title": s.title,
             "instructions": s.instructions, "notes": s.notes, "source": s.source} for s in plan.schedule]


REAGENT_COLUMNS = ("category", "item", "supplier", "catalog_number", "composition", "amount", "source")


def reagent_rows(plan: ProtocolPlan) -> list[dict]:
    return [{**r, "catalog_number": r["catalog"]} for r in plan.reagents]


BUDGET_COLUMNS = ("quantity", "value", "unit", "basis")


def budget_rows(plan: ProtocolPlan) -> list[tuple]:
    """The material budget of the chosen build method, one row per quantity,
    each with its own basis (Fig. S18, 7.4, S8.2)."""
    b, c, sc, d = plan.budget, plan.constants, plan.scale, plan.budget.donors
    ext = sc.extent_um
    rho_mm3 = b.cells_per_um3 * 1e9
    cohort = {co["tissue"]: co for co in c.injections}

    def inj(tissue: str) -> str:
        co = cohort.get(tissue)
        return "" if co is None else f" ({' + '.join(m['name'] for m in co['mrnas'])})"

    margin = f"x {b.organisms} organisms x (1 + {b.safety_margin:g} margin), rounded up"
    rows = [
        ("build method", plan.build_method, "", f"follow layering section {plan.method.section} "
         f"({plan.method.title}); chosen by {plan.method.why_short()}; reason on the PDF's front page"),
        ("body length (longest axis)", f"{sc.body_length_um:g}", "um", f"scale.body_length_um: {c.cite('scale.body_length_um')}"),
        ("um per voxel", f"{sc.um_per_voxel:.2f}", "um", f"body length / {sc.extent_vox[sc.longest_axis]} voxels along {'xyz'[sc.longest_axis]}"),
        ("body extent x", f"{ext[0]:.0f}", "um", f"{sc.extent_vox[0]} voxels along x x {sc.um_per_voxel:.2f} um"),
        ("body extent y", f"{ext[1]:.0f}", "um", f"{sc.extent_vox[1]} voxels along y x {sc.um_per_voxel:.2f} um"),
        ("body extent z (ventral to dorsal)", f"{ext[2]:.0f}", "um", f"{sc.extent_vox[2]} voxels along z x {sc.um_per_voxel:.2f} um"),
        ("voxels (passive / contractile)", f"{b.n_voxels} ({b.n_passive} / {b.n_contractile})", "voxels", "the design"),
        ("cell density", f"{rho_mm3:.0f}", "cells/mm3",
         f"packing {c['cells.packing_fraction']:g} / (pi/6 x ({c['cells.cell_diameter_um']:g} um)^3): "
         f"cells.packing_fraction, cells.cell_diameter_um (Video S2)"),
        ("passive volume", f"{b.passive_volume_um3 / 1e9:.4f}", "mm3",
         f"{b.n_passive} passive voxels x ({sc.um_per_voxel:.2f} um)^3; fraction {b.passive_fraction:.3f}"),
        ("contractile volume", f"{b.contractile_volume_um3 / 1e9:.4f}", "mm3",
         f"{b.n_contractile} contractile voxels x ({sc.um_per_voxel:.2f} um)^3; fraction {b.contractile_fraction:.3f}"),
        ("cells in the body (passive / contractile)", f"{b.body_cells} ({b.passive_cells} / {b.contractile_cells})",
         "cells", f"volumes x cell density; thesis: about {c['cells.final_body_cells']:.0f} cells (Fig. S18)"),
        ("aggregate diameter", f"{b.aggregate_diameter_um:.0f}", "um",
         "smallest sphere holding the design (tissue at the start of shaping); thesis 650-750 um (Video S2)"),
        ("aggregate volume", f"{b.aggregate_volume_um3 / 1e9:.4f}", "mm3",
         f"{plan.shaping.aggregate.mask.sum()} lattice cells of ({plan.shaping.aggregate.cell_um:.2f} um)^3"),
        ("aggregate cells", f"{b.aggregate_cells}", "cells",
         f"aggregate volume x cell density; thesis: ~{c['cells.aggregate_cells']:.0f} (Fig. S18)"),
        ("cells removed by shaping", f"{b.removed_cells}", "cells", "aggregate cells minus body cells"),
        ("epidermis cells per organism", f"{d.epidermis_cells}", "cells",
         "(aggregate volume - contractile volume) x cell density: the design's passive tissue plus all tissue "
         "that shaping removes"),
        ("cardiac cells per organism", f"{d.cardiac_cells}", "cells", "contractile volume x cell density"),
        ("animal caps per organism", f"{d.caps_per_organism}", "caps", d.caps_basis),
        ("heart fields per organism", f"{d.heart_fields_per_organism}", "heart fields", d.heart_fields_basis),
        ("organisms to build", f"{b.organisms}", "organisms", c.cite("donors.organisms_per_design")),
        ("safety margin", f"{b.safety_margin:g}", "fraction", c.cite("donors.safety_margin")),
        ("animal caps total", f"{d.caps_total}", "caps", f"{d.caps_per_organism} caps {margin}"),
        ("heart fields total", f"{d.heart_fields_total}", "heart fields",
         f"{d.heart_fields_per_organism} heart fields {margin}"),
        (f"epidermis-donor embryos to inject{inj('passive')}", f"{d.epidermis_donor_embryos}", "embryos",
         f"one animal cap per embryo: {d.caps_total} caps"),
        (f"cardiac-donor embryos to inject{inj('contractile')}", f"{d.cardiac_donor_embryos}", "embryos",
         f"one presumptive heart field per embryo: {d.heart_fields_total} heart fields"),
    ]
    return rows


def write_csvs(plan: ProtocolPlan, out: Path) -> list[Path]:
    out = Path(out)
    return [write_csv_atomic(out / "layers.csv", LAYER_COLUMNS, layer_rows(plan)),
            write_csv_atomic(out / "cuts.csv", CUT_COLUMNS, cut_rows(plan)),
            write_csv_atomic(out / "schedule.csv", SCHEDULE_COLUMNS, schedule_rows(plan)),
            write_csv_atomic(out / "reagents.csv", REAGENT_COLUMNS, reagent_rows(plan)),
            write_csv_atomic(out / "budget.csv", BUDGET_COLUMNS, budget_rows(plan))]
