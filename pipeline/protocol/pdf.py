"""Render a realizability plan as a lab protocol PDF (thesis 7.4, S8, Fig. S6).

Library choice: **fpdf2** (compared with reportlab and
matplotlib's PdfPages on a 3-page table + images + checklist document).
fpdf2 is pure Python and small, builds such a document in ~15 ms, has a
simple table API, places PNGs directly, and is byte-reproducible with a
fixed creation date. reportlab's Paragraph markup silently eats
``<placeholders>`` such as ``lab_data/cycle{N}/<organism>/`` that this
protocol must print; matplotlib is not a document tool (it draws the
pictures here, saved as PNG). fpdf2's core fonts are Latin-1 only, so the
DejaVu Sans TTF is embedded for µ, °, ≥ (Debian fonts-dejavu-core, else
matplotlib's bundled copy).
"""

from __future__ import annotations

import datetime as _dt
import tempfile
from pathlib import Path

import logging

from fpdf import FPDF
from fpdf.enums import XPos, YPos

from pipeline.io import atomic_path
from pipeline.protocol import figures
from pipeline.protocol.imaging_plan import COMPOSITE, METADATA_FILE, TRACK_COLUMNS
from pipeline.protocol.layering import CARDIAC, EPIDERMIS
from pipeline.protocol.plan import METHOD_LETTERS, METHOD_SECTIONS, METHOD_TITLES, ProtocolPlan, budget_rows
from pipeline.protocol.provenance import provenance_lines
from pipeline.protocol.schedule import dose_text
from pipeline.protocol.surgery import cut_instruction, landmark_lines, tool_setting, where_text

#: fixed creation date -> same plan, same PDF bytes (thesis publication, PNAS 2020-01-13)
CREATION_DATE = _dt.datetime(2020, 1, 13, tzinfo=_dt.timezone.utc)
DEJAVU_DIRS = [Path("/usr/share/fonts/truetype/dejavu")]
logging.getLogger("fontTools").setLevel(logging.WARNING)  # its subsetter logs every glyph at INFO


def _font_files() -> tuple[Path, Path]:
    import matplotlib
    dirs = DEJAVU_DIRS + [Path(matplotlib.get_data_path()) / "fonts" / "ttf"]
    for d in dirs:
        reg, bold = d / "DejaVuSans.ttf", d / "DejaVuSans-Bold.ttf"
        if reg.exists() and bold.exists():
            return reg, bold
    raise FileNotFoundError("DejaVuSans.ttf not found (install fonts-dejavu-core or matplotlib)")


