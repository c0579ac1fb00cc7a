"""docs/settings-reference.md is generated from workflow/schemas/*.yaml
(pipeline.settings_reference); this keeps the committed page in sync."""

from __future__ import annotations

from pathlib import Path

import yaml

from pipeline import settings_reference as ref

PAGE = Path(__file__).resolve().parents[1] / "docs" / "settings-reference.md"


def test_committed_page_matches_the_schemas():
    assert PAGE.read_text() == ref.render(), (
        f"docs/settings-reference.md is out of date with workflow/schemas/; "
        f"regenerate it from the repository root with:\n    {ref.COMMAND}")


def _keys(node: dict, prefix: str = ""):
    for name, sub in (node.get("properties") or {}).items():
        key = f"{prefix}.{name}" if prefix else name
        yield key, sub
        yield from _keys(sub, key)


def test_every_schema_key_is_listed_with_its_default():
    page = ref.render().splitlines()
    files = sorted(ref.SCHEMA_DIR.glob("*.yaml"))
    assert files
    for f in files:
        for key, sub in _keys(yaml.safe_load(f.read_text())):
            if "." not in key and sub.get("properties"):       # a section: its own table
                assert f"### `{key}`" in page, f"{f.name}: section {key} missing from the page"
                continue
            rows = [line for line in page if line.startswith(f"| `{key}` |")]
            assert rows, f"{f.name}: {key} missing from the page"
            if "default" in sub:
                assert f"`{ref._literal(sub['default'])}`" in rows[0], (key, rows[0])


def test_a_tiny_schema_renders_type_default_range_and_description(tmp_path):
    (tmp_path / "s.yaml").write_text(yaml.safe_dump({
        "definitions": {"angle": {"description": "radians", "type": "number"}},
        "properties": {
            "n": {"type": "integer", "minimum": 1, "exclusiveMaximum": 9, "default": 2,
                  "description": "how many | a pipe"},
            "grp": {"type": "object", "description": "a group", "properties": {
                "mode": {"enum": ["a", "b"], "default": "a"},
                "phi": {"$ref": "#/definitions/angle", "default": "0.4pi"}}}}}))
    page = ref.render(tmp_path)
    assert "| `n` | integer | `2` | >= 1, < 9 | how many \\| a pipe |" in page
    assert "| `grp.mode` | one of `a`, `b` | `a` |  |  |" in page
    assert "| `grp.phi` | angle (radians) | `0.4pi` |  |  |" in page


def test_a_reference_into_a_sibling_schema_file_is_followed(tmp_path):
    (tmp_path / "defs.yaml").write_text(yaml.safe_dump({
        "definitions": {"seconds": {"type": "number", "minimum": 0, "description": "seconds"}}}))
    (tmp_path / "main.yaml").write_text(yaml.safe_dump({
        "properties": {"t": {"$ref": "defs.yaml#/definitions/seconds", "default": 2.0,
                             "description": "evaluation time"}}}))
    page = ref.render(tmp_path)
    assert "| `t` | seconds (seconds) | `2.0` | >= 0 | evaluation time |" in page
