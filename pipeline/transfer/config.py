"""The transferability filter's settings: the ``transfer:`` section of the
workflow config (thesis S9.1; paper values noted beside each field), its
options (defaults from :class:`TransferConfig`, each key checked once) and
the settings the stage reads besides its section (docs/settings.md)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from pipeline.angles import PHASE_NOISE_SIGMA
from pipeline.imaging.structure import PoseGrid
from pipeline.lattice import voxel_um
from pipeline.settings import (ENVIRONMENT, Problem, Settings, angle, boolean, choice, integer, number,
                               options_from, text)


@dataclass(frozen=True)
class TransferConfig:
    """The ``transfer:`` section of config/config.yaml (paper values noted)."""

    runs: int = 25                    # S9.1: 25 noisy evaluations per orientation
    seconds: float = 60.0             # S9.1: 18750 steps = 60 s
    settle: float | None = None       # null: the environment's (1 s = 312 steps)
    sigma: float = PHASE_NOISE_SIGMA  # S9.1 phase noise s.d. (rad)
    seed: int = 0                     # noise seed of the silico runs
    smooth_sigma_s: float = 30.0      # S9.1 Gaussian smoothing of lab tracks (s)
    invert_axis: str = "x"            # 180 deg about the transverse plane
    record_hz: float = 2.0            # silico trajectory sampling for the plot
    threshold: float = 10.0           # S9.1 autocrop threshold (/255)
    use_colour: bool = True           # channel convention constrains label matching
    score_all_candidates: bool = True # rank every known design for every picture
    pose_grid: dict | str = field(default_factory=dict)   # preset (all-rotations | paper) and/or
                                                          # elevation, azimuth, rotation [lo, hi], step, mirror
    body_length_um: float | None = None   # null: build_filter.body_length_um (850)
    environment: str | None = None    # null: the top-level environment
    overlays: bool = True
    lab_dir: str = "lab_data"         # used by the Snakemake rules
    designs: list = field(default_factory=list)   # extra design paths (Snakemake rules)
    from_build_filter: bool = True    # Snakemake rules: search the build filter's selection too

    @classmethod
    def from_config(cls, cfg: dict | None, source: str = "config") -> "TransferConfig":
        """From a whole config mapping (every key the stage reads checked once,
        by :func:`transfer_settings`' options)."""
        s = transfer_settings()
        s.update(dict(cfg or {}), source)
        return cls.from_settings(s)

    @classmethod
    def from_settings(cls, s: Settings) -> "TransferConfig":
        kw = s.section_values("transfer")
        if kw["body_length_um"] is None:
            kw["body_length_um"] = s.values["build_filter.body_length_um"]
        if kw["environment"] is None:
            kw["environment"] = s.values["environment"]
        return cls(**kw)

    @property
    def voxel_um(self) -> float:
        return voxel_um(self.body_length_um)


def _pose_grid(v: Any) -> Any:
    try:
        PoseGrid.from_dict(v)
    except (TypeError, ValueError) as exc:
        raise Problem(str(exc)) from None
    return v


def _paths(v: Any) -> list:
    if not (isinstance(v, list) and all(isinstance(x, str) for x in v)):
        raise Problem(f"must be a list of paths, got {v!r}")
    return v


#: the transfer section's options (defaults: TransferConfig)
OPTIONS = options_from(TransferConfig, {
    "runs": integer(0), "seconds": number(0, lo_open=True), "settle": number(0, optional=True),
    "sigma": angle(), "seed": integer(0), "smooth_sigma_s": number(0, lo_open=True),
    "invert_axis": choice("x", "y"), "record_hz": number(0, lo_open=True), "threshold": number(0, 255),
    "use_colour": boolean(), "score_all_candidates": boolean(), "pose_grid": _pose_grid,
    "body_length_um": number(0, lo_open=True, optional=True), "environment": text(optional=True),
    "overlays": boolean(), "lab_dir": text(), "designs": _paths, "from_build_filter": boolean(),
})


def transfer_settings() -> Settings:
    """The transfer stage reads its section, the top-level environment and
    the generator, build filter and protocol sections (the feedback rules
    compare their values; next_cycle.yaml previews them), each key checked
    by the option of the stage that owns it."""
    from pipeline.evolve.config import OPTIONS as GENERATOR
    from pipeline.filters.settings import SHARED as BUILD_FILTER
    from pipeline.protocol.settings import SHARED as PROTOCOL

    return Settings("transfer", OPTIONS, {**ENVIRONMENT, **BUILD_FILTER, **PROTOCOL,
                                          **{f"generator.{k}": o for k, o in GENERATOR.items()}})
