"""Structure step of the transferability filter (thesis S9.1, Fig. S8):
every picture of an organism against the candidate designs, one
``organisms/{name}/structure.json`` per organism, and its rows of
``structure.csv``."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from pipeline.lattice import BODY_LENGTH_UM
from pipeline.design import Design
from pipeline.imaging.autocrop import AutocropError
from pipeline.imaging.structure import PoseGrid, save_overlay, score_picture
from pipeline.io import output_path, write_json_atomic
from pipeline.labdata.loader import load_organism
from pipeline.transfer.config import TransferConfig

log = logging.getLogger("xenoloop.transfer")

#: the columns of structure.csv, in order
STRUCTURE_COLUMNS = [
    "organism", "design", "image", "orientation", "structural_error_um", "error_fraction", "elevation",
    "azimuth", "rotation", "mirrored", "pose_on_edge", "hausdorff_passive_um", "hausdorff_contractile_um",
    "iou_passive", "iou_contractile", "missing_tissue", "um_per_px", "scale_source", "diameter_um", "concavity_fill",
    "contractile_share_vivo", "contractile_share_silico", "best_candidate", "best_candidate_error_um",
    "overlay"]


def score_organism(folder: Path, designs: dict[str, Design], tc: TransferConfig, out: Path,
                   cache: dict | None = None) -> dict:
    """Score every picture of one organism; the result is also written to
    ``out/organisms/{name}/structure.json``."""
    org, errs = load_organism(folder, designs.keys())
    cache = {} if cache is None else cache   # each design is rendered once for all of its pictures
    result: dict[str, Any] = {"organism": folder.name, "design_id": org.design_id if org else None,
                              "images": [], "errors": [e.to_dict() for e in errs],
                              "warnings": list(org.warnings) if org else []}
    if org is not None:
        grid = PoseGrid.from_dict(tc.pose_grid)
        declared = designs[org.design_id]
        cands = [declared] + ([d for i, d in sorted(designs.items()) if i != org.design_id]
                              if tc.score_all_candidates else [])
        for im in org.images:
            try:
                pic, scores = score_picture(im.rgb, cands, um_per_px=im.um_per_px, grid=grid,
                                            body_length_um=tc.body_length_um or BODY_LENGTH_UM, threshold=tc.threshold,
                                            use_colour=tc.use_colour, cache=cache)
            except AutocropError as exc:
                result["errors"].append({"file": im.path, "field": "pixels", "problem": str(exc)})
                continue
            own = next(s for s in scores if s.design == org.design_id)
            if own.pose_on_edge:
                log.warning("%s: best pose on the edge of the searched range: %s (widen transfer.pose_grid)",
                            im.path, "; ".join(own.pose_on_edge))
            entry = {"image": im.name, "file": im.path, "orientation": im.orientation,
                     "declared": own.to_dict(), "ranking": [s.to_dict() for s in scores]}
            if tc.overlays:
                op = output_path(out, f"overlays/{org.name}/{Path(im.name).stem}.png")
                save_overlay(op, pic, own, title=f"{org.name} / {im.name}")
                entry["overlay"] = str(op.relative_to(out))
            result["images"].append(entry)
    write_json_atomic(output_path(out, f"organisms/{folder.name}/structure.json"), result, indent=1)
    return result


def structure_row(organism: str, im: dict) -> dict:
    """One picture's row of structure.csv, from its entry in an organism's
    structure.json (the declared design's score and the best candidate)."""
    d = im["declared"]
    best = im["ranking"][0]
    return {
        "organism": organism, "design": d["design"], "image": im["image"],
        "orientation": im["orientation"], "structural_error_um": d["structural_error_um"],
        "error_fraction": d["error_fraction"], "elevation": d["pose"]["elevation"],
        "azimuth": d["pose"]["azimuth"], "rotation": d["pose"]["rotation"],
        "mirrored": d["pose"].get("mirrored", False), "pose_on_edge": "; ".join(d.get("pose_on_edge", [])),
        "hausdorff_passive_um": d["hausdorff_um"]["passive"],
        "hausdorff_contractile_um": d["hausdorff_um"]["contractile"],
        "iou_passive": d["iou"]["passive"], "iou_contractile": d["iou"]["contractile"],
        "missing_tissue": ";".join(d["missing_tissue"]), "um_per_px": d["um_per_px"],
        "scale_source": d["scale_source"], "diameter_um": d["diameter_um"],
        "concavity_fill": "" if d["concavity_fill"] is None else d["concavity_fill"],
        "contractile_share_vivo": d["contractile_share"]["vivo"],
        "contractile_share_silico": d["contractile_share"]["silico"],
        "best_candidate": best["design"], "best_candidate_error_um": best["structural_error_um"],
        "overlay": im.get("overlay", "")}
