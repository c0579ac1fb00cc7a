"""`snakemake --report` (docs/architecture.md "Look and feel"): the Configuration
section shows the whole configuration, and the Transfer section (thesis S9,
Fig. 7.4, Fig. S8) carries every table, text and picture the stage writes."""
from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _render_workflow_rst(config: dict) -> tuple[str, str]:
    """workflow/report/workflow.rst as Snakemake renders it: Jinja2 with
    trim_blocks/lstrip_blocks and ``snakemake.config``, then docutils HTML."""
    from docutils.core import publish_parts
    from jinja2 import Environment

    class Snakemake:
        pass

    Snakemake.config = config
    env = Environment(trim_blocks=True, lstrip_blocks=True)
    text = env.from_string((ROOT / "workflow/report/workflow.rst").read_text()).render(
        snakemake=Snakemake, categories={}, files={})
    html = publish_parts(text, writer="html")["html_body"]
    return text, html


def _leaves(d: dict, prefix: str = ""):
    for k, v in d.items():
        if isinstance(v, dict) and v:
            yield from _leaves(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def test_configuration_section_lists_every_key_as_yaml():
    config = yaml.safe_load((ROOT / "config/config.yaml").read_text())
    config["generator"]["runs"] = 7  # a --config override shows, as Snakemake merges it
    text, html = _render_workflow_rst(config)
    assert "system-message" not in html, html  # docutils accepted the markup
    block = text.split("::\n\n", 1)[1]
    shown = yaml.safe_load("\n".join(line[4:] for line in block.splitlines()))
    assert shown == config
    assert "generator:\n      runs: 7\n" in block
    assert sorted(k for k, _ in _leaves(config)) == sorted(k for k, _ in _leaves(shown))
    assert "Configuration</h1>" in html or "Configuration</h2>" in html


def test_configuration_section_survives_empty_sections_and_odd_values():
    text, html = _render_workflow_rst({"a": {}, "b": {"c": None, "d": [1, {"e": "x y"}]}, "f": "*bold*"})
    assert "system-message" not in html
    block = text.split("::\n\n", 1)[1]
    assert yaml.safe_load("\n".join(line[4:] for line in block.splitlines())) == {
        "a": {}, "b": {"c": None, "d": [1, {"e": "x y"}]}, "f": "*bold*"}


def _report_outputs(smk: Path) -> dict[str, set[str]]:
    """rule -> names of its outputs wrapped in report(...)."""
    out: dict[str, set[str]] = {}
    rule = None
    for line in smk.read_text().splitlines():
        m = re.match(r"^(?:rule|checkpoint) (\w+):", line)
        if m:
            rule = m.group(1)
        m = re.match(r"^\s+(\w+)=report\(", line)
        if m and rule:
            out.setdefault(rule, set()).add(m.group(1))
    return out


def test_transfer_section_has_tables_text_plots_and_overlays():
    smk = ROOT / "workflow/rules/transfer.smk"
    wrapped = _report_outputs(smk)
    assert {"structure", "behaviour", "stats", "constraints", "report", "plots"} <= wrapped["transfer"]
    assert "overlays" in wrapped["transfer_structure"]
    text = smk.read_text()
    # directories are reported file by file
    assert re.search(r'overlays=report\(\s*directory\([^)]*\),\s*patterns=\["\{picture\}\.png"\]', text)
    assert re.search(r'plots=report\(\s*directory\([^)]*\),\s*patterns=\["\{plot\}\.png"\]', text)
    for cap in re.findall(r'caption="\.\./report/([\w.]+)"', text):
        assert (ROOT / "workflow/report" / cap).is_file(), cap


@pytest.mark.slow
def test_report_of_a_tiny_cycle_holds_the_transfer_outputs(tmp_path):
    """End to end: a tiny cycle through the transfer stage on the shipped
    sample lab data, then `snakemake --report report.zip`."""
    import subprocess
    import sys
    import zipfile

    tiny = tmp_path / "tiny.yaml"
    tiny.write_text(yaml.safe_dump({
        "generator": {"runs": 2, "generations": 2, "population": 4, "seconds": 0.5, "settle": 0.2},
        "robustness": {"copies": 2, "seconds": 0.5, "settle": 0.2},
        # paths in the config are relative to --directory: name the project's own
        "protocol": {"constants": str(ROOT / "protocols")},
        "transfer": {"runs": 2, "seconds": 2.0, "lab_dir": str(ROOT / "lab_data"),
                     "designs": [str(ROOT / "examples/designs")],
                     "pose_grid": {"elevation": [0, 20], "azimuth": [-90, -70], "rotation": [0, 360],
                                   "step": 20, "mirror": False}},
        "viewer": {"seconds": 0.5}}))
    base = [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"), "--directory",
            str(tmp_path), "--configfile", str(ROOT / "config/config.yaml"), str(tiny), "--cores", "2"]
    r = subprocess.run(base, capture_output=True, text=True, cwd=tmp_path, timeout=1800)
    assert r.returncode == 0, r.stderr[-3000:]
    r = subprocess.run(base + ["--report", str(tmp_path / "report.zip")], capture_output=True, text=True,
                       cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    # the zip keeps each reported file under report/data/raw/<hash>/<name>
    names = {Path(n).name for n in zipfile.ZipFile(tmp_path / "report.zip").namelist()}
    for want in ("behaviour.csv", "report.md", "structure.csv", "stats.json", "constraints.yaml"):
        assert want in names, (want, sorted(names))
    assert any(re.fullmatch(r"fig74_[^/]+\.png", n) for n in names), sorted(names)
    pictures = {p.stem for p in (ROOT / "lab_data/cycle1").glob("*/images/*.png")}
    overlays = {n[:-4] for n in names if n.endswith(".png")} & pictures
    assert overlays, sorted(names)  # an overlay per scored picture, named after it
    html = zipfile.ZipFile(tmp_path / "report.zip").read("report/report.html").decode()
    assert "Configuration</h1>" in html and "runs: 2" in html
