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
from pipeline.design import load_design
from pipeline.encoding.genotype import (CPPNEncoding, Genotype, Validity, design_from_genotype,
                                        genotype_from_dict)
from pipeline.evolve import afpo, checkpoint
from pipeline.evolve.config import ConfigError, GeneratorConfig
from pipeline.evolve.history import champion_id, history_row, plot_fitness, write_history
from pipeline.build_rules import check_conditionals
from pipeline.sim import Environment, load_environment, simulate
from pipeline.tasks.scores import surface_to_volume

log = logging.getLogger("xenoloop.evolve")


def make_encoding(cfg: GeneratorConfig) -> CPPNEncoding:
    """The CPPN encoding (S4.1) with the validity rules; under
    ``build_mode: validity`` the build constraints (S7.2) are validity rules
    too, so an offending child is re-mutated and a random individual redrawn.

    Parameters
    ----------
    cfg : GeneratorConfig

    Returns
    -------
    CPPNEncoding
    """
    build = cfg.build_constraints if cfg.build_mode == "validity" else ()
    return CPPNEncoding(lattice=cfg.lattice, phase_mode=cfg.phase_mode, phase_range=cfg.phase_range,
                        style=cfg.cppn_style, max_tries=cfg.max_neutral_tries,
                        mutation_mode=cfg.mutation_mode, retry_invalid=cfg.retry_invalid,
                        validity=Validity(cfg.min_fill, cfg.min_contractile, build, cfg.build_filter),
                        empty_cells=task_empty_cells(cfg))


def task_empty_cells(cfg: GeneratorConfig) -> tuple[tuple[int, int, int], ...]:
    """Cells the task masks out of every design: the transport pouch (S10.2), else none.

    Parameters
    ----------
    cfg : GeneratorConfig
        Its ``task`` and ``lattice``; a transport lattice that cannot hold the
        pouch is a :class:`ConfigError`.

    Returns
    -------
    tuple of (int, int, int)
        Lattice cells kept empty (the pouch), or ``()``.
    """
    if cfg.task != "transport":
        return ()
    from pipeline.tasks.scores import pouch_mask
    try:
        mask = pouch_mask(cfg.lattice)
    except ValueError as exc:
        raise ConfigError("generator", "lattice", f"task transport: {exc} (thesis S10.2: 10x10x9)") from None
    return tuple(tuple(int(v) for v in c) for c in np.argwhere(mask))


def task_simulate_fn(cfg: GeneratorConfig, simulate_fn: Callable[..., list]) -> Callable[..., list]:
    """The generator's simulation for its task: designs alone (locomotion,
    and aggregation, which is scored together only after evolution, S10.4),
    else each design in its task's scene (:class:`pipeline.tasks.evaluate.TaskSimulator`).
    A ``simulate_fn`` other than :func:`pipeline.sim.simulate` (a test's) is kept.

    Parameters
    ----------
    cfg : GeneratorConfig
        Its ``task`` (and ``lattice``, warned about when not the thesis's).
    simulate_fn : callable
        The generator's simulation of a list of designs.

    Returns
    -------
    callable
        ``simulate_fn``, or a :class:`pipeline.tasks.evaluate.TaskSimulator`.
    """
    from pipeline.tasks import SCENE_TASKS
    if cfg.task not in SCENE_TASKS or simulate_fn is not simulate:
        return simulate_fn
    from pipeline.tasks.evaluate import PAPER_LATTICE, TaskSimulator
    if cfg.task in PAPER_LATTICE and tuple(cfg.lattice) != PAPER_LATTICE[cfg.task]:
        log.warning("task %s on a %s workspace; the thesis used %s (config/tasks/%s.yaml)", cfg.task,
                    "x".join(map(str, cfg.lattice)), "x".join(map(str, PAPER_LATTICE[cfg.task])), cfg.task)
    return TaskSimulator(cfg.task)


