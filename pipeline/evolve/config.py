"""The generator's configuration: the ``generator:`` section of
``config/config.yaml`` (thesis S4, S5, S6), validated with errors that name
the file and the key, plus the constraints fed back by the transfer stage.

Keys (defaults are the paper's values; ``config/profiles/quick.yaml`` is the
2-core profile):

=====================  ======================================================
algorithm              afpo (S5.1, the thesis's generator) | pgpe (PGPE + Adam
                       on the ternary cells under a fixed random actuation
                       pattern, S5.5, Fig. S16) | pgpe-restart (restarted
                       every 1000 evaluations, SGDre)
runs                   independent runs, seeds 1..runs (S5.1: 100)
generations            generations per run (S5.1: 1000)
population             population size (S5.1: 50)
n_random               random individuals injected per generation (1)
checkpoint_every       write a checkpoint every k generations (and at the end)
lattice                workspace [X, Y, Z] (S2: [8, 8, 7])
phase_mode             random (pass 2, S6) | cppn (pass 1, Fig. S2)
phase_range            phase offsets' range in radians ([-pi/2, pi/2], S6)
objectives             list of {name, sense}; first performance objective is
                       "displacement" (S5.2); others: age, contractile,
                       passive, voxels
min_fill               validity: design fills >= this share of the lattice
                       (0.5 pass 2; 0.25 pass 1)
min_contractile        validity: at least this many contractile voxels (1)
seconds                evaluation time (s) after settling (S5.2: 10)
settle                 settle time (s) under gravity before evaluation (1)
cppn_style             thesis (inputs in [0, 1]) | code (published: [-1, 1])
mutation_mode          accumulate (thesis: neutral mutations pile up) |
                       restart (published code: retry from the parent)
max_neutral_tries      neutral-mutation retries (S4.1: 1500)
retry_invalid          also retry mutations giving an invalid design (code)
ranking                fronts (thesis) | count (published "Pareto level")
tie_break              none (thesis) | newer (published code)
environment            land | water | ENV.yaml (else the top-level key)
cycle                  design-manufacture cycle; cycle c > 1 draws its own
                       seeds (:func:`pipeline.evolve.afpo.run_seed`)
base_seed              run r of cycle 1 uses seed base_seed + r (S5.1: 0,
                       i.e. seed = run number 1..100)
build_constraints      build filter conditionals (S7.2) evolution must
                       respect: any of [B1, B2, B3]; [] = the thesis's
                       unconstrained search (S5.1)
build_mode             validity: a child failing a build constraint is
                       re-mutated, as for min_fill (default) | objective:
                       the number failed is one more AFPO objective (min)
build_filter           the build filter's rule thresholds the constraints
                       are judged with (the workflow passes the top-level
                       ``build_filter:`` section; the stage's ``select`` and
                       ``fallback`` are ignored here)
warm_start             cycle N > 1: start each run's first population from
                       cycle N-1's champions (``--warm-start``), re-mutated
                       until valid under the new constraints
constraints            path of a constraints.yaml from the transfer stage
=====================  ======================================================
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import yaml

from pipeline.evolve import pareto
from pipeline.evolve.afpo import OBJECTIVE_FUNCS, PERFORMANCE_NAMES
from pipeline.filters.build_filter import CONDITIONALS, BuildFilterConfig

PHASE_MODES = ("random", "cppn")
ALGORITHMS = ("afpo", "pgpe", "pgpe-restart")
BUILD_MODES = ("validity", "objective")
#: keys of the build filter's section that are stage options, not rule thresholds
BUILD_FILTER_STAGE_KEYS = ("select", "fallback")
_RULE_KEYS = tuple(f.name for f in fields(BuildFilterConfig))


class ConfigError(ValueError):
    """A bad generator configuration value; names the file and the key."""

    def __init__(self, source: str | os.PathLike | None, key: str, problem: str):
        self.source, self.key, self.problem = str(source or "<config>"), key, problem
        super().__init__(f"{self.source}: key '{key}': {problem}")


@dataclass(frozen=True)
class GeneratorConfig:
    algorithm: str = "afpo"
    runs: int = 100
    generations: int = 1000
    population: int = 50
    n_random: int = 1
    checkpoint_every: int = 10
    lattice: tuple[int, int, int] = (8, 8, 7)
    phase_mode: str = "random"
    phase_range: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    objectives: tuple[tuple[str, str], ...] = (("displacement", "max"), ("age", "min"),
                                               ("contractile", "min"))
    min_fill: float = 0.5
    min_contractile: int = 1
    seconds: float = 10.0
    settle: float = 1.0
    cppn_style: str = "thesis"
    mutation_mode: str = "accumulate"
    max_neutral_tries: int = 1500
    retry_invalid: bool = True
    ranking: str = "fronts"
    tie_break: str = "none"
    environment: str = "water"
    cycle: int = 1
    base_seed: int = 0
    build_constraints: tuple[str, ...] = ()
    build_mode: str = "validity"
    build_filter: BuildFilterConfig = BuildFilterConfig()
    warm_start: bool = False
    constraints: str | None = None

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["lattice"] = list(self.lattice)
        d["build_constraints"] = list(self.build_constraints)
        d["phase_range"] = list(self.phase_range)
        d["objectives"] = [{"name": n, "sense": s} for n, s in self.objectives]
        return d

    def fingerprint(self) -> dict[str, Any]:
        """Everything that changes a run's trajectory; ``generations`` (a run
        may be extended), ``runs``, ``checkpoint_every``, ``constraints``
        (a path; its effect is already in the other keys) and ``algorithm``
        (each algorithm has its own checkpoint file) are left out."""
        d = self.to_dict()
        for k in ("generations", "runs", "checkpoint_every", "constraints", "algorithm"):
            d.pop(k)   # algorithm: AFPO and PGPE keep different checkpoint files
        return d


_KEYS = {f.name for f in fields(GeneratorConfig)}


def _int(src, key, v, lo=None):
    if isinstance(v, bool) or not isinstance(v, int):
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        else:
            raise ConfigError(src, key, f"must be an integer, got {v!r}")
    if lo is not None and v < lo:
        raise ConfigError(src, key, f"must be >= {lo}, got {v}")
    return v


def _num(src, key, v, lo=None, hi=None, strict_lo=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(src, key, f"must be a finite number, got {v!r}")
    v = float(v)
    if lo is not None and (v < lo or (strict_lo and v == lo)):
        raise ConfigError(src, key, f"must be {'>' if strict_lo else '>='} {lo}, got {v}")
    if hi is not None and v > hi:
        raise ConfigError(src, key, f"must be <= {hi}, got {v}")
    return v


def _choice(src, key, v, options):
    if v not in options:
        raise ConfigError(src, key, f"must be one of {list(options)}, got {v!r}")
    return v


def generator_config(data: dict[str, Any] | None, source: str | os.PathLike | None = None,
                     base: GeneratorConfig | None = None, prefix: str = "generator.") -> GeneratorConfig:
    """Validate a ``generator:`` mapping on top of ``base`` (paper defaults).

    Parameters
    ----------
    data : dict or None
        The ``generator:`` keys (None or empty: ``base`` unchanged).
    source : str or os.PathLike, optional
        File the mapping came from, named in errors.
    base : GeneratorConfig, optional
        Values the mapping overrides (default: the built-in defaults).
    prefix : str
        Prefix of the key names in error messages.

    Returns
    -------
    GeneratorConfig

    Raises
    ------
    ConfigError
        An unknown key (with the closest known key) or a bad value, naming
        the source and the key.
    """
    cfg = base or GeneratorConfig()
    if data is None:
        return cfg
    if not isinstance(data, dict):
        raise ConfigError(source, prefix.rstrip("."), "must be a mapping")
    ch: dict[str, Any] = {}
    for key, v in data.items():
        k = f"{prefix}{key}"
        if key not in _KEYS:
            raise ConfigError(source, k, f"unknown key; known keys: {sorted(_KEYS)}")
        if key == "algorithm":
            ch[key] = _choice(source, k, v, ALGORITHMS)
            continue
        if key in ("runs", "generations", "population", "checkpoint_every", "max_neutral_tries", "cycle"):
            lo = 0 if key == "generations" else 1
            if key == "population":
                lo = 2
            ch[key] = _int(source, k, v, lo)
        elif key in ("n_random", "min_contractile", "base_seed"):
            ch[key] = _int(source, k, v, 0)
        elif key == "build_constraints":
            ch[key] = _build_constraints(source, k, v)
        elif key == "build_mode":
            ch[key] = _choice(source, k, v, BUILD_MODES)
        elif key == "build_filter":
            ch[key] = build_rules(v, source, k, base=ch.get(key, cfg.build_filter))
        elif key == "warm_start":
            if not isinstance(v, bool):
                raise ConfigError(source, k, f"must be true or false, got {v!r}")
            ch[key] = v
        elif key == "lattice":
            if not (isinstance(v, (list, tuple)) and len(v) == 3):
                raise ConfigError(source, k, f"must be [X, Y, Z], got {v!r}")
            ch[key] = tuple(_int(source, f"{k}[{i}]", x, 1) for i, x in enumerate(v))
        elif key == "phase_mode":
            ch[key] = _choice(source, k, v, PHASE_MODES)
        elif key == "phase_range":
            if not (isinstance(v, (list, tuple)) and len(v) == 2):
                raise ConfigError(source, k, f"must be [low, high] radians, got {v!r}")
            lo_, hi_ = (_num(source, f"{k}[{i}]", x) for i, x in enumerate(v))
            if not lo_ < hi_:
                raise ConfigError(source, k, f"low must be < high, got {v!r}")
            ch[key] = (lo_, hi_)
        elif key == "objectives":
            ch[key] = _objectives(source, k, v)
        elif key == "min_fill":
            ch[key] = _num(source, k, v, 0.0, 1.0)
        elif key == "seconds":
            ch[key] = _num(source, k, v, 0.0, strict_lo=True)
        elif key == "settle":
            ch[key] = _num(source, k, v, 0.0)
        elif key == "cppn_style":
            ch[key] = _choice(source, k, v, ("thesis", "code"))
        elif key == "mutation_mode":
            ch[key] = _choice(source, k, v, ("accumulate", "restart"))
        elif key == "retry_invalid":
            if not isinstance(v, bool):
                raise ConfigError(source, k, f"must be true or false, got {v!r}")
            ch[key] = v
        elif key == "ranking":
            ch[key] = _choice(source, k, v, pareto.RANKINGS)
        elif key == "tie_break":
            ch[key] = _choice(source, k, v, pareto.TIE_BREAKS)
        elif key in ("environment", "constraints"):
            if v is not None and not (isinstance(v, str) and v.strip()):
                raise ConfigError(source, k, f"must be a name or path, got {v!r}")
            if key == "environment" and v is None:
                raise ConfigError(source, k, "must be land, water or an environment file")
            ch[key] = v
    return replace(cfg, **ch)


def _build_constraints(src, key, v) -> tuple[str, ...]:
    if v is None:
        return ()
    if not isinstance(v, (list, tuple)):
        raise ConfigError(src, key, f"must be a list, a subset of {list(CONDITIONALS)}, got {v!r}")
    for i, name in enumerate(v):
        if name not in CONDITIONALS:
            raise ConfigError(src, f"{key}[{i}]", f"must be one of {list(CONDITIONALS)}, got {name!r}")
    if len(set(v)) != len(v):
        raise ConfigError(src, key, f"names repeat: {list(v)}")
    return tuple(n for n in CONDITIONALS if n in set(v))   # Fig. S4's order


def build_rules(data: Any, source: str | os.PathLike | None = None, key: str = "build_filter",
                base: BuildFilterConfig | None = None) -> BuildFilterConfig:
    """The build filter's rule thresholds (S7.2) from its config section, as
    the generator's build constraints use them; the stage's own options
    (``select``, ``fallback``) are ignored, unknown keys are errors.

    Parameters
    ----------
    data : mapping or None
        The ``build_filter:`` section.
    source : str or os.PathLike, optional
        File it came from, named in errors.
    key : str
        Section name used in error messages.
    base : BuildFilterConfig, optional
        Values the section overrides (default: the build filter's defaults).

    Returns
    -------
    BuildFilterConfig

    Raises
    ------
    ConfigError
        An unknown key or a bad value, naming the source and the key.
    """
    base = base or BuildFilterConfig()
    if data is None:
        return base
    if not isinstance(data, dict):
        raise ConfigError(source, key, "must be a mapping")
    ch = {}
    for name, v in data.items():
        if name in BUILD_FILTER_STAGE_KEYS:
            continue
        if name not in _RULE_KEYS:
            raise ConfigError(source, f"{key}.{name}", f"unknown key; known keys: {sorted(_RULE_KEYS + BUILD_FILTER_STAGE_KEYS)}")
        ch[name] = v
    try:
        return replace(base, **ch)
    except (TypeError, ValueError) as exc:
        raise ConfigError(source, key, str(exc)) from None


def _objectives(src, key, v) -> tuple[tuple[str, str], ...]:
    if not isinstance(v, list) or not v:
        raise ConfigError(src, key, "must be a non-empty list of {name, sense}")
    out = []
    for i, o in enumerate(v):
        k = f"{key}[{i}]"
        if not isinstance(o, dict) or set(o) != {"name", "sense"}:
            raise ConfigError(src, k, f"must be {{name, sense}}, got {o!r}")
        if o["name"] not in OBJECTIVE_FUNCS:
            raise ConfigError(src, f"{k}.name", f"unknown objective {o['name']!r}; known: {sorted(OBJECTIVE_FUNCS)}")
        if o["sense"] not in pareto.SENSES:
            raise ConfigError(src, f"{k}.sense", f"must be 'max' or 'min', got {o['sense']!r}")
        out.append((o["name"], o["sense"]))
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise ConfigError(src, key, f"objective names repeat: {names}")
    perf = [(n, s) for n, s in out if n in PERFORMANCE_NAMES]
    if not perf:
        raise ConfigError(src, key, "must include {name: displacement, sense: max} (S5.2)")
    if perf[0][1] != "max":
        raise ConfigError(src, key, "displacement must be maximised")
    return tuple(out)


def read_yaml(path: str | os.PathLike) -> Any:
    """A YAML file's content, with errors naming the file.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    object
        The parsed document (None for an empty file).

    Raises
    ------
    ConfigError
        Missing, unreadable or not UTF-8 (key ``<file>``), or invalid YAML
        (key ``<yaml>``).
    """
    p = Path(path)
    from pipeline.io import InputFileError, read_text

    try:
        text = read_text(p)   # missing, unreadable, not UTF-8: named
    except InputFileError as exc:
        raise ConfigError(p, "<file>", str(exc)[len(str(p)) + 2:]) from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(p, "<yaml>", f"invalid YAML: {exc}") from None


def load_config(path: str | os.PathLike | None = None, data: dict | None = None,
                source: str | None = None) -> GeneratorConfig:
    """Generator config from a workflow config file (its ``generator:``
    section and top-level ``environment``), or from an already parsed
    mapping. A file holding only generator keys is accepted too.

    Parameters
    ----------
    path : str or os.PathLike, optional
        A workflow config file (``config/config.yaml`` or a profile).
    data : dict, optional
        An already parsed config, used instead of ``path``.
    source : str, optional
        Name used in errors when ``data`` is given.

    Returns
    -------
    GeneratorConfig
        Defaults when neither ``path`` nor ``data`` is given.

    Raises
    ------
    ConfigError
        As :func:`generator_config`.
    """
    if path is not None:
        data = read_yaml(path)
        source = str(path)
    if data is None:
        return GeneratorConfig()
    if not isinstance(data, dict):
        raise ConfigError(source, "<root>", "must be a mapping")
    return generator_config(generator_section(data), source)


def generator_section(data: dict[str, Any]) -> dict[str, Any]:
    """The generator's keys of a whole workflow config: its ``generator:``
    section plus the top-level ``environment`` and ``build_filter:`` (the
    thresholds build constraints are judged with) unless the section sets
    them itself. A mapping without a ``generator:`` key is taken as the
    section already.

    Parameters
    ----------
    data : dict
        A whole workflow config, or a ``generator:`` section.

    Returns
    -------
    dict
        The keys :func:`generator_config` reads.
    """
    if "generator" not in data:
        return dict(data)
    gen = dict(data.get("generator") or {})
    for key in ("environment", "build_filter"):
        if data.get(key) is not None and key not in gen:
            gen[key] = data[key]
    return gen


# ---------------------------------------------------------------------------
# constraints fed back by the transfer stage (thesis Fig. 7.1, S6)
# ---------------------------------------------------------------------------
@dataclass
class AppliedConstraint:
    """What one constraint did to the generator's config: ``status`` is
    ``applied`` (the value changed), ``no change`` (the config already had
    it) or ``not applied: <why>``."""

    id: str
    key: str
    value: Any
    status: str
    why: str = ""

    @property
    def applied(self) -> bool:
        return self.status == "applied"

    def log_line(self) -> str:
        return f"constraint {self.id} ({self.key} = {self.value!r}): {self.status}"


def apply_constraints(cfg: GeneratorConfig, path: str | os.PathLike) -> tuple[GeneratorConfig, list[AppliedConstraint]]:
    """Apply the enabled constraints whose key the generator reads from a
    ``constraints.yaml``: ``environment``, ``generator.<key>`` and the build
    filter's rule thresholds ``build_filter.<rule key>`` (the generator's
    build constraints are judged with them)::

        constraints:
          - {id: water, key: environment, value: water, evidence: "...", enabled: true}

    Each is reported ``applied`` or ``no change`` (the value was already in
    force); constraints for other stages are reported as not applied. A bad
    value raises :class:`ConfigError` naming the file and the constraint.

    Parameters
    ----------
    cfg : GeneratorConfig
        The configuration before the constraints.
    path : str or os.PathLike
        The previous cycle's ``constraints.yaml``.

    Returns
    -------
    cfg : GeneratorConfig
        With the applicable constraints in force.
    applied : list of AppliedConstraint
        One record per constraint in the file: id, key, whether it applied,
        old and new value.

    Raises
    ------
    ConfigError
        An unreadable file or a bad constraint value.
    """
    data = read_yaml(path)
    src = str(path)
    if not isinstance(data, dict) or not isinstance(data.get("constraints"), list):
        raise ConfigError(src, "constraints", "must be a mapping with a list 'constraints:'")
    report: list[AppliedConstraint] = []
    for i, c in enumerate(data["constraints"]):
        where = f"constraints[{i}]"
        if not isinstance(c, dict) or "key" not in c or "value" not in c:
            raise ConfigError(src, where, "must have at least 'key' and 'value'")
        cid = str(c.get("id", where))
        key, value = c["key"], c["value"]
        enabled = c.get("enabled", True)
        if not isinstance(enabled, bool):
            raise ConfigError(src, f"{where}.enabled", f"must be true or false, got {enabled!r}")
        if not isinstance(key, str):
            raise ConfigError(src, f"{where}.key", f"must be a dotted config key, got {key!r}")
        if not enabled:
            report.append(AppliedConstraint(cid, key, value, "not applied: disabled (enabled: false)"))
            continue
        if key == "environment":
            sub = {"environment": value}
        elif key.startswith("generator."):
            sub = {key.split(".", 1)[1]: value}
        elif key.startswith("build_filter.") and key.split(".", 1)[1] in _RULE_KEYS:
            sub = {"build_filter": {key.split(".", 1)[1]: value}}
        else:
            report.append(AppliedConstraint(cid, key, value, "not applied: not a generator key"))
            continue
        new = generator_config(sub, f"{src} ({where}, id {cid})", base=cfg)
        status = "no change" if new == cfg else "applied"
        cfg = new
        report.append(AppliedConstraint(cid, key, value, status, str(c.get("evidence", ""))))
    return cfg, report
