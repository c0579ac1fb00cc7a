"""``xenoloop build-filter``: the build filter (thesis S7.2, Fig. S4B).

    xenoloop build-filter DESIGN.json|DIR ... --out build_filter.csv
        [--selected-dir DIR] [--select K] [--robustness robustness.csv]

Designs are judged in the given order -- or, with ``--robustness``, in the
rank order of that table (matched by design id, else by file) -- by the three
conditionals B1 contiguous tissue regions, B2 stable geometry and B3 mostly
passive (rules: :mod:`pipeline.filters.build_filter`). The first ``K``
designs (default 1) that pass all three are selected; each is written,
turned into its build orientation (body and phase rotated together, the
rotation recorded in the design's ``build`` field), to ``--selected-dir``.

Writes
  --out          one row per design: id, run, rank, B1, B2, B3 (pass/fail,
                 'error' when the file could not be judged), failed, reason,
                 b1_rotation (JSON 3x3, cells move by x' = R x), build_up
                 (which original axis points up), selected (yes/no),
                 passive_fraction, min_gap_voxels, file, error
  --details      the same plus every narrow/enclosed cell (JSON); default
                 OUT with .json; also the resolved settings and the
                 constraints (id, key, applied, old, new)
  --figure/--markdown  the Fig. S4 table (default fig_s4.png / fig_s4.md
                 beside OUT)

Options (``--min-gap-um`` ... ``--fallback``) come in layers, lowest first
(docs/settings.md): defaults (``pipeline/filters/settings.py``) <
``--config FILE`` (its ``build_filter:`` section) < ``--settings JSON`` (the
document the workflow passes) <
``--constraints constraints.yaml`` (the previous cycle's transfer stage: every
enabled ``build_filter.<option>`` constraint, e.g. G1 ``min_gap_um``, M1
``passive_threshold``) < command-line flags (:mod:`pipeline.settings`). Each constraint is logged as
applied (old -> new) or not applied (another stage's key, disabled,
overridden), and listed under ``constraints`` in ``--details`` with the
resolved ``settings`` (value and source of every option). A bad value is an
error naming the file, the constraint id and the key.

A design that fails to load or is empty gets an error row and the rest are
judged. Files are judged as written: voxels outside the largest
face-connected component are kept (the simulator's loader would drop them),
so a body in several pieces fails B1. Exit status 0 (also when nothing passes: that is a result, logged as
a warning); 1 only when no design could be read.

The work is done by :mod:`pipeline.filters.build_filter` (the rules) and
:mod:`pipeline.filters.selection` (judging in order, selection, the table
rows, the selected designs' folder); this module reads the options and
calls them.
"""

from __future__ import annotations

import argparse
import logging
from dataclasses import asdict
from pathlib import Path

from pipeline.filters.build_filter import GAP_RULES
from pipeline.filters.inputs import load_slots, order_by_robustness, read_robustness_order
from pipeline.filters.selection import COLUMNS, judge_slots, select_for_build, write_selected
from pipeline.filters.settings import FALLBACKS, OPTIONS as BF_OPTIONS, BuildFilterSection
from pipeline.io import write_csv_atomic, write_json_atomic
from pipeline import settings as _settings
from pipeline.settings import Settings

log = logging.getLogger("xenoloop.build_filter")