def make_params(cfg: GeneratorConfig) -> afpo.Params:
    """AFPO's parameters; under ``build_mode: objective`` the number of
    build constraints failed is one more objective (minimised).

    Parameters
    ----------
    cfg : GeneratorConfig

    Returns
    -------
    afpo.Params
    """
    objectives = [afpo.Objective(n, s) for n, s in cfg.objectives]
    if cfg.build_constraints and cfg.build_mode == "objective" and "build_failures" not in dict(cfg.objectives):
        objectives.append(afpo.Objective("build_failures", "min"))
    return afpo.Params(population_size=cfg.population, n_random=cfg.n_random, objectives=tuple(objectives),
                       ranking=cfg.ranking, tie_break=cfg.tie_break)


def build_failures(body: np.ndarray, cfg: GeneratorConfig) -> int:
    """How many of the configured build constraints a body fails, by the
    build filter's rules (S7.2).

    Parameters
    ----------
    body : ndarray of int
        Lattice of cell values (0 empty, 1 passive, 2 contractile).
    cfg : GeneratorConfig
        ``build_constraints`` and the build filter's thresholds.

    Returns
    -------
    int
        0 to ``len(cfg.build_constraints)``.
    """
    return sum(not c.passed for c in check_conditionals(body, cfg.build_constraints, cfg.build_filter))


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
    count_build_failures: Callable[[np.ndarray], int] | None = None   # build_mode objective
    measure_surface: bool = False       # S10.3: surface area to volume is an objective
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
            nb = self.count_build_failures(ph.body) if self.count_build_failures else 0
            sv = surface_to_volume(ph.body) if self.measure_surface else 0.0
            slots.append((i, n_vox, n_con, nb, sv))
        t1 = time.perf_counter()
        results = self.simulate_fn(designs, self.env, seconds=self.seconds, settle=self.settle) if designs else []
        self.sim_seconds = time.perf_counter() - t1
        self.expr_seconds = t1 - t0
        for (i, n_vox, n_con, nb, sv), r in zip(slots, results):
            ok = bool(r.stable) and np.isfinite(r.displacement)
            scores[i] = afpo.Score(float(r.displacement) if ok else 0.0, n_vox, n_con, valid=True,
                                   stable=ok, note=None if ok else (r.error or "unstable"), build_failures=nb,
                                   surface_to_volume=sv)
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


