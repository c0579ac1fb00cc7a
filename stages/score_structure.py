"""``xenoloop score-structure``: structural error of one picture against
one or more candidate designs (thesis S9.1, Fig. S8).

Prints one JSON object::

    {"image": ..., "scores": [{"design": id, "structural_error_um": ...,
      "error_fraction": ..., "pose": {"elevation", "azimuth", "rotation"},
      "hausdorff_um": {"passive", "contractile"}, "iou": {...}, ...}, ...]}

sorted best (smallest error) first, so the first entry is the design that
was most likely built. Without ``--um-per-px`` the organism's largest
diameter is taken to be the body length (``--body-length-um``, 850 um).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pipeline.design import load_design
from pipeline.imaging.autocrop import AutocropError
from pipeline.imaging.structure import POSE_GRID_PRESETS, PoseGrid, save_overlay, score_picture
from pipeline.labdata.loader import LabFileError, read_image


def _grid_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--pose-grid", choices=sorted(POSE_GRID_PRESETS), default=None,
                   help="perspective grid preset: all-rotations (default: every in-plane rotation) or "
                        "paper (S9.1 as published: rotation 0..30 deg); the flags below override it")
    p.add_argument("--mirror", action="store_true", default=None,
                   help="also match mirror images (microscopes that flip pictures left-right)")
    p.add_argument("--elevation", nargs=2, type=float, default=None, metavar=("LO", "HI"),
                   help="elevation range in degrees (default -40 60, S9.1)")
    p.add_argument("--azimuth", nargs=2, type=float, default=None, metavar=("LO", "HI"),
                   help="azimuth range in degrees (default -120 -60)")
    p.add_argument("--rotation", nargs=2, type=float, default=None, metavar=("LO", "HI"),
                   help="in-plane rotation range in degrees (default 0 360: the whole turn)")
    p.add_argument("--step", type=float, default=None, help="grid step in degrees (default 10)")


def grid_from_args(args: argparse.Namespace, base: dict | str | None = None) -> PoseGrid:
    d = {"preset": base} if isinstance(base, str) else dict(base or {})
    if getattr(args, "pose_grid", None):
        d["preset"] = args.pose_grid
    for k in ("elevation", "azimuth", "rotation", "step", "mirror"):
        v = getattr(args, k, None)
        if v is not None:
            d[k] = v
    return PoseGrid.from_dict(d)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("score-structure", help="structural error of a picture vs candidate designs (S9.1)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("image", type=Path, help="RGB composite (green FITC epidermis, red TRITC cardiac)")
    p.add_argument("--design", action="append", type=Path, required=True,
                   help="candidate *.design.json (repeat for several)")
    p.add_argument("--um-per-px", type=float, default=None, help="picture scale (um per pixel)")
    from pipeline.filters.build_filter import BuildFilterConfig

    p.add_argument("--body-length-um", type=float, default=BuildFilterConfig.body_length_um,
                   help="assumed organism diameter without --um-per-px (build_filter.body_length_um's default, "
                        "S7.2: 850)")
    p.add_argument("--overlay", type=Path, default=None, help="write the best design's overlay PNG here")
    p.add_argument("--no-colour", action="store_true",
                   help="match k-means labels by overlap only (the paper), ignoring the channel convention")
    _grid_args(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    designs = [load_design(p) for p in args.design]
    try:
        rgb = read_image(args.image)
    except LabFileError as exc:
        print(json.dumps({"image": str(args.image), "error": str(exc), "scores": []}))
        return 1
    try:
        pic, scores = score_picture(rgb, designs, um_per_px=args.um_per_px, grid=grid_from_args(args),
                                    body_length_um=args.body_length_um, use_colour=not args.no_colour)
    except AutocropError as exc:
        print(json.dumps({"image": str(args.image), "error": f"{args.image}: {exc}", "scores": []}))
        return 1
    if scores and scores[0].pose_on_edge:
        print(f"xenoloop score-structure: warning: {args.image}: best pose of {scores[0].design} is on the edge "
              f"of the searched range: {'; '.join(scores[0].pose_on_edge)} (widen it)", file=sys.stderr)
    if args.overlay and scores:
        save_overlay(args.overlay, pic, scores[0], title=str(args.image.name))
    print(json.dumps({"image": str(args.image), "scores": [s.to_dict() for s in scores]}))
    sys.stdout.flush()
    return 0
