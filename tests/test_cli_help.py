"""The ``xenoloop`` command as a new user first meets it: ``--version`` and
each sub-command's own ``--help`` (one stage per command, docs/architecture.md)."""
from __future__ import annotations

import re
import subprocess
import sys

import pytest

import pipeline
from stages.cli import COMMANDS, build_parser, main, plain_text

MARKUP = re.compile(r"``|:(?:func|mod|class|meth|attr|ref):`|(?<![\w`])`[^`\s][^`]*`")


def _help(command: str) -> str:
    parser = build_parser(command)
    sub = next(a for a in parser._actions if a.dest == "command")
    return sub.choices[command].format_help()


def test_version_flag_prints_the_package_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"xenoloop {pipeline.__version__}"


def test_version_from_the_console_entry_point():
    r = subprocess.run([sys.executable, "-m", "stages", "--version"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == f"xenoloop {pipeline.__version__}"


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_each_help_is_plain_text(command):
    text = _help(command)
    assert text.startswith(f"usage: xenoloop {command}")
    bad = MARKUP.findall(text)
    assert not bad, f"{command} --help shows reStructuredText markup {bad[:5]}:\n{text}"


def test_each_command_has_its_own_description():
    descriptions = {}
    for command in COMMANDS:
        parser = build_parser(command)
        sub = next(a for a in parser._actions if a.dest == "command")
        descriptions[command] = sub.choices[command].description
    assert all(descriptions.values()), [c for c, d in descriptions.items() if not d]
    seen: dict[str, str] = {}
    for command, text in descriptions.items():
        assert text not in seen, f"{command} --help repeats {seen.get(text)}'s description"
        seen[text] = command
    assert "champions.csv" in descriptions["champions"]
    assert "AFPO" not in descriptions["champions"].split("\n")[0]


def test_plain_text_keeps_words_and_layout():
    doc = ("Rules: :mod:`pipeline.filters.build_filter` and :func:`~pipeline.io.output_path`.\n"
           "Writes ``DIR/x.csv`` (see `lab_data/README.md`)::\n\n    {\"a\": 1}\n")
    assert plain_text(doc) == ("Rules: pipeline.filters.build_filter and pipeline.io.output_path.\n"
                               "Writes DIR/x.csv (see lab_data/README.md):\n\n    {\"a\": 1}\n")


def test_python_m_pipeline_points_to_the_command():
    """The library has no dispatcher; ``python -m pipeline`` says where it is."""
    r = subprocess.run([sys.executable, "-m", "pipeline", "--version"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stdout == ""
    assert "python -m stages" in r.stderr and len(r.stderr.strip().splitlines()) == 1
