"""``xenoloop summary RESULTS [--cycles N]``: what each design-manufacture
cycle delivered (thesis Fig. 7.1): champions and their displacement, how
many pass B1-B3 (S7.2), the selected design and its protocol, or why
nothing was selected; the constraints fed to the next cycle. The workflow
prints the same when it finishes (``pipeline/cycle_summary.py``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from pipeline.cycle_summary import summarize


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("summary", help="what each cycle delivered (champions, B1-B3, selection, protocol)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("workspace", type=Path, nargs="?", default=Path("results"), help="results folder")
    p.add_argument("--cycles", type=int, default=None, help="cycles 1..N (default: every cycle folder)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    print(summarize(args.workspace, args.cycles))
    return 0