def run_evolution(cfg: GeneratorConfig, run: int, out: str | Path, env: Environment | None = None,
                  simulate_fn: Callable[..., list] = simulate, stop_after: int | None = None,
                  provenance_extra: dict | None = None, warm_start: Sequence[Genotype] = ()) -> RunResult:
    """Run (or resume, or extend) trial ``run`` to ``cfg.generations``.

    The trial's random seed is :func:`pipeline.evolve.afpo.run_seed` of
    (run, cfg.cycle, cfg.base_seed): the run number itself in cycle 1 with
    the default base seed (S5.1). ``warm_start``: genotypes (an earlier
    cycle's champions) that open the first population; one that is invalid
    under this config (e.g. a new build constraint) is re-mutated until
    valid (:meth:`CPPNEncoding.mutate`). ``stop_after`` ends the
    process-equivalent early after that generation (a simulated kill, for
    tests) without writing the final outputs.

    Parameters
    ----------
    cfg : GeneratorConfig
        Lattice, budget, environment, validity and selection settings.
    run : int
        Run number.
    out : str or Path
        The run's folder: ``checkpoint/``, ``history.csv``, ``fitness.png``,
        ``champion.design.json``.
    env : Environment, optional
        Default: ``cfg.environment``.
    simulate_fn : callable
        The batch simulator (tests substitute a stub).
    stop_after : int, optional
        As above.
    provenance_extra : dict, optional
        Added to the champion's provenance.
    warm_start : sequence of Genotype
        As above.

    Returns
    -------
    RunResult
        Champion design, history rows, final state, the generation resumed
        from (or None) and timings.
    """
    if cfg.algorithm != "afpo" and cfg.task != "locomotion":
        raise ConfigError("generator", "task", f"task {cfg.task!r} needs algorithm afpo (the thesis's S10 "
                                               f"runs); {cfg.algorithm!r} evolves for locomotion only")
    if cfg.algorithm != "afpo":   # the policy-gradient baseline (S5.5, Fig. S16)
        from pipeline.evolve.pgpe import SGDRE_RESTART_EVERY
        from pipeline.evolve.pgpe_run import run_pgpe

        if warm_start:
            raise ConfigError("generator", "warm_start", f"algorithm {cfg.algorithm!r} has no genomes to warm-start")
        return run_pgpe(cfg, run, out, env=env, simulate_fn=simulate_fn, stop_after=stop_after,
                        restart_every=SGDRE_RESTART_EVERY if cfg.algorithm == "pgpe-restart" else None,
                        provenance_extra=provenance_extra)  # type: ignore[return-value]
    out = Path(out)
    ckdir = out / "checkpoint"
    seed = afpo.run_seed(run, cfg.cycle, cfg.base_seed)
    enc = make_encoding(cfg)
    params = make_params(cfg)
    env = env or load_environment(cfg.environment)
    fp = cfg.fingerprint()
    fp["environment"] = env.to_dict()
    if warm_start:
        fp["warm_start"] = [enc.to_dict(g) for g in warm_start]
    loaded = checkpoint.load(ckdir, seed, fp, _genotype_loader)
    resumed_from = None
    if loaded is not None:
        state, history = loaded
        resumed_from = state.generation
        if state.generation > cfg.generations:
            raise ConfigError(ckdir / checkpoint.FILENAME, "generation",
                              f"checkpoint is at generation {state.generation}, beyond --generations "
                              f"{cfg.generations}; use another --out or more generations")
        log.info("run %d (seed %d): resuming from checkpoint at generation %d", run, seed, state.generation)
    else:
        state, history = afpo.init(params), []
    counter = (lambda body: build_failures(body, cfg)) if cfg.build_constraints and cfg.build_mode == "objective" else None
    evaluator = Evaluator(enc, env, cfg.seconds, cfg.settle, task_simulate_fn(cfg, simulate_fn), counter,
                          measure_surface="surface_to_volume" in dict(cfg.objectives))
    timings = {"mutation": 0.0, "expression": 0.0, "simulation": 0.0, "selection": 0.0, "io": 0.0}
    while state.generation < cfg.generations:
        gen = state.generation + 1
        t0 = time.perf_counter()
        rng = afpo.generation_rng(seed, gen)
        seeds = _repair(enc, warm_start, rng) if gen == 0 else ()
        cands, state = afpo.ask(rng, state, params, enc, seeds=seeds)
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
        log.info("run %d gen %d/%d: best %.5f champion %.5f | %d evals, %d invalid, %.1f evals/s | fronts %s",
                 run, gen, cfg.generations, metrics["best_performance"], metrics["champion_performance"],
                 metrics["evaluations_generation"], metrics["invalid"], row["evals_per_second"],
                 row["front_sizes"])
        if gen % cfg.checkpoint_every == 0 or gen == cfg.generations:
            t4 = time.perf_counter()
            checkpoint.save(ckdir, state, history, seed, fp, enc.to_dict)
            timings["io"] += time.perf_counter() - t4
        if stop_after is not None and gen >= stop_after:
            return RunResult(None, history, state, resumed_from, timings)  # type: ignore[arg-type]
    if state.best is None:
        raise RuntimeError(f"run {run} (seed {seed}): no valid, stable design was found in "
                           f"{cfg.generations} generations")
    t4 = time.perf_counter()
    champ = write_outputs(out, cfg, run, enc, state, history, env, provenance_extra, seed=seed)
    timings["io"] += time.perf_counter() - t4
    return RunResult(champ, history, state, resumed_from, timings)


def _repair(enc: CPPNEncoding, genotypes: Sequence[Genotype], rng: np.random.Generator) -> list[Genotype]:
    """Warm-start genotypes, each made valid under the current rules: kept
    as is when valid, else re-mutated (the mutation's own retries accept a
    valid child only)."""
    out = []
    for g in genotypes:
        if enc.invalid_reason(enc.express(g)) is not None:
            g = enc.mutate(g, rng)
        out.append(g)
    return out


