"""Age-Fitness Pareto Optimisation, AFPO (Schmidt & Lipson 2011; thesis S5.1).

evosax-style interface over immutable dataclasses::

    params = Params(population_size=50)
    state = init(params)
    for gen in range(G + 1):
        rng = generation_rng(seed, state.generation + 1)
        candidates, state = ask(rng, state, params, encoding)
        scores = evaluate(candidates)                  # one batched simulate() call
        state, metrics = tell(rng, candidates, scores, state, params)

The first ``ask`` returns ``population_size`` random individuals of age 0.
Every later ``ask`` returns one mutated child per parent (the child inherits
the parent's age, and is then aged with it: age + 1) followed by
``n_random`` new random individuals of age 0 (S5.1: 50 + 50 + 1 = 101).
``tell`` ages the parents by one, merges them with the scored candidates and
selects back to ``population_size`` by Pareto fronts over the configured
objectives (default: performance max, age min, contractile voxels min),
keeping whole fronts while they fit and filling the rest stochastically in
proportion to performance (``pareto.select``).

The champion is the most performant valid, stable individual ever scored
(earliest wins ties); with build constraints as an objective
(``generator.build_mode: objective``) one failing fewer of them comes first
(:func:`champion_key`). Under ``build_mode: validity`` (the default when
``generator.build_constraints`` is set) a design failing one of the build
filter's conditionals (S7.2) is invalid like an under-filled one, so it is
never simulated and never a champion.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Callable, Sequence, TypeAlias

import numpy as np

from pipeline.evolve import pareto

#: objective name -> (individual -> value); "displacement" is the S5.2 performance
OBJECTIVE_FUNCS: dict[str, Callable[["Individual"], float]] = {
    "displacement": lambda i: i.performance,
    "performance": lambda i: i.performance,
    "age": lambda i: float(i.age),
    "contractile": lambda i: float(i.n_contractile),
    "passive": lambda i: float(i.n_voxels - i.n_contractile),
    "voxels": lambda i: float(i.n_voxels),
    # build constraints as an objective (generator.build_mode: objective): conditionals failed
    "build_failures": lambda i: float(i.build_failures),
    # S10.3 expulsion: exposed faces per voxel (pipeline.tasks.scores.surface_to_volume), maximised for limbs
    "surface_to_volume": lambda i: float(i.surface_to_volume),
}
PERFORMANCE_NAMES = ("displacement", "performance")


@dataclass(frozen=True)
class Objective:
    name: str
    sense: str  # "max" | "min"

    def __post_init__(self) -> None:
        if self.name not in OBJECTIVE_FUNCS:
            raise ValueError(f"unknown objective {self.name!r}; known: {sorted(OBJECTIVE_FUNCS)}")
        if self.sense not in pareto.SENSES:
            raise ValueError(f"objective {self.name!r}: sense must be 'max' or 'min', got {self.sense!r}")


DEFAULT_OBJECTIVES: tuple[Objective, ...] = (Objective("displacement", "max"), Objective("age", "min"),
                                             Objective("contractile", "min"))


@dataclass(frozen=True)
class Params:
    """AFPO hyper-parameters (S5.1 values as defaults)."""

    population_size: int = 50
    n_random: int = 1
    objectives: tuple[Objective, ...] = DEFAULT_OBJECTIVES
    ranking: str = "fronts"
    tie_break: str = "none"

    def __post_init__(self) -> None:
        if self.population_size < 2:
            raise ValueError(f"population_size must be >= 2, got {self.population_size}")
        if self.n_random < 0:
            raise ValueError(f"n_random must be >= 0, got {self.n_random}")
        if not any(o.name in PERFORMANCE_NAMES for o in self.objectives):
            raise ValueError("objectives must include 'displacement' (the S5.2 performance)")
        if self.ranking not in pareto.RANKINGS:
            raise ValueError(f"ranking must be one of {pareto.RANKINGS}")
        if self.tie_break not in pareto.TIE_BREAKS:
            raise ValueError(f"tie_break must be one of {pareto.TIE_BREAKS}")


@dataclass(frozen=True)
class Individual:
    """A member of the population. ``clade`` is the id of the random,
    parentless ancestor; ``born`` the generation it was created in."""

    id: int
    genotype: Any
    age: int
    parent: int | None
    clade: int
    born: int
    performance: float = 0.0
    n_voxels: int = 0
    n_contractile: int = 0
    valid: bool = False
    stable: bool = True
    evaluated: bool = False
    note: str | None = None
    build_failures: int = 0      # build constraints (S7.2) failed; always 0 under build_mode validity
    surface_to_volume: float = 0.0   # S10.3 expulsion; measured only when it is an objective

    def objective(self, name: str) -> float:
        return float(OBJECTIVE_FUNCS[name](self))


Population: TypeAlias = tuple[Individual, ...]


@dataclass(frozen=True)
class Score:
    """What evaluation tells AFPO about one candidate."""

    performance: float
    n_voxels: int
    n_contractile: int
    valid: bool
    stable: bool = True
    note: str | None = None
    build_failures: int = 0
    surface_to_volume: float = 0.0


@dataclass(frozen=True)
class State:
    generation: int = -1                # last completed generation (-1: none yet)
    population: Population = ()
    next_id: int = 0
    evaluations: int = 0                # simulations run so far
    best: Individual | None = None
    meta: dict = field(default_factory=dict)


def init(params: Params) -> State:
    """The state before the first generation (S5.1).

    Parameters
    ----------
    params : Params
        AFPO parameters (unused; kept for the ``init / ask / tell`` interface).

    Returns
    -------
    State
        No population, generation -1.
    """
    return State()


def ask(rng: np.random.Generator, state: State, params: Params, encoding: Any,
        seeds: Sequence[Any] = ()) -> tuple[list[Individual], State]:
    """Candidates of the next generation (see module docstring). ``seeds``:
    genotypes that take the place of the first random individuals of the
    first generation (a warm start from an earlier cycle's champions); each
    is a new clade of age 0.

    Parameters
    ----------
    rng : numpy.random.Generator
        This generation's randomness (:func:`generation_rng`).
    state : State
        The population after the last :func:`tell`.
    params : Params
        Population size and random injections per generation.
    encoding : object
        Provides ``random(rng)`` and ``mutate(genotype, rng)`` (the CPPN
        encoding of S4.1).
    seeds : sequence of genotypes, optional
        Warm-start genotypes for the first generation.

    Returns
    -------
    candidates : list of Individual
        The first generation: ``population_size`` random individuals; later:
        one mutated child per survivor (age inherited + 1) and ``n_random``
        new random individuals of age 0.
    state : State
        ``state`` with its id counter advanced.
    """
    gen = state.generation + 1
    nid = state.next_id
    out: list[Individual] = []
    if not state.population:
        for i in range(params.population_size):
            g = seeds[i] if i < len(seeds) else encoding.random(rng)
            out.append(Individual(nid, g, 0, None, nid, gen))
            nid += 1
    else:
        for p in state.population:
            g = encoding.mutate(p.genotype, rng)
            out.append(Individual(nid, g, p.age + 1, p.id, p.clade, gen))
            nid += 1
        for _ in range(params.n_random):
            out.append(Individual(nid, encoding.random(rng), 0, None, nid, gen))
            nid += 1
    return out, replace(state, next_id=nid)


def objective_matrix(pop: Sequence[Individual], objectives: Sequence[Objective]) -> np.ndarray:
    """(N, M) objective values; an invalid or unstable individual gets the
    worst possible value in every objective, so any valid one dominates it.

    Parameters
    ----------
    pop : sequence of Individual
        The pool to rank.
    objectives : sequence of Objective
        Names (keys of :data:`OBJECTIVE_FUNCS`: ``displacement``, ``age``,
        ``contractile``, ``build_failures``, ...) and senses.

    Returns
    -------
    ndarray, shape (len(pop), len(objectives))
        Raw values in the objectives' own senses.
    """
    M = np.empty((len(pop), len(objectives)))
    for i, ind in enumerate(pop):
        ok = ind.valid and ind.stable
        for j, o in enumerate(objectives):
            if ok:
                M[i, j] = ind.objective(o.name)
            else:
                M[i, j] = -np.inf if o.sense == "max" else np.inf
    return M


def tell(rng: np.random.Generator, candidates: Sequence[Individual], scores: Sequence[Score],
         state: State, params: Params) -> tuple[State, dict]:
    """Score candidates, age parents, select survivors (S5.1).

    Parameters
    ----------
    rng : numpy.random.Generator
        Randomness of the stochastic fill.
    candidates : sequence of Individual
        The candidates :func:`ask` returned.
    scores : sequence of Score
        One per candidate, in the same order.
    state : State
        The state :func:`ask` returned.
    params : Params
        Population size, objectives, ranking and tie-break rules.

    Returns
    -------
    state : State
        The survivors (parents aged by one, children scored), generation
        + 1, evaluations counted and the champion updated.
    metrics : dict
        Best and median performance, champion, evaluations, invalid and
        unstable counts, front sizes, mean age (a ``history.csv`` row's
        content).

    Raises
    ------
    ValueError
        When the numbers of candidates and scores differ.
    """
    if len(candidates) != len(scores):
        raise ValueError(f"{len(candidates)} candidates but {len(scores)} scores")
    scored = [replace(c, performance=float(s.performance), n_voxels=int(s.n_voxels),
                      n_contractile=int(s.n_contractile), valid=bool(s.valid), stable=bool(s.stable),
                      evaluated=True, note=s.note, build_failures=int(s.build_failures),
                      surface_to_volume=float(s.surface_to_volume))
              for c, s in zip(candidates, scores)]
    parents = [replace(p, age=p.age + 1) for p in state.population]
    pool = parents + scored
    objs = objective_matrix(pool, params.objectives)
    perf = np.array([p.performance if (p.valid and p.stable) else 0.0 for p in pool])
    k = min(params.population_size, len(pool))
    chosen, front_sizes = pareto.select(objs, [o.sense for o in params.objectives], k, perf, rng,
                                        ids=[p.id for p in pool], tie_break=params.tie_break,
                                        ranking=params.ranking)
    survivors = tuple(pool[i] for i in chosen)
    best = state.best
    for c in scored:
        if c.valid and c.stable and (best is None or champion_key(c) > champion_key(best)):
            best = c
    n_sim = sum(1 for s in scores if s.valid)
    new_state = replace(state, generation=state.generation + 1, population=survivors,
                        evaluations=state.evaluations + n_sim, best=best)
    perf_pop = np.array([p.performance if (p.valid and p.stable) else 0.0 for p in survivors])
    metrics = {
        "generation": new_state.generation,
        "best_performance": float(perf_pop.max()) if len(perf_pop) else 0.0,
        "median_performance": float(np.median(perf_pop)) if len(perf_pop) else 0.0,
        "champion_performance": float(best.performance) if best else 0.0,
        "champion_id": best.id if best else -1,
        "evaluations": new_state.evaluations,
        "evaluations_generation": n_sim,
        "invalid": sum(1 for s in scores if not s.valid),
        "unstable": sum(1 for s in scores if s.valid and not s.stable),
        "front_sizes": front_sizes,
        "mean_age": float(np.mean([p.age for p in survivors])) if survivors else 0.0,
    }
    return new_state, metrics


def champion_key(ind: Individual) -> tuple[float, float]:
    """Champion order: fewer build constraints failed first (only ever
    non-zero under build_mode objective), then performance (S5.1).

    Parameters
    ----------
    ind : Individual
        A valid, stable individual.

    Returns
    -------
    tuple of float
        Larger is better: (-build_failures, performance).
    """
    return (-float(ind.build_failures), float(ind.performance))


def run_seed(run: int, cycle: int = 1, base_seed: int = 0) -> int:
    """The random seed of run ``run`` of design-manufacture cycle ``cycle``.

    Cycle 1 uses ``base_seed + run`` (S5.1: seed = run number 1..100 with
    the default base seed 0). A later cycle draws its own seed from
    (base_seed + run, cycle), so cycle N+1 does not replay cycle N.

    Parameters
    ----------
    run : int
        Run number (1..runs).
    cycle : int
        Design-manufacture cycle (1 = the first).
    base_seed : int
        The workflow's ``generator.base_seed``.

    Returns
    -------
    int
        The seed.
    """
    s = int(base_seed) + int(run)
    if int(cycle) <= 1:
        return s
    return int(np.random.SeedSequence([s, int(cycle)]).generate_state(1)[0])


def generation_rng(seed: int, generation: int) -> np.random.Generator:
    """The randomness of one generation, derived only from (seed,
    generation): a run resumed from any checkpoint, or extended to more
    generations, draws exactly what an uninterrupted run would.

    Parameters
    ----------
    seed : int
        The run's seed (:func:`run_seed`).
    generation : int
        Generation number (0 = the first).

    Returns
    -------
    numpy.random.Generator
    """
    return np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(int(generation),)))
