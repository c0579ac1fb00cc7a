"""The robustness filter (thesis S7.1, Fig. S4A).

Each design is copied ``copies`` times (20 in the paper). In copy ``k``
(k = 1..copies) the phase offset of every *contractile* voxel gets
independent Gaussian noise N(0, sigma^2) (sigma = 0.4 pi rad: 40 % of the
-pi/2..pi/2 range of valid phase offsets); passive and empty cells are never
touched. All copies of all designs, plus every design once without noise,
are simulated as ONE batch (``pipeline.sim.simulate``) and the designs are
ranked by the median of their noisy performance (Fig. S4 ranks by the median;
the S7.1 text says "average" -- mean, std and min are reported too).

Noise seeds (so a result never depends on batch order or on which other
designs are in the batch)
------------------------------------------------------------------------------
``seed_mode="common"`` (default, the paper's "random seeds 1-20"): copy ``k``
uses ``numpy.random.default_rng(k)`` (PCG64 seeded with the integer k) and
draws one standard normal per *lattice cell* in C order over
``body[x][y][z]``, scaled by sigma: ``noise = sigma * rng.standard_normal(
body.shape)``. The noise of a cell therefore depends only on k, the cell's
position and the lattice shape: designs on the same lattice see the same
noise field in copy k (common random numbers, which make the ranking fairer).

``seed_mode="design"``: copy ``k`` of design ``id`` uses
``default_rng(SeedSequence([k, h]))`` with ``h`` the first 8 bytes (big
endian) of SHA-256 of the UTF-8 design id, drawn the same way. Use it when
designs must see unrelated noise.

Phase range and clipping
------------------------
Noisy phases are clipped to the valid range ``phase_range`` (default
[-pi/2, pi/2], S6): ``noisy = clip(phase + noise, lo, hi)``. With sigma =
0.4 pi about 21 % of the draws from a phase at 0 land beyond a bound and are
held at it (the paper chose sigma so that not all mutations end up there).
A design whose own phase offsets lie outside the range (e.g. a hand-made
travelling wave) is not forced into it: each cell's bounds are widened to
include its own offset, ``clip(phase + noise, min(lo, phase), max(hi,
phase))``, so noise never pushes a phase further out than it already was and
sigma = 0 copies always equal the noise-free design (a warning is logged).
Clipping can be switched off (``clip=False``); the published code instead
works in cycles and lets phases run free.

Score
-----
Performance is the simulator's planar displacement of the centre of mass
(metres, from the end of settling, S5.2), or whatever ``simulate_fn``
returns as ``displacement``: for a scene task (thesis S10) the task's score
(:class:`pipeline.tasks.evaluate.TaskSimulator`, chosen by
:func:`pipeline.tasks.evaluate.simulator_for`). A copy whose simulation diverged
(``stable=False``) scores 0 (the simulator's rule) and is counted in
``unstable_copies``. ``std`` is the sample standard deviation (ddof = 1).
Ties in the median are broken by the mean, then the noise-free score, then
input order.
"""

from __future__ import annotations

import hashlib
import logging
import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from pipeline.angles import parse_angle  # noqa: F401 - the robustness stage's --phase-min/max
from pipeline.design import CONTRACTILE, Design
from pipeline.errors import InputError
from pipeline.angles import PHASE_NOISE_SIGMA, PHASE_RANGE

log = logging.getLogger("xenoloop.robustness")

#: paper's noise level (S7.1): 0.4 pi rad
DEFAULT_SIGMA = PHASE_NOISE_SIGMA
DEFAULT_COPIES = 20
DEFAULT_PHASE_RANGE = PHASE_RANGE
SEED_MODES = ("common", "design")

def parse_sigma(value: str | float | int, source: str | None = None, key: str | None = "sigma") -> float:
    """Noise standard deviation in radians (>= 0); see
    :func:`pipeline.angles.parse_angle`.

    Parameters
    ----------
    value : str, float or int
        Radians, or an expression in pi such as ``0.4pi``.
    source, key : str, optional
        The file (or ``<command line>``) and setting named by an error.

    Returns
    -------
    float
        Sigma in radians; an :class:`~pipeline.errors.InputError` when the
        value is not an angle or is negative.
    """
    v = parse_angle(value, source, key)
    if v < 0:
        raise InputError(source, key, f"must be >= 0, got {value!r}")
    return v


