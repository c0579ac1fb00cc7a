"""Parameter-exploring policy gradients, PGPE (Sehnke et al. 2010), with
Adam (Kingma & Ba 2015): the gradient baseline of thesis S5.5 (Figs. S16,
S17), applied directly to a ternary design.

Same shape as :mod:`pipeline.evolve.afpo` (evosax-style ``init / ask /
tell`` over immutable dataclasses)::

    params = Params(population_size=50, restart_every=1000)    # SGDre
    state = init(n_cells, params)
    for gen in itertools.count():
        rng = generation_rng(seed, gen)
        x, state = ask(rng, state, params)            # (50, n_cells) floats
        fitness, valid = evaluate(ternary(x, params))
        state, metrics = tell(x, fitness, state, params, n_evaluations=int(valid.sum()))

The policy (S5.5). "The policy vector of floating-point values was
discretized to determine tissue type at each point in the workspace: values
below -0.05 were left empty, values above 0.05 were encoded as passive
voxels, and values in between were contractile" -- one float per lattice
cell, :func:`ternary`. We follow the thesis rather than a softmax over three
materials per cell: with the published initial search distribution (mean 0,
sigma 0.10) the two thresholds give every tissue type at the start (31 %
empty, 38 % contractile, 31 % passive per cell), and it is the
parameterisation whose published numbers (Fig. S17) we compare against. The
design is then the largest face-connected component (S2), as for AFPO.

The update is that of the implementation the thesis used ("adapted from"
estool's PEPG, all hyper-parameters at their defaults, population as AFPO's,
S5.5); every default of :class:`Params` is that default:

* symmetric (antithetic) sampling: ``B = P/2`` perturbations
  eps_i ~ N(0, diag(sigma^2)), solutions ``mu + eps_i`` then ``mu - eps_i``;
* fitness shaping: centred ranks in [-0.5, 0.5], minus an L2 penalty
  ``weight_decay * mean(x^2)`` per solution; baseline b = the batch mean;
* mean: Adam (beta1 0.99, beta2 0.999, step 0.01) ascends
  ``sum_i (r+_i - r-_i) eps_i`` = 2 B sigma^2 * (the PGPE estimate of
  grad_mu J, :func:`gradient_estimate`);
* spread: ``sigma += clip(sigma_alpha * sigma^2 / 2 * g_sigma,
  +-sigma_max_change * sigma)`` (g_sigma the PGPE estimate of grad_sigma J,
  reward spread normalised to 1 when ranks are used), then
  ``sigma *= sigma_decay`` where sigma > sigma_limit; the step size decays
  by ``learning_rate_decay`` down to ``learning_rate_limit``.

Restarts (SGDre, S5.5): "to combat this premature convergence, we modified
the algorithm to restart, every 1000 evaluations, from a different random
initialization". With ``restart_every = N`` the search distribution and
Adam's moments are reset (:func:`restart`) once N evaluations were spent
since the last restart; as in the published code the mean restarts at 0 and
the new start differs by the random draws that follow. The champion and
the evaluation count survive a restart.

Evaluations are counted by the caller (``n_evaluations`` in :func:`tell`):
the algorithm check counts valid designs only, as it does for AFPO.

Randomness: each generation draws only from ``generation_rng(seed,
generation)``, and the state holds everything else, so a run resumed from
:func:`state_to_dict` draws what an uninterrupted run would.

Why not a library: evosax (JAX) and evotorch (PyTorch) both implement PGPE,
but each would add a >500 MB array framework to a NumPy project for ~100
lines of update rule, and neither reproduces estool's exact rule (centred
ranks + weight decay + clipped sigma step + Adam with beta1 = 0.99) that
the published numbers come from.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np

from pipeline.design import CONTRACTILE, EMPTY, PASSIVE
from pipeline.errors import InputError
from pipeline.evolve.afpo import generation_rng
from pipeline.io import load_json, write_json_atomic

Solutions: TypeAlias = np.ndarray   # (P, n) float policy samples
Fitness: TypeAlias = np.ndarray     # (P,) float

FORMAT = "xenoloop.pgpe-state/1"
#: S5.5: the thresholds of the ternary policy
EMPTY_BELOW, PASSIVE_ABOVE = -0.05, 0.05
#: S5.5: SGDre restarts every 1000 evaluations
SGDRE_RESTART_EVERY = 1000


class PGPEError(InputError):
    """A bad PGPE parameter or state: ``"pgpe: KEY: PROBLEM"``."""

    noun = ""

    def __init__(self, key: str, problem: str):   # the source is always PGPE itself
        super().__init__("pgpe", key, problem)


@dataclass(frozen=True)
class Params:
    """PGPE hyper-parameters; defaults are the published ones (S5.5)."""

    population_size: int = 50
    sigma_init: float = 0.10
    sigma_alpha: float = 0.20
    sigma_decay: float = 0.999
    sigma_limit: float = 0.01
    sigma_max_change: float = 0.2
    learning_rate: float = 0.01
    learning_rate_decay: float = 0.9999
    learning_rate_limit: float = 0.01
    beta1: float = 0.99
    beta2: float = 0.999
    adam_epsilon: float = 1e-8
    weight_decay: float = 0.01
    rank_fitness: bool = True
    restart_every: int | None = None     # evaluations between restarts (SGDre: 1000)
    empty_below: float = EMPTY_BELOW
    passive_above: float = PASSIVE_ABOVE

    def __post_init__(self) -> None:
        if self.population_size < 2 or self.population_size % 2:
            raise PGPEError("population_size", f"must be an even number >= 2 (antithetic pairs), "
                                               f"got {self.population_size}")
        for k in ("sigma_init", "learning_rate", "beta2"):
            if not getattr(self, k) > 0:
                raise PGPEError(k, f"must be > 0, got {getattr(self, k)!r}")
        for k in ("beta1", "beta2", "sigma_decay", "learning_rate_decay"):
            if not 0 <= getattr(self, k) <= 1:
                raise PGPEError(k, f"must lie in [0, 1], got {getattr(self, k)!r}")
        if self.restart_every is not None and self.restart_every < 1:
            raise PGPEError("restart_every", f"must be >= 1 evaluations or None, got {self.restart_every}")
        if not self.empty_below <= self.passive_above:
            raise PGPEError("empty_below", "must not exceed passive_above")

    @property
    def batch_size(self) -> int:
        return self.population_size // 2


@dataclass(frozen=True)
class State:
    """Search distribution, Adam moments, counters and champion."""

    mu: np.ndarray
    sigma: np.ndarray
    adam_m: np.ndarray
    adam_v: np.ndarray
    adam_t: int = 0
    learning_rate: float = 0.01
    generation: int = -1                 # last completed generation
    evaluations: int = 0
    restarts: int = 0
    evaluations_at_restart: int = 0
    epsilon: np.ndarray | None = None    # (B, n) perturbations of the pending ask
    best_x: np.ndarray | None = None
    best_fitness: float = -np.inf
    meta: dict = field(default_factory=dict)

    @property
    def n_params(self) -> int:
        return int(self.mu.size)


def init(n_params: int, params: Params) -> State:
    """A fresh search distribution: mean 0, sigma = ``sigma_init``.

    Parameters
    ----------
    n_params : int
        Policy length (one value per lattice cell).
    params : Params
        PGPE parameters.

    Returns
    -------
    State
    """
    if n_params < 1:
        raise PGPEError("n_params", f"must be >= 1, got {n_params}")
    z = np.zeros(int(n_params))
    return State(mu=z.copy(), sigma=np.full(int(n_params), float(params.sigma_init)), adam_m=z.copy(),
                 adam_v=z.copy(), learning_rate=float(params.learning_rate))


def restart(state: State, params: Params) -> State:
    """SGDre (S5.5): a new search distribution and optimiser; counters and
    champion kept.

    Parameters
    ----------
    state : State
        The running state.
    params : Params
        PGPE parameters.

    Returns
    -------
    State
        Mean, sigma and Adam moments reset; generation, evaluation and
        restart counters and the best solution kept.
    """
    fresh = init(state.n_params, params)
    return replace(fresh, generation=state.generation, evaluations=state.evaluations,
                   restarts=state.restarts + 1, evaluations_at_restart=state.evaluations,
                   best_x=state.best_x, best_fitness=state.best_fitness, meta=dict(state.meta))


def ask(rng: np.random.Generator, state: State, params: Params) -> tuple[Solutions, State]:
    """``P`` policy samples: ``mu + eps_i`` (i < B), then ``mu - eps_i``.

    Parameters
    ----------
    rng : numpy.random.Generator
    state : State
        The search distribution (mu, sigma).
    params : Params
        ``population_size`` P = 2B (antithetic pairs).

    Returns
    -------
    x : ndarray, shape (P, n_params)
        The samples.
    state : State
        With the perturbations eps stored for :func:`tell`.
    """
    eps = rng.standard_normal((params.batch_size, state.n_params)) * state.sigma[None, :]
    x = state.mu[None, :] + np.concatenate([eps, -eps])
    return x, replace(state, epsilon=eps)


def centered_ranks(x: np.ndarray) -> np.ndarray:
    """Ranks mapped linearly onto [-0.5, 0.5] (ties by order, as estool).

    Parameters
    ----------
    x : ndarray
        Values to rank.

    Returns
    -------
    ndarray
        Same shape, in [-0.5, 0.5].
    """
    x = np.asarray(x, float).ravel()
    r = np.empty(x.size)
    r[np.argsort(x, kind="stable")] = np.arange(x.size)
    return r / max(x.size - 1, 1) - 0.5


def gradient_estimate(epsilon: np.ndarray, r_plus: np.ndarray, r_minus: np.ndarray, sigma: np.ndarray,
                      baseline: float) -> tuple[np.ndarray, np.ndarray]:
    """PGPE with symmetric sampling (Sehnke et al. 2010): unbiased estimates
    of the gradient of J(mu, sigma) = E[f(mu + sigma z)], z ~ N(0, I)::

        grad_mu    ~ mean_i  eps_i (r+_i - r-_i) / (2 sigma^2)
        grad_sigma ~ mean_i ((r+_i + r-_i)/2 - b) (eps_i^2 - sigma^2) / sigma^3

    Parameters
    ----------
    epsilon : ndarray, shape (B, n)
        The perturbations of the antithetic pairs.
    r_plus, r_minus : ndarray, shape (B,)
        Rewards of mu + eps and mu - eps.
    sigma : ndarray, shape (n,)
        Current standard deviations.
    baseline : float
        Reward baseline b.

    Returns
    -------
    grad_mu, grad_sigma : ndarray, shape (n,)
    """
    eps = np.asarray(epsilon, float)
    s2 = np.asarray(sigma, float) ** 2
    d = np.asarray(r_plus, float) - np.asarray(r_minus, float)
    avg = 0.5 * (np.asarray(r_plus, float) + np.asarray(r_minus, float)) - float(baseline)
    g_mu = (d @ eps) / (2.0 * len(d) * s2)
    g_sigma = (avg @ (eps * eps - s2[None, :])) / (len(d) * s2 * np.asarray(sigma, float))
    return g_mu, g_sigma


def adam_step(g: np.ndarray, m: np.ndarray, v: np.ndarray, t: int, lr: float, beta1: float, beta2: float,
              eps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One Adam ascent step on ``g`` (step t >= 1; estool's bias correction
    folded into the step size). Returns (step, m, v).

    Parameters
    ----------
    g : ndarray
        Gradient estimate (ascent direction).
    m, v : ndarray
        First and second moment estimates.
    t : int
        Step number, >= 1.
    lr : float
        Learning rate.
    beta1, beta2, eps : float
        Adam constants.

    Returns
    -------
    step, m, v : ndarray
        The step to add to the parameters and the updated moments.
    """
    a = lr * np.sqrt(1.0 - beta2 ** t) / (1.0 - beta1 ** t)
    m = beta1 * m + (1.0 - beta1) * g
    v = beta2 * v + (1.0 - beta2) * g * g
    return a * m / (np.sqrt(v) + eps), m, v


