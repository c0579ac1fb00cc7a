"""One PGPE trial on the full workspace (thesis S5.5, Fig. S16): the
policy-gradient baseline run like an AFPO trial, with the same outputs.

S16: "A policy gradient method was paired with a popular SGD optimizer and
directly applied to the design problem given a random actuation pattern
(seed=1)". So the run draws one fixed actuation pattern from its seed
(``phase_range``, per cell, as a random-mode AFPO clade does, S6) and
optimises the ternary cells with :mod:`pipeline.evolve.pgpe`; every
generation's valid samples are simulated in one batched call (invalid ones
score 0 and are not simulated, as in AFPO's evaluator; ``min_fill`` and
``min_contractile`` apply).

Outputs in the run directory, as :func:`pipeline.evolve.run.run_evolution`:
``champion.design.json`` (the best sample ever scored; provenance
``algorithm: pgpe``; no CPPN ``genome`` -- the policy is direct -- but
``extra.policy`` with the search mean at the end), ``history.csv``,
``fitness.png`` and ``checkpoint/pgpe.json`` (state, history, seed and
configuration; resuming redraws what an uninterrupted run would).

Selected by ``generator.algorithm: pgpe | pgpe-restart``
(:func:`pipeline.evolve.run.run_evolution` hands the run over).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from pipeline.design import CONTRACTILE, EMPTY, Design, make_design
from pipeline.encoding.genotype import Validity
from pipeline.encoding.phases import random_phases
from pipeline.evolve import pgpe
from pipeline.evolve.checkpoint import read_checked
from pipeline.evolve.config import ConfigError, GeneratorConfig
from pipeline.evolve.history import champion_id, history_row, plot_fitness, write_history
from pipeline.io import write_json_atomic
from pipeline.lattice import largest_component
from pipeline.sim import Environment, load_environment, simulate

log = logging.getLogger("xenoloop.evolve.pgpe")
CHECKPOINT = "pgpe.json"
FORMAT = "xenoloop.pgpe-checkpoint/1"
#: spawn key of the actuation pattern's random stream (generations use 0, 1, ...)
PATTERN_KEY = 2 ** 31 - 1


@dataclass
class PGPERunResult:
    champion: Design | None
    history: list[dict]
    state: pgpe.State
    resumed_from: int | None
    timings: dict = field(default_factory=dict)


def actuation_pattern(cfg: GeneratorConfig, seed: int) -> np.ndarray:
    """The run's fixed random actuation pattern (S16: "given a random
    actuation pattern"), one offset per cell from ``phase_range``.

    Parameters
    ----------
    cfg : GeneratorConfig
        Lattice and phase range.
    seed : int
        The run's seed.

    Returns
    -------
    ndarray
        Phase offsets (rad), lattice-shaped.
    """
    rng = np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(PATTERN_KEY,)))
    lo, hi = cfg.phase_range
    return random_phases(cfg.lattice, rng, lo, hi)


def make_pgpe_params(cfg: GeneratorConfig, restart_every: int | None = None) -> pgpe.Params:
    """PGPE parameters for a generator configuration (S5.5).

    Parameters
    ----------
    cfg : GeneratorConfig
        ``population`` becomes the number of samples per generation.
    restart_every : int, optional
        Evaluations between restarts (SGDre); None never restarts.

    Returns
    -------
    pgpe.Params

    Raises
    ------
    ConfigError
        An odd population (samples come in antithetic pairs).
    """
    if cfg.population % 2:
        raise ConfigError("generator", "population", f"PGPE samples antithetic pairs: the population must be "
                                                     f"even, got {cfg.population}")
    return pgpe.Params(population_size=cfg.population, restart_every=restart_every)


def _bodies(x: np.ndarray, params: pgpe.Params, lattice: tuple[int, int, int]) -> np.ndarray:
    cells = pgpe.ternary(x, params, lattice)
    for c in cells:
        if (c > 0).any():
            c[~largest_component(c > 0)] = EMPTY
    return cells


def run_pgpe(cfg: GeneratorConfig, run: int, out: str | Path, env: Environment | None = None,
             simulate_fn: Callable[..., list] = simulate, restart_every: int | None = None,
             stop_after: int | None = None, provenance_extra: dict | None = None) -> PGPERunResult:
    """Run (or resume, or extend) PGPE trial ``run`` to ``cfg.generations``
    generations of ``cfg.population`` samples (module docstring); its seed
    is AFPO's for the same run (:func:`pipeline.evolve.afpo.run_seed`).

    Parameters
    ----------
    cfg : GeneratorConfig
        Lattice, budget, environment and validity settings.
    run : int
        Run number.
    out : str or Path
        The run's folder (checkpoint, history, champion).
    env : Environment, optional
        Default: ``cfg.environment``.
    simulate_fn : callable
        The batch simulator (tests substitute a stub).
    restart_every : int, optional
        Evaluations between restarts (``pgpe-restart``).
    stop_after : int, optional
        Stop after this generation without final outputs (a simulated kill).
    provenance_extra : dict, optional
        Added to the champion's provenance.

    Returns
    -------
    PGPERunResult
        Champion design, history rows, final state, the generation resumed
        from (or None) and timings.
    """
    from pipeline.evolve.afpo import run_seed

    seed = run_seed(run, cfg.cycle, cfg.base_seed)
    if cfg.phase_mode != "random":
        raise ConfigError("generator", "phase_mode", "PGPE optimises the cells under a fixed random actuation "
                                                     f"pattern (S16): use 'random', got {cfg.phase_mode!r}")
    out = Path(out)
    params = make_pgpe_params(cfg, restart_every)
    env = env or load_environment(cfg.environment)
    validity = Validity(cfg.min_fill, cfg.min_contractile)
    phase = actuation_pattern(cfg, seed)
    fp = cfg.fingerprint()
    fp["environment"] = env.to_dict()
    fp["algorithm"] = "pgpe"
    fp["restart_every"] = restart_every
    ck = out / "checkpoint" / CHECKPOINT
    state, history, resumed_from = pgpe.init(int(np.prod(cfg.lattice)), params), [], None
    if ck.exists():
        doc = read_checked(ck, FORMAT, seed, fp)
        state, history = pgpe.state_from_dict(doc["state"], str(ck)), list(doc["history"])
        resumed_from = state.generation
        if state.generation >= cfg.generations:
            raise ConfigError(ck, "generation", f"checkpoint is at generation {state.generation}, beyond "
                                                f"--generations {cfg.generations}")
        log.info("seed %d: resuming PGPE from generation %d", seed, state.generation)
    timings = {"simulation": 0.0, "update": 0.0, "io": 0.0}
    # generation g (0-based) holds population samples; cfg.generations + 1 generations, as AFPO's 0..G
    while state.generation < cfg.generations:
        gen = state.generation + 1
        t0 = time.perf_counter()
        x, state = pgpe.ask(pgpe.generation_rng(seed, gen), state, params)
        bodies = _bodies(x, params, cfg.lattice)
        valid = [validity.check(b) is None for b in bodies]
        designs = [Design(id=f"g{gen}s{i}", body=b, phase=phase) for i, (b, v) in enumerate(zip(bodies, valid)) if v]
        t1 = time.perf_counter()
        results = simulate_fn(designs, env, seconds=cfg.seconds, settle=cfg.settle) if designs else []
        t2 = time.perf_counter()
        fitness, it, unstable = np.zeros(len(x)), iter(results), 0
        for i, v in enumerate(valid):
            if v:
                r = next(it)
                ok = bool(r.stable) and np.isfinite(r.displacement)
                fitness[i] = float(r.displacement) if ok else 0.0
                unstable += not ok
        k = int(np.argmax(fitness))
        meta = dict(state.meta)
        if fitness[k] > state.best_fitness:
            meta.update(best_generation=gen, best_body=bodies[k].astype(int).tolist())
        state, m = pgpe.tell(x, fitness, state, params, n_evaluations=len(designs))
        state = replace(state, meta=meta)
        t3 = time.perf_counter()
        metrics = {"generation": gen, "best_performance": float(fitness.max()),
                   "median_performance": float(np.median(fitness)), "champion_performance": state.best_fitness,
                   "champion_id": -1, "evaluations": state.evaluations, "evaluations_generation": len(designs),
                   "invalid": len(x) - len(designs), "unstable": unstable, "front_sizes": [], "mean_age": 0.0}
        history.append(history_row(metrics, t3 - t0, t2 - t1))
        timings["simulation"] += t2 - t1
        timings["update"] += (t1 - t0) + (t3 - t2)
        log.info("seed %d PGPE gen %d/%d: best %.5f champion %.5f | %d evals | sigma %.4f, restarts %d", seed,
                 gen, cfg.generations, metrics["best_performance"], state.best_fitness, len(designs),
                 m["sigma_mean"], state.restarts)
        if gen % cfg.checkpoint_every == 0 or gen == cfg.generations:
            t4 = time.perf_counter()
            write_json_atomic(ck, {"format": FORMAT, "seed": int(seed), "config": fp,
                                   "state": pgpe.state_to_dict(state), "history": history})
            timings["io"] += time.perf_counter() - t4
        if stop_after is not None and gen >= stop_after:
            return PGPERunResult(None, history, state, resumed_from, timings)
    if "best_body" not in state.meta:
        raise RuntimeError(f"seed {seed}: PGPE found no valid, stable design in {cfg.generations} generations")
    champ = _write_outputs(out, cfg, run, seed, state, history, phase, env, restart_every, provenance_extra)
    return PGPERunResult(champ, history, state, resumed_from, timings)


def _write_outputs(out: Path, cfg: GeneratorConfig, run: int, seed: int, state: pgpe.State, history: list[dict],
                   phase: np.ndarray, env: Environment, restart_every: int | None,
                   provenance_extra: dict | None) -> Design:
    prov = {"cycle": cfg.cycle, "run": run, "seed": seed, "generation": state.meta["best_generation"],
            "fitness": state.best_fitness, "stage": "generator", "algorithm": "pgpe",
            "restart_every": restart_every, "environment": env.name, "generations": state.generation,
            "config": cfg.to_dict()}
    prov.update(provenance_extra or {})
    d = make_design(np.array(state.meta["best_body"], np.int8), phase, id=champion_id(cfg.cycle, run),
                    provenance=prov)
    d.extra["policy"] = {"algorithm": "pgpe", "parameterisation": "ternary thresholds (S5.5)",
                         "empty_below": pgpe.EMPTY_BELOW, "passive_above": pgpe.PASSIVE_ABOVE,
                         "mu": np.asarray(state.mu).reshape(cfg.lattice).tolist()}
    d.extra["scores"] = {"generator": {"displacement": state.best_fitness, "n_voxels": d.n_voxels,
                                       "n_contractile": int(np.count_nonzero(d.body == CONTRACTILE))}}
    out.mkdir(parents=True, exist_ok=True)
    write_history(out / "history.csv", history)
    plot_fitness(out / "fitness.png", history, title=f"cycle {cfg.cycle}, run {run}: PGPE (S5.5)")
    d.save(out / "champion.design.json")
    return d


__all__ = ["run_pgpe", "actuation_pattern", "make_pgpe_params", "PGPERunResult", "CHECKPOINT"]
