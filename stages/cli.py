"""The ``xenoloop`` command: one sub-command per stage of the loop (thesis
Fig. 7.1; docs/architecture.md); also ``python -m stages``.

Each stage module in ``stages/`` exposes ``register(subparsers)``, which adds
its sub-command and sets ``func`` to a callable ``(args) -> int``. The
dispatcher lives with the stages, not in ``pipeline/``, so that the library
never imports the application (``tests/test_architecture.py`` checks it).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import re
import sys

from pipeline import __version__

#: sub-command -> (stage module, one-line help), in the order of the loop
#: (thesis Fig. 7.1). Modules are imported only when their command runs, so
#: `xenoloop simulate` does not pay for sklearn, fpdf2 or viser.
COMMANDS: dict[str, tuple[str, str]] = {
    "simulate": ("stages.simulate", "simulate design files (batched) and print JSON results"),
    "evolve": ("stages.evolve", "run one AFPO trial over CPPN genomes (S4, S5.1)"),
    "champions": ("stages.evolve", "gather run champions into champions.csv + designs/"),
    "task": ("stages.task", "replay champions in their S10 task's scene: scores, scenes, figure (S10)"),
    "upscale": ("stages.upscale", "a design on K-times finer lattices, simulated at each (S11, Fig. S18)"),
    "algorithm-check": ("stages.algorithm_check", "enumerate tiny workspaces; AFPO vs PGPE vs the optimum (S5.4-5.5)"),
    "robustness": ("stages.robustness", "robustness filter: rank designs under phase noise (S7.1)"),
    "build-filter": ("stages.build_filter", "build filter B1-B3 and selection for build (S7.2, Fig. S4)"),
    "protocol": ("stages.protocol", "build protocol (PDF + CSVs) for a selected design (7.4, S8)"),
    "score-structure": ("stages.score_structure", "structural error of a picture vs candidate designs (S9.1)"),
    "transfer": ("stages.transfer", "transferability filter: score lab data, write constraints (S9)"),
    "track": ("stages.track", "x-y tracks (CSV + overlay) from the lab's videos (S9.1)"),
    "virtual-lab": ("stages.virtual_lab", "synthetic lab data (pictures, tracks) from a design"),
    "view": ("stages.view", "browse candidate designs in a viser web viewer"),
    "summary": ("stages.summary", "what each cycle delivered: champions, B1-B3, selection, protocol"),
}
#: the commands that simulate: each takes --backend/--threads (one choice,
#: set once for the whole process, honoured by every simulate() call)
SIMULATING = ("simulate", "evolve", "champions", "upscale", "algorithm-check", "robustness", "transfer",
              "virtual-lab", "view", "task")
#: kept for tools that list the stage modules
STAGE_MODULES = list(dict.fromkeys(m for m, _ in COMMANDS.values()))


#: reStructuredText markup that docstrings use and a terminal should not show:
#: roles (:func:`x`, :mod:`x`), inline literals (``x``), interpreted text (`x`)
_RST_ROLE = re.compile(r":(?:func|mod|class|meth|attr|data|obj|ref|doc|term|py:\w+):`~?([^`]+)`")
_RST_LITERAL = re.compile(r"``([^`]+)``")
_RST_TEXT = re.compile(r"(?<![\w`])`([^`]+)`(?![\w`])")


def plain_text(doc: str | None) -> str | None:
    """A docstring as a terminal should show it: reStructuredText roles,
    inline literals and the literal-block marker ``::`` reduced to plain
    text, the layout (indentation, line breaks) kept."""
    if doc is None:
        return None
    text = _RST_ROLE.sub(r"\1", doc)
    text = _RST_LITERAL.sub(r"\1", text)
    text = _RST_TEXT.sub(r"\1", text)
    # "Prints one JSON object::" -> "Prints one JSON object:"
    return re.sub(r"(?<=\S)::$", ":", text, flags=re.M)


def _plain_help(parser: argparse.ArgumentParser) -> None:
    """Strip markup from a sub-command's description and option help, so each
    stage keeps one docstring for both its module documentation and its
    ``--help``."""
    parser.description = plain_text(parser.description)
    parser.epilog = plain_text(parser.epilog)
    for action in parser._actions:
        if isinstance(action.help, str):
            action.help = plain_text(action.help)


def _command_of(argv: list[str]) -> str | None:
    for a in argv:
        if not a.startswith("-"):
            return a
    return None


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The full parser for ``command`` (its module imported), or a light one
    that lists every command when ``command`` is None/unknown."""
    parser = argparse.ArgumentParser(
        prog="xenoloop",
        description="xenobot design-manufacture loop (Kriegman 2020, ch. 7)")
    parser.add_argument("--version", action="version", version=f"xenoloop {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    if command in COMMANDS:
        mod = importlib.import_module(COMMANDS[command][0])
        mod.register(sub)
        if command in SIMULATING:
            from pipeline.sim.backend import add_arguments
            add_arguments(sub.choices[command])
        for registered in sub.choices.values():
            _plain_help(registered)
        # the other commands, listed but not imported
        for name, (_, text) in COMMANDS.items():
            if name not in sub.choices:
                sub.add_parser(name, help=text)
    else:
        for name, (_, text) in COMMANDS.items():
            sub.add_parser(name, help=text, add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(_command_of(argv))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        if args.command in SIMULATING:
            from pipeline.settings import simulator_of
            from pipeline.sim.backend import configure
            configure(*simulator_of(args))   # defaults < --config < --settings < --backend/--threads
        return int(args.func(args) or 0)
    except (ValueError, OSError) as exc:
        # DesignError / EnvironmentError_ / config errors name the file and field
        print(f"xenoloop {args.command}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
