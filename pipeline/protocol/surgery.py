"""The cautery plan as instructions a surgeon can follow (thesis 7.4, S8.2,
Fig. S6 D, Table S2, Video S2).

Turns the geometry of :mod:`pipeline.protocol.shaping` into words: how to
find the centre and the +x axis on the aggregate, and per cut where to place
it relative to them, how deep, with which tool at which setting (the tools
are lab constants, ``shaping.*`` in ``protocols/lab_constants.yaml``). The
CSV and the PDF both print these sentences.
"""

from __future__ import annotations

from pipeline.protocol.constants import LabConstants
from pipeline.protocol.shaping import ENCLOSED_STAGE, FEATURE, TRIM, Cut, Landmarks

AXES = "xyz"
#: where the surgeon sees a plane from (side of the approach)
PLANE_WORDS = {(2, +1): "above the centre", (2, -1): "below the centre", (0, +1): "on the +x side of the centre",
               (0, -1): "on the -x side of the centre", (1, +1): "on the +y side of the centre",
               (1, -1): "on the -y side of the centre"}


def tool_setting(c: LabConstants, tool: str) -> str:
    """A tool's setting from the lab constants, or what to do when unset."""
    setting = c[f"shaping.{tool}_setting"]
    return f"not given in the thesis: set your lab's (shaping.{tool}_setting)" if setting is None else str(setting)


def tool_text(cut: Cut, c: LabConstants) -> tuple[str, str]:
    """(tool, setting) of a cut from the lab constants; '' for an enclosed void."""
    if not cut.tool:
        return "", ""
    return str(c[f"shaping.{cut.tool}_tool"]), tool_setting(c, cut.tool)


def _span(lo: float, hi: float) -> str:
    return f"{lo:+.0f} to {hi:+.0f}"


def where_text(cut: Cut) -> str:
    """Where the cut lies, relative to the centre and the marked axes (µm)."""
    if cut.stage == TRIM:
        ax = cut.axis
        orient = "parallel to the dish" if ax == 2 else f"perpendicular to the {AXES[ax]} axis"
        return (f"{orient}, {abs(cut.plane_um):.0f} µm {PLANE_WORDS[(ax, cut.sign)]} "
                f"(plane {AXES[ax]} = {cut.plane_um:+.0f} µm)")
    return ", ".join(f"{AXES[a]} {_span(cut.min_um[a], cut.max_um[a])}" for a in range(3)) + " µm"


def cut_instruction(cut: Cut, c: LabConstants) -> str:
    """One sentence per cut (the checklist line and the CSV's instruction)."""
    tool, setting = tool_text(cut, c)
    vol = f"{cut.volume_um3 / 1e6:.2f}×10⁶ µm³"
    if cut.stage == TRIM:
        txt = (f"Trim from {cut.approach}: cut flat, {where_text(cut)}; remove everything beyond the plane "
               f"({vol}, up to {cut.depth_um:.0f} µm deep from the surface).")
    elif cut.stage == FEATURE:
        txt = (f"Sculpt from {cut.approach}: remove the tissue at {where_text(cut)} ({vol}), working in from the "
               f"{cut.side} surface, up to {cut.depth_um:.0f} µm deep; the path in crosses no tissue the design "
               "keeps.")
    else:
        txt = (f"Enclosed void at {where_text(cut)} ({vol}): no straight path reaches it without cutting "
               "tissue the design keeps; leave it (it will likely fill in).")
    if tool:
        txt += f" Tool: {cut.tool} ({tool}); setting: {setting}."
    if cut.warning and cut.stage != ENCLOSED_STAGE:
        txt += " WARNING: " + cut.warning
    return txt


def _turn(patch_angle_deg: float) -> str:
    """+x relative to the line towards the patch, which lies ``patch_angle_deg``
    counter-clockwise from +x."""
    rot = round(-patch_angle_deg) % 360
    if rot == 0:
        return "along that line"
    return (f"{rot}° counter-clockwise from that line" if rot <= 180 else f"{360 - rot}° clockwise from that line")


def landmark_lines(lm: Landmarks) -> list[str]:
    """How to find the centre and the +x axis on the aggregate."""
    lines = [f"Centre: the middle of the aggregate ({2 * lm.radius_um:.0f} µm across) seen from above, half-way "
             "up. Every position is µm from it; z is up (dorsal), the ventral side rests on the dish; seen from "
             "above, +y is 90° counter-clockwise from +x."]
    if lm.cardiac_centroid_um is None:
        lines.append("The design has no cardiac tissue to align by.")
    else:
        cx, cy, cz = lm.cardiac_centroid_um
        lines.append(f"Cardiac patch (tdTomato, red under the TRITC filter, seen through the epidermis): its centre "
                     f"lies at x {cx:+.0f}, y {cy:+.0f}, z {cz:+.0f} µm, {lm.cardiac_offset_um:.0f} µm off the "
                     "vertical axis.")
    if lm.axis_from_patch:
        lines.append(f"+x axis: seen from above, draw the line from the centre to the cardiac patch's centre; +x "
                     f"points {_turn(lm.cardiac_angle_deg)}. The patch fixes the axis.")
    else:
        why = (f"the cardiac patch's centre is within {lm.min_offset_um:.0f} µm (one design voxel) of the vertical "
               "axis, too close to fix a direction" if lm.cardiac_centroid_um is not None
               else "there is no cardiac patch")
        mark = (f" Mark it with a shallow nick at x {lm.nick_um[0]:+.0f}, y {lm.nick_um[1]:+.0f}, z "
                f"{lm.nick_um[2]:+.0f} µm, in tissue cut {lm.nick_cut} removes." if lm.nick_um else "")
        lines.append(f"+x axis: {why}, so +x may point any way (a rotation about the vertical axis does not change "
                     f"the design, S2): choose it.{mark}")
    return lines
