"""In-silico behaviour of a design under actuation noise (thesis S9.1).

"The design was evaluated 25 times ... by adding to each of the original
phase-offsets a value drawn from a normal distribution with mean zero and
standard deviation 0.4 pi", each run 312 settle + 18750 evaluation steps
(60 s). The inverted design is the design rotated 180 degrees about its
transverse plane (Fig. 7.4D): body and phase rotated together with
:func:`pipeline.lattice.rotate_grid` (about the x axis by default, so
dorsal and ventral swap). Run i upright and run i inverted share the same
per-cell noise (it travels with the cell), which pairs them for the
signed-rank test.

A run that goes unstable keeps ``stable: false`` (its displacement is
recorded as 0 but means "unknown"); the statistics leave it out
(``pipeline.behaviour.stats.pair_silico``).

Positions are turned into micrometres with the voxel's real size
(``voxel_um``: 1 voxel = 1/8 of the ~850 um body, S7.2;
:data:`pipeline.lattice.VOXEL_UM`) over the
simulator's voxel size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pipeline.design import CONTRACTILE, Design
from pipeline.lattice import VOXEL_UM, rotate_grid
from pipeline.angles import PHASE_NOISE_SIGMA

INVERT_AXES = {"x": np.diag([1, -1, -1]), "y": np.diag([-1, 1, -1])}


def inverted(design: Design, axis: str = "x") -> Design:
    """The design rotated 180 deg about its transverse plane (S9.1)."""
    if axis not in INVERT_AXES:
        raise ValueError(f"invert axis must be one of {sorted(INVERT_AXES)}, got {axis!r}")
    R = INVERT_AXES[axis]
    return design.with_body(rotate_grid(design.body, R), phase=rotate_grid(design.phase, R),
                            id=f"{design.id}-inverted")


def noisy_copies(design: Design, runs: int, sigma: float, seed: int, invert_axis: str | None = None
                 ) -> list[Design]:
    """``runs`` copies with N(0, sigma^2) added to every contractile cell's
    phase; seeds (seed, i) so run i is reproducible on its own. With
    ``invert_axis`` the noisy copies are then inverted."""
    out = []
    for i in range(runs):
        rng = np.random.default_rng([int(seed), i])
        noise = rng.normal(0.0, sigma, design.phase.shape)
        phase = np.where(design.body == CONTRACTILE, design.phase + noise, design.phase)
        d = design.with_phase(phase, id=f"{design.id}-n{i}")
        if invert_axis:
            R = INVERT_AXES[invert_axis]
            d = d.with_body(rotate_grid(d.body, R), phase=rotate_grid(d.phase, R), id=f"{d.id}-inverted")
        out.append(d)
    return out


@dataclass
class SilicoRun:
    run: int
    orientation: str
    displacement_um: float
    dx_um: float
    dy_um: float
    heading_deg: float
    contact_fraction: float
    stable: bool
    xy_um: np.ndarray = field(repr=False)   # (T, 2) com from the end of settling


@dataclass
class SilicoBehaviour:
    design_id: str
    runs: list[SilicoRun]
    seconds: float
    sigma: float
    seed: int
    um_per_m: float

    def of(self, orientation: str) -> list[SilicoRun]:
        return [r for r in self.runs if r.orientation == orientation]

    def to_dict(self) -> dict:
        return {"design": self.design_id, "seconds": self.seconds, "sigma": self.sigma,
                "seed": self.seed, "um_per_m": self.um_per_m,
                "runs": [{"run": r.run, "orientation": r.orientation,
                          "displacement_um": r.displacement_um, "dx_um": r.dx_um, "dy_um": r.dy_um,
                          "heading_deg": r.heading_deg, "contact_fraction": r.contact_fraction,
                          "stable": r.stable, "xy_um": np.round(r.xy_um, 3).tolist()} for r in self.runs]}

    @classmethod
    def from_dict(cls, d: dict) -> "SilicoBehaviour":
        runs = [SilicoRun(run=int(r["run"]), orientation=r["orientation"],
                          displacement_um=float(r["displacement_um"]), dx_um=float(r["dx_um"]),
                          dy_um=float(r["dy_um"]), heading_deg=float(r["heading_deg"]),
                          contact_fraction=float(r["contact_fraction"]), stable=bool(r["stable"]),
                          xy_um=np.asarray(r["xy_um"], float).reshape(-1, 2)) for r in d["runs"]]
        return cls(d["design"], runs, float(d["seconds"]), float(d["sigma"]), int(d["seed"]),
                   float(d["um_per_m"]))


def simulate_behaviour(design: Design, *, env="water", runs: int = 25, seconds: float = 60.0,
                       settle: float | None = None, sigma: float = PHASE_NOISE_SIGMA, seed: int = 0,
                       voxel_um: float = VOXEL_UM, invert_axis: str = "x",
                       record_hz: float = 2.0) -> SilicoBehaviour:
    """25 noisy runs upright and 25 inverted, batched in one simulator call."""
    from pipeline.sim import load_environment, simulate

    env = load_environment(env) if not hasattr(env, "voxel_size") else env
    up = noisy_copies(design, runs, sigma, seed)
    down = noisy_copies(design, runs, sigma, seed, invert_axis=invert_axis)
    res = simulate(up + down, env, seconds=seconds, settle=settle, record=record_hz)
    um_per_m = voxel_um / env.voxel_size
    out = []
    for k, r in enumerate(res):
        orient = "upright" if k < runs else "inverted"
        dx, dy = (float(v) * um_per_m for v in r.displacement_xy)
        if r.trajectory is not None:
            com = np.asarray(r.trajectory.com)[:, :2]
            t = np.asarray(r.trajectory.t)
            i0 = int(np.searchsorted(t, r.settle_steps * r.dt - 1e-9))
            com = com[min(i0, len(com) - 1):]
            xy = (com - com[0]) * um_per_m
        else:
            xy = np.array([[0.0, 0.0], [dx, dy]])
        if not r.stable:
            dx = dy = 0.0
        out.append(SilicoRun(run=k % runs, orientation=orient, displacement_um=math.hypot(dx, dy),
                             dx_um=dx, dy_um=dy, heading_deg=math.degrees(math.atan2(dy, dx)),
                             contact_fraction=float(r.contact_fraction), stable=bool(r.stable), xy_um=xy))
    return SilicoBehaviour(design.id, out, float(seconds), float(sigma), int(seed), float(um_per_m))
