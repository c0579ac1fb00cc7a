"""Simulation environments: the physical constants of a run (thesis S3, S6;
docs/physics.md "Parameters the published runs actually used").

Two presets reproduce the two design passes of chapter 7:

``land``  pass 1: L = 0.01 m, E = 1e7 Pa, 5 Hz, g = -9.81 m/s^2, dt = 0.9 x
          recommended (4.5296e-4 s), 0.4 s settle + 3.0 s evaluation
          (883 + 6623 steps).
``water`` pass 2 (S6): L = 0.05 m, E = 5e6 Pa, 2 Hz, g = -0.1 m/s^2
          (buoyancy), quadratic drag on every exposed face (rho_fluid = 1000,
          Cd = 1.5), dt = 0.0032 s, 1 s settle + 10 s evaluation
          (312 + 3125 steps).

Environment files (YAML or JSON) name any subset of the keys below; the
rest come from ``base`` (a preset name, default ``water``). The key names are
those of the Voxelyze reference cases (``tests/data/voxelyze``), so
their ``*.env.json`` files load as they are.

=====================  =====================================================
key                    meaning (unit)
=====================  =====================================================
base                   preset the file starts from: land | water
voxel_size             nominal voxel edge L (m)
E                      Young's modulus (Pa)
density                rho (kg/m^3); 1e6 in the published runs
poisson                Poisson's ratio nu; 0 in the published physics
mu_static, mu_kinetic  Coulomb friction with the floor
zeta_internal          bond damping ratio (1 = critical)
zeta_global            global (ground) damping ratio
zeta_collision         floor and self-collision damping ratio
freq                   actuation frequency (Hz)
edge_amplitude         linear edge-length amplitude (0.144714 = +-14.47 %)
gravity                m/s^2, negative = down
floor                  floor plane on/off
collisions             self-collision on/off
dt                     fixed time step (s); null = dt_frac x recommended.
                       A file that changes dt_frac, voxel_size, E, density
                       or poisson without giving dt gets dt = null. A dt
                       above the recommended stable step is refused (below)
dt_frac                fraction of the recommended stable step
allow_unstable_dt      true: accept a dt above the stable step anyway, with
                       a warning on every load (default false)
settle_time            seconds under gravity before evaluation
eval_time              seconds of evaluation
actuation_from_t0      true: actuate during settling too (reference cases);
                       false (default): actuation switches on after settling
drag.enabled           per-face quadratic drag on/off
drag.rho_fluid         fluid density (kg/m^3)
drag.cd                drag coefficient
contact_sample_rate    Hz at which floor contact is sampled (100, S6)
=====================  =====================================================

The stable step (Voxelyze's ``recommendedTimeStep``, thesis S3) is
``1 / (2 pi sqrt(k_ax / m))``. Above it the explicit integrator does not
always blow up: it can stay bounded, so the run reports ``stable: true``,
while the displacement is simply wrong (``examples/designs/bar422-wave``
in water moves 0.205 m at dt = 0.0032 s but 0.081 m at dt = 0.005 s, 1.4 x
the stable step, and still reports ``stable: true``). An explicit ``dt`` larger than
the stable step is therefore an error naming the key, the step and the
limit; ``allow_unstable_dt: true`` is the deliberate override (a warning is
logged each time such an environment is built).
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from pipeline.errors import InputError, reraised_as

EDGE_AMPLITUDE = 0.144714242553  # +-14.47 % edge length = +50 % peak volume


class EnvironmentError_(InputError):
    """A bad environment value or file; names the file and the key."""

    noun, default_source = "key", "<environment>"


@dataclass(frozen=True)
class Drag:
    enabled: bool = False
    rho_fluid: float = 1000.0
    cd: float = 1.5

    @property
    def coefficient(self) -> float:
        """C = 1/2 rho_fluid Cd (750 for water, docs/physics.md 2.11)."""
        return 0.5 * self.rho_fluid * self.cd


@dataclass(frozen=True)
class Environment:
    """Every physical constant of a simulation (docs/physics.md; thesis S3, S6)."""

    name: str = "water"
    voxel_size: float = 0.05
    E: float = 5e6
    density: float = 1e6
    poisson: float = 0.0
    mu_static: float = 1.0
    mu_kinetic: float = 0.5
    zeta_internal: float = 1.0
    zeta_global: float = 0.01
    zeta_collision: float = 0.8
    freq: float = 2.0
    edge_amplitude: float = EDGE_AMPLITUDE
    gravity: float = -0.1
    floor: bool = True
    collisions: bool = True
    dt: float | None = 0.0032
    dt_frac: float = 0.9
    settle_time: float = 1.0
    eval_time: float = 10.0
    actuation_from_t0: bool = False
    drag: Drag = field(default_factory=lambda: Drag(enabled=True))
    contact_sample_rate: float = 100.0
    allow_unstable_dt: bool = False

    # -- derived constants (docs/physics.md 1, 2.1, 2.7) -----------------------
    @property
    def mass(self) -> float:
        return self.density * self.voxel_size ** 3

    @property
    def inertia(self) -> float:
        return self.mass * self.voxel_size ** 2 / 6.0

    @property
    def recommended_dt(self) -> float:
        """1 / (2 pi sqrt(k_ax / m)) with k_ax = E L (nu = 0) or E_hat L."""
        k = self.E * self.voxel_size
        if self.poisson:
            nu = self.poisson
            k = self.E / ((1 - 2 * nu) * (1 + nu)) * self.voxel_size
        return 1.0 / (2.0 * math.pi * math.sqrt(k / self.mass))

    @property
    def time_step(self) -> float:
        return float(self.dt) if self.dt else self.dt_frac * self.recommended_dt

    @property
    def settle_steps(self) -> int:
        return int(round(self.settle_time / self.time_step))

    @property
    def eval_steps(self) -> int:
        return int(round(self.eval_time / self.time_step))

    def with_(self, **changes: Any) -> "Environment":
        if "drag" in changes and isinstance(changes["drag"], dict):
            changes["drag"] = replace(self.drag, **changes["drag"])
        env = replace(self, **changes)
        env.validate()
        return env

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def _check_dt(self, source: str | None) -> None:
        """An explicit dt above the stable step: refused, or with
        ``allow_unstable_dt`` accepted with a warning (module docstring)."""
        if self.dt is None or self.dt <= self.recommended_dt * (1.0 + 1e-12):
            return
        limit = (f"dt = {self.dt:g} s is above the stable step {self.recommended_dt:.6g} s of this "
                 f"environment (voxel_size {self.voxel_size:g} m, E {self.E:g} Pa, density {self.density:g}, "
                 f"poisson {self.poisson:g}; {self.dt / self.recommended_dt:.2f} x)")
        if not self.allow_unstable_dt:
            raise EnvironmentError_(source, "dt", f"{limit}: the physics would be wrong even where the run looks "
                                                  f"stable. Use dt <= {self.recommended_dt:.6g}, dt: null "
                                                  f"(dt_frac x the stable step), or allow_unstable_dt: true")
        logging.getLogger("xenoloop.sim").warning("%s: %s; running anyway (allow_unstable_dt: true): "
                                                  "displacements are not trustworthy", source or self.name, limit)

    def validate(self, source: str | None = None) -> None:
        positive = ("voxel_size", "E", "density", "freq", "dt_frac", "contact_sample_rate")
        for k in positive:
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise EnvironmentError_(source, k, f"must be a positive number, got {v!r}")
        nonneg = ("mu_static", "mu_kinetic", "zeta_internal", "zeta_global", "zeta_collision",
                  "settle_time", "eval_time", "edge_amplitude")
        for k in nonneg:
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise EnvironmentError_(source, k, f"must be a number >= 0, got {v!r}")
        if not (-1.0 < self.poisson < 0.5):
            raise EnvironmentError_(source, "poisson", f"must lie in (-1, 0.5), got {self.poisson!r}")
        if self.edge_amplitude >= 0.5:
            raise EnvironmentError_(source, "edge_amplitude", "must be < 0.5 (edge would invert)")
        if self.dt is not None and not (math.isfinite(self.dt) and self.dt > 0):
            raise EnvironmentError_(source, "dt", f"must be a positive number or null, got {self.dt!r}")
        if self.dt_frac > 1.0:
            raise EnvironmentError_(source, "dt_frac", f"must be <= 1 for stability, got {self.dt_frac!r}")
        self._check_dt(source)
        if not math.isfinite(self.gravity):
            raise EnvironmentError_(source, "gravity", "must be finite")
        if self.drag.rho_fluid < 0 or self.drag.cd < 0:
            raise EnvironmentError_(source, "drag", "rho_fluid and cd must be >= 0")


LAND = Environment(name="land", voxel_size=0.01, E=1e7, freq=5.0, gravity=-9.81, dt=None,
                   settle_time=0.4, eval_time=3.0, drag=Drag(enabled=False))
WATER = Environment(name="water")
PRESETS: dict[str, Environment] = {"land": LAND, "water": WATER}


def _coerce(key: str, value: Any, default: Any, src: str | None) -> Any:
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise EnvironmentError_(src, key, f"must be true or false, got {value!r}")
        return value
    if key == "dt":
        if value is None:
            return None
    if key == "name":
        return str(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise EnvironmentError_(src, key, f"must be a number, got {value!r}")
    return float(value)


def environment_from_dict(data: dict[str, Any], source: str | None = None,
                          base: str | Environment | None = None) -> Environment:
    """Build an environment from a mapping of documented keys (see module
    docstring); unknown keys are an error naming the key.

    Parameters
    ----------
    data : dict
        Environment keys (a ``base`` key picks the preset to start from);
        keys starting with ``_`` and ``note``/``notes``/``description`` are
        ignored.
    source : str or None
        File the mapping came from, named in errors; its stem becomes the
        environment's ``name``.
    base : str or Environment or None
        Start from this preset or environment instead of ``data["base"]``
        (default ``water``).

    Returns
    -------
    Environment
        Validated; a file that changes the stable step (``dt_frac``,
        ``voxel_size``, ``E``, ``density``, ``poisson``) without giving
        ``dt`` gets ``dt = None`` (``dt_frac`` x recommended).

    Raises
    ------
    EnvironmentError_
        Unknown key, wrong type, out-of-range value or a dt above the
        stable step, naming the source and the key.
    """
    if not isinstance(data, dict):
        raise EnvironmentError_(source, "<root>", "must be a mapping")
    data = dict(data)
    b = data.pop("base", None) if base is None else base
    if isinstance(b, Environment):
        env = b
    else:
        bname = b or "water"
        if bname not in PRESETS:
            raise EnvironmentError_(source, "base", f"unknown preset {bname!r} (land, water)")
        env = PRESETS[bname]
    known = {f.name: f for f in fields(Environment)}
    changes: dict[str, Any] = {}
    for k, v in data.items():
        if k.startswith("_") or k in ("note", "notes", "description"):
            continue
        if k not in known:
            raise EnvironmentError_(source, k, f"unknown key (known: {', '.join(sorted(known))})")
        if k == "drag":
            if isinstance(v, bool):
                changes["drag"] = replace(env.drag, enabled=v)
                continue
            if not isinstance(v, dict):
                raise EnvironmentError_(source, "drag", "must be a mapping or true/false")
            dk = {}
            for kk, vv in v.items():
                if kk not in ("enabled", "rho_fluid", "cd"):
                    raise EnvironmentError_(source, f"drag.{kk}", "unknown key (enabled, rho_fluid, cd)")
                dk[kk] = _coerce(f"drag.{kk}", vv, getattr(env.drag, kk), source)
            changes["drag"] = replace(env.drag, **dk)
            continue
        if v is None and k in ("settle_time", "eval_time"):
            continue  # reference files leave these open: keep the preset's
        changes[k] = _coerce(k, v, getattr(env, k), source)
    # a fixed dt inherited from the base preset is meaningless once the stable
    # step changes: fall back to dt_frac x recommended unless dt is given
    if "dt" not in data and any(k in data for k in ("dt_frac", "voxel_size", "E", "density", "poisson")):
        changes["dt"] = None
    if "name" not in changes and source:
        changes["name"] = Path(source).stem
    env = replace(env, **changes)
    env.validate(source)
    return env


def load_environment(spec: str | os.PathLike | Environment | None = None, **overrides: Any) -> Environment:
    """``land``, ``water``, a YAML/JSON file path, or an Environment; keyword
    overrides are applied last (and validated).

    Parameters
    ----------
    spec : str, os.PathLike, Environment or None
        A preset name (``land``, ``water``), a ``.yaml``/``.yml``/``.json``
        environment file, or an Environment; None is ``water``.
    **overrides
        Environment fields to replace (``drag`` may be a partial mapping).

    Returns
    -------
    Environment

    Raises
    ------
    EnvironmentError_
        A missing or unreadable file, bad syntax or a bad value, naming the
        file and the key.

    Examples
    --------
    >>> from pipeline.sim import load_environment
    >>> load_environment("water").time_step
    0.0032
    >>> load_environment("land", eval_time=1.0).eval_steps
    2208
    """
    if spec is None:
        env = WATER
    elif isinstance(spec, Environment):
        env = spec
    elif str(spec) in PRESETS:
        env = PRESETS[str(spec)]
    else:
        from pipeline.io import load_json, load_yaml

        p = Path(spec)
        with reraised_as(EnvironmentError_):   # missing, unreadable, not UTF-8, bad syntax
            data = (load_yaml(p) if p.suffix.lower() in (".yaml", ".yml") else load_json(p)) or {}
        env = environment_from_dict(data, source=str(p))
    if overrides:
        env = env.with_(**overrides)
    return env
