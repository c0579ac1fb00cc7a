"""The settings contract (docs/settings.md): one layering, one default per
key, one check per key."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from pipeline.sections import section_options
from pipeline.settings import ENVIRONMENT, Settings, SettingError, integer, number, options_from

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())
#: keys only the workflow reads (Snakefile, common.smk): the schema holds their one default
WORKFLOW_ONLY = {"workspace", "cycles"}


def _schema_defaults():
    """(section, key, schema node) for every key of every section, and the
    top-level keys ('' section)."""
    for key, node in SCHEMA["properties"].items():
        if node.get("type") == "object" and "properties" in node:
            if key in WORKFLOW_ONLY:
                continue
            for k, sub in node["properties"].items():
                yield key, k, sub
        elif key not in WORKFLOW_ONLY:
            yield "", key, node


@pytest.mark.parametrize("section,key,node", list(_schema_defaults()),
                         ids=lambda v: v if isinstance(v, str) else "")
def test_every_schema_default_is_the_dataclass_default(section, key, node):
    """Every key of a section has an option (one check), and a default in the
    schema equals the dataclass's (compared after the key's own check, so
    '0.4pi' equals 0.4 * pi); a key without a schema default has its one
    default in the dataclass."""
    options = section_options()[section]
    assert key in options, f"schema key {section}.{key} has no option: no stage reads or checks it"
    if "default" in node:
        opt = options[key]
        assert opt.check(node["default"]) == opt.check(opt.default) if opt.default is not None \
            else node["default"] is None, f"{section}.{key}: schema {node['default']!r} != dataclass {opt.default!r}"


def test_every_option_is_in_the_schema():
    for section, options in section_options().items():
        props = SCHEMA["properties"] if not section else SCHEMA["properties"][section]["properties"]
        assert set(options) <= set(props), f"{section}: options {sorted(set(options) - set(props))} not in the schema"


def test_config_files_leave_defaults_out_unless_meant_to_be_edited():
    """config/config.yaml sets only what differs from the defaults or what a
    user is expected to edit; a profile (an overlay on it) only what differs
    from config/config.yaml's effective value."""
    meant = {("protocol", "constants"), ("transfer", "lab_dir"), ("transfer", "designs"),
             ("transfer", "from_build_filter"), ("", "environment"),
             ("generator", "build_constraints"),
             ("simulator", "backend")}                    # a user picks the backend here   # the quick profile's point: build-aware evolution
    opts = section_options()
    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())

    def effective(section, k, data):
        values = data if not section else (data.get(section) or {})
        return opts[section][k].check(values[k]) if k in values else opts[section][k].default

    for section, values in base.items():
        if section in opts:
            for k, v in values.items():
                assert (section, k) in meant or opts[section][k].check(v) != opts[section][k].default, \
                    f"config.yaml: {section}.{k} = {v!r} is the default (pipeline/sections.py)"
    for f in sorted((ROOT / "config" / "profiles").glob("*.yaml")):
        for section, values in (yaml.safe_load(f.read_text()) or {}).items():
            for k, v in values.items():
                assert (section, k) in meant or opts[section][k].check(v) != effective(section, k, base), \
                    f"{f.name}: {section}.{k} = {v!r} is what config/config.yaml already has"


# -- the layering ---------------------------------------------------------------
OPTS = {"a": (integer(1), "--a"), "b": (number(0, 1), "--b")}


class _Sec:
    pass


def _settings():
    from dataclasses import make_dataclass

    cls = make_dataclass("S", [("a", int, 1), ("b", float, 0.5)])
    return options_from(cls, OPTS)


