"""``xenoloop protocol``: the realizability generator (thesis 7.4, S8, Fig. S6).

``xenoloop protocol DESIGN.json --out DIR [--force] [--build-filter CSV]``
writes into DIR: ``protocol.pdf`` (front page, scale and material budget,
schedule, both layering plans, cautery plan, reagents, imaging plan),
``layers.csv``, ``cuts.csv``, ``schedule.csv``, ``reagents.csv``,
``budget.csv`` and ``lab_templates/`` (pre-filled lab-data metadata per
organism).

A design that failed the build filter (its row in ``--build-filter``, or the
B1/B3 checks the layering depends on) is refused with the reason (exit 3)
and nothing is written, unless ``--force``, which stamps every page
"not buildable: B… failed".
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from pipeline.design import load_design
from pipeline.protocol.constants import load_constants
from pipeline.protocol.imaging_plan import write_lab_templates
from pipeline.protocol.pdf import render_pdf
from pipeline.protocol.plan import make_plan, write_csvs

log = logging.getLogger("xenoloop.protocol")
EXIT_REFUSED = 3


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("protocol", help="build protocol (PDF + CSVs) for a selected design",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("design", type=Path, help="*.design.json (build orientation: z = 0 ventral)")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--force", action="store_true", help="write it even if not buildable (stamped)")
    p.add_argument("--build-filter", type=Path, default=None, help="build_filter.csv with this design's row")
    p.add_argument("--constants", type=Path, default=None,
                   help="protocols/ directory or lab_constants.yaml (default: the shipped protocols/)")
    p.add_argument("--body-length-um", type=float, default=None, help="override scale.body_length_um")
    p.add_argument("--upsample", type=int, default=None, help="override build.upsample (cautery plan resolution)")
    p.add_argument("--organisms", type=int, default=None, help="override donors.organisms_per_design")
    p.add_argument("--cycle", type=int, default=None, help="design-manufacture cycle (default: provenance.cycle or 1)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    c = load_constants(args.constants).with_overrides(**{
        "scale.body_length_um": args.body_length_um, "build.upsample": args.upsample,
        "donors.organisms_per_design": args.organisms})
    if args.organisms is not None:
        from pipeline.protocol.constants import Constant
        c.imaging["organisms"] = Constant(args.organisms, "", "override (--organisms)")
    design = load_design(args.design)
    log.info("read %s (%d voxels) and lab constants from %s", args.design, design.n_voxels, c.directory)
    plan = make_plan(design, c, build_filter_csv=args.build_filter, cycle=args.cycle)
    # a design the build filter passed on with --fallback top carries
    # extra.build.forced: print it, stamped, as --force would
    forced = bool((design.extra.get("build") or {}).get("forced"))
    if plan.verdict.failed and forced and not args.force:
        log.warning("%s: passed on by the build filter's fallback although it fails %s: "
                    "printing a stamped protocol", design.id, ", ".join(plan.verdict.failed))
    if plan.verdict.failed and not (args.force or forced):
        print(f"xenoloop protocol: refused: design {design.id} is {plan.verdict.stamp()} ({args.design}): "
              + "; ".join(plan.verdict.reasons) + " (use --force to print a stamped protocol)", file=sys.stderr)
        return EXIT_REFUSED
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    files = write_csvs(plan, out)
    files += write_lab_templates(plan.imaging, out / "lab_templates")
    pages = render_pdf(plan, out / "protocol.pdf", design_source=str(args.design))
    files.append(out / "protocol.pdf")
    for n in plan.notes:
        log.warning("%s: %s", design.id, n)
    log.info("wrote %s (%d pages) and %d other files to %s%s", out / "protocol.pdf", pages, len(files) - 1, out,
             f" [{plan.verdict.stamp()}]" if plan.verdict.failed else "")
    return 0
