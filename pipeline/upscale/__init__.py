"""Scaling designs up (thesis S4.1, S11, Figs. 7.2H and S18).

"Because the genetic encoding is scale-free, evolved designs can be scaled
to a higher resolution in silico while preserving geometry, but not
necessarily behavior" (Fig. S18). This module re-expresses a design on a
K-times finer lattice *of the same physical size* and says what changed:

* **geometry** (:func:`upscale`): a design with a CPPN genome (extra field
  ``genome``) is re-sampled on the finer lattice (``cppn.lattice_inputs``
  with ``upscale = K``: the centres of the K^3 sub-cells of every coarse
  cell); its phase offsets are sampled the same way as at K = 1 -- in
  ``random`` phase mode every sub-cell keeps its coarse cell's offset, in
  ``cppn`` mode the phase CPPN is sampled at the sub-cell centres. A design
  without a genome is subdivided: every voxel becomes K^3 voxels of its
  tissue and phase (:func:`subdivide`). K = 1 returns the design as it is.
* **physics** (:func:`scaled_environment`): voxel edge L/K, every material
  constant per volume or area unchanged (E in Pa, density in kg/m^3,
  friction, damping ratios, drag per exposed face area, gravity,
  actuation amplitude and frequency), so a voxel's mass falls by K^3. The
  stable time step of the explicit integrator scales with L (``1 / (2 pi
  sqrt(E L / (rho L^3)))``), so dt becomes dt/K: the same fraction of the
  stable step; K times as many steps per simulated second.
  Damping in the model is a ratio per voxel (zeta: a fraction of each
  voxel's or bond's critical damping 2 sqrt(m k), m ~ L^3, k ~ L), so it
  is not a constant per volume: with the ratios unchanged the global
  (ground) damping of a body grows K-fold and its bond damping falls
  K-fold. ``damping="per-volume"`` (the default) keeps the global damping
  per volume by zeta_global / K; the bond damping stays critical per bond
  (zeta_internal = 1), since an explicit integrator diverges when it is
  raised above 1 (tried: K = 2 and 3 both go unstable), so that part of the
  model remains resolution-dependent. ``damping="per-voxel"`` keeps both
  ratios.
* **behaviour and cost** (:func:`compare_resolutions`): each resolution
  simulated alone, with displacement, heading, floor-contact fraction and
  wall time per step. The cost per step grows with the voxel count n = K^3
  n_1 (and collisions with the surface voxels s, O(n + s^2), S11), and
  there are K times more steps: roughly K^4 per simulated second.

The simulator puts the centre of voxel (0, 0, 0) at the origin and the
floor under the bottom voxels, so the finer body sits (K - 1)/2 fine voxels
further along every axis: the same body translated, which changes no
displacement.

An upscaled design file records ``extra.upscale = K`` and
``extra.voxel_size`` (m); simulate it elsewhere with an environment whose
``voxel_size`` is that value, or it is simulated as a K-times larger body.

Beside this module (the rescaling and the comparison):
:mod:`~pipeline.upscale.outputs` (one design's folder of upscaled designs,
resolution table and summary), :mod:`~pipeline.upscale.figure` (Fig. S18)
and :mod:`~pipeline.upscale.filter` (the S11 upscaling filter: which designs,
and rank preservation across K).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Callable, Sequence

import numpy as np

from pipeline.design import Design
from pipeline.lattice import exposed_faces
from pipeline.sim import Environment, simulate

#: Fig. S18 compares the evolved resolution with finer ones; K = 1, 2, 3 here
DEFAULT_FACTORS = (1, 2, 3)
#: how damping ratios follow the voxel size (module docstring)
DAMPING_MODES = ("per-volume", "per-voxel")
DEFAULT_DAMPING = "per-volume"


def _check_factor(k: int) -> int:
    if isinstance(k, bool) or int(k) != k or int(k) < 1:
        raise ValueError(f"upscale factor must be a positive integer, got {k!r}")
    return int(k)


def subdivide(design: Design, k: int, id: str | None = None) -> Design:
    """Every voxel split into k^3 voxels of its tissue and phase."""
    k = _check_factor(k)
    body, phase = design.body, design.phase
    for ax in range(3):
        body = np.repeat(body, k, axis=ax)
        phase = np.repeat(phase, k, axis=ax)
    out = design.with_body(body, phase, id=id or f"{design.id}-x{k}")
    out.fixed = [(x * k + i, y * k + j, z * k + l) for (x, y, z) in design.fixed
                 for i in range(k) for j in range(k) for l in range(k)]
    return out


def upscale(design: Design, k: int, voxel_size: float | None = None, id: str | None = None) -> Design:
    """The design on a k-times finer lattice of the same physical size
    (module docstring): re-expressed from its genome, else subdivided.
    ``voxel_size`` (the coarse L, m) is recorded as ``extra.voxel_size`` =
    L/k when given."""
    k = _check_factor(k)
    if k == 1:
        out = design.with_body(design.body, design.phase, id=design.id)
        method = "identity"
    elif "genome" in design.extra:
        from pipeline.encoding.genotype import upscale_design

        out = upscale_design(design, k, id=id or f"{design.id}-x{k}")
        method = "genome"
    else:
        out = subdivide(design, k, id=id)
        method = "subdivided"
    if k != 1:
        out.extra["upscale"] = k
        out.extra["upscale_method"] = method
        if voxel_size is not None:
            out.extra["voxel_size"] = float(voxel_size) / k
    return out


def scaled_environment(env: Environment, k: int, damping: str = DEFAULT_DAMPING) -> Environment:
    """``env`` with voxel edge L/k and dt/k, all constants per volume and
    area unchanged, global damping per ``damping`` (module docstring). k = 1
    returns ``env`` itself."""
    k = _check_factor(k)
    if damping not in DAMPING_MODES:
        raise ValueError(f"damping must be one of {DAMPING_MODES}, got {damping!r}")
    if k == 1:
        return env
    zg = env.zeta_global / k if damping == "per-volume" else env.zeta_global
    return env.with_(voxel_size=env.voxel_size / k, dt=env.time_step / k, zeta_global=zg, name=f"{env.name}-x{k}")


def surface_voxels(body: np.ndarray) -> int:
    """Voxels with at least one exposed face: the s of O(n + s^2) (S11)."""
    return int(exposed_faces(np.asarray(body) > 0).any(axis=-1).sum())


@dataclass(frozen=True)
class ResolutionRow:
    """One line of the S18 table."""

    factor: int
    lattice: str
    method: str
    voxel_size_m: float
    zeta_global: float
    n_voxels: int
    n_surface: int
    volume_m3: float
    dt_s: float
    steps: int
    displacement_m: float
    displacement_body_lengths: float
    direction_deg: float
    direction_change_deg: float
    contact_fraction: float
    stable: bool
    wall_s: float
    ms_per_step: float
    voxel_steps_per_s: float

    def to_dict(self) -> dict:
        return asdict(self)


def body_length(design: Design, voxel_size: float) -> float:
    """Largest planar extent of the body (m): the "body length" of
    displacements in body lengths."""
    idx = np.argwhere(design.body > 0)
    if not len(idx):
        return 0.0
    ext = idx.max(0) - idx.min(0) + 1
    return float(max(ext[0], ext[1]) * voxel_size)


def _angle_diff(a: float, b: float) -> float:
    return float((a - b + 180.0) % 360.0 - 180.0)


def compare_resolutions(design: Design, env: Environment, factors: Sequence[int] = DEFAULT_FACTORS,
                        seconds: float | None = None, settle: float | None = None,
                        simulate_fn: Callable = simulate, warm_up: bool = True, damping: str = DEFAULT_DAMPING
                        ) -> tuple[list[Design], list[ResolutionRow]]:
    """Upscale ``design`` by every factor and simulate each alone in the
    scaled environment; returns the designs and one row per factor (K = 1
    is always included, first, as the reference)."""
    ks = sorted({1, *(_check_factor(k) for k in factors)})
    designs = [upscale(design, k, voxel_size=env.voxel_size) for k in ks]
    if warm_up:   # compile / warm caches outside the timed runs
        simulate_fn([design], env, seconds=min(0.05, env.eval_time), settle=0.0)
    rows: list[ResolutionRow] = []
    ref_dir = None
    for k, d in zip(ks, designs):
        e = scaled_environment(env, k, damping)
        t = time.perf_counter()
        (r,) = simulate_fn([d], e, seconds=seconds, settle=settle)
        wall = time.perf_counter() - t
        dx, dy = (float(v) for v in r.displacement_xy)
        direction = math.degrees(math.atan2(dy, dx))
        ref_dir = direction if ref_dir is None else ref_dir
        steps = int(r.steps)              # settle + evaluation
        L = e.voxel_size
        bl = body_length(d, L)
        rows.append(ResolutionRow(
            factor=k, lattice="x".join(map(str, d.shape)), method=d.extra.get("upscale_method", "identity"),
            voxel_size_m=L, zeta_global=e.zeta_global, n_voxels=d.n_voxels, n_surface=surface_voxels(d.body),
            volume_m3=d.n_voxels * L ** 3,
            dt_s=float(r.dt), steps=steps, displacement_m=float(r.displacement),
            displacement_body_lengths=float(r.displacement) / bl if bl else 0.0,
            direction_deg=direction, direction_change_deg=_angle_diff(direction, ref_dir),
            contact_fraction=float(r.contact_fraction), stable=bool(r.stable), wall_s=wall,
            ms_per_step=1e3 * wall / max(steps, 1),
            voxel_steps_per_s=d.n_voxels * steps / wall if wall > 0 else float("nan")))
    return designs, rows


__all__ = ["DEFAULT_FACTORS", "DAMPING_MODES", "DEFAULT_DAMPING", "subdivide", "upscale", "scaled_environment",
           "surface_voxels", "ResolutionRow", "compare_resolutions", "body_length"]


def rank_preservation(displacement: dict[str, dict[int, float]]) -> dict[int, float | None]:
    """Spearman's rho between the designs' ranks at K = 1 and at each finer
    K (thesis S11: a low-resolution population can stand in for a
    high-resolution one only if it ranks designs the same way). None where
    fewer than three designs were simulated at both resolutions, or where
    one resolution ranks them all alike (rho is undefined)."""
    from scipy.stats import spearmanr

    ks = sorted({k for row in displacement.values() for k in row} - {1})
    out: dict[int, float | None] = {}
    for k in ks:
        pairs = [(row[1], row[k]) for row in displacement.values() if 1 in row and k in row]
        if len(pairs) < 3:
            out[k] = None
            continue
        a, b = zip(*pairs)
        if len(set(a)) < 2 or len(set(b)) < 2:
            out[k] = None
            continue
        out[k] = float(spearmanr(a, b).statistic)
    return out


# -- the upscale: section (thesis S11, Fig. S18) --------------------------------
@dataclass(frozen=True)
class UpscaleSection:
    """The upscaling filter's keys (``stages/upscale.py``)."""

    top: int = 0                       # the N best-ranked designs passing B1-B3; the workflow: 0 = off;
                                       #   the command without --top: every design given
    factors: tuple[int, ...] = tuple(k for k in DEFAULT_FACTORS if k > 1)   # K; K = 1 is always the reference
    seconds: float | None = None       # evaluation time (s) at every K; null = the environment's (10 s)


def _options():
    from pipeline.settings import int_list, integer, number, options_from

    return options_from(UpscaleSection, {
        "top": (integer(0), "--top"),
        "factors": (int_list(1), "--factor"),
        "seconds": (number(0, lo_open=True, optional=True), "--seconds"),
    })


OPTIONS = _options()
