"""One independent evolutionary trial (thesis S5.1): AFPO over CPPN genomes,
every generation's candidates simulated in one batched ``simulate`` call,
checkpointed and resumable.

Outputs in the run directory: ``champion.design.json`` (the most performant
design of the run, genome in ``extra['genome']``), ``history.csv``,
``fitness.png`` and ``checkpoint/checkpoint.json``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from pipeline.design import CONTRACTILE, Design
from pipeline.encoding.genotype import (CPPNEncoding, Validity, design_from_genotype,
                                        genotype_from_dict)
from pipeline.evolve import afpo, checkpoint
from pipeline.evolve.config import ConfigError, GeneratorConfig
from pipeline.evolve.history import history_row, plot_fitness, write_history
from pipeline.sim import Environment, load_environment, simulate

log = logging.getLogger("xenoloop.evolve")


def make_encoding(cfg: GeneratorConfig) -> CPPNEncoding:
    return CPPNEncoding(lattice=cfg.lattice, phase_mode=cfg.phase_mode, phase_range=cfg.phase_range,
                        style=cfg.cppn_style, max_tries=cfg.max_neutral_tries,
                        mutation_mode=cfg.mutation_mode, retry_invalid=cfg.retry_invalid,
                        validity=Validity(cfg.min_fill, cfg.min_contractile))


def make_params(cfg: GeneratorConfig) -> afpo.Params:
    return afpo.Params(population_size=cfg.population, n_random=cfg.n_random,
                       objectives=tuple(afpo.Objective(n, s) for n, s in cfg.objectives),
                       ranking=cfg.ranking, tie_break=cfg.tie_break)


@dataclass
class Evaluator:
    """Express candidates, score invalid ones without simulating, and
    simulate the valid ones in ONE batch (S5.2 performance: planar
    displacement after settling; unstable runs score worst)."""

    encoding: Any
    env: Environment
    seconds: float | None = None
    settle: float | None = None
    simulate_fn: Callable[..., list] = simulate
    sim_seconds: float = 0.0
    expr_seconds: float = 0.0

    def __call__(self, candidates: Sequence[afpo.Individual]) -> list[afpo.Score]:
        t0 = time.perf_counter()
        scores: list[afpo.Score | None] = [None] * len(candidates)
        designs, slots = [], []
        for i, c in enumerate(candidates):
            ph = self.encoding.express(c.genotype)
            n_vox = int(np.count_nonzero(ph.body))
            n_con = int(np.count_nonzero(ph.body == CONTRACTILE))
            reason = self.encoding.invalid_reason(ph)
            if reason is not None:
                scores[i] = afpo.Score(0.0, n_vox, n_con, valid=False, note=reason)
                continue
            designs.append(Design(id=f"i{c.id}", body=ph.body, phase=ph.phase))
            slots.append((i, n_vox, n_con))
        t1 = time.perf_counter()
        results = self.simulate_fn(designs, self.env, seconds=self.seconds, settle=self.settle) if designs else []
        self.sim_seconds = time.perf_counter() - t1
        self.expr_seconds = t1 - t0
        for (i, n_vox, n_con), r in zip(slots, results):
            ok = bool(r.stable) and np.isfinite(r.displacement)
            scores[i] = afpo.Score(float(r.displacement) if ok else 0.0, n_vox, n_con, valid=True,
                                   stable=ok, note=None if ok else (r.error or "unstable"))
        return scores  # type: ignore[return-value]


@dataclass
class RunResult:
    champion: Design
    history: list[dict]
    state: afpo.State
    resumed_from: int | None
    timings: dict = field(default_factory=dict)


def _genotype_loader(data: dict) -> Any:
    return genotype_from_dict(data)[1]


def run_evolution(cfg: GeneratorConfig, seed: int, out: str | Path, env: Environment | None = None,
                  simulate_fn: Callable[..., list] = simulate, stop_after: int | None = None,
                  provenance_extra: dict | None = None) -> RunResult:
    """Run (or resume, or extend) trial ``seed`` to ``cfg.generations``.

    ``stop_after`` ends the process-equivalent early after that generation
    (a simulated kill, for tests) without writing the final outputs.
    """
    out = Path(out)
    ckdir = out / "checkpoint"
    enc = make_encoding(cfg)
    params = make_params(cfg)
    env = env or load_environment(cfg.environment)
    fp = cfg.fingerprint()
    fp["environment"] = env.to_dict()
    loaded = checkpoint.load(ckdir, seed, fp, _genotype_loader)
    resumed_from = None
    if loaded is not None:
        state, history = loaded
        resumed_from = state.generation
        if state.generation > cfg.generations:
            raise ConfigError(ckdir / checkpoint.FILENAME, "generation",
                              f"checkpoint is at generation {state.generation}, beyond --generations "
                              f"{cfg.generations}; use another --out or more generations")
        log.info("seed %d: resuming from checkpoint at generation %d", seed, state.generation)
    else:
        state, history = afpo.init(params), []
    evaluator = Evaluator(enc, env, cfg.seconds, cfg.settle, simulate_fn)
    timings = {"mutation": 0.0, "expression": 0.0, "simulation": 0.0, "selection": 0.0, "io": 0.0}
    while state.generation < cfg.generations:
        gen = state.generation + 1
        t0 = time.perf_counter()
        rng = afpo.generation_rng(seed, gen)
        cands, state = afpo.ask(rng, state, params, enc)
        t1 = time.perf_counter()
        scores = evaluator(cands)
        t2 = time.perf_counter()
        state, metrics = afpo.tell(rng, cands, scores, state, params)
        t3 = time.perf_counter()
        wall = t3 - t0
        row = history_row(metrics, wall, evaluator.sim_seconds)
        history.append(row)
        timings["mutation"] += t1 - t0
        timings["expression"] += evaluator.expr_seconds
        timings["simulation"] += evaluator.sim_seconds
        timings["selection"] += t3 - t2
        log.info("seed %d gen %d/%d: best %.5f champion %.5f | %d evals, %.1f evals/s | fronts %s",
                 seed, gen, cfg.generations, metrics["best_performance"], metrics["champion_performance"],
                 metrics["evaluations_generation"], row["evals_per_second"], row["front_sizes"])
        if gen % cfg.checkpoint_every == 0 or gen == cfg.generations:
            t4 = time.perf_counter()
            checkpoint.save(ckdir, state, history, seed, fp, enc.to_dict)
            timings["io"] += time.perf_counter() - t4
        if stop_after is not None and gen >= stop_after:
            return RunResult(None, history, state, resumed_from, timings)  # type: ignore[arg-type]
    if state.best is None:
        raise RuntimeError(f"seed {seed}: no valid, stable design was found in {cfg.generations} generations")
    t4 = time.perf_counter()
    champ = write_outputs(out, cfg, seed, enc, state, history, env, provenance_extra)
    timings["io"] += time.perf_counter() - t4
    return RunResult(champ, history, state, resumed_from, timings)


def champion_id(cycle: int, seed: int) -> str:
    return f"c{cycle}-r{seed:03d}"


def write_outputs(out: Path, cfg: GeneratorConfig, seed: int, enc: CPPNEncoding, state: afpo.State,
                  history: list[dict], env: Environment, provenance_extra: dict | None = None) -> Design:
    best = state.best
    prov = {"cycle": cfg.cycle, "run": seed, "seed": seed, "generation": best.born,
            "fitness": best.performance, "stage": "generator", "environment": env.name,
            "generations": state.generation, "config": cfg.to_dict()}
    prov.update(provenance_extra or {})
    design = design_from_genotype(enc, best.genotype, champion_id(cfg.cycle, seed), prov)
    design.extra["lineage"] = {"individual": best.id, "parent": best.parent, "clade": best.clade,
                               "age": best.age, "born": best.born}
    design.extra["scores"] = {"generator": {"displacement": best.performance,
                                            "n_voxels": best.n_voxels, "n_contractile": best.n_contractile}}
    out.mkdir(parents=True, exist_ok=True)
    write_history(out / "history.csv", history)
    plot_fitness(out / "fitness.png", history, title=f"cycle {cfg.cycle}, run {seed}: AFPO (S5.1)")
    design.save(out / "champion.design.json")
    return design