def shaped_rewards(x: Solutions, fitness: Fitness, params: Params) -> np.ndarray:
    """Centred ranks (or raw fitness) minus the L2 penalty.

    Parameters
    ----------
    x : ndarray, shape (P, n)
        The samples.
    fitness : ndarray, shape (P,)
        Their fitness.
    params : Params
        ``rank_fitness`` and ``weight_decay``.

    Returns
    -------
    ndarray, shape (P,)
    """
    r = centered_ranks(fitness) if params.rank_fitness else np.asarray(fitness, float).copy()
    if params.weight_decay > 0:
        r = r - params.weight_decay * np.mean(np.asarray(x) ** 2, axis=1)
    return r


def tell(x: Solutions, fitness: Fitness, state: State, params: Params,
         n_evaluations: int | None = None) -> tuple[State, dict]:
    """Update the search distribution from the scored samples of the last
    :func:`ask` (module docstring), then restart if due.

    Parameters
    ----------
    x : ndarray, shape (P, n)
        The samples :func:`ask` returned.
    fitness : ndarray, shape (P,)
        Their fitness.
    state : State
        The state :func:`ask` returned.
    params : Params
        PGPE parameters.
    n_evaluations : int, optional
        Simulations this generation cost (default P).

    Returns
    -------
    state : State
        Updated distribution, counters and best solution.
    metrics : dict
        Generation, evaluations, best and mean fitness of the generation,
        champion fitness, mean sigma, whether it restarted, restarts.

    Raises
    ------
    PGPEError
        No preceding :func:`ask`, wrongly shaped or non-finite fitness.
    """
    x = np.asarray(x, float)
    f = np.asarray(fitness, float)
    B = params.batch_size
    if state.epsilon is None:
        raise PGPEError("state.epsilon", "tell() without a preceding ask()")
    if x.shape != (2 * B, state.n_params) or f.shape != (2 * B,):
        raise PGPEError("fitness", f"expected {2 * B} samples of {state.n_params} values, got x {x.shape}, "
                                   f"fitness {f.shape}")
    if not np.all(np.isfinite(f)):
        raise PGPEError("fitness", "must be finite (score failed designs 0)")
    n_eval = 2 * B if n_evaluations is None else int(n_evaluations)
    k = int(np.argmax(f))
    best_x, best_f = state.best_x, state.best_fitness
    if f[k] > best_f:
        best_x, best_f = x[k].copy(), float(f[k])

    r = shaped_rewards(x, f, params)
    b = float(np.mean(r))
    eps, sigma = state.epsilon, state.sigma
    g_mu, g_sigma = gradient_estimate(eps, r[:B], r[B:], sigma, b)
    t = state.adam_t + 1
    # the published mean update: Adam on sum_i (r+ - r-) eps_i = 2 B sigma^2 g_mu
    step, m, v = adam_step(2 * B * sigma ** 2 * g_mu, state.adam_m, state.adam_v, t, state.learning_rate,
                           params.beta1, params.beta2, params.adam_epsilon)
    mu = state.mu + step
    sigma = sigma.copy()
    if params.sigma_alpha > 0:
        spread = 1.0 if params.rank_fitness else (float(np.std(r)) or 1.0)
        change = params.sigma_alpha * 0.5 * state.sigma ** 2 * g_sigma / spread
        lim = params.sigma_max_change * state.sigma
        sigma = sigma + np.clip(change, -lim, lim)
    if params.sigma_decay < 1:
        sigma[sigma > params.sigma_limit] *= params.sigma_decay
    lr = state.learning_rate
    if params.learning_rate_decay < 1 and lr > params.learning_rate_limit:
        lr *= params.learning_rate_decay
    new = replace(state, mu=mu, sigma=sigma, adam_m=m, adam_v=v, adam_t=t, learning_rate=lr,
                  generation=state.generation + 1, evaluations=state.evaluations + n_eval, epsilon=None,
                  best_x=best_x, best_fitness=best_f)
    restarted = False
    if params.restart_every is not None and new.evaluations - new.evaluations_at_restart >= params.restart_every:
        new, restarted = restart(new, params), True
    metrics = {"generation": new.generation, "evaluations": new.evaluations, "best_fitness": float(f.max()),
               "mean_fitness": float(f.mean()), "champion_fitness": best_f, "sigma_mean": float(sigma.mean()),
               "restarted": restarted, "restarts": new.restarts}
    return new, metrics


