"""What one simulated design gives the stages (thesis S5.2, S6): the
result and trajectory types, in a leaf module that the backends and the
API import."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Trajectory:
    t: np.ndarray      # (T,)
    com: np.ndarray    # (T, 3)
    pos: np.ndarray    # (T, N, 3)

    def save(self, path) -> None:
        from pipeline.io import atomic_path
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez_compressed(tmp, t=self.t, com=self.com, pos=self.pos.astype(np.float32))


@dataclass
class SimResult:
    id: str
    displacement: float
    displacement_xy: tuple[float, float]
    com_initial: tuple[float, float, float]
    com_start: tuple[float, float, float]
    com_end: tuple[float, float, float]
    contact_fraction: float
    steps: int
    settle_steps: int
    dt: float
    stable: bool
    n_voxels: int
    error: str | None = None
    trajectory: Trajectory | None = field(default=None, repr=False)
    backend: str = "numpy"      # which simulator backend ran it

    def to_dict(self) -> dict:
        d = {
            "id": self.id,
            "displacement": self.displacement,
            "displacement_xy": list(self.displacement_xy),
            "com_initial": list(self.com_initial),
            "com_start": list(self.com_start),
            "com_end": list(self.com_end),
            "contact_fraction": self.contact_fraction,
            "steps": self.steps,
            "settle_steps": self.settle_steps,
            "dt": self.dt,
            "stable": self.stable,
            "n_voxels": self.n_voxels,
            "backend": self.backend,
        }
        if self.error:
            d["error"] = self.error
        return d