class ProtocolPDF(FPDF):
    def __init__(self, design_id: str, stamp: str, method: str = ""):
        super().__init__(orientation="P", unit="mm", format="A4")
        self.design_id, self.stamp, self.method = design_id, stamp, method
        reg, bold = _font_files()
        self.add_font("DejaVu", "", str(reg))
        self.add_font("DejaVu", "B", str(bold))
        self.set_margins(14, 16, 14)
        self.set_auto_page_break(True, margin=16)
        self.set_creation_date(CREATION_DATE)
        self.set_title(f"Realizability protocol {design_id}")
        self.set_author("xenoloop")
        self.set_creator("xenoloop protocol (fpdf2)")
        self.alias_nb_pages()

    def header(self) -> None:
        self.set_font("DejaVu", "", 7.5)
        self.set_text_color(90, 90, 90)
        self.set_xy(self.l_margin, 7)
        self.cell(self.epw / 2, 4, f"xenoloop realizability protocol · {self.design_id}"
                  + (f" · {self.method} build" if self.method else ""))
        if self.stamp:
            self.set_text_color(200, 0, 0)
            self.set_font("DejaVu", "B", 8)
            self.cell(self.epw / 2, 4, self.stamp.upper(), align="R")
        self.set_text_color(0, 0, 0)
        self.set_draw_color(180, 180, 180)
        self.line(self.l_margin, 11.5, self.w - self.r_margin, 11.5)
        self.set_draw_color(0, 0, 0)
        self.set_y(self.t_margin)

    def footer(self) -> None:
        self.set_y(-11)
        self.set_font("DejaVu", "", 7.5)
        self.set_text_color(90, 90, 90)
        self.cell(0, 4, f"page {self.page_no()}/{{nb}}", align="C")
        self.set_text_color(0, 0, 0)

    # -- building blocks -----------------------------------------------
    def h1(self, text: str) -> None:
        self.set_font("DejaVu", "B", 14)
        self.multi_cell(0, 7, text, new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        self.ln(1)

    def h2(self, text: str) -> None:
        self.ensure(14)
        self.ln(1.5)
        self.set_font("DejaVu", "B", 10.5)
        self.multi_cell(0, 5.5, text, new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        self.ln(0.5)

    def para(self, text: str, size: float = 8.5, h: float = 4.2) -> None:
        self.set_font("DejaVu", "", size)
        self.multi_cell(0, h, text, new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        self.ln(0.8)

    def ensure(self, height: float) -> None:
        if self.get_y() + height > self.page_break_trigger:
            self.add_page()

    def check_height(self, text: str, indent: float = 0.0, size: float = 8.5) -> float:
        """Height (mm) that :meth:`check` will use for this text."""
        self.set_font("DejaVu", "", size)
        lines = self.multi_cell(self.epw - indent - 5, 4.4, text, align="L", dry_run=True, output="LINES")
        return 4.4 * len(lines) + 0.6

    def check(self, text: str, indent: float = 0.0, size: float = 8.5) -> None:
        """A checkbox line: an empty square to tick, then the step text."""
        self.set_font("DejaVu", "", size)
        self.ensure(6)
        x, y = self.l_margin + indent, self.get_y()
        self.rect(x, y + 0.6, 3.2, 3.2)
        self.set_xy(x + 5, y)
        self.multi_cell(self.epw - indent - 5, 4.4, text, align="L", new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        self.ln(0.6)

    def table_rows(self, header: list[str], rows: list[list], widths: tuple, size: float = 7.0,
                   align: str = "LEFT") -> None:
        self.set_font("DejaVu", "", size)
        self.ensure(12)
        with self.table(col_widths=widths, width=self.epw, text_align=align, line_height=size * 0.5,
                        first_row_as_headings=True, headings_style=_heading_style(),
                        padding=0.8) as t:
            r = t.row()
            for h in header:
                r.cell(h)
            for row in rows:
                r = t.row()
                for v in row:
                    r.cell("" if v is None else str(v))
        self.ln(1.5)

    def picture(self, path: Path, width: float) -> None:
        from PIL import Image
        with Image.open(path) as im:
            w, h = im.size
        height = width * h / w
        self.ensure(height + 2)
        x = self.l_margin + (self.epw - width) / 2
        self.image(str(path), x=x, y=self.get_y(), w=width)
        self.set_y(self.get_y() + height + 2)


def _heading_style():
    from fpdf.fonts import FontFace
    return FontFace(family="DejaVu", emphasis="BOLD", fill_color=(225, 238, 236))


def _um(v: float | None, nd: int = 0) -> str:
    return "–" if v is None else f"{v:.{nd}f}"


def _triple(t: tuple | None, nd: int = 0) -> str:
    return "–" if t is None else ", ".join(f"{v:.{nd}f}" for v in t)


def render_pdf(plan: ProtocolPlan, path: Path, design_source: str = "") -> int:
    """Write the protocol PDF atomically; returns the page count."""
    stamp = plan.verdict.stamp()
    with tempfile.TemporaryDirectory(prefix="xenoloop-protocol-") as tmp:
        tmpd = Path(tmp)
        img = figures.render_design(plan.body, tmpd / "design.png", plan.scale.um_per_voxel)
        for width, size in FRONT_LAYOUTS:   # keep the front page on one page if it stays readable
            pdf = ProtocolPDF(plan.design.id, stamp, plan.build_method)
            _front(pdf, plan, img, width, design_source, size)
            if pdf.page_no() == 1:
                break
        _budget(pdf, plan)
        _schedule(pdf, plan)
        _stacked(pdf, plan, tmpd)
        _dissociated(pdf, plan, tmpd)
        _shaping(pdf, plan, tmpd)
        _reagents(pdf, plan)
        _imaging(pdf, plan)
        with atomic_path(path) as out:
            pdf.output(str(out))
    return pdf.pages_count


#: (3-D picture width [mm], table font [pt]) tried in turn for the front page:
#: below ~150 mm the picture's µm labels get too small to read and below 7 pt
#: the table, so a very long front page spills onto page 2 instead
FRONT_LAYOUTS = ((180, 7.5), (165, 7.5), (150, 7.5), (150, 7.0))


def _front(pdf: ProtocolPDF, plan: ProtocolPlan, img: Path, width: float, source: str, size: float = 7.5) -> None:
    pdf.add_page()
    pdf.set_font("DejaVu", "B", 18)
    pdf.multi_cell(0, 9, "Realizability protocol", new_x=XPos.LMARGIN, new_y=YPos.NEXT)
    pdf.set_font("DejaVu", "", 11)
    pdf.multi_cell(0, 6, f"Design {plan.design.id} — building a reconfigurable organism from Xenopus laevis "
                         "tissue by layering and cautery shaping (Kriegman 2020, ch. 7, 7.4 and S8)",
                   new_x=XPos.LMARGIN, new_y=YPos.NEXT)
    pdf.ln(2)
    if plan.verdict.failed:
        pdf.set_draw_color(200, 0, 0)
        pdf.set_text_color(200, 0, 0)
        pdf.set_line_width(0.8)
        pdf.set_font("DejaVu", "B", 16)
        pdf.multi_cell(0, 10, plan.verdict.stamp().upper(), border=1, align="C",
                       new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        pdf.set_font("DejaVu", "", 8.5)
        pdf.multi_cell(0, 4.2, plan.printed_because + " " + "; ".join(plan.verdict.reasons),
                       new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        pdf.set_line_width(0.2)
        pdf.set_draw_color(0, 0, 0)
        pdf.set_text_color(0, 0, 0)
        pdf.ln(2)
    _method_box(pdf, plan)
    pdf.picture(img, width)
    rows = [["design", f"{plan.design.id} ({source or plan.design.source or 'no file'}), cycle {plan.cycle}"]]
    rows += [[label, text] for label, text in provenance_lines(plan.design.provenance or {})]
    rows.append(["build orientation", plan.orientation])
    rows.append(["build method", f"{plan.method.title} (section {plan.method.section}); chosen by "
                                 f"{plan.method.why_short()}"])
    cons = _constraints_text(plan)
    if cons:
        rows.append(["constraints", cons])
    if plan.verdict.notes:
        rows.append(["build filter", "; ".join(plan.verdict.notes)])
    rows.append(["buildability (B1 layers, B3 passive)", "buildable" if not plan.verdict.failed
                 else f"{plan.verdict.stamp()}: the reasons are in the box above"])
    b, sc = plan.budget, plan.scale
    follow = {m: "the method to follow" if m == plan.build_method else "alternative"
              for m in ("stacked", "dissociated")}
    nb = len(plan.bands)
    rows += [["scale and body", f"{sc.um_per_voxel:.2f} µm per voxel (longest axis {sc.body_length_um:g} µm at "
                                f"cutting); {b.n_voxels} voxels, {b.passive_fraction:.0%} passive / "
                                f"{b.contractile_fraction:.0%} contractile, ≈{b.body_cells} cells"],
             ["shaping start", f"{plan.start.name}, at least {b.aggregate_diameter_um:.0f} µm across, "
                               f"≈{b.aggregate_cells} cells; {len(plan.shaping.cuts)} cuts (section 6)"],
             ["layering", f"stacked: {nb} band{'s' if nb != 1 else ''} ventral → dorsal ({follow['stacked']}); "
                          f"dissociated: {len(plan.slices)} slices ({follow['dissociated']})"]]
    pdf.table_rows(["item", "value"], rows, (45, 135), size=size)
    follow = {m: " [follow]" if m == plan.build_method else " [alternative]" for m in ("stacked", "dissociated")}
    pdf.para(f"Contents: 2 budget · 3 schedule · 4 layering (a) stacked{follow['stacked']} · 5 layering (b) "
             f"dissociated{follow['dissociated']} · 6 shaping · 7 reagents, tools · 8 imaging. Tick each box when "
             "done. Layer positions: µm from the design's lower corner (z = 0 ventral, on the dish); cut "
             "positions: µm from the centre of the tissue being shaped.", size=7.5, h=3.8)


TEAL = (0, 110, 100)


def _method_box(pdf: ProtocolPDF, plan: ProtocolPlan) -> None:
    """The build method to follow and why, framed, under the title."""
    m = plan.method
    letter = METHOD_LETTERS
    x, w, y0 = pdf.l_margin, pdf.epw, pdf.get_y()
    pdf.set_xy(x + 3, y0 + 2)
    pdf.set_font("DejaVu", "B", 12)
    pdf.set_text_color(*TEAL)
    pdf.multi_cell(w - 6, 6, f"Build method: {m.title} — follow section {m.section}, layering "
                             f"({letter[m.method]})", new_x=XPos.LMARGIN, new_y=YPos.NEXT)
    pdf.set_text_color(0, 0, 0)
    pdf.set_font("DejaVu", "", 8.5)
    pdf.set_x(x + 3)
    pdf.multi_cell(w - 6, 4.2, "Why: " + m.why(), align="L", new_x=XPos.LMARGIN, new_y=YPos.NEXT)
    pdf.set_font("DejaVu", "", 7.5)
    pdf.set_text_color(90, 90, 90)
    pdf.set_x(x + 3)
    pdf.multi_cell(w - 6, 3.8, f"Section {METHOD_SECTIONS[m.other]}, layering ({letter[m.other]}), "
                               f"{METHOD_TITLES[m.other]}, is the other build method (S8.2), printed for "
                               "reference only.", new_x=XPos.LMARGIN, new_y=YPos.NEXT)
    pdf.set_text_color(0, 0, 0)
    y1 = pdf.get_y() + 1.5
    pdf.set_draw_color(*TEAL)
    pdf.set_line_width(0.6)
    pdf.rect(x, y0, w, y1 - y0)
    pdf.set_line_width(0.2)
    pdf.set_draw_color(0, 0, 0)
    pdf.set_y(y1 + 2)


def _method_mark(pdf: ProtocolPDF, plan: ProtocolPlan, method: str) -> None:
    """Under a layering section's title: follow it, or it is the alternative."""
    pdf.set_font("DejaVu", "B", 9)
    if method == plan.build_method:
        pdf.set_text_color(*TEAL)
        text = f"FOLLOW THIS METHOD — chosen by {plan.method.why_short()}; see the front page."
    else:
        pdf.set_text_color(120, 120, 120)
        text = (f"Alternative method, for reference only — this protocol builds with {plan.method.title} "
                f"(section {plan.method.section}); see the front page.")
    pdf.multi_cell(0, 4.6, text, new_x=XPos.LMARGIN, new_y=YPos.NEXT)
    pdf.set_text_color(0, 0, 0)
    pdf.ln(1)


def _constraints_text(plan: ProtocolPlan) -> str:
    """The constraints file as this stage read it: its own keys, then a count."""
    own = [r for r in plan.constraints if str(r.get("key", "")).startswith("protocol.")]
    others = len(plan.constraints) - len(own)
    parts = [f"{r['id']} ({r['key']} = {r['value']}): {r['status']}" for r in own]
    if others:
        parts.append(f"{others} constraint{'s' if others != 1 else ''} for other stages (not read here)")
    return "; ".join(parts)


def _budget(pdf: ProtocolPDF, plan: ProtocolPlan) -> None:
    pdf.add_page()
    pdf.h1("2  Scale and material budget")
    pdf.para("The design's longest axis is scaled to the body length at cutting; cell counts follow from the "
             "cell diameter and packing fraction (protocols/lab_constants.yaml, each value cited there).")
    rows = [[q, v, u.replace("um", "µm").replace("mm3", "mm³"), basis] for q, v, u, basis in budget_rows(plan)]
    pdf.table_rows(["quantity", "value", "unit", "basis"], rows, (52, 25, 17, 86), size=6.8)
    for n in plan.notes:
        pdf.para("Note: " + n, size=8)


def _deg(t: float | None) -> str:
    return "" if t is None else f"{t:g} °C"


def _schedule(pdf: ProtocolPDF, plan: ProtocolPlan) -> None:
    pdf.add_page()
    pdf.h1(f"3  Schedule: {plan.method.title} (day 0 = mRNA injection)")
    pdf.para(f"The timeline of the {plan.method.title} method only (S8.2); steps marked 'both' are the same in "
             "either method. An empty temperature is not given in the thesis (see the step's note).", size=8)
    d = plan.budget.donors
    need = {"passive": (d.caps_total, "animal caps"), "contractile": (d.heart_fields_total, "heart fields")}
    rows = []
    for co in plan.constants.injections:
        n, what = need[co["tissue"]]
        rows.append([co["cohort"], f"{co['donor_tissue']} ({co['tissue']} tissue)",
                     "; ".join(f"{m['name']} {dose_text(m['dose_pg'])}" for m in co["mrnas"]),
                     "; ".join(m["purpose"] for m in co["mrnas"]),
                     f"{n}" + (f" (one per {what[:-1]})" if n else " (none needed)")])
    pdf.h2("Injections at the 4-cell stage")
    pdf.table_rows(["cohort", "donor tissue", "mRNA per embryo", "what for", "embryos to inject"], rows,
                   (24, 34, 36, 58, 28), size=6.8)
    rows = []
    for s in plan.schedule:
        dur = "" if s.duration_h is None else f"{s.duration_h:g} h"
        rows.append([str(s.day), f"{s.start_h:g}", dur, s.title, s.stage or "", _deg(s.temperature_C), s.medium,
                     s.method])
    pdf.h2("Timeline")
    pdf.table_rows(["day", "start [h]", "duration", "step", "NF stage", "temperature", "medium", "method"], rows,
                   (8, 12, 14, 47, 19, 21, 42, 17), size=6.8)
    day = None
    for s in plan.schedule:
        if s.day != day:
            day = s.day
            pdf.h2(f"Day {day}")
        t = "" if s.temperature_C is None else f", {_deg(s.temperature_C)}"
        pdf.check(f"{s.title} (t = {s.start_h:g} h{t}). {s.instructions}")
        if s.notes:
            pdf.set_font("DejaVu", "", 7)
            pdf.set_x(pdf.l_margin + 5)
            pdf.multi_cell(pdf.epw - 5, 3.4, "Note: " + s.notes, new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        pdf.set_font("DejaVu", "", 6.5)
        pdf.set_text_color(90, 90, 90)
        pdf.set_x(pdf.l_margin + 5)
        pdf.multi_cell(pdf.epw - 5, 3.2, "Source: " + s.source, new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        pdf.set_text_color(0, 0, 0)
        pdf.ln(0.8)


def _maps_width(n: int) -> float:
    """PDF width of a row of n tissue maps at the figure's own size (100 %)."""
    return min(figures.MAP_COLUMNS, n) * figures.MAP_WIDTH_IN * 25.4


def _band_label(b) -> str:
    return f"{b.tissue}, z {b.z_first}–{b.z_last}"


def _stacked(pdf: ProtocolPDF, plan: ProtocolPlan, tmp: Path) -> None:
    pdf.add_page()
    pdf.h1("4  Layering (a): stacked tissue layers")
    _method_mark(pdf, plan, "stacked")
    c = plan.constants
    pdf.para("Stack tissue sheets from ventral (bottom, layer 1) to dorsal (S8.2, Fig. S6 B–C): epidermis "
             "layers are Notch ICD animal caps; cardiac progenitor tissue (tdTomato presumptive heart field) "
             "goes where the design is contractile, laid on the epidermis below it and covered by the next. "
             f"Once all layers are placed, the stack heals {c['build.healing_time_h']:g} h at "
             f"{c['build.healing_temperature_C']:g} °C (7.4: \"the three layers were allowed to heal for one hour\"). "
             "Layers are bands of consecutive z-slices with the same tissues; positions in µm from the lower "
             "corner of the design's bounding box.")
    rows = []
    for b in plan.bands:
        rows.append([str(b.index), f"{b.z_first}–{b.z_last}", f"{b.thickness_vox}", _um(b.thickness_um),
                     f"{b.z_bottom_um:.0f}–{b.z_top_um:.0f}", b.tissue, f"{b.passive_voxels}/{b.contractile_voxels}",
                     "–" if b.cardiac_min_um is None else
                     f"x {b.cardiac_min_um[0]:.0f}–{b.cardiac_max_um[0]:.0f}, y {b.cardiac_min_um[1]:.0f}–"
                     f"{b.cardiac_max_um[1]:.0f}", _triple(b.cardiac_centroid_um)])
    pdf.table_rows(["layer", "z slices", "vox", "thick [µm]", "z [µm]", "tissue", "P/C vox",
                    "cardiac extent [µm]", "cardiac centroid x,y,z [µm]"], rows,
                   (10, 14, 9, 15, 18, 27, 14, 40, 33), size=6.6)
    img = figures.band_maps(plan.bands, plan.scale.um_per_voxel, tmp / "bands.png",
                            [f"layer {b.index}: {_band_label(b)}" for b in plan.bands])
    pdf.para("Top views (seen from dorsal, x → right, y ↑): cyan = epidermis, red = cardiac tissue.", size=7.5)
    pdf.picture(img, _maps_width(len(plan.bands)))
    pdf.h2("Steps")
    for i, b in enumerate(plan.bands):
        what = {EPIDERMIS: "an animal cap (epidermis)", CARDIAC: "presumptive heart-field tissue"}.get(
            b.tissue, "heart-field tissue at the red positions, surrounded by animal-cap epidermis")
        pdf.check(f"Layer {b.index} ({'ventral' if i == 0 else 'dorsal' if i == len(plan.bands) - 1 else 'middle'}): "
                  f"place {what}, {b.thickness_um:.0f} µm thick ({b.thickness_vox} voxel slices).")
    pdf.check(f"Heal the stack {c['build.healing_time_h']:g} h at {c['build.healing_temperature_C']:g} °C, then "
              "move it to the culture dish (schedule).")


def _dissociated(pdf: ProtocolPDF, plan: ProtocolPlan, tmp: Path) -> None:
    pdf.add_page()
    pdf.h1("5  Layering (b): dissociated cells in a 1 mm well")
    _method_mark(pdf, plan, "dissociated")
    c = plan.constants
    pdf.para(f"Dissociate caps and heart fields in Ca/Mg-free medium and place the cells slice by slice into a "
             f"{c['build.well_diameter_um'] / 1000:g} mm well by their design location (S8.2), ventral slice "
             f"first, one slice after another (Video S2: \"different cell types can be layer[ed] sequentially\"); "
             "then they re-aggregate. Cell counts are estimates "
             f"({plan.budget.cells_per_voxel:.1f} cells per voxel). Footprint "
             f"diagonal {plan.footprint_um:.0f} µm vs. well {c['build.well_diameter_um']:.0f} µm"
             f"{' — fits' if plan.footprint_um <= c['build.well_diameter_um'] else ' — DOES NOT FIT'}.")
    cpv = plan.budget.cells_per_voxel
    rows = [[str(s.index), str(s.z_first), f"{s.z_bottom_um:.0f}–{s.z_top_um:.0f}", s.tissue,
             str(s.passive_voxels), str(s.contractile_voxels), str(int(round(s.passive_voxels * cpv))),
             str(int(round(s.contractile_voxels * cpv)))] for s in plan.slices]
    pdf.table_rows(["slice", "z", "z [µm]", "tissue", "P vox", "C vox", "epidermis cells", "cardiac cells"],
                   rows, (12, 9, 22, 35, 15, 15, 36, 36), size=6.8)
    labels = [f"slice {s.index} (z={s.z_first}): {int(round(s.passive_voxels * cpv))} P + "
              f"{int(round(s.contractile_voxels * cpv))} C cells" for s in plan.slices]
    img = figures.band_maps(plan.slices, plan.scale.um_per_voxel, tmp / "slices.png", labels)
    pdf.picture(img, _maps_width(len(plan.slices)))
    pdf.h2("Steps")
    for i, s in enumerate(plan.slices):
        pdf.check(f"Slice {s.index}: place ≈{int(round(s.passive_voxels * cpv))} epidermis and "
                  f"≈{int(round(s.contractile_voxels * cpv))} cardiac cells as in the map.")
    pdf.check("Leave the cells to re-aggregate (schedule: 24 h at 14 °C in the welled dish).")


#: width of a cut's two-view picture: the figure's own width, so its text prints at its nominal size
PICTURE_MM = figures.CUT_PICTURE_IN[0] * 25.4


def _aspect(path: Path) -> float:
    from PIL import Image
    with Image.open(path) as im:
        return im.size[1] / im.size[0]


def _shaping(pdf: ProtocolPDF, plan: ProtocolPlan, tmp: Path) -> None:
    pdf.add_page()
    pdf.h1("6  Shaping (cautery) plan")
    sh, c, st = plan.shaping, plan.constants, plan.start
    when = "" if st.start_h is None else f" at t = {st.start_h:g} h (day {int(st.start_h // 24)}, schedule)"
    pdf.para(f"Start{when} from {st.description}. Carve the design out of it cut by cut in the order below: "
             f"first trim the rough shape flat with the cautery, then sculpt the features with the forceps "
             f"(Video S2); about {c['build.shaping_duration_h']:g} h (7.4). Concavities below "
             f"{sh.min_concavity_um:.0f} µm close again (Fig. S7). Plan resolution {sh.aggregate.cell_um:.1f} µm "
             f"(upsample ×{sh.upsample}).")
    pdf.h2("Landmarks: the centre and the +x axis")
    for line in landmark_lines(plan.landmarks):
        pdf.para(line, size=8)
    rows = []
    for cut in sh.cuts:
        rows.append([str(cut.number), cut.stage, cut.approach, cut.tool or "–", where_text(cut),
                     f"{cut.depth_um:.0f}", f"{cut.volume_um3 / 1e6:.2f}",
                     "–" if cut.concavity_um is None else f"{cut.concavity_um:.0f}", cut.warning or "ok"])
    pdf.h2("Cuts in order (positions in µm from the centre)")
    pdf.table_rows(["cut", "stage", "from", "tool", "where", "depth [µm]", "vol [10⁶ µm³]", "gap [µm]",
                    "warning"], rows, (8, 13, 17, 14, 62, 12, 13, 10, 33), size=6.4)
    pdf.para("Tools and settings (protocols/lab_constants.yaml): cautery = "
             f"{c['shaping.cautery_tool']}, setting {tool_setting(c, 'cautery')}; forceps = "
             f"{c['shaping.forceps_tool']}, setting {tool_setting(c, 'forceps')}.", size=7.5)
    pdf.h2("Steps: one picture per cut")
    pdf.para("Each picture: left, the tissue seen from dorsal before the cut; right, a section through the "
             "cut's centre. Cyan/red = tissue the design keeps (epidermis/cardiac), orange = what this cut removes "
             "(hatched on the left: its whole extent, also where it lies over kept tissue), grey = what later "
             "cuts remove, white = already removed; dotted = the aggregate before shaping, black line = the "
             "design's outline, + = centre, arrow = +x, circle = cardiac patch centre, dashed = a trim's plane"
             + ("; yellow = an enclosed void, which no cut reaches (it stays)."
                if any(cut.stage == "enclosed" for cut in sh.cuts) else "."), size=7.5)
    for cut in sh.cuts:
        img = figures.cut_picture(sh, cut.number, tmp / f"cut{cut.number:02d}.png", plan.landmarks)
        text = f"Cut {cut.number}. " + cut_instruction(cut, c)
        pdf.ensure(pdf.check_height(text, size=7.8) + PICTURE_MM * _aspect(img) + 3)   # words + picture together
        pdf.check(text, size=7.8)
        pdf.picture(img, PICTURE_MM)
    pdf.check("Move to a clean 1% agarose dish with 10 ml 0.75x MMR + 5 µl gentamicin; raise at 14 °C.", size=7.8)


def _reagents(pdf: ProtocolPDF, plan: ProtocolPlan) -> None:
    pdf.add_page()
    pdf.h1("7  Media, reagents, tools and imaging equipment")
    pdf.para("From thesis 7.4 and Tables S1–S3, compositions as printed there; 'not given in the thesis' "
             "marks values the thesis does not state.", size=8)
    titles = {"medium": "Media", "substrate": "Substrates and dishes", "biological": "Biological reagents (Table S1)",
              "tool": "Shaping tools (Table S2)", "imaging": "Imaging (Table S3)"}
    cats = []
    for r in plan.reagents:
        if r["category"] not in cats:
            cats.append(r["category"])
    for cat in cats:
        pdf.h2(titles.get(cat, cat))
        rows = [[r["item"], (r["supplier"] + (" " + r["catalog"] if r["catalog"] else "")).strip(),
                 r["composition"], r["amount"], r["source"]] for r in plan.reagents if r["category"] == cat]
        pdf.table_rows(["item", "supplier / catalog", "composition", "amount", "source"], rows,
                       (38, 30, 50, 22, 42), size=6.4)
    pdf.h2("Ready before day 0")
    for r in plan.reagents:
        if r["category"] in ("medium", "substrate"):
            pdf.check(f"{r['item']}" + (f": {r['composition']}" if r["composition"] else ""), size=7.8)


def _imaging(pdf: ProtocolPDF, plan: ProtocolPlan) -> None:
    pdf.add_page()
    ip = plan.imaging
    pdf.h1("8  Imaging and tracking plan")
    donors = {co["tissue"]: co["cohort"] for co in plan.constants.injections}
    ch = ", ".join(f"{k} ({v.get('reporter', '')} in the {v['tissue']} tissue, injected into the "
                   f"{donors.get(v['tissue'], '?')} on day 0)" for k, v in ip.channels.items())
    pdf.para(f"Build {len(ip.organisms)} organisms of this design. Image each live in {ip.medium} at "
             f"{ip.temperature_C:g} °C (Nikon SMZ-1500, QImaging Retiga 2000R): channels {ch}"
             f"{' plus an ImageJ composite' if ip.composite else ''}, in {len(ip.orientations)} orientations "
             f"({', '.join(ip.orientations)}), with the scale (µm per pixel, stage micrometer). Film "
             f"{ip.runs_upright} upright and {ip.runs_inverted} inverted runs (inverted = rotated 180° about the "
             f"transverse plane) of {ip.duration_s / 60:g} min at {ip.fps:g} fps and export raw x-y tracks "
             "(Noldus Ethovision 14) in µm. The transferability filter (S9) reads exactly these files.")
    pdf.h2("Where to save (the transfer stage reads this layout)")
    org = ip.organisms[0]
    imgs = ip.image_entries(org)
    tracks = ip.track_entries(org)
    up = [t["file"] for t in tracks if t["orientation"] == "upright"]
    inv = [t["file"] for t in tracks if t["orientation"] == "inverted"]
    chans = ", ".join(list(ip.channels) + ([COMPOSITE] if ip.composite else []))
    lines = [f"{ip.organism_dir(org)}/   (one folder per organism: {ip.organisms[0]} … {ip.organisms[-1]})",
             f"    {METADATA_FILE}   pre-filled in lab_templates/; fill date, operator, um_per_px, body_axis_deg",
             f"    {imgs[0]['fitc']}, {imgs[0]['tritc'].split('/')[-1]}, {imgs[0]['file'].split('/')[-1]}",
             f"        … one set per orientation ({', '.join(ip.orientations)}); channels {chans}"]
    if up:
        lines.append(f"    {up[0]} … {up[-1].split('/')[-1]}   ({len(up)} upright runs)")
    if inv:
        lines.append(f"    {inv[0]} … {inv[-1].split('/')[-1]}   ({len(inv)} inverted runs)")
    lines.append(f"        track CSV columns {','.join(TRACK_COLUMNS)} (µm, raw, unsmoothed)")
    pdf.set_font("DejaVu", "", 7.6)
    for ln in lines:
        pdf.multi_cell(0, 4.0, ln, new_x=XPos.LMARGIN, new_y=YPos.NEXT)
    pdf.ln(1)
    pdf.para("body_axis_deg: the angle (degrees, counter-clockwise) of the design's +x axis in the track's "
             "x-y frame, so the predicted heading can be compared (S9.1).", size=7.5)
    pdf.h2("Per organism")
    for org in ip.organisms:
        pdf.ensure(20)
        pdf.set_font("DejaVu", "B", 8.5)
        pdf.multi_cell(0, 4.5, f"{org}  →  {ip.organism_dir(org)}/", new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        imgs = ", ".join(ip.orientations)
        pdf.check(f"Stills ({', '.join(ip.channels)}{', composite' if ip.composite else ''}) in {imgs}; "
                  "scale recorded.", indent=3, size=7.8)
        pdf.check(f"{ip.runs_upright} upright runs, {ip.duration_s / 60:g} min each "
                  f"({org}_upright_run01 … run{ip.runs_upright:02d}).", indent=3, size=7.8)
        pdf.check(f"{ip.runs_inverted} inverted runs, {ip.duration_s / 60:g} min each "
                  f"({org}_inverted_run01 … run{ip.runs_inverted:02d}).", indent=3, size=7.8)
        pdf.check("metadata.yaml filled in (date, operator, um_per_px, body_axis_deg).", indent=3, size=7.8)
