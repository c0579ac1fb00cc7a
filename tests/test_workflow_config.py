"""Workflow start-up check (pipeline/workflow_config.py): short messages
naming the key and the closest known key; environments that can load."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.io import load_yaml
from pipeline.workflow_config import config_problems, environment_problems, schema_problems

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow/schemas/config.schema.yaml"


@pytest.fixture(scope="module")
def config():
    return load_yaml(ROOT / "config/config.yaml")


def test_shipped_config_and_profiles_have_no_problems(config):
    assert config_problems(config, SCHEMA, ROOT) == []
    for prof in sorted((ROOT / "config/profiles").glob("*.yaml")):
        merged = {**config, **{k: ({**config.get(k, {}), **v} if isinstance(v, dict) else v)
                               for k, v in (load_yaml(prof) or {}).items()}}
        assert config_problems(merged, SCHEMA, ROOT) == [], prof.name


def test_typo_names_key_closest_key_and_its_meaning(config):
    (msg,) = schema_problems({**config, "cylces": 2}, load_yaml(SCHEMA))
    assert msg.startswith("key 'cylces': unknown; closest known key: 'cycles'")
    assert "design-manufacture cycles" in msg and "\n" not in msg and len(msg) < 200
    (msg,) = schema_problems({**config, "generator": {**config["generator"], "rnus": 3}}, load_yaml(SCHEMA))
    assert "'generator.rnus'" in msg and "'generator.runs'" in msg
    (msg,) = schema_problems({**config, "zzzzzz": 1}, load_yaml(SCHEMA))
    assert "known keys here:" in msg and "cycles" in msg


def test_value_errors_are_one_line_with_the_key(config):
    (msg,) = schema_problems({**config, "robustness": {**config["robustness"], "copies": 0}}, load_yaml(SCHEMA))
    assert msg.startswith("key 'robustness.copies': 0 is less than the minimum of 1") and "\n" not in msg


@pytest.mark.parametrize("value,words", [("watr", "did you mean 'water'"), ("Land", "did you mean 'land'"),
                                         ("nowhere.yaml", "neither a preset")])
def test_environment_must_be_a_preset_or_an_existing_file(config, tmp_path, value, words):
    (msg,) = environment_problems({**config, "environment": value}, tmp_path)
    assert msg.startswith("key 'environment'") and words in msg


def test_environment_files_are_loaded_and_overrides_checked(config, tmp_path):
    (tmp_path / "ok.yaml").write_text("base: water\nE: 4.0e6\n")
    (tmp_path / "bad.yaml").write_text("base: water\nfreq: fast\n")
    assert environment_problems({**config, "environment": "ok.yaml"}, tmp_path) == []
    (msg,) = environment_problems({**config, "environment": "bad.yaml"}, tmp_path)
    assert "bad.yaml" in msg and "'freq'" in msg
    (msg,) = environment_problems({**config, "generator": {**config["generator"], "environment": "lnad"}}, tmp_path)
    assert msg.startswith("key 'generator.environment'") and "'land'" in msg


def test_snakemake_stops_at_start_up_with_a_short_message(tmp_path, snakemake):
    p = snakemake("-n", "--config", "cylces=2")
    out = p.stdout + p.stderr
    assert p.returncode == 1
    assert "key 'cylces': unknown; closest known key: 'cycles'" in out
    assert len(out.splitlines()) < 10 and "properties" not in out      # no schema dump
    p = snakemake("-n", "--config", "environment=watr")
    out = p.stdout + p.stderr
    assert p.returncode == 1 and "'watr' is neither a preset" in out and "did you mean 'water'" in out
    assert "Job stats" not in out and not (tmp_path / "results").exists()