@dataclass(frozen=True)
class RobustnessConfig:
    """Settings of the robustness filter (S7.1), paper values by default."""

    copies: int = DEFAULT_COPIES
    sigma: float = DEFAULT_SIGMA
    seed_mode: str = "common"
    clip: bool = True
    phase_range: tuple[float, float] = DEFAULT_PHASE_RANGE
    first_seed: int = 1  # copies use seeds first_seed .. first_seed + copies - 1

    def __post_init__(self) -> None:
        if int(self.copies) < 1:
            raise ValueError(f"copies must be >= 1, got {self.copies}")
        if not (self.sigma >= 0 and math.isfinite(self.sigma)):
            raise ValueError(f"sigma must be finite and >= 0, got {self.sigma}")
        if self.seed_mode not in SEED_MODES:
            raise ValueError(f"seed_mode must be one of {SEED_MODES}, got {self.seed_mode!r}")
        lo, hi = self.phase_range
        if not lo < hi:
            raise ValueError(f"phase_range must be (lo, hi) with lo < hi, got {self.phase_range}")

    @property
    def seeds(self) -> list[int]:
        return list(range(self.first_seed, self.first_seed + int(self.copies)))


def _design_hash(design_id: str) -> int:
    return int.from_bytes(hashlib.sha256(design_id.encode("utf-8")).digest()[:8], "big")


def noise_rng(seed: int, design_id: str, seed_mode: str = "common") -> np.random.Generator:
    """The generator for copy ``seed`` of design ``design_id`` (module
    docstring, "Noise seeds").

    Parameters
    ----------
    seed : int
        The copy's seed (1..copies by default).
    design_id : str
        Mixed into the seed when ``seed_mode`` is ``design``.
    seed_mode : {'common', 'design'}
        ``common`` (paper): copy k of every design uses seed k.

    Returns
    -------
    numpy.random.Generator

    Raises
    ------
    ValueError
        An unknown ``seed_mode``.
    """
    if seed_mode == "common":
        return np.random.default_rng(int(seed))
    if seed_mode == "design":
        return np.random.default_rng(np.random.SeedSequence([int(seed), _design_hash(design_id)]))
    raise ValueError(f"seed_mode must be one of {SEED_MODES}, got {seed_mode!r}")


def noisy_phase(design: Design, seed: int, cfg: RobustnessConfig) -> np.ndarray:
    """Phase field of noisy copy ``seed`` (S7.1): N(0, sigma^2) added to the
    contractile cells only, then clipped to the valid range.

    Parameters
    ----------
    design : Design
    seed : int
        The copy's seed.
    cfg : RobustnessConfig
        ``sigma``, ``seed_mode``, ``clip`` and ``phase_range``.

    Returns
    -------
    ndarray, lattice-shaped
        Phase offsets (rad); non-contractile cells unchanged.
    """
    rng = noise_rng(seed, design.id, cfg.seed_mode)
    # one draw per lattice cell in C order, whatever the cell holds, so the
    # noise of a cell does not depend on the rest of the body
    noise = cfg.sigma * rng.standard_normal(design.body.shape)
    contractile = design.body == CONTRACTILE
    out = design.phase.copy()
    own = out[contractile]
    new = own + noise[contractile]
    if cfg.clip:  # bounds widened per cell to include its own offset (module docstring)
        new = np.clip(new, np.minimum(cfg.phase_range[0], own), np.maximum(cfg.phase_range[1], own))
    out[contractile] = new
    return out