def ternary(x: np.ndarray, params: Params = Params(), shape: tuple[int, ...] | None = None) -> np.ndarray:
    """Policy values -> cells (S5.5): < ``empty_below`` empty, >
    ``passive_above`` passive, in between contractile. int8, reshaped
    (C order) to ``shape`` per sample when given.

    Parameters
    ----------
    x : ndarray, shape (n,) or (P, n)
        Policy values.
    params : Params
        The two thresholds.
    shape : tuple of int, optional
        Lattice shape to reshape each sample to.

    Returns
    -------
    ndarray of int8
        Cell values 0 (empty), 1 (passive), 2 (contractile).
    """
    x = np.asarray(x, float)
    cells = np.where(x < params.empty_below, EMPTY,
                     np.where(x > params.passive_above, PASSIVE, CONTRACTILE)).astype(np.int8)
    if shape is not None:
        cells = cells.reshape(*x.shape[:-1], *shape)
    return cells


# -- checkpoint / resume -------------------------------------------------------
_ARRAYS = ("mu", "sigma", "adam_m", "adam_v", "epsilon", "best_x")


def state_to_dict(state: State) -> dict[str, Any]:
    """JSON-ready state; floats round-trip exactly (repr).

    Parameters
    ----------
    state : State

    Returns
    -------
    dict
        ``format`` ``xenoloop.pgpe-state/1`` and every field.
    """
    d: dict[str, Any] = {"format": FORMAT}
    for k in ("adam_t", "learning_rate", "generation", "evaluations", "restarts", "evaluations_at_restart",
              "best_fitness", "meta"):
        v = getattr(state, k)
        d[k] = None if (k == "best_fitness" and not np.isfinite(v)) else v
    for k in _ARRAYS:
        a = getattr(state, k)
        d[k] = None if a is None else np.asarray(a, float).tolist()
    return d


