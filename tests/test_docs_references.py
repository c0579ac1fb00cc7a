"""Citations of docs pages point at something that exists: "docs/physics.md
2.9" names a numbered section (or a row of the table in section 5), and
'docs/architecture.md "Look and feel"' names a heading of that page."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NUMBERED = re.compile(r"docs/physics\.md (?:section )?(\d+(?:\.\d+)?[a-z]?)")
#: a quoted title or phrase after the page name: a heading, or words the page says
QUOTED = re.compile(r'docs/(physics|architecture|simulator|settings-reference)\.md:? "([^"]+)"')


def _files() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout
    return [ROOT / p for p in out.splitlines()
            if p.endswith((".py", ".md", ".smk", ".yaml", ".rst")) and (ROOT / p).is_file()]


def _headings(page: str) -> list[str]:
    return [re.sub(r"^#+\s*", "", l).strip() for l in (ROOT / "docs" / f"{page}.md").read_text().splitlines()
            if l.startswith("#")]


def _physics_sections() -> set[str]:
    text = (ROOT / "docs" / "physics.md").read_text()
    out = {m.group(1) for m in re.finditer(r"^#+ (\d+(?:\.\d+)?[a-z]?)\.? ", text, re.M)}
    out |= {m.group(1) for m in re.finditer(r"^\| (\d+\.\d+) \|", text, re.M)}   # the table of section 5
    return out


def _citations(pattern: re.Pattern) -> list[tuple[str, re.Match]]:
    found = []
    for p in _files():
        text = " ".join(p.read_text(errors="replace").split())     # quotes may span lines
        found += [(str(p.relative_to(ROOT)), m) for m in pattern.finditer(text)]
    return found


def test_numbered_physics_citations_name_existing_sections():
    sections = _physics_sections()
    assert {"1", "2.1", "2.9", "2.11", "3a", "5", "5.7"} <= sections
    bad = [f"{f}: {m.group(0)}" for f, m in _citations(NUMBERED) if m.group(1) not in sections]
    assert not bad, "\n".join(bad)


def test_quoted_docs_citations_name_existing_headings():
    bad = []
    for f, m in _citations(QUOTED):
        heads = [h.lower() for h in _headings(m.group(1))]
        page = " ".join((ROOT / "docs" / f"{m.group(1)}.md").read_text().lower().split())
        if not any(m.group(2).lower() in h for h in heads) and m.group(2).lower() not in page:
            bad.append(f"{f}: {m.group(0)}")
    assert not bad, "\n".join(bad)
