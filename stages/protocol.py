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

Build method (thesis S8.2): ``stacked`` tissue layers (default; the
thesis's method for movement assays, about ten times the organisms per unit
time) or ``dissociated`` cells placed by design location in a 1 mm well
(slower, more precise tissue placement). The protocol follows one method:
the schedule, the material budget and the shaping start (healed stack or
re-aggregate) are that method's; both layering plans are printed, the
chosen one marked as the one to follow. The front page names it and why
(default, config, constraint id with its rationale and evidence, or the
command line), ``layers.csv`` marks its rows ``chosen = yes``, ``budget.csv``
opens with it and the lab-data templates record it (``build_method``).

Options (``--constants``, ``--body-length-um``, ``--upsample``,
``--organisms``, ``--force``, ``--build-method``) come in layers, lowest
first (docs/settings.md): defaults (``pipeline/protocol/settings.py``) <
``--config FILE`` (its ``protocol:`` section) < ``--settings JSON`` (the
document the workflow passes) <
``--constraints constraints.yaml`` (the previous cycle's transfer stage: every
enabled ``protocol.<option>`` constraint, e.g. S1 ``build_method =
dissociated``) < command-line flags (:mod:`pipeline.settings`). Each constraint is logged
as applied or not applied (another stage's key, disabled, overridden); a bad
value is an error naming the file, the constraint id and the key.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from pipeline.design import load_design
from pipeline.filters.build_record import build_record
from pipeline.protocol.constants import load_constants
from pipeline.protocol.imaging_plan import write_lab_templates
from pipeline.protocol.method import method_choice
from pipeline.protocol.pdf import render_pdf
from pipeline.protocol.plan import BUILD_METHODS, make_plan, write_csvs
from pipeline import settings as _settings
from pipeline.protocol.settings import OPTIONS as PROTOCOL_OPTIONS
from pipeline.settings import Settings

log = logging.getLogger("xenoloop.protocol")
EXIT_REFUSED = 3

#: the stage's options: the protocol section's (pipeline/protocol/settings.py)
OPTIONS = PROTOCOL_OPTIONS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("protocol", help="build protocol (PDF + CSVs) for a selected design",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("design", type=Path, help="*.design.json (build orientation: z = 0 ventral)")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--force", action="store_true", default=None,
                   help="write it even if not buildable (stamped)")
    p.add_argument("--build-filter", type=Path, default=None, help="build_filter.csv with this design's row")
    p.add_argument("--constants", type=Path, default=None,
                   help="protocols/ directory or lab_constants.yaml (default: the shipped protocols/)")
    p.add_argument("--body-length-um", type=float, default=None, help="override scale.body_length_um")
    p.add_argument("--upsample", type=int, default=None, help="override build.upsample (cautery plan resolution)")
    p.add_argument("--organisms", type=int, default=None, help="override donors.organisms_per_design")
    p.add_argument("--build-method", choices=BUILD_METHODS, default=None,
                   help="layering plan to follow: stacked tissue layers (default) or dissociated cells (S8.2)")
    p.add_argument("--cycle", type=int, default=None, help="design-manufacture cycle (default: provenance.cycle or 1)")
    _settings.add_arguments(p, "protocol: section")
    p.add_argument("--constraints", type=Path, default=None,
                   help="constraints.yaml from the previous cycle's transfer stage (protocol.* keys)")
    p.set_defaults(func=main)


def resolve_settings(args: argparse.Namespace) -> Settings:
    """defaults < --config < --settings < --constraints < flags (pipeline/settings.py)."""
    flags = {name: getattr(args, name) for name in OPTIONS}
    if flags["constants"] is not None:
        flags["constants"] = str(flags["constants"])
    return Settings.layered("protocol", OPTIONS, config=args.config, settings=args.settings,
                            constraints=args.constraints, flags=flags)


def main(args: argparse.Namespace) -> int:
    s = resolve_settings(args)
    for line in s.constraint_log_lines():
        log.info("%s", line)
    opt = s.values
    c = load_constants(opt["constants"]).with_overrides(**{
        "scale.body_length_um": opt["body_length_um"], "build.upsample": opt["upsample"],
        "donors.organisms_per_design": opt["organisms"]})
    if opt["organisms"] is not None:
        from pipeline.protocol.constants import Constant
        c.imaging["organisms"] = Constant(opt["organisms"], "", f"override ({s.sources['organisms']})")
    force = bool(opt["force"])
    method = method_choice(s)
    design = load_design(args.design)
    log.info("read %s (%d voxels) and lab constants from %s", args.design, design.n_voxels, c.directory)
    plan = make_plan(design, c, build_filter_csv=args.build_filter, cycle=args.cycle, method=method,
                     constraints=s.constraints)
    # a design the build filter passed on with --fallback top carries
    # extra.build.forced: print it, stamped, as --force would
    forced = bool((rec := build_record(design)) and rec.fallback)
    if plan.verdict.failed and forced and not force:
        plan.printed_because = ("Printed because the build filter passed it on as its fallback "
                                "(build_filter.fallback: top; no design passed B1-B3).")
        log.warning("%s: passed on by the build filter's fallback although it fails %s: "
                    "printing a stamped protocol", design.id, ", ".join(plan.verdict.failed))
    if plan.verdict.failed and not (force or forced):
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
    log.info("wrote %s (%d pages, build method %s: %s) and %d other files to %s%s", out / "protocol.pdf", pages,
             method.method, method.why_short(), len(files) - 1, out,
             f" [{plan.verdict.stamp()}]" if plan.verdict.failed else "")
    return 0
