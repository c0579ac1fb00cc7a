"""AFPO (thesis S5.1): Pareto fronts and survivor selection on hand-built
populations, and the ask/tell generation step."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.evolve import afpo, pareto
from pipeline.evolve.afpo import Individual, Objective, Params, Score

SENSES3 = ["max", "min", "min"]            # performance, age, contractile
# hand-built population: (performance, age, contractile voxels)
POP = np.array([
    [1.0, 0, 5],    # 0 A  non-dominated
    [0.5, 0, 5],    # 1 B  dominated by A (and C)
    [0.5, 0, 1],    # 2 C  non-dominated only thanks to fewer contractile voxels
    [2.0, 3, 10],   # 3 D  non-dominated (best performance)
    [1.0, 1, 5],    # 4 E  dominated by A (older)
    [0.2, 5, 20],   # 5 F  dominated by everyone above
])


def test_fronts_by_hand():
    F = pareto.as_maximised(POP, SENSES3)
    fronts = pareto.pareto_fronts(F)
    assert [f.tolist() for f in fronts] == [[0, 2, 3], [1, 4], [5]]


def test_each_objective_matters():
    # without the contractile objective C (0.5, 0) is dominated by A (1.0, 0)
    F2 = pareto.as_maximised(POP[:, :2], ["max", "min"])
    assert 2 not in pareto.pareto_fronts(F2)[0]
    # without age, E (older copy of A) ties A exactly and joins the first front
    F_pc = pareto.as_maximised(POP[:, [0, 2]], ["max", "min"])
    assert pareto.pareto_fronts(F_pc)[0].tolist() == [0, 2, 3, 4]
    # performance only: a single best
    assert pareto.pareto_fronts(pareto.as_maximised(POP[:, :1], ["max"]))[0].tolist() == [3]
    # age: a brand-new poor individual is non-dominated on (performance, age)
    young = np.vstack([POP[:, :2], [[0.01, -1]]])
    assert 6 in pareto.pareto_fronts(pareto.as_maximised(young, ["max", "min"]))[0]


def test_selection_keeps_exactly_the_nondominated_set_first():
    rng = np.random.default_rng(0)
    chosen, sizes = pareto.select(POP, SENSES3, 3, POP[:, 0], rng)
    assert sorted(chosen) == [0, 2, 3] and sizes == [3, 2, 1]
    chosen, _ = pareto.select(POP, SENSES3, 5, POP[:, 0], rng)
    assert sorted(chosen) == [0, 1, 2, 3, 4]          # whole fronts while they fit


def test_partial_front_filled_in_proportion_to_performance():
    picks = {1: 0, 4: 0}
    for s in range(3000):
        chosen, _ = pareto.select(POP, SENSES3, 4, POP[:, 0], np.random.default_rng(s))
        assert sorted(chosen[:3]) == [0, 2, 3] and len(chosen) == 4
        picks[chosen[3]] += 1
    # B has performance 0.5, E has 1.0 -> E chosen with probability 2/3
    assert picks[4] / 3000 == pytest.approx(2 / 3, abs=0.03)


def test_zero_performance_front_is_filled_uniformly():
    vals = np.array([[0.0, 0, 1], [0.0, 0, 1], [0.0, 0, 1], [0.0, 0, 1]])
    chosen, _ = pareto.select(vals, SENSES3, 2, vals[:, 0], np.random.default_rng(1))
    assert len(set(chosen)) == 2


def test_ties_and_code_ranking():
    vals = np.array([[1.0, 0, 1], [1.0, 0, 1], [0.5, 0, 1]])
    F = pareto.as_maximised(vals, SENSES3)
    assert pareto.pareto_fronts(F)[0].tolist() == [0, 1]
    fr = pareto.pareto_fronts(F, ids=[7, 9, 3], tie_break="newer")
    assert fr[0].tolist() == [1]                      # the newer of two exact ties wins
    # published "Pareto level" = number of dominators: F is dominated by 5
    lv = pareto.pareto_fronts(pareto.as_maximised(POP, SENSES3), ranking="count")
    assert [f.tolist() for f in lv][0] == [0, 2, 3] and lv[-1].tolist() == [5]


def test_bad_sense_is_an_error():
    with pytest.raises(ValueError, match="sense"):
        pareto.as_maximised(POP, ["max", "down", "min"])
    with pytest.raises(ValueError, match="unknown objective"):
        Objective("speed", "max")
    with pytest.raises(ValueError, match="displacement"):
        Params(objectives=(Objective("age", "min"),))


def _ind(i, perf, age, con, valid=True):
    return Individual(i, None, age, None, i, 0, perf, 10, con, valid, True, True)


def test_invalid_individuals_are_dominated_by_all_valid():
    pop = [_ind(0, 0.0, 100, 50), _ind(1, 0.0, 0, 0, valid=False)]
    M = afpo.objective_matrix(pop, afpo.DEFAULT_OBJECTIVES)
    F = pareto.as_maximised(M, ["max", "min", "min"])
    assert pareto.pareto_fronts(F)[0].tolist() == [0]


class ToyEncoding:
    """Genotype = an integer; mutation adds 1; random draws 0..9."""

    def random(self, rng):
        return int(rng.integers(10))

    def mutate(self, g, rng):
        return g + 1


def _scores(cands):
    return [Score(float(c.genotype), 10, 1 + c.genotype % 3, True) for c in cands]


def test_ask_tell_generation_step():
    params = Params(population_size=6, n_random=1)
    enc = ToyEncoding()
    state = afpo.init(params)
    rng = afpo.generation_rng(1, 0)
    cands, state = afpo.ask(rng, state, params, enc)
    assert len(cands) == 6 and all(c.age == 0 and c.parent is None for c in cands)
    state, m = afpo.tell(rng, cands, _scores(cands), state, params)
    assert state.generation == 0 and len(state.population) == 6 and m["evaluations"] == 6
    parents = state.population
    rng = afpo.generation_rng(1, 1)
    cands, state2 = afpo.ask(rng, state, params, enc)
    assert len(cands) == 7                                  # one child per parent + one random
    for p, c in zip(parents, cands[:6]):
        assert c.parent == p.id and c.clade == p.clade and c.age == p.age + 1
        assert c.genotype == p.genotype + 1
    assert cands[6].age == 0 and cands[6].parent is None and cands[6].clade == cands[6].id
    assert len({c.id for c in cands} | {p.id for p in parents}) == 13
    state3, m = afpo.tell(rng, cands, _scores(cands), state2, params)
    assert len(state3.population) == 6 and state3.generation == 1 and m["evaluations"] == 13
    ages = {p.id: p.age for p in state3.population}
    for p in parents:
        if p.id in ages:
            assert ages[p.id] == p.age + 1                  # parents aged by one
    assert state3.best.performance == max(c.genotype for c in cands + list(parents))


def test_generation_rng_is_a_function_of_seed_and_generation():
    a = afpo.generation_rng(3, 17).random(4)
    b = afpo.generation_rng(3, 17).random(4)
    c = afpo.generation_rng(3, 18).random(4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