def state_from_dict(d: dict[str, Any], source: str = "<pgpe state>") -> State:
    """The inverse of :func:`state_to_dict`.

    Parameters
    ----------
    d : dict
        A ``xenoloop.pgpe-state/1`` document.
    source : str
        Name used in errors.

    Returns
    -------
    State

    Raises
    ------
    PGPEError
        Another format, a missing field or a malformed value.
    """
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise PGPEError(f"{source}: format", f"expected {FORMAT!r}")
    try:
        arrays = {k: None if d[k] is None else np.asarray(d[k], float) for k in _ARRAYS}
        return State(adam_t=int(d["adam_t"]), learning_rate=float(d["learning_rate"]),
                     generation=int(d["generation"]), evaluations=int(d["evaluations"]),
                     restarts=int(d["restarts"]), evaluations_at_restart=int(d["evaluations_at_restart"]),
                     best_fitness=-np.inf if d["best_fitness"] is None else float(d["best_fitness"]),
                     meta=dict(d.get("meta") or {}), **arrays)
    except KeyError as exc:
        raise PGPEError(f"{source}: {exc.args[0]}", "missing") from None
    except (TypeError, ValueError) as exc:
        raise PGPEError(f"{source}", f"malformed state: {exc}") from None


def save(path: str | Path, state: State, seed: int, params: Params) -> Path:
    """Write a PGPE checkpoint (seed, parameters, state) atomically.

    Parameters
    ----------
    path : str or Path
        The checkpoint file.
    state : State
    seed : int
        The run's seed.
    params : Params

    Returns
    -------
    Path
        The file written.
    """
    doc = {"seed": int(seed), "params": {k: getattr(params, k) for k in params.__dataclass_fields__},
           "state": state_to_dict(state)}
    return write_json_atomic(Path(path), doc)


