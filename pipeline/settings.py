"""How settings reach a stage: one document, one layering, one check per key.

Every stage (``stages/*.py``) receives its settings one way: the options it
reads -- its config section plus the shared top-level keys it uses (such as
``environment``) and any other section it needs -- resolved by
:meth:`Settings.layered`, lowest first::

    defaults (the section's dataclass)
        < --config FILE (a workflow config, or the section alone)
        < --settings JSON (the document the workflow builds, workflow/rules/common.smk)
        < constraints (--constraints: the previous cycle's constraints.yaml, thesis Fig. 7.1)
        < command-line flags (for people typing commands)

Every value remembers where it came from, so a bad one names its source and
key (``config/config.yaml: key 'build_filter.passive_threshold': ...``), and
each key is checked once, here, by the :class:`Option` its stage declares.
Defaults live in one dataclass per config section, in the library module
that consumes the section (:func:`options_from` reads them off it); the
workflow schema's ``default:`` entries equal them (tests/test_settings.py).
A person vetoes a constraint with ``enabled: false`` in the constraints file
(or ``lab_data/cycle{N}/constraints.review.yaml``), not in the config.
docs/settings.md describes the contract.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

from pipeline.angles import parse_angle
from pipeline.errors import InputError, reraised_as


class SettingError(InputError):
    """A bad option value; names where it came from and the key."""

    default_source = "<config>"


class Problem(ValueError):
    """Raised by a check: what is wrong with a value. ``subkey`` names the
    part of a structured value at fault (``[0].sense``), appended to the key."""

    def __init__(self, problem: str, subkey: str = ""):
        super().__init__(problem)
        self.subkey = subkey


_Problem = Problem   # the name the checks below raise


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


def choice_or_null(*options: str) -> Check:
    def check(v):
        if v is None:
            return None
        if v not in options:
            raise _Problem(f"must be one of {list(options)} or null, got {v!r}")
        return v
    return check


def angle(*, optional: bool = False) -> Check:
    """Radians: a number or an expression in pi (``0.4pi``, ``-pi/2``)."""
    def check(v):
        if v is None and optional:
            return None
        try:
            return parse_angle(v)
        except (TypeError, ValueError) as exc:
            raise _Problem(str(exc)) from None   # names the value and the accepted forms
    return check


def each_item(v: Any, each: Check) -> tuple:
    """``each`` applied to every item of the list ``v``; a bad item's
    problem names its index (``[2]``) after the key."""
    out = []
    for i, x in enumerate(v):
        try:
            out.append(each(x))
        except _Problem as exc:
            raise _Problem(str(exc), f"[{i}]") from None
    return tuple(out)


def int_list(lo: int | None = None, *, min_items: int = 1) -> Check:
    def check(v):
        if not isinstance(v, (list, tuple)) or len(v) < min_items:
            raise _Problem(f"must be a list of at least {min_items} integer(s), got {v!r}")
        return each_item(v, integer(lo))
    return check


def anything() -> Check:
    """A value the consuming library checks structurally (kept as given)."""
    return lambda v: v


@dataclass(frozen=True)
class Option:
    """One setting: its check, its default (from the section's dataclass)
    and the command-line flag that sets it, if any."""

    check: Check
    default: Any
    flag: str | None = None      # the command-line flag that sets it


def field_default(cls: type, name: str) -> Any:
    """The default of dataclass field ``name`` (``default_factory`` called)."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            if f.default is not dataclasses.MISSING:
                return f.default
            if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
                return f.default_factory()  # type: ignore[misc]
            raise TypeError(f"{cls.__name__}.{name} has no default")
    raise KeyError(f"{cls.__name__} has no field {name!r}")


def options_from(cls: type, checks: Mapping[str, Check | tuple[Check, str | None]],
                 exclude: Iterable[str] = ()) -> dict[str, Option]:
    """The options of a config section: one per field of its dataclass
    ``cls``, the default read off the field (the one place it is written),
    the check and flag from ``checks`` -- which must name every field but
    those in ``exclude`` (fields filled from elsewhere), so no key goes
    unchecked."""
    names = [f.name for f in dataclasses.fields(cls) if f.name not in set(exclude)]
    missing, extra = set(names) - set(checks), set(checks) - set(names)
    if missing or extra:
        raise TypeError(f"options of {cls.__name__}: checks missing for {sorted(missing)}, "
                        f"no such field {sorted(extra)}")
    out = {}
    for n in names:
        c = checks[n]
        check, flag = c if isinstance(c, tuple) else (c, None)
        out[n] = Option(check, field_default(cls, n), flag)
    return out


@dataclass(frozen=True)
class SharedSettings:
    """The top-level keys several stages read (config/config.yaml)."""

    environment: str = "water"   # land (pass 1) | water (pass 2, S6) | an environment file


#: ``environment``: every simulating stage reads it (its flag is ``--env``)
ENVIRONMENT = {"environment": Option(text(), field_default(SharedSettings, "environment"), "--env")}


@dataclass(frozen=True)
class SimulatorSection:
    """The ``simulator:`` section (docs/simulator.md): the backend every
    simulating stage uses, and its threads. A job's threads are what the
    workflow allocated it (the rule's ``threads:``, passed as ``--threads``),
    so the flag wins over the document there."""

    backend: str = "auto"        # auto (numba when it imports, else numpy) | numba | numpy
    threads: int | None = None   # None: the CPUs the process may use (the workflow: its --cores)


def _backend(v: Any) -> str:
    from pipeline.sim.backend import BACKENDS   # the simulator's own list of backends

    if v not in BACKENDS:
        raise _Problem(f"must be one of {list(BACKENDS)}, got {v!r}")
    return v


#: ``simulator.*``: read by every command that simulates (flags ``--backend``, ``--threads``)
SIMULATOR = {f"simulator.{k}": o for k, o in options_from(SimulatorSection, {
    "backend": (_backend, "--backend"), "threads": (integer(1, optional=True), "--threads")}).items()}


#: who reads a constraint key (for "not applied: ..." reports)
def key_owner(key: str) -> str | None:
    if key == "environment" or key.startswith("generator."):
        return "the generator"
    if key.startswith("build_filter."):
        return "the build filter"
    if key.startswith("protocol."):
        return "the protocol stage"
    owners = {"robustness.": "the robustness filter", "transfer.": "the transfer stage",
              "upscale.": "the upscaling filter", "viewer.": "the viewer"}
    return next((who for p, who in owners.items() if key.startswith(p)), None)


#: the top-level keys of a workflow config (workflow/schemas/config.schema.yaml)
WORKFLOW_KEYS = frozenset({"workspace", "cycles", "environment", "simulator", "generator", "robustness",
                           "build_filter", "protocol", "transfer", "upscale", "viewer"})


def enabled_(c: Mapping) -> bool:
    return bool(c.get("enabled", True))


def _dotted(section: str, name: str) -> str:
    return f"{section}.{name}" if section else name


class Settings:
    """The resolved settings of one stage: its own ``section``'s options
    (``options``, by name) and any ``shared`` ones (by dotted key:
    ``environment``, ``build_filter.min_gap_um``). ``ignore``: dotted keys a
    document may hold that this stage does not read (another stage checks
    them). ``values``/``sources`` are keyed by option name for the stage's
    own section and by dotted key for the shared ones."""

    def __init__(self, section: str, options: Mapping[str, Option],
                 shared: Mapping[str, Option] | None = None, ignore: Iterable[str] = ()):
        self.section = section
        self.options: dict[str, Option] = {_dotted(section, k): o for k, o in options.items()}
        for k, o in (shared or {}).items():
            self.options[k] = o
        self.ignore = set(ignore)
        self._v = {k: o.default for k, o in self.options.items()}
        self._src = {k: "default" for k in self.options}
        self._layer = {k: 0 for k in self.options}
        self.constraints: list[dict] = []     # one record per constraint in the file
        self.constraints_file: str | None = None
        self._set_by: dict[str, dict] = {}    # key -> the constraint record that set it
        self._prefix = section + "." if section else ""

    # -- names -------------------------------------------------------------
    def _name(self, key: str) -> str:
        """Dotted key -> the name ``values`` uses."""
        return key[len(self._prefix):] if self._prefix and key.startswith(self._prefix) else key

    def _key(self, name: str) -> str:
        """A name as ``values`` uses it (or a dotted key) -> the dotted key."""
        if name in self.options or "." in name:
            return name
        return _dotted(self.section, name)

    @property
    def values(self) -> dict[str, Any]:
        return {self._name(k): v for k, v in self._v.items()}

    @property
    def sources(self) -> dict[str, str]:
        return {self._name(k): v for k, v in self._src.items()}

    def section_values(self, section: str) -> dict[str, Any]:
        """The resolved options of one section, by name (``section=''``: top level)."""
        if not section:
            return {k: v for k, v in self._v.items() if "." not in k}
        p = section + "."
        return {k[len(p):]: v for k, v in self._v.items() if k.startswith(p)}

    def document(self) -> dict[str, Any]:
        """Every resolved value as a nested config document."""
        out: dict[str, Any] = {}
        for k, v in self._v.items():
            if "." in k:
                sec, name = k.split(".", 1)
                out.setdefault(sec, {})[name] = v
            else:
                out[k] = v
        return out

    # -- one value ---------------------------------------------------------
    def check(self, name: str, value: Any, source: str, key: str | None = None) -> Any:
        """``value`` checked by the option ``name`` (a name or dotted key);
        ``key``: how the error names it (default the dotted key)."""
        k = self._key(name)
        key = key or k
        if k not in self.options:
            sec = k.split(".", 1)[0] if "." in k else ""
            known = sorted(self._name(o) for o in self.options if (o.split(".", 1)[0] if "." in o else "") == sec)
            raise SettingError(source, key, f"unknown {sec or 'top-level'} option; known: {known}")
        try:
            return self.options[k].check(value)
        except _Problem as exc:
            raise SettingError(source, key + exc.subkey, str(exc)) from None

    def _set(self, key: str, value: Any, source: str, layer: int) -> None:
        prev = self._set_by.pop(key, None)
        if prev is not None:   # a constraint's value replaced by a later layer
            prev["applied"] = False
            prev["status"] = f"not applied: overridden by {source}"
        self._v[key], self._src[key], self._layer[key] = value, source, layer

    # -- layers ------------------------------------------------------------
    def _sections(self) -> set[str]:
        return {k.split(".", 1)[0] for k in (*self.options, *self.ignore) if "." in k}

    def update(self, data: Any, source: str, layer: int = 1) -> None:
        """A config document: a mapping of top-level keys and sections (the
        sections this stage does not read are skipped), or the stage's own
        section alone (a mapping of its option names)."""
        if data is None:
            return
        if not isinstance(data, Mapping):
            raise SettingError(source, self.section or "<root>", f"must be a mapping, got {type(data).__name__}")
        sections = self._sections()
        keys = set(map(str, data))
        own = {self._name(k) for k in self.options if self._prefix and k.startswith(self._prefix)}
        if self.section and (keys & own or not keys & WORKFLOW_KEYS) and not keys & (sections | set(self.options)):
            data = {self.section: data}   # the section alone
        for k, v in data.items():
            k = str(k)
            if k in self.options:
                self._set(k, self.check(k, v, source), source, layer)
            elif k in sections:
                if v is None:
                    continue
                if not isinstance(v, Mapping):
                    raise SettingError(source, k, f"must be a mapping, got {type(v).__name__}")
                for kk, vv in v.items():
                    key = f"{k}.{kk}"
                    if key in self.ignore:
                        continue
                    self._set(key, self.check(key, vv, source), source, layer)
            elif k == self.section and v is None:
                continue
            elif k not in WORKFLOW_KEYS:
                raise SettingError(source, k, f"unknown key; a workflow config has {sorted(WORKFLOW_KEYS)}")
            # else: a section of the workflow config this stage does not read

    def update_file(self, path: str | os.PathLike) -> None:
        from pipeline.io import load_yaml

        with reraised_as(SettingError):   # load_yaml names the file and line of any problem
            data = load_yaml(path)
        self.update(data, str(path))

    def update_json(self, text_: str, source: str = "--settings") -> None:
        try:
            data = json.loads(text_)
        except json.JSONDecodeError as exc:
            raise SettingError(source, "<json>", f"invalid JSON: {exc}") from None
        self.update(data, source, layer=2)

    def apply_constraints(self, path: str | os.PathLike) -> list[dict]:
        """Apply every enabled constraint whose key this stage reads from a
        ``constraints.yaml`` (``pipeline/feedback/constraints.py``); the
        others are recorded as not applied (another stage's key, or
        disabled), and one whose value is already in force as ``no change``.
        A bad value raises :class:`SettingError` naming the file, the
        constraint id and the key."""
        from pipeline.feedback.constraints import read_constraints

        self.constraints_file = str(path)
        for i, c in enumerate(read_constraints(path)):
            cid = str(c.get("id") or f"constraints[{i}]")
            key = str(c["key"])
            rec = {"id": cid, "rule": c.get("rule"), "key": key, "value": c["value"],
                   "enabled": bool(c.get("enabled", True)), "applied": False, "status": "",
                   "old": None, "new": None, "rationale": c.get("rationale", ""),
                   "evidence": c.get("evidence")}
            if key not in self.options and key.startswith(self._prefix or "\0") and enabled_(c):
                self.check(key, c["value"], f"{path} (constraint {cid})", key)   # unknown option: an error
            if key not in self.options:
                owner = key_owner(key)
                rec["status"] = f"not applied: {owner}'s key" if owner else "not applied: no stage reads this key"
            elif not rec["enabled"]:
                rec["status"] = "not applied: disabled (enabled: false)"
            else:
                value = self.check(key, c["value"], f"{path} (constraint {cid})", key)
                if value == self._v[key]:   # already in force: reported as such, never as applied
                    rec.update(old=value, new=value, status="no change")
                else:
                    rec.update(old=self._v[key], new=value, applied=True, status="applied")
                    self._set(key, value, f"constraint {cid}", 3)
                    self._set_by[key] = rec
            self.constraints.append(rec)
        return self.constraints

    def update_flags(self, flags: Mapping[str, Any]) -> None:
        """Command-line flags, by option name or dotted key (``None``: not given)."""
        for name, v in flags.items():
            if v is None:
                continue
            k = self._key(name)
            flag = self.options[k].flag or name
            self._set(k, self.check(k, v, "command line", flag), f"command line ({flag})", 4)

    def layer_of(self, name: str) -> int:
        """0 default, 1 config file, 2 --settings, 3 constraint, 4 flag."""
        return self._layer[self._key(name)]

    @classmethod
    def layered(cls, section: str, options: Mapping[str, Option], *, shared: Mapping[str, Option] | None = None,
                ignore: Iterable[str] = (), config=None, settings=None, constraints=None,
                flags: Mapping[str, Any] | None = None) -> "Settings":
        """THE layering: defaults < config file < --settings document <
        constraints < flags; ``settings``: the JSON text or the mapping."""
        s = cls(section, options, shared, ignore)
        if config is not None:
            s.update_file(config)
        if settings:
            if isinstance(settings, Mapping):
                s.update(settings, "--settings", layer=2)
            else:
                s.update_json(settings)
        if constraints is not None:
            s.apply_constraints(constraints)
        s.update_flags(flags or {})
        return s

    # -- reports -----------------------------------------------------------
    def table(self) -> dict[str, dict]:
        return {self._name(k): {"value": self._v[k], "source": self._src[k]} for k in self.options}

    def constraint_log_lines(self) -> list[str]:
        out = []
        for r in self.constraints:
            if r["applied"]:
                out.append(f"constraint {r['id']} ({r['key']}): applied, {r['old']!r} -> {r['new']!r}")
            else:
                out.append(f"constraint {r['id']} ({r['key']} = {r['value']!r}): {r['status']}")
        return out


def add_arguments(parser, what: str) -> None:
    """``--config FILE`` and ``--settings JSON``: the two documents every
    stage reads (``what``: its section, for the help text)."""
    parser.add_argument("--config", type=Path, default=None,
                        help=f"workflow config YAML (its {what} and the shared top-level keys)")
    parser.add_argument("--settings", "--config-json", dest="settings", default=None, metavar="JSON",
                        help=f"settings document as JSON with the {what} (the workflow passes one; above "
                             "--config, below --constraints and flags; docs/settings.md). --config-json: "
                             "its former name")


def simulator_of(args) -> tuple[str, int | None]:
    """(backend, threads) of a simulating command: defaults < --config <
    --settings < --backend/--threads."""
    v = Settings.layered("", {}, shared=SIMULATOR, config=getattr(args, "config", None),
                         settings=getattr(args, "settings", None),
                         flags={"simulator.backend": getattr(args, "backend", None),
                                "simulator.threads": getattr(args, "threads", None)}).values
    return v["simulator.backend"], v["simulator.threads"]


def environment_of(args) -> str:
    """The environment of a stage that reads no section of its own (simulate,
    champions, algorithm-check): defaults < --config < --settings < --env."""
    return Settings.layered("", {}, shared=ENVIRONMENT, config=getattr(args, "config", None),
                            settings=getattr(args, "settings", None),
                            flags={"environment": getattr(args, "env", None)}).values["environment"]
