"""The searches compared on an enumerated workspace (thesis S5.4, S5.5):
AFPO with a direct encoding (S5.1) and PGPE + Adam on the ternary threshold
policy, with or without restarts (SGDre). An evaluation is a look-up of the
enumerated score; only valid designs count, for every algorithm alike."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.design import CONTRACTILE, EMPTY
from pipeline.encoding.genotype import DirectEncoding, Validity
from pipeline.evolve import afpo, pgpe
from pipeline.lattice import largest_component

ALGORITHMS = ("afpo", "pgpe", "pgpe-restart")


@dataclass
class SearchResult:
    """One search on one pattern: whether and when it evaluated the optimum,
    and its best-so-far curve."""

    found: bool
    evaluations_needed: int | None
    best: float
    curve: list[tuple[int, float]]       # (evaluations so far, best score so far) per generation
    generations: int
    restarts: int = 0
    distinct: int = 0                    # distinct designs among the counted evaluations


class _Counter:
    """Counts valid evaluations up to the budget and notes when the optimum
    was first evaluated (the same bookkeeping for every algorithm)."""

    def __init__(self, optimum: float, budget: int, tol: float):
        self.optimum, self.budget, self.tol = optimum, budget, tol
        self.evals, self.best, self.needed = 0, -np.inf, None
        self.curve: list[tuple[int, float]] = []
        self.seen: set[bytes] = set()

    def score(self, table: dict[bytes, float], body: np.ndarray, valid: bool) -> tuple[float, bool]:
        """(score, counted)."""
        key = body.tobytes()
        s = table.get(key, 0.0) if valid else 0.0
        if not valid or self.evals >= self.budget:
            return s, False
        self.evals += 1
        self.seen.add(key)
        self.best = max(self.best, s)
        if self.needed is None and s >= self.optimum - self.tol:
            self.needed = self.evals
        return s, True

    def done(self) -> bool:
        return self.needed is not None or self.evals >= self.budget


def afpo_search(table: dict[bytes, float], phase: np.ndarray, optimum: float, budget: int, seed: int,
                population: int = 50, tol: float = 1e-12) -> SearchResult:
    """AFPO (S5.1) with a direct encoding; evaluation = enumerated score."""
    enc = DirectEncoding(phase=phase, validity=Validity(min_fill=0.0, min_contractile=1))
    params = afpo.Params(population_size=population, n_random=1,
                         objectives=(afpo.Objective("displacement", "max"), afpo.Objective("age", "min")))
    state = afpo.init(params)
    c = _Counter(optimum, budget, tol)
    gen = 0
    while not c.done():
        rng = afpo.generation_rng(seed, gen)
        cands, state = afpo.ask(rng, state, params, enc)
        scores = []
        for cand in cands:
            ph = enc.express(cand.genotype)
            body, valid = ph.body, enc.invalid_reason(ph) is None
            s, _ = c.score(table, body, valid)
            scores.append(afpo.Score(s, int(np.count_nonzero(body)),
                                     int(np.count_nonzero(body == CONTRACTILE)), valid))
        state, _ = afpo.tell(rng, cands, scores, state, params)
        c.curve.append((c.evals, float(c.best)))
        gen += 1
    return SearchResult(c.needed is not None, c.needed, float(c.best), c.curve, gen, 0, len(c.seen))


def pgpe_search(table: dict[bytes, float], shape: tuple[int, int, int], optimum: float, budget: int, seed: int,
                population: int = 50, restart_every: int | None = None, tol: float = 1e-12) -> SearchResult:
    """PGPE + Adam on the ternary threshold policy (S5.5); ``restart_every``
    evaluations: SGDre. A sample's design is its largest component (S2);
    evaluation = enumerated score, 0 for an invalid design."""
    params = pgpe.Params(population_size=population, restart_every=restart_every)
    state = pgpe.init(int(np.prod(shape)), params)
    validity = Validity(min_fill=0.0, min_contractile=1)
    c = _Counter(optimum, budget, tol)
    cache: dict[bytes, tuple[np.ndarray, bool]] = {}
    gen = 0
    while not c.done():
        x, state = pgpe.ask(pgpe.generation_rng(seed, gen), state, params)
        cells = pgpe.ternary(x, params, shape)
        scores, counted = np.zeros(len(x)), 0
        for i, cl in enumerate(cells):
            key = cl.tobytes()
            if key not in cache:
                body = cl.copy()
                if (cl > 0).any():
                    body[~largest_component(cl > 0)] = EMPTY
                cache[key] = (body, validity.check(body) is None)
            body, valid = cache[key]
            scores[i], was = c.score(table, body, valid)
            counted += was
        state, _ = pgpe.tell(x, scores, state, params, n_evaluations=counted)
        c.curve.append((c.evals, float(c.best)))
        gen += 1
    return SearchResult(c.needed is not None, c.needed, float(c.best), c.curve, gen, state.restarts, len(c.seen))


def search(algorithm: str, table: dict[bytes, float], phase: np.ndarray, optimum: float, budget: int,
           seed: int, population: int = 50, restart_every: int = pgpe.SGDRE_RESTART_EVERY) -> SearchResult:
    """One algorithm of :data:`ALGORITHMS` on one pattern."""
    if algorithm == "afpo":
        return afpo_search(table, phase, optimum, budget, seed, population)
    if algorithm == "pgpe":
        return pgpe_search(table, phase.shape, optimum, budget, seed, population, None)
    if algorithm == "pgpe-restart":
        return pgpe_search(table, phase.shape, optimum, budget, seed, population, restart_every)
    raise ValueError(f"unknown algorithm {algorithm!r}; known: {', '.join(ALGORITHMS)}")
