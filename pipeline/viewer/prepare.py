"""Precompute the viewer's replays (``xenoloop view --prepare DIR``).

For each chosen candidate, simulate the design upright and inverted (S9.1:
rotated 180 degrees about the transverse x axis) with
:func:`pipeline.sim.simulate` (``record`` Hz) and write
``DIR/{id}.trajectory.npz`` and ``DIR/{id}.inverted.trajectory.npz`` in the
``xenoloop simulate --trajectory`` format (t, com, pos float32, body order)
plus the ``body`` the voxels came from, atomically. With ``noisy > 0`` also
``{id}.noisy{i:02d}.trajectory.npz``: the S9.1 transfer check's runs with
N(0, sigma^2) added to contractile phases (seeds (seed, i), as the transfer
stage draws them). All designs of one call are simulated as one batch.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.design import CONTRACTILE, Design
from pipeline.io import atomic_path, output_path
from pipeline.viewer.catalog import Candidate, Catalog
from pipeline.viewer.scene import invert_body
from pipeline.angles import PHASE_NOISE_SIGMA

log = logging.getLogger("xenoloop.view")

WHICH = ("selected", "champions", "passing")


@dataclass(frozen=True)
class ViewerSection:
    """The ``viewer:`` section (replays the workflow precomputes)."""

    which: str = "champions"       # champions (all) | selected | passing: whose replays
    rate_hz: float = 30.0          # trajectory sample rate (Hz)
    seconds: float | None = None   # evaluation time (s) of each replay; null = the environment's (10 s)
    noisy: int = 0                 # extra noisy runs per orientation (S9.1 phase noise)
    sigma: float = PHASE_NOISE_SIGMA   # phase noise s.d. (rad) of the noisy runs, N(0, (0.4 pi)^2) (S9.1)
    seed: int = 1                  # noise seed of the noisy runs


def _options():
    from pipeline.settings import choice, integer, number, options_from

    return options_from(ViewerSection, {
        "which": (choice(*WHICH), "--which"),
        "rate_hz": (number(0, lo_open=True), "--rate"),
        "seconds": (number(0, lo_open=True, optional=True), "--sim-seconds"),
        "noisy": (integer(0), "--noisy"),
        "sigma": (number(0), "--sigma"),
        "seed": (integer(0), "--seed"),
    })


OPTIONS = _options()


def choose(catalog: Catalog, which: str = "champions") -> list[Candidate]:
    """Readable candidates to prepare: all (champions), the ones selected for
    build, or those that pass B1-B3."""
    if which not in WHICH:
        raise ValueError(f"--which must be one of {', '.join(WHICH)}, got {which!r}")
    ok = [c for c in catalog.candidates if c.design is not None]
    if which == "selected":
        return [c for c in ok if c.selected]
    if which == "passing":
        return [c for c in ok if c.passes_build_filter]
    return ok


def noisy_phase(design: Design, i: int, sigma: float, seed: int) -> np.ndarray:
    """Phase field of noisy run ``i`` (S9.1): N(0, sigma^2) on contractile cells."""
    rng = np.random.default_rng([int(seed), int(i)])
    noise = rng.normal(0.0, sigma, design.phase.shape)
    return np.where(design.body == CONTRACTILE, design.phase + noise, design.phase)


def prepare_trajectories(cands: list[Candidate], out_dir: str | Path, env: str = "water",
                         seconds: float | None = ViewerSection.seconds, record_hz: float = ViewerSection.rate_hz,
                         noisy: int = ViewerSection.noisy, sigma: float = ViewerSection.sigma,
                         seed: int = ViewerSection.seed) -> list[Path]:
    """Simulate and write the replays; returns the files written."""
    from pipeline.sim import simulate

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jobs: list[tuple[Path, Design]] = []   # every destination checked before anything runs
    for c in cands:
        d = c.design
        jobs.append((output_path(out, f"{d.id}.trajectory.npz"), d))
        jobs.append((output_path(out, f"{d.id}.inverted.trajectory.npz"),
                     d.with_body(invert_body(d.body), invert_body(d.phase), id=f"{d.id}-inverted")))
        for i in range(noisy):
            jobs.append((output_path(out, f"{d.id}.noisy{i:02d}.trajectory.npz"),
                         d.with_phase(noisy_phase(d, i, sigma, seed), id=f"{d.id}-n{i}")))
    if not jobs:
        return []
    results = simulate([d for _, d in jobs], env, seconds=seconds, record=record_hz)
    written = []
    for (dest, d), r in zip(jobs, results):
        if r.trajectory is None:
            log.warning("%s: no trajectory (%s)", d.id, r.error or "unstable")
            continue
        tr = r.trajectory
        with atomic_path(dest, suffix=".npz") as tmp:
            np.savez_compressed(tmp, t=np.asarray(tr.t), com=np.asarray(tr.com),
                                pos=np.asarray(tr.pos, np.float32), body=d.body)
        if not r.stable:
            log.warning("%s: simulation unstable (%s); replay kept for inspection", d.id, r.error)
        written.append(dest)
    return written