def noisy_copies(design: Design, cfg: RobustnessConfig) -> list[Design]:
    """The ``cfg.copies`` noisy copies of a design, ids ``<id>+noise<k>``
    (safe design ids: a scene task builds a scene of each).

    Parameters
    ----------
    design : Design
    cfg : RobustnessConfig
        Copies, seeds and noise settings.

    Returns
    -------
    list of Design
        In seed order.
    """
    if cfg.clip:
        ph = design.phase[design.body == CONTRACTILE]
        lo, hi = cfg.phase_range
        if ph.size and (ph.min() < lo or ph.max() > hi):
            log.warning("%s: contractile phase offsets span [%.3f, %.3f] rad, outside the valid "
                        "range [%.3f, %.3f]; noise will not push them further out",
                        design.id, ph.min(), ph.max(), lo, hi)
    return [design.with_phase(noisy_phase(design, k, cfg), id=f"{design.id}+noise{k:02d}")
            for k in cfg.seeds]


@dataclass
class RobustnessScore:
    """Robustness of one design (one row of robustness.csv)."""

    id: str
    scores: list[float]           # displacement (m) of each noisy copy, seed order
    seeds: list[int]
    stable: list[bool]
    noise_free: float
    noise_free_stable: bool
    rank: int | None = None
    extra: dict = field(default_factory=dict)

    @property
    def median(self) -> float:
        return float(np.median(self.scores))

    @property
    def mean(self) -> float:
        return float(np.mean(self.scores))

    @property
    def std(self) -> float:
        if len(self.scores) < 2:
            return 0.0
        x = np.asarray(self.scores, float)
        return float(np.std(x - x[0], ddof=1))  # shifted: exactly 0 for equal scores

    @property
    def min(self) -> float:
        return float(np.min(self.scores))

    @property
    def max(self) -> float:
        return float(np.max(self.scores))

    @property
    def stable_copies(self) -> int:
        return int(sum(self.stable))


def _score(r) -> float:
    d = float(r.displacement) if r.stable else 0.0
    return d if math.isfinite(d) else 0.0


def evaluate_robustness(designs: Sequence[Design], cfg: RobustnessConfig, env=None, *,
                        seconds: float | None = None, settle: float | None = None,
                        simulate_fn=None) -> list[RobustnessScore]:
    """Score designs under phase noise (S7.1): all noisy copies and all
    noise-free originals go to the simulator as one batch. Returns one
    :class:`RobustnessScore` per design, in input order, ranked (1 = most
    robust) by :func:`rank_scores`.

    Parameters
    ----------
    designs : sequence of Design
    cfg : RobustnessConfig
        Copies, seeds and noise settings.
    env : Environment or str, optional
        Simulation environment (default ``water``).
    seconds, settle : float, optional
        Evaluation and settle time (s); None keeps the environment's.
    simulate_fn : callable, optional
        The batch simulator (default :func:`pipeline.sim.simulate`; tests
        substitute a stub).

    Returns
    -------
    list of RobustnessScore
    """
    if simulate_fn is None:
        from pipeline.sim import simulate as simulate_fn
    batch: list[Design] = []
    for d in designs:
        batch.append(d.with_phase(d.phase, id=f"{d.id}+nominal"))
        batch.extend(noisy_copies(d, cfg))
    if not batch:
        return []
    log.info("robustness: simulating %d designs x (%d noisy + 1 noise-free) = %d in one batch",
             len(designs), cfg.copies, len(batch))
    results = simulate_fn(batch, env, seconds=seconds, settle=settle)
    per = cfg.copies + 1
    out: list[RobustnessScore] = []
    for i, d in enumerate(designs):
        rs = results[i * per:(i + 1) * per]
        nominal, noisy = rs[0], rs[1:]
        out.append(RobustnessScore(
            id=d.id, scores=[_score(r) for r in noisy], seeds=cfg.seeds,
            stable=[bool(r.stable) for r in noisy], noise_free=_score(nominal),
            noise_free_stable=bool(nominal.stable)))
    rank_scores(out)
    return out


def rank_scores(scores: Sequence[RobustnessScore]) -> None:
    """Rank in place: median noisy performance descending (Fig. S4A), ties
    by mean, then noise-free score, then input order.

    Parameters
    ----------
    scores : sequence of RobustnessScore
        Their ``rank`` fields are set (1 = most robust).
    """
    order = sorted(range(len(scores)),
                   key=lambda i: (-scores[i].median, -scores[i].mean, -scores[i].noise_free, i))
    for r, i in enumerate(order, start=1):
        scores[i].rank = r
