"""The workflow passes `snakemake --lint` and dry-runs the tiny CI config
(.test/config/config.yaml), as the Snakemake workflow catalog's CI does:
every rule of a cycle (generator to transfer, upscale included) must
resolve its inputs and parameters without running anything."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEST_CONFIG = ".test/config/config.yaml"


def _snakemake(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "snakemake", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def test_snakemake_lint_finds_nothing():
    p = _snakemake("--lint", "--configfile", TEST_CONFIG)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out
    assert "Lints for" not in out, out


def test_dry_run_of_the_tiny_config_plans_every_stage():
    p = _snakemake("-n", "--cores", "2", "--configfile", TEST_CONFIG)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out
    assert "This was a dry-run" in out
    for rule in ("evolve_run", "gather_champions", "robustness_filter", "build_filter",
                 "protocols", "transfer_silico", "transfer_structure", "transfer",
                 "upscale_filter", "viewer_trajectories"):
        assert f"rule {rule}:" in out or f"checkpoint {rule}:" in out, f"{rule} not planned:\n{out}"
    assert ".test/results/cycle1/" in out      # the tiny config's workspace, not results/
    assert "evolve_run 2" in " ".join(out.split())     # generator.runs: 2