def load(path: str | Path, seed: int, params: Params) -> State | None:
    """The saved state, or None if there is none; a checkpoint of another
    seed or other parameters raises :class:`PGPEError` naming the field.

    Parameters
    ----------
    path : str or Path
        The checkpoint file.
    seed : int
        Expected seed.
    params : Params
        Expected parameters.

    Returns
    -------
    State or None

    Raises
    ------
    PGPEError
        Another seed, other parameters or a malformed file.
    """
    p = Path(path)
    if not p.exists():
        return None
    try:
        doc = load_json(p)
    except InputError as exc:
        raise PGPEError(str(p), f"unreadable checkpoint: {exc.key}: {exc.problem}") from None
    if not isinstance(doc, dict):
        raise PGPEError(str(p), "unreadable checkpoint: must be a JSON object")
    if doc.get("seed") != seed:
        raise PGPEError(f"{p}: seed", f"checkpoint is of seed {doc.get('seed')}, this run is seed {seed}")
    for k in params.__dataclass_fields__:
        if doc.get("params", {}).get(k) != getattr(params, k):
            raise PGPEError(f"{p}: params.{k}", f"checkpoint has {doc.get('params', {}).get(k)!r}, this run "
                                                f"{getattr(params, k)!r}")
    return state_from_dict(doc.get("state"), str(p))


__all__ = ["Params", "State", "PGPEError", "init", "ask", "tell", "restart", "ternary", "gradient_estimate",
           "centered_ranks", "adam_step", "shaped_rewards", "state_to_dict", "state_from_dict", "save", "load",
           "generation_rng", "EMPTY_BELOW", "PASSIVE_ABOVE", "SGDRE_RESTART_EVERY"]