#: the stage's options: one per key of the build_filter section, defaults
#: from its dataclass (pipeline/filters/settings.py), checked once
OPTIONS = BF_OPTIONS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("build-filter", help="build filter B1-B3 and selection for build (S7.2, Fig. S4)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("designs", nargs="+", type=Path,
                   help="*.design.json files or directories holding them (judged in this order)")
    p.add_argument("--out", type=Path, required=True, help="build filter CSV to write")
    p.add_argument("--robustness", type=Path, default=None,
                   help="robustness CSV: judge designs in its rank order and report its rank")
    p.add_argument("--selected-dir", type=Path, default=None,
                   help="write the selected designs here, in build orientation")
    p.add_argument("--select", type=int, default=None,
                   help=f"how many passing designs to select ({BF_OPTIONS['select'].default})")
    p.add_argument("--fallback", choices=FALLBACKS, default=None,
                   help="when fewer than --select designs pass: none (select nothing more; the "
                        f"paper's rule) or top (also pass on the best-ranked failing designs, "
                        "marked selected=fallback and extra.build.forced, so the realizability "
                        f"stage prints protocols stamped 'not buildable'); default {BF_OPTIONS['fallback'].default}")
    p.add_argument("--details", type=Path, default=None, help="details JSON (default OUT.json)")
    p.add_argument("--figure", type=Path, default=None, help="Fig. S4 PNG (default fig_s4.png beside OUT)")
    p.add_argument("--markdown", type=Path, default=None, help="Fig. S4 Markdown (default fig_s4.md)")
    _settings.add_arguments(p, "build_filter: section")
    p.add_argument("--constraints", type=Path, default=None,
                   help="constraints.yaml from the previous cycle's transfer stage (build_filter.* keys)")
    p.add_argument("--min-gap-um", type=float, default=None, help=f"smallest stable concavity, um ({BF_OPTIONS['min_gap_um'].default:g})")
    p.add_argument("--body-length-um", type=float, default=None, help=f"organism length, um ({BF_OPTIONS['body_length_um'].default:g})")
    p.add_argument("--min-gap-voxels", type=int, default=None,
                   help="fixed minimal gap width in voxels (overrides the um computation)")
    p.add_argument("--gap-rule", choices=GAP_RULES, default=None,
                   help="box: every empty cell fits an empty w-cube (default); axis: axis runs only")
    p.add_argument("--enclosed-cavities", action=argparse.BooleanOptionalAction, default=None,
                   help="enclosed cavities fail B2 (default on)")
    p.add_argument("--passive-threshold", type=float, default=None,
                   help=f"B3: passive fraction must be strictly above this ({BF_OPTIONS['passive_threshold'].default:g})")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from pipeline.filters.figures import render_fig_s4

    settings = resolve_settings(args)
    for line in settings.constraint_log_lines():
        log.info("%s", line)
    opt = settings.values
    cfg = BuildFilterSection(**opt).rules()
    n_select, fallback = opt["select"], opt["fallback"]
    slots = load_slots(args.designs, keep_largest=False)  # judge the file as written
    if args.robustness is not None:
        ordered = order_by_robustness(slots, read_robustness_order(args.robustness))
    else:
        ordered = [(s, str(i)) for i, s in enumerate(slots, start=1)]

    verdicts, rows, details = judge_slots(ordered, cfg)
    chosen, selected_designs = select_for_build(ordered, verdicts, rows, details, n_select, fallback)

    write_csv_atomic(args.out, COLUMNS, rows)
    write_json_atomic(args.details or args.out.with_suffix(".json"),
                      {"config": asdict(cfg), "settings": settings.table(),
                       "constraints_file": settings.constraints_file,
                       "constraints": [_constraint_record(r) for r in settings.constraints],
                       "designs": details}, indent=1)
    render_fig_s4(rows, args.figure or args.out.with_name("fig_s4.png"),
                  args.markdown or args.out.with_name("fig_s4.md"))
    if args.selected_dir is not None:
        for p in write_selected(args.selected_dir, selected_designs):
            log.info("selected for build: %s", p)
    n_ok = sum(v is not None for v in verdicts)
    log.info("wrote %s (%d judged, %d errors, %d selected)", args.out, n_ok, len(rows) - n_ok,
             len(chosen))
    return 0 if n_ok or not rows else 1


def resolve_settings(args: argparse.Namespace) -> Settings:
    """defaults < --config < --settings < --constraints < flags (pipeline/settings.py)."""
    return Settings.layered("build_filter", OPTIONS, config=args.config, settings=args.settings,
                            constraints=args.constraints,
                            flags={name: getattr(args, name) for name in OPTIONS})


def _constraint_record(r: dict) -> dict:
    return {k: r[k] for k in ("id", "rule", "key", "value", "enabled", "applied", "status", "old", "new")}
