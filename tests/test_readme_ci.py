"""README and CI agree (docs/architecture.md: README opens with the two set-up
commands; CI runs exactly the README's test command, then the SLURM test
that the quick tier leaves out)."""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _bash_blocks(text: str) -> list[list[str]]:
    blocks = re.findall(r"```bash\n(.*?)```", text, re.S)
    return [[ln for ln in b.splitlines() if ln.strip() and not ln.lstrip().startswith("#")] for b in blocks]


def test_readme_opens_with_install_run_and_test_commands():
    blocks = _bash_blocks((ROOT / "README.md").read_text())
    assert blocks[0] == ["python -m pip install -e . && snakemake --cores 2"]
    (test_cmd,) = blocks[1]
    assert test_cmd.startswith("python -m pip install -q -e '.[test]' && python -m pytest")
    assert '-m "not slow and not slurm"' in test_cmd


def test_ci_runs_the_readme_test_command_verbatim_then_the_slurm_tests():
    (test_cmd,) = _bash_blocks((ROOT / "README.md").read_text())[1]
    ci = (ROOT / ".ci" / "run").read_text()
    lines = [ln.strip() for ln in ci.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    quick = next(i for i, ln in enumerate(lines) if ln.startswith(test_cmd))
    slurm = next(i for i, ln in enumerate(lines) if ln.startswith("python -m pytest -q -m slurm tests/test_slurm.py"))
    assert quick < slurm
    # either failing fails CI: both exit codes are kept and checked at the end
    assert lines[-1] == '[ "$quick" -eq 0 ] && [ "$slurm" -eq 0 ]'


def test_slurm_marker_is_registered_and_marks_the_slurm_module():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert any(m.startswith("slurm:") for m in cfg["markers"]) and "--strict-markers" in cfg["addopts"]
    assert "pytestmark = pytest.mark.slurm" in (ROOT / "tests" / "test_slurm.py").read_text()
