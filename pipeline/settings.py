"""A stage's options in layers, each validated by one check, each value
remembering where it came from (docs/architecture.md: a bad value names the file and
the key).

Precedence, lowest first, as the generator has it (``stages/evolve.py``)::

    built-in defaults < --config FILE (the stage's section)
        < --config-json < constraints (--constraints) < command-line flags

The workflow passes the config section as ``--config-json``, so the
constraints the transfer stage fed back (``constraints.yaml``, thesis
Fig. 7.1) override the config, and a flag typed by hand overrides both. A
person vetoes a constraint with ``enabled: false`` in the constraints file
(or ``lab_data/cycle{N}/constraints.review.yaml``), not in the config.

Used by ``stages/build_filter.py`` (``build_filter.*`` keys) and
``stages/protocol.py`` (``protocol.*`` keys).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from typing import Any, Callable, Mapping


class SettingError(ValueError):
    """A bad option value; names where it came from and the key."""

    def __init__(self, source: str | os.PathLike, key: str, problem: str):
        self.source, self.key, self.problem = str(source), key, problem
        super().__init__(f"{source}: key '{key}': {problem}")


class _Problem(ValueError):
    pass


Check = Callable[[Any], Any]


def number(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
           hi_open: bool = False, optional: bool = False) -> Check:
    def check(v):
        if v is None and optional:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise _Problem(f"must be a finite number{' or null' if optional else ''}, got {v!r}")
        v = float(v)
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise _Problem(f"must be {'>' if lo_open else '>='} {lo:g}, got {v:g}")
        if hi is not None and (v > hi or (hi_open and v == hi)):
            raise _Problem(f"must be {'<' if hi_open else '<='} {hi:g}, got {v:g}")
        return v
    return check


def integer(lo: int | None = None, *, optional: bool = False) -> Check:
    def check(v):
        if v is None and optional:
            return None
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        if isinstance(v, bool) or not isinstance(v, int):
            raise _Problem(f"must be an integer{' or null' if optional else ''}, got {v!r}")
        if lo is not None and v < lo:
            raise _Problem(f"must be >= {lo}, got {v}")
        return v
    return check


def choice(*options: str) -> Check:
    def check(v):
        if v not in options:
            raise _Problem(f"must be one of {list(options)}, got {v!r}")
        return v
    return check


def boolean() -> Check:
    def check(v):
        if not isinstance(v, bool):
            raise _Problem(f"must be true or false, got {v!r}")
        return v
    return check


def text(*, optional: bool = False) -> Check:
    def check(v):
        if v is None and optional:
            return None
        if not (isinstance(v, str) and v.strip()):
            raise _Problem(f"must be a non-empty string{' or null' if optional else ''}, got {v!r}")
        return v
    return check


@dataclass(frozen=True)
class Option:
    check: Check
    default: Any
    flag: str | None = None      # the command-line flag that sets it


#: who reads a constraint key (for "not applied: ..." reports)
def key_owner(key: str) -> str | None:
    if key == "environment" or key.startswith("generator."):
        return "the generator"
    if key.startswith("build_filter."):
        return "the build filter"
    if key.startswith("protocol."):
        return "the protocol stage"
    return None


class Settings:
    """The options of one stage (``section``: ``build_filter``, ``protocol``)."""

    def __init__(self, section: str, options: Mapping[str, Option]):
        self.section, self.options = section, dict(options)
        self.values = {k: o.default for k, o in self.options.items()}
        self.sources = {k: "default" for k in self.options}
        self.constraints: list[dict] = []     # one record per constraint in the file
        self.constraints_file: str | None = None
        self._set_by: dict[str, dict] = {}    # option -> the constraint record that set it

    # -- one value ---------------------------------------------------------
    def check(self, name: str, value: Any, source: str, key: str | None = None) -> Any:
        key = key or f"{self.section}.{name}"
        if name not in self.options:
            raise SettingError(source, key, f"unknown {self.section} option; known: {sorted(self.options)}")
        try:
            return self.options[name].check(value)
        except _Problem as exc:
            raise SettingError(source, key, str(exc)) from None

    def _set(self, name: str, value: Any, source: str) -> None:
        prev = self._set_by.pop(name, None)
        if prev is not None:   # a constraint's value replaced by a later layer
            prev["applied"] = False
            prev["status"] = f"not applied: overridden by {source}"
        self.values[name], self.sources[name] = value, source

    # -- layers ------------------------------------------------------------
    def update(self, data: Any, source: str) -> None:
        """A mapping of options (the stage's config section), or a whole
        config holding the section under its name."""
        if data is None:
            return
        if isinstance(data, Mapping) and self.section in data and isinstance(data[self.section], (Mapping, type(None))):
            data = data[self.section] or {}
        if not isinstance(data, Mapping):
            raise SettingError(source, self.section, f"must be a mapping, got {type(data).__name__}")
        for k, v in data.items():
            self._set(str(k), self.check(str(k), v, source), source)

    def update_file(self, path: str | os.PathLike) -> None:
        from pipeline.io import load_yaml

        data = load_yaml(path)   # names the file and line of any problem
        if isinstance(data, Mapping) and self.section not in data and not set(map(str, data)) & set(self.options):
            data = {}   # a workflow config without this stage's section (else: the section alone)
        self.update(data, str(path))

    def update_json(self, text_: str, source: str = "--config-json") -> None:
        try:
            data = json.loads(text_)
        except json.JSONDecodeError as exc:
            raise SettingError(source, "<json>", f"invalid JSON: {exc}") from None
        self.update(data, source)

    def apply_constraints(self, path: str | os.PathLike) -> list[dict]:
        """Apply every enabled constraint whose key is ``{section}.<option>``
        from a ``constraints.yaml`` (``pipeline/feedback/constraints.py``);
        the others are recorded as not applied (another stage's key, or
        disabled), and one whose value is already in force as ``no change``. A bad value or an unknown option of this stage raises
        :class:`SettingError` naming the file, the constraint id and the key."""
        from pipeline.feedback.constraints import read_constraints

        self.constraints_file = str(path)
        prefix = self.section + "."
        for i, c in enumerate(read_constraints(path)):
            cid = str(c.get("id") or f"constraints[{i}]")
            key = str(c["key"])
            rec = {"id": cid, "rule": c.get("rule"), "key": key, "value": c["value"],
                   "enabled": bool(c.get("enabled", True)), "applied": False, "status": "",
                   "old": None, "new": None, "rationale": c.get("rationale", ""),
                   "evidence": c.get("evidence")}
            if not key.startswith(prefix):
                owner = key_owner(key)
                rec["status"] = f"not applied: {owner}'s key" if owner else "not applied: no stage reads this key"
            elif not rec["enabled"]:
                rec["status"] = "not applied: disabled (enabled: false)"
            else:
                name = key[len(prefix):]
                source = f"{path} (constraint {cid})"
                value = self.check(name, c["value"], source, key)
                if value == self.values[name]:   # already in force: reported as such, never as applied
                    rec.update(old=value, new=value, status="no change")
                else:
                    rec.update(old=self.values[name], new=value, applied=True, status="applied")
                    self._set(name, value, f"constraint {cid}")
                    self._set_by[name] = rec
            self.constraints.append(rec)
        return self.constraints

    def update_flags(self, flags: Mapping[str, Any]) -> None:
        """Command-line flags (``None``: not given)."""
        for name, v in flags.items():
            if v is None:
                continue
            flag = self.options[name].flag or name
            self._set(name, self.check(name, v, "command line", flag), f"command line ({flag})")

    @classmethod
    def layered(cls, section: str, options: Mapping[str, Option], *, config=None, config_json=None,
                constraints=None, flags: Mapping[str, Any] | None = None) -> "Settings":
        """defaults < config file < --config-json < constraints < flags,
        the generator's order (stages/evolve.py)."""
        s = cls(section, options)
        if config is not None:
            s.update_file(config)
        if config_json:
            s.update_json(config_json)
        if constraints is not None:
            s.apply_constraints(constraints)
        s.update_flags(flags or {})
        return s

    # -- reports -----------------------------------------------------------
    def table(self) -> dict[str, dict]:
        return {k: {"value": self.values[k], "source": self.sources[k]} for k in self.options}

    def constraint_log_lines(self) -> list[str]:
        out = []
        for r in self.constraints:
            if r["applied"]:
                out.append(f"constraint {r['id']} ({r['key']}): applied, {r['old']!r} -> {r['new']!r}")
            else:
                out.append(f"constraint {r['id']} ({r['key']} = {r['value']!r}): {r['status']}")
        return out