def test_layers_in_order_with_provenance(tmp_path):
    cfg = tmp_path / "config.yaml"
    cfg.write_text("environment: land\nsec:\n  a: 2\n  b: 0.1\nviewer: {noisy: 1}\n")
    cons = tmp_path / "constraints.yaml"
    cons.write_text(yaml.safe_dump({"constraints": [{"id": "c1", "key": "sec.b", "value": 0.3},
                                                    {"id": "c2", "key": "environment", "value": "water"}]}))
    s = Settings.layered("sec", _settings(), shared=ENVIRONMENT, config=cfg,
                         settings=json.dumps({"sec": {"a": 3}}), constraints=cons, flags={"a": 4})
    assert s.values == {"a": 4, "b": 0.3, "environment": "water"}
    assert s.sources == {"a": "command line (--a)", "b": "constraint c1", "environment": "constraint c2"}
    s = Settings.layered("sec", _settings(), shared=ENVIRONMENT, config=cfg, settings='{"sec": {"a": 3}}')
    assert s.values == {"a": 3, "b": 0.1, "environment": "land"}
    assert s.sources["a"] == "--settings" and s.sources["b"] == str(cfg)
    assert Settings.layered("sec", _settings()).values == {"a": 1, "b": 0.5}


@pytest.mark.parametrize("doc,where,key", [
    ('{"sec": {"a": 0}}', "--settings", "sec.a"),
    ('{"sec": {"c": 1}}', "--settings", "sec.c"),
    ('{"b": 2}', "--settings", "sec.b"),            # the section alone
    ('{"sec": 3}', "--settings", "sec"),
    ('{"environment": "water", "bulid_filter": {}}', "--settings", "bulid_filter"),   # a misspelt section
])
def test_a_bad_value_names_its_source_and_key(doc, where, key):
    with pytest.raises(SettingError) as exc:
        Settings.layered("sec", _settings(), settings=doc)
    assert str(exc.value).startswith(f"{where}: key '{key}'")


def test_options_must_check_every_field():
    from dataclasses import make_dataclass

    with pytest.raises(TypeError, match="checks missing"):
        options_from(make_dataclass("S", [("a", int, 1), ("z", int, 0)]), {"a": integer()})


def test_workflow_passes_each_stage_one_settings_document():
    """Every xenoloop command of the workflow gets its settings as one
    --settings document (no per-setting flags, no --env)."""
    text = "".join(p.read_text() for p in (ROOT / "workflow" / "rules").glob("*.smk"))
    assert "--config-json" not in text and "--env " not in text
    for helper in ("_generator_settings", "section_json", "_filters_opt", "_robustness_args", "_upscale_args",
                   "_viewer_args", "_champions_env", "TRANSFER_CONFIG_JSON"):
        assert helper not in text
    assert text.count("stage_settings(") >= 10


def test_config_json_is_the_former_name_of_settings():
    from stages.cli import build_parser

    args = build_parser("build-filter").parse_args(["build-filter", "d", "--out", "o", "--config-json", "{}"])
    assert args.settings == "{}"


def test_transfer_reads_a_given_config_file_or_none(tmp_path, capsys):
    """No config file is read unless named (the workflow passes the document
    only); a named one that is missing is an error naming it."""
    from stages.cli import main

    missing = tmp_path / "missing.yaml"
    rc = main(["transfer", str(ROOT / "lab_data" / "cycle1"), "--designs", str(ROOT / "examples" / "designs"),
               "--out", str(tmp_path / "t"), "--config", str(missing)])
    assert rc == 1 and str(missing) in capsys.readouterr().err


def test_the_simulator_backend_reaches_a_stage_in_the_settings_document(capsys):
    """simulator.backend comes in the one document like every setting; the
    --backend flag (a person typing) wins over it; a bad value names the key."""
    from pipeline.sim import backend as sim_backend
    from stages.cli import main

    design = str(ROOT / "examples" / "designs" / "bar422-wave.design.json")
    doc = json.dumps({"environment": "water", "simulator": {"backend": "numpy"}})
    args = ["simulate", design, "--seconds", "0.01", "--settle", "0"]
    try:
        assert main(args + ["--settings", doc]) == 0
        assert json.loads(capsys.readouterr().out.splitlines()[-1])["backend"] == "numpy"
        assert main(args + ["--settings", doc, "--backend", "numba"]) == 0
        assert json.loads(capsys.readouterr().out.splitlines()[-1])["backend"] == "numba"
        bad = json.dumps({"simulator": {"backend": "gpu"}})
        assert main(args + ["--settings", bad]) == 1
        err = capsys.readouterr().err
        assert "simulator.backend" in err and "gpu" in err
    finally:
        sim_backend.configure(None, None)   # the choice is process-wide: leave the default for other tests
