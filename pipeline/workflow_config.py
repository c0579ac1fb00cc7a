"""Start-up check of the workflow configuration (``config/config.yaml``
plus profiles and ``--config``; the Snakefile runs it before any job).

Two things the JSON schema alone does badly:

* a typo (``--config cylces=2``) must say which key is wrong, the closest
  known key and what that key means, in a line or two, not a dump of the
  whole schema;
* ``environment`` (and the ``generator.environment`` /
  ``transfer.environment`` overrides) must name something the simulator can
  load: ``land`` (pass 1), ``water`` (pass 2, thesis S6) or an existing
  environment file, itself valid. A typo such as ``watr`` would otherwise
  pass the schema and fail every generator job later, after finished
  results of an earlier run had been scheduled for rebuilding.

:func:`config_problems` returns one message per problem (empty when the
config is good); the Snakefile prints them and stops with exit status 1.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterable, Mapping

from pipeline.io import closest_key, load_yaml

#: config keys naming a simulation environment (None / absent: not set)
ENVIRONMENT_KEYS = (("environment",), ("generator", "environment"), ("transfer", "environment"))


def _dotted(path: Iterable[Any]) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<top level>"


def _subschema(schema: dict, path: Iterable[Any]) -> dict:
    node = schema
    for p in path:
        props = node.get("properties") or {}
        if isinstance(p, str) and p in props:
            node = props[p]
        elif isinstance(p, int) and isinstance(node.get("items"), dict):
            node = node["items"]
        else:
            return {}
    return node


def _describe(node: dict) -> str:
    text = " ".join(str(node.get("description", "")).split())
    return f" ({text})" if text else ""


def schema_problems(config: Mapping[str, Any], schema: dict) -> list[str]:
    """Short messages for every place ``config`` breaks ``schema``: the key
    (dotted), the closest known key for an unknown one, and one line of
    context (the schema's description of the key)."""
    from jsonschema import Draft202012Validator

    out = []
    validator = Draft202012Validator(schema)
    for err in sorted(validator.iter_errors(dict(config)), key=lambda e: [str(p) for p in e.absolute_path]):
        path = list(err.absolute_path)
        if err.validator == "additionalProperties" and isinstance(err.instance, dict):
            node = _subschema(schema, path)
            known = list((node.get("properties") or {}).keys())
            for key in sorted(set(err.instance) - set(known)):
                near = closest_key(str(key), known)
                where = _dotted(path + [key])
                if near:
                    out.append(f"key '{where}': unknown; closest known key: '{_dotted(path + [near])}'"
                               f"{_describe((node.get('properties') or {}).get(near, {}))}")
                else:
                    out.append(f"key '{where}': unknown; known keys here: {', '.join(known)}")
            continue
        message = " ".join(err.message.split())
        if len(message) > 160:
            message = message[:157] + "..."
        out.append(f"key '{_dotted(path)}': {message}{_describe(_subschema(schema, path))}")
    return out


def environment_problems(config: Mapping[str, Any], workdir: str | os.PathLike = ".") -> list[str]:
    """Every environment the config names must load (S3, S6): a preset or
    an existing, valid environment file (relative to ``workdir``)."""
    from pipeline.sim.environment import PRESETS, load_environment

    out = []
    for path in ENVIRONMENT_KEYS:
        node: Any = config
        for p in path:
            node = node.get(p) if isinstance(node, Mapping) else None
        if node is None:
            continue
        where = ".".join(path)
        value = str(node)
        if value in PRESETS:
            continue
        f = Path(value) if Path(value).is_absolute() else Path(workdir) / value
        if not f.is_file():
            near = closest_key(value, PRESETS)
            out.append(f"key '{where}': {value!r} is neither a preset ({', '.join(PRESETS)}) nor an existing "
                       f"environment file" + (f"; did you mean '{near}'?" if near else ""))
            continue
        try:
            load_environment(f)
        except ValueError as exc:   # EnvironmentError_ / InputFileError: file, key, problem
            out.append(f"key '{where}': {exc}")
    return out


def config_problems(config: Mapping[str, Any], schema_path: str | os.PathLike,
                    workdir: str | os.PathLike = ".") -> list[str]:
    """Schema problems first; the environments only once the shape is right."""
    problems = schema_problems(config, load_yaml(schema_path))
    return problems or environment_problems(config, workdir)


def format_problems(problems: list[str], source: str = "config") -> str:
    """The text the Snakefile prints before stopping."""
    head = f"xenoloop: {len(problems)} problem(s) in the workflow {source} (config/config.yaml, profiles, --config):"
    return "\n".join([head] + [f"  {p}" for p in problems])
