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
environment            the top-level ``environment`` key: land | water | ENV.yaml
cycle                  design-manufacture cycle (``--cycle``); cycle c > 1
                       draws its own seeds (:func:`pipeline.evolve.afpo.run_seed`)
base_seed              run r of cycle 1 uses seed base_seed + r (S5.1: 0,
                       i.e. seed = run number 1..100)
build_constraints      build filter conditionals (S7.2) evolution must
                       respect: any of [B1, B2, B3]; [] = the thesis's
                       unconstrained search (S5.1)
build_mode             validity: a child failing a build constraint is
                       re-mutated, as for min_fill (default) | objective:
                       the number failed is one more AFPO objective (min)
build_filter           the build filter's rule thresholds the constraints
                       are judged with (read from the top-level
                       ``build_filter:`` section, checked by its options in
                       ``pipeline/filters/settings.py``; ``select`` and
                       ``fallback`` are the build filter stage's, not read here)
warm_start             cycle N > 1: start each run's first population from
                       cycle N-1's champions (``--warm-start``), re-mutated
                       until valid under the new constraints
constraints            path of the constraints.yaml applied (``--constraints``;
                       a record, not a config key)
task                   the goal behaviour (docs/tasks.md): locomotion (S5.2,
                       default) | manipulation (S10.1) | transport (S10.2;
                       the 4x4x4 pouch is masked out of the design) |
                       expulsion (S10.3) | aggregation (S10.4: evolves for
                       locomotion; champions are scored together after)
task_seconds           evaluation time (s) of the task's replay (``xenoloop
                       task``) and of the champions' re-simulation in their
                       task's scene (``xenoloop champions``); null (default)
                       = the thesis's time for the task (S10.1: 30, else 10;
                       ``pipeline.tasks.evaluate.PAPER_SECONDS``)
=====================  ======================================================

The defaults are :class:`GeneratorConfig`'s, the checks :data:`OPTIONS`'s;
the layering (config < ``--settings`` < constraints < flags) is
:class:`pipeline.settings.Settings`'s, as for every stage (docs/settings.md).
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from typing import Any

from pipeline.build_rules import CONDITIONALS, MIN_CONTRACTILE, MIN_FILL, BuildFilterConfig
from pipeline.evolve import pareto
from pipeline.evolve.afpo import OBJECTIVE_FUNCS, PERFORMANCE_NAMES
from pipeline.filters.settings import RULE_KEYS, STAGE_KEYS
from pipeline.filters.settings import SHARED as BUILD_FILTER_OPTIONS
from pipeline.angles import PHASE_RANGE
from pipeline.settings import (ENVIRONMENT, Option, Problem, SettingError, Settings, angle, boolean, choice,
                               each_item, field_default, integer, number, options_from)
from pipeline.tasks import TASKS

PHASE_MODES = ("random", "cppn")
ALGORITHMS = ("afpo", "pgpe", "pgpe-restart")
BUILD_MODES = ("validity", "objective")


