"""The ``xenoloop`` command: one sub-command per stage (DESIGN.md).

Each stage module in ``stages/`` exposes ``register(subparsers)``, which adds
its sub-command and sets ``func`` to a callable ``(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

#: stage modules, in the order of the loop (thesis Fig. 7.1)
STAGE_MODULES = [
    "stages.simulate",
    "stages.evolve",
    "stages.algorithm_check",
    "stages.robustness",
    "stages.build_filter",
    "stages.protocol",
    "stages.score_structure",
    "stages.transfer",
    "stages.virtual_lab",
    "stages.view",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="xenoloop",
        description="xenobot design-manufacture loop (Kriegman 2020, ch. 7)")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in STAGE_MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # stage not built yet
                continue
            raise
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (ValueError, OSError) as exc:
        # DesignError / EnvironmentError_ / config errors name the file and field
        print(f"xenoloop {args.command}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
