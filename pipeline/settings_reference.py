"""The settings reference page (``docs/settings-reference.md``), generated
from the workflow's JSON schemas (``workflow/schemas/*.yaml``).

The schema is the one home of every workflow setting, its default and its
range; this module only renders it, so the page cannot drift from what the
workflow validates. Regenerate after changing a schema::

    python -m pipeline.settings_reference > docs/settings-reference.md

``tests/test_settings_reference.py`` regenerates the page and fails, naming
this command, when the committed page differs.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any, Iterator

import yaml

ROOT = Path(__file__).resolve().parents[1]
SCHEMA_DIR = ROOT / "workflow" / "schemas"
COMMAND = "python -m pipeline.settings_reference > docs/settings-reference.md"
_DIR = "__schema_dir__"      # where a loaded schema's sibling files are


def _resolve(schema: dict[str, Any], node: dict[str, Any]) -> dict[str, Any]:
    """Follow a ``$ref``: local (``#/definitions/...``, ``#/$defs/...``) or
    into a sibling schema file (``other.yaml#/...``); keys next to the
    ``$ref`` (default, description) win over the target's."""
    ref = node.get("$ref")
    if not isinstance(ref, str) or "#" not in ref:
        return node
    file, _, pointer = ref.partition("#")
    root: Any = schema
    if file:
        root = yaml.safe_load((Path(schema.get(_DIR, SCHEMA_DIR)) / file).read_text())
        root[_DIR] = schema.get(_DIR, SCHEMA_DIR)
    target: Any = root
    for part in pointer.strip("/").split("/") if pointer.strip("/") else []:
        target = target[part]
    merged = dict(_resolve(root, target))
    merged.update({k: v for k, v in node.items() if k != "$ref"})
    return merged


def _literal(value: Any) -> str:
    """A value as it would be written in config.yaml (JSON flow style)."""
    if isinstance(value, str):
        return value
    return json.dumps(value, ensure_ascii=False)


def _type_text(schema: dict[str, Any], node: dict[str, Any]) -> str:
    ref = node.get("$ref")
    if isinstance(ref, str):
        target = _resolve(schema, {"$ref": ref})
        if target.get("description"):     # a named type: angle, ...
            return f"{ref.rsplit('/', 1)[-1]} ({target['description']})"
    node = _resolve(schema, node)
    if "enum" in node:
        return "one of " + ", ".join(f"`{_literal(v)}`" for v in node["enum"])
    if "oneOf" in node or "anyOf" in node:
        parts = [_type_text(schema, alt) for alt in node.get("oneOf", node.get("anyOf"))]
        return " or ".join(dict.fromkeys(parts))
    t = node.get("type")
    if isinstance(t, list):
        text = " or ".join(t)
    elif t == "array":
        items = node.get("items")
        inner = _type_text(schema, items) if isinstance(items, dict) else ""
        text = f"array of {inner}" if inner else "array"
    elif t is not None:
        text = str(t)
    elif "description" in node and "pattern" in node:
        text = "string"
    else:
        text = ""
    if "pattern" in node:
        text += f" matching `{node['pattern']}`"
    return text.strip()


def _range_text(schema: dict[str, Any], node: dict[str, Any]) -> str:
    """Bounds and sizes of a value (and of its items), e.g. ``>= 1``."""
    node = _resolve(schema, node)
    out = []
    for key, op in (("minimum", ">="), ("exclusiveMinimum", ">"),
                    ("maximum", "<="), ("exclusiveMaximum", "<")):
        if key in node:
            out.append(f"{op} {_literal(node[key])}")
    if "minItems" in node or "maxItems" in node:
        lo, hi = node.get("minItems"), node.get("maxItems")
        out.append(f"{lo} items" if lo == hi else
                   f"{lo if lo is not None else 0}..{hi if hi is not None else 'any'} items")
    if node.get("uniqueItems"):
        out.append("unique items")
    items = node.get("items")
    if isinstance(items, dict):
        inner = _range_text(schema, items)
        if inner:
            out.append(f"each {inner}")
    for alt in node.get("oneOf", node.get("anyOf", [])):
        inner = _range_text(schema, alt)
        if inner:
            out.append(inner)
    return ", ".join(dict.fromkeys(out))


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _rows(schema: dict[str, Any], node: dict[str, Any], prefix: str) -> Iterator[tuple[str, ...]]:
    """(key, type, default, range, description) for every property below
    ``node``, depth first in schema order; objects with properties recurse."""
    node = _resolve(schema, node)
    for name, raw in node.get("properties", {}).items():
        sub = _resolve(schema, raw)
        key = f"{prefix}.{name}" if prefix else name
        default = f"`{_literal(sub['default'])}`" if "default" in sub else "(none)"
        # the key's own description; a named type's is in the type column
        yield (f"`{key}`", _cell(_type_text(schema, raw)), _cell(default),
               _cell(_range_text(schema, sub)), _cell(raw.get("description", "")))
        if sub.get("type") == "object" and "properties" in sub:
            yield from _rows(schema, sub, key)
        items = sub.get("items")
        if isinstance(items, dict) and "properties" in _resolve(schema, items):
            yield from _rows(schema, items, f"{key}[]")        # list of mappings
        for alt in sub.get("oneOf", []):
            alt = _resolve(schema, alt)
            if alt.get("type") == "object" and "properties" in alt:
                yield from _rows(schema, alt, f"{key}.")   # mapping form: key..sub


def _table(rows: list[tuple[str, ...]]) -> list[str]:
    lines = ["| key | type | default | allowed | description |",
             "|---|---|---|---|---|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return lines


def render(schema_dir: Path = SCHEMA_DIR) -> str:
    """The whole reference page as Markdown, one section per schema file and
    one table per top-level object setting.

    Parameters
    ----------
    schema_dir : Path
        Folder holding the workflow's ``*.yaml`` JSON schemas.

    Returns
    -------
    str
        The page, ending in a newline; deterministic for the same schemas.
    """
    out = ["# Settings reference", "",
           "<!-- generated from workflow/schemas/*.yaml; do not edit by hand. Regenerate with:",
           f"     {COMMAND} -->", "",
           "Every setting the workflow reads, as its schema declares it: type, default, "
           "allowed values or range, and meaning. Settings live in `config/config.yaml`, "
           "the profiles in `config/profiles/`, or `--config key=value`; the workflow "
           "validates them at start-up and names any wrong key. A dotted key `a.b` is "
           "`b` inside the mapping `a`; `a[].b` is `b` in each mapping of the list `a`; "
           "`a..b` is `b` in the mapping form of a setting that also accepts a plain value. Thesis section numbers (S5.1, S7.2, ...) refer "
           "to chapter 7's supplement.", ""]
    for path in sorted(schema_dir.glob("*.yaml")):
        schema = yaml.safe_load(path.read_text())
        schema[_DIR] = path.parent
        if not schema.get("properties"):
            continue        # a file of shared definitions only
        rel = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
        out += [f"## `{rel.as_posix()}`", ""]
        if schema.get("description"):
            out += [" ".join(schema["description"].split()), ""]
        top, sections = [], []
        for name, sub in schema.get("properties", {}).items():
            r = _resolve(schema, sub)
            if r.get("type") == "object" and "properties" in r:
                sections.append((name, r))
            else:
                top.extend(_rows(schema, {"properties": {name: sub}}, ""))
        if top:
            out += ["### Top-level settings", ""] + _table(top) + [""]
        for name, r in sections:
            out += [f"### `{name}`", ""]
            if r.get("description"):
                out += [" ".join(r["description"].split()), ""]
            out += _table(list(_rows(schema, r, name))) + [""]
    return "\n".join(out).rstrip("\n") + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write the page to stdout (``python -m pipeline.settings_reference``)."""
    sys.stdout.write(render())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