#: the generator's errors are the settings' (one error type; names source and key)
ConfigError = SettingError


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
    phase_range: tuple[float, float] = PHASE_RANGE
    objectives: tuple[tuple[str, str], ...] = (("displacement", "max"), ("age", "min"),
                                               ("contractile", "min"))
    min_fill: float = MIN_FILL
    min_contractile: int = MIN_CONTRACTILE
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
    task: str = "locomotion"
    task_seconds: float | None = None   # replay/re-simulation time; None: the thesis's for the task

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
        (each algorithm has its own checkpoint file) and ``task_seconds`` (read
        after evolution) are left out."""
        d = self.to_dict()
        for k in ("generations", "runs", "checkpoint_every", "constraints", "algorithm", "task_seconds"):
            d.pop(k)   # algorithm: AFPO and PGPE keep different checkpoint files
        if self.task == "locomotion":
            d.pop("task")   # checkpoints made before tasks existed resume unchanged
        return d



# -- the checks of the structured keys (the others use pipeline.settings') --
def _lattice(v):
    if not (isinstance(v, (list, tuple)) and len(v) == 3):
        raise Problem(f"must be [X, Y, Z], got {v!r}")
    return each_item(v, integer(1))


def _phase_range(v):
    if not (isinstance(v, (list, tuple)) and len(v) == 2):
        raise Problem(f"must be [low, high] radians, got {v!r}")
    vals = each_item(v, angle())
    if not vals[0] < vals[1]:
        raise Problem(f"low must be < high, got {v!r}")
    return vals


def _build_constraints(v) -> tuple[str, ...]:
    if v is None:
        return ()
    if not isinstance(v, (list, tuple)):
        raise Problem(f"must be a list, a subset of {list(CONDITIONALS)}, got {v!r}")
    for i, name in enumerate(v):
        if name not in CONDITIONALS:
            raise Problem(f"must be one of {list(CONDITIONALS)}, got {name!r}", f"[{i}]")
    if len(set(v)) != len(v):
        raise Problem(f"names repeat: {list(v)}")
    return tuple(n for n in CONDITIONALS if n in set(v))   # Fig. S4's order


def _objectives(v) -> tuple[tuple[str, str], ...]:
    if isinstance(v, tuple) and all(isinstance(o, tuple) for o in v):
        v = [{"name": n, "sense": s} for n, s in v]    # the dataclass's own form
    if not isinstance(v, list) or not v:
        raise Problem("must be a non-empty list of {name, sense}")
    out = []
    for i, o in enumerate(v):
        if not isinstance(o, dict) or set(o) != {"name", "sense"}:
            raise Problem(f"must be {{name, sense}}, got {o!r}", f"[{i}]")
        if o["name"] not in OBJECTIVE_FUNCS:
            raise Problem(f"unknown objective {o['name']!r}; known: {sorted(OBJECTIVE_FUNCS)}", f"[{i}].name")
        if o["sense"] not in pareto.SENSES:
            raise Problem(f"must be 'max' or 'min', got {o['sense']!r}", f"[{i}].sense")
        out.append((o["name"], o["sense"]))
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise Problem(f"objective names repeat: {names}")
    perf = [(n, s) for n, s in out if n in PERFORMANCE_NAMES]
    if not perf:
        raise Problem("must include {name: displacement, sense: max} (S5.2)")
    if perf[0][1] != "max":
        raise Problem("displacement must be maximised")
    return tuple(out)


#: fields of GeneratorConfig that are not ``generator:`` keys: the top-level
#: environment, the build filter's thresholds, the cycle (--cycle) and the
#: constraints file applied (--constraints)
NOT_SECTION_KEYS = ("environment", "build_filter", "cycle", "constraints")

#: the generator section's options (defaults: GeneratorConfig)
OPTIONS: dict[str, Option] = options_from(GeneratorConfig, {
    "algorithm": choice(*ALGORITHMS),
    "task": choice(*TASKS),
    "runs": integer(1),
    "generations": (integer(0), "--generations"),
    "population": (integer(2), "--population"),
    "n_random": integer(0),
    "checkpoint_every": integer(1),
    "lattice": _lattice,
    "phase_mode": choice(*PHASE_MODES),
    "phase_range": _phase_range,
    "objectives": _objectives,
    "min_fill": number(0, 1),
    "min_contractile": integer(0),
    "seconds": (number(0, lo_open=True), "--seconds"),
    "settle": number(0),
    "cppn_style": choice("thesis", "code"),
    "mutation_mode": choice("accumulate", "restart"),
    "max_neutral_tries": integer(1),
    "retry_invalid": boolean(),
    "ranking": choice(*pareto.RANKINGS),
    "tie_break": choice(*pareto.TIE_BREAKS),
    "base_seed": integer(0),
    "build_constraints": _build_constraints,
    "build_mode": choice(*BUILD_MODES),
    "warm_start": boolean(),
    "task_seconds": number(0, lo_open=True, optional=True),
}, exclude=NOT_SECTION_KEYS)

#: what the generator reads besides its section
SHARED: dict[str, Option] = {
    **ENVIRONMENT,
    "cycle": Option(integer(1), field_default(GeneratorConfig, "cycle"), "--cycle"),
    **{k: o for k, o in BUILD_FILTER_OPTIONS.items() if k.split(".", 1)[1] in RULE_KEYS},
}
#: the build filter stage's own keys: in the document, not read here
IGNORE = tuple(f"build_filter.{k}" for k in STAGE_KEYS)


def generator_keys(*names: str) -> tuple[dict[str, Option], tuple[str, ...]]:
    """For a stage that reads a few generator keys (the filters read
    ``task``): those options by dotted key (``generator.task``), to pass as
    ``shared``, and the section's other keys, to pass as ``ignore``.

    Parameters
    ----------
    *names : str
        Generator option names (keys of :data:`OPTIONS`).

    Returns
    -------
    shared : dict of str to Option
        The named options by dotted key.
    ignore : tuple of str
        The dotted keys of the section's other options.

    Raises
    ------
    KeyError
        A name that is not a generator option.
    """
    unknown = set(names) - set(OPTIONS)
    if unknown:
        raise KeyError(f"not generator options: {sorted(unknown)}")
    return ({f"generator.{n}": OPTIONS[n] for n in names},
            tuple(f"generator.{k}" for k in OPTIONS if k not in names))


def settings_of(cfg: GeneratorConfig | None = None, source: str = "config") -> Settings:
    """A :class:`Settings` of the generator's options, holding ``cfg``'s values.

    Parameters
    ----------
    cfg : GeneratorConfig, optional
        Values to hold; None leaves the options' defaults.
    source : str
        The source recorded for those values.

    Returns
    -------
    Settings
        The generator's options (``generator.*``, ``environment``, ``cycle``
        and the build filter's rule thresholds).
    """
    s = Settings("generator", OPTIONS, SHARED, IGNORE)
    if cfg is not None:
        for name in OPTIONS:
            s._set(f"generator.{name}", getattr(cfg, name), source, 1)
        s._set("environment", cfg.environment, source, 1)
        s._set("cycle", cfg.cycle, source, 1)
        for k in RULE_KEYS:
            s._set(f"build_filter.{k}", getattr(cfg.build_filter, k), source, 1)
    return s


def config_of(s: Settings, constraints: str | None = None) -> GeneratorConfig:
    """The :class:`GeneratorConfig` of resolved settings.

    Parameters
    ----------
    s : Settings
        Resolved settings (:func:`settings_of`).
    constraints : str, optional
        The constraints file the config names.

    Returns
    -------
    GeneratorConfig
    """
    bf = s.section_values("build_filter")
    return GeneratorConfig(**s.section_values("generator"), environment=s.values["environment"],
                           cycle=s.values["cycle"], constraints=constraints,
                           build_filter=BuildFilterConfig(**{k: bf[k] for k in RULE_KEYS}))


def generator_config(data: dict[str, Any] | None, source: str | os.PathLike | None = None,
                     base: GeneratorConfig | None = None, prefix: str = "generator.") -> GeneratorConfig:
    """A ``generator:`` mapping on top of ``base`` (paper defaults), each key
    checked by :data:`OPTIONS`; ``environment``, ``cycle`` and a nested
    ``build_filter`` mapping (its rule thresholds) are accepted too.

    Parameters
    ----------
    data : dict or None
        The ``generator:`` mapping; None returns ``base`` unchanged.
    source : str or path-like, optional
        Where it was read, named by a :class:`ConfigError`.
    base : GeneratorConfig, optional
        The values the mapping overrides (paper defaults when None).
    prefix : str
        Prefix of the keys named in errors.

    Returns
    -------
    GeneratorConfig
    """
    cfg = base or GeneratorConfig()
    if data is None:
        return cfg
    src = str(source or "<config>")
    if not isinstance(data, dict):
        raise ConfigError(source, prefix.rstrip("."), "must be a mapping")
    s = settings_of(cfg)
    constraints = cfg.constraints
    for key, v in data.items():
        label = f"{prefix}{key}"
        if key == "constraints":
            if v is not None and not (isinstance(v, str) and v.strip()):
                raise ConfigError(src, label, f"must be a path or null, got {v!r}")
            constraints = v
        elif key in ("environment", "cycle"):
            s._set(key, s.check(key, v, src, label), src, 1)
        elif key == "build_filter":
            if not isinstance(v, dict):
                raise ConfigError(src, label, "must be a mapping")
            for k, x in v.items():
                if k in STAGE_KEYS:
                    continue
                if k not in RULE_KEYS:
                    raise ConfigError(src, f"{label}.{k}", f"unknown key; known keys: {sorted(RULE_KEYS + STAGE_KEYS)}")
                try:
                    s._set(f"build_filter.{k}", s.check(f"build_filter.{k}", x, src), src, 1)
                except SettingError as exc:
                    raise ConfigError(src, label, f"{k} {exc.problem}") from None
        elif f"generator.{key}" in s.options:
            s._set(f"generator.{key}", s.check(f"generator.{key}", v, src, label), src, 1)
        else:
            raise ConfigError(src, label, f"unknown key; known keys: {sorted(OPTIONS)}")
    return config_of(s, constraints)


def load_config(path: str | os.PathLike | None = None, data: dict | None = None,
                source: str | None = None) -> GeneratorConfig:
    """Generator config from a workflow config file (its ``generator:``
    section, the top-level ``environment`` and the ``build_filter:``
    thresholds), or from an already parsed mapping; a mapping of generator
    keys alone is accepted too.

    Parameters
    ----------
    path : str or path-like, optional
        A workflow config file.
    data : dict, optional
        An already parsed mapping, used when ``path`` is None.
    source : str, optional
        What errors name for ``data`` (default ``<config>``).

    Returns
    -------
    GeneratorConfig
        Paper defaults where neither gives a value.
    """
    s = settings_of()
    if path is not None:
        s.update_file(path)
    elif data is not None:
        s.update(data, source or "<config>")
    return config_of(s)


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


def applied_records(s: Settings) -> list[AppliedConstraint]:
    """The generator's view of the constraints :class:`Settings` applied.

    Parameters
    ----------
    s : Settings
        Settings after :meth:`Settings.apply_constraints`.

    Returns
    -------
    list of AppliedConstraint
        One per constraint, in file order; a key the generator does not read
        is ``not applied: not a generator key``.
    """
    out = []
    for r in s.constraints:
        status = r["status"]
        if status.startswith("not applied:") and not status.startswith(("not applied: disabled",
                                                                        "not applied: overridden")):
            status = "not applied: not a generator key"
        out.append(AppliedConstraint(r["id"], r["key"], r["value"], status,
                                     str(r.get("evidence") or "") if r["applied"] or status == "no change" else ""))
    return out


def apply_constraints(cfg: GeneratorConfig, path: str | os.PathLike) -> tuple[GeneratorConfig, list[AppliedConstraint]]:
    """Apply the enabled constraints whose key the generator reads from a
    ``constraints.yaml``: ``environment``, ``generator.<key>`` and the build
    filter's rule thresholds ``build_filter.<rule key>``; each reported
    ``applied`` or ``no change``, the others as not applied. A bad value
    raises :class:`SettingError` naming the file and the constraint.

    Parameters
    ----------
    cfg : GeneratorConfig
        The config the constraints apply to.
    path : str or path-like
        The ``constraints.yaml`` of the transfer stage.

    Returns
    -------
    config : GeneratorConfig
        ``cfg`` with the applied constraints.
    records : list of AppliedConstraint
        What each constraint did.
    """
    s = settings_of(cfg)
    s.apply_constraints(path)
    return config_of(s, cfg.constraints), applied_records(s)
