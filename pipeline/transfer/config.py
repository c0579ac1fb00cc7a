"""The transferability filter's settings: the ``transfer:`` section of the
workflow config (thesis S9.1; paper values noted beside each field)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

from pipeline.angles import parse_angle as _number  # a number, or radians as 0.4pi / pi/2
from pipeline.imaging.structure import PoseGrid
from pipeline.lattice import BODY_LENGTH_UM, voxel_um


@dataclass(frozen=True)
class TransferConfig:
    """The ``transfer:`` section of config/config.yaml (paper values noted)."""

    runs: int = 25                    # S9.1: 25 noisy evaluations per orientation
    seconds: float = 60.0             # S9.1: 18750 steps = 60 s
    settle: float | None = None       # null: the environment's (1 s = 312 steps)
    sigma: float = 0.4 * math.pi      # S9.1 phase noise s.d. (rad)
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
        cfg = dict(cfg or {})
        sec = dict(cfg.get("transfer") or {})
        names = {f.name for f in fields(cls)}
        bad = sorted(set(sec) - names)
        if bad:
            raise ValueError(f"{source}: key 'transfer.{bad[0]}': unknown (known: {', '.join(sorted(names))})")
        kw: dict[str, Any] = {}
        for f in fields(cls):
            if f.name not in sec or sec[f.name] is None:
                continue
            v = sec[f.name]
            try:
                if f.name in ("runs", "seed"):
                    v = int(v)
                elif f.name in ("seconds", "settle", "sigma", "smooth_sigma_s", "record_hz", "threshold",
                                "body_length_um"):
                    v = _number(v)
                elif f.name in ("use_colour", "score_all_candidates", "overlays", "from_build_filter"):
                    if isinstance(v, str) and v.strip().lower() in ("true", "false"):
                        v = v.strip().lower() == "true"   # as `snakemake --config` passes it
                    if not isinstance(v, bool):
                        raise ValueError(f"must be true or false, got {v!r}")
                elif f.name == "pose_grid":
                    PoseGrid.from_dict(v)
                elif f.name == "invert_axis" and v not in ("x", "y"):
                    raise ValueError(f"must be x or y, got {v!r}")
                elif f.name == "designs" and not isinstance(v, list):
                    raise ValueError("must be a list of paths")
            except (TypeError, ValueError) as exc:
                raise ValueError(f"{source}: key 'transfer.{f.name}': {exc}") from None
            kw[f.name] = v
        if "body_length_um" not in kw:
            kw["body_length_um"] = float((cfg.get("build_filter") or {}).get("body_length_um", BODY_LENGTH_UM))
        if "environment" not in kw:
            kw["environment"] = str(cfg.get("environment", "water"))
        return cls(**kw)

    @property
    def voxel_um(self) -> float:
        return voxel_um(self.body_length_um)