def load_warm_start(paths: Sequence[str | Path], cfg: GeneratorConfig) -> list[Genotype]:
    """The genotypes of an earlier cycle's champions (design files, or
    folders of them, sorted by name) for ``warm_start``; a design without a
    genome, or one evolved on another lattice or phase mode, is an error
    naming the file.

    Parameters
    ----------
    paths : sequence of str or Path
        Design files or folders.
    cfg : GeneratorConfig
        Lattice and phase mode they must match.

    Returns
    -------
    list of Genotype

    Raises
    ------
    ConfigError
        A file without a genome or of another lattice or phase mode.
    """
    files: list[Path] = []
    for p in map(Path, paths):
        files += sorted(p.glob("*.design.json")) if p.is_dir() else [p]
    out = []
    for f in files:
        d = load_design(f)
        if "genome" not in d.extra:
            raise ConfigError(f, "genome", "warm start needs the champion's genome (extra field 'genome')")
        enc, g = genotype_from_dict(d.extra["genome"], str(f))
        if tuple(enc.lattice) != tuple(cfg.lattice) or enc.phase_mode != cfg.phase_mode:
            raise ConfigError(f, "genome", f"lattice {list(enc.lattice)} / phase_mode {enc.phase_mode} does not "
                                           f"match generator.lattice {list(cfg.lattice)} / {cfg.phase_mode}")
        out.append(g)
    return out


def write_outputs(out: Path, cfg: GeneratorConfig, run: int, enc: CPPNEncoding, state: afpo.State,
                  history: list[dict], env: Environment, provenance_extra: dict | None = None,
                  seed: int | None = None) -> Design:
    """Write a finished run's champion, history and fitness plot.

    Parameters
    ----------
    out : Path
        The run's folder.
    cfg : GeneratorConfig
    run : int
        Run number.
    enc : CPPNEncoding
        Expresses the champion's genotype as a design.
    state : afpo.State
        The final state (its ``best`` is the champion).
    history : list of dict
        ``history.csv`` rows.
    env : Environment
        Named in the provenance.
    provenance_extra : dict, optional
        Added to the provenance.
    seed : int, optional
        The run's seed (default :func:`pipeline.evolve.afpo.run_seed`).

    Returns
    -------
    Design
        The champion, with lineage and generator scores, as written to
        ``champion.design.json``.
    """
    best = state.best
    seed = afpo.run_seed(run, cfg.cycle, cfg.base_seed) if seed is None else seed
    prov = {"cycle": cfg.cycle, "run": run, "seed": seed, "generation": best.born,
            "fitness": best.performance, "stage": "generator", "environment": env.name,
            "generations": state.generation, "config": cfg.to_dict()}
    prov.update(provenance_extra or {})
    design = design_from_genotype(enc, best.genotype, champion_id(cfg.cycle, run), prov)
    design.extra["lineage"] = {"individual": best.id, "parent": best.parent, "clade": best.clade,
                               "age": best.age, "born": best.born}
    design.extra["scores"] = {"generator": {"displacement": best.performance, "seconds": cfg.seconds,
                                            "n_voxels": best.n_voxels, "n_contractile": best.n_contractile,
                                            "build_constraints": list(cfg.build_constraints),
                                            "build_mode": cfg.build_mode,
                                            "build_failures": best.build_failures}}
    if cfg.task != "locomotion":     # the score is the task's (docs/tasks.md), not the design's displacement
        design.extra["scores"]["generator"].update(task=cfg.task, score=best.performance,
                                                   surface_to_volume=best.surface_to_volume)
    out.mkdir(parents=True, exist_ok=True)
    write_history(out / "history.csv", history)
    title = f"cycle {cfg.cycle}, run {run}: AFPO (S5.1)" + ("" if cfg.task == "locomotion" else f", task {cfg.task}")
    plot_fitness(out / "fitness.png", history, title=title)
    design.save(out / "champion.design.json")
    return design
