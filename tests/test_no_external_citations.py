"""The repository cites only what its reader has: thesis sections (S3,
S7.2, ...) and pages under docs/. No file may cite the team's background
notes, which live outside the repository, a path into the shared folder
beside it, or an issue number (docs/physics.md and docs/architecture.md
hold what those notes said)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# spelled in pieces so that this file does not cite them itself
NOTES = ["PHYSICS", "DESIGN", "SPEC", "ECOSYSTEM"]
FORBIDDEN = re.compile("|".join([rf"\b{n}\.md\b" for n in NOTES]
                                + [r"\.\./" + "shared", "/work/" + "shared", r"(?i:\bissues? #?\d+\b)"]))
SKIP_DIRS = {".git", "__pycache__", ".snakemake", ".pytest_cache", "results", "logs", "benchmarks"}


def _repository_files() -> list[Path]:
    """Tracked files plus untracked ones git does not ignore; without git,
    every file below the root outside SKIP_DIRS."""
    try:
        out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout
        files = [ROOT / p for p in out.splitlines() if p]
    except (OSError, subprocess.CalledProcessError):
        files = [p for p in ROOT.rglob("*") if not SKIP_DIRS & set(p.relative_to(ROOT).parts)]
    return [p for p in files if p.is_file()]


def _text(path: Path) -> str | None:
    data = path.read_bytes()
    if b"\0" in data[:8192]:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def citations(text: str) -> list[tuple[int, str]]:
    return [(i, line.strip()) for i, line in enumerate(text.splitlines(), 1) if FORBIDDEN.search(line)]


def test_no_file_cites_outside_notes_or_issue_numbers():
    found = []
    for p in _repository_files():
        text = _text(p)
        if text is None:
            continue
        found += [f"{p.relative_to(ROOT)}:{i}: {line[:120]}" for i, line in citations(text)]
    assert not found, ("cite a thesis section or a docs/ page instead (the lead's citation sweep "
                       "rewrites the known forms):\n" + "\n".join(found))


def test_the_check_catches_each_form_and_spares_look_alikes():
    bad = [f"see {NOTES[0]}.md 2.9", f"({NOTES[1]}.md)", f"{NOTES[2]}.md S7.2", f"{NOTES[3]}.md 6",
           "../" + "shared/reference", "(iss" + "ue 8)", "Iss" + "ue #12", "iss" + "ues 2"]
    assert all(citations(b) for b in bad), [b for b in bad if not citations(b)]
    good = ["docs/physics.md 2.9", "thesis S7.2", "tissue 2 is passive", "Dumont 11241-30 #4",
            "robustness #3", "an issue with the floor"]
    assert not any(citations(g) for g in good), [g for g in good if citations(g)]
