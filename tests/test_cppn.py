"""CPPN genome (thesis S4.1): expression, mutation operators, neutral
retries, pruning, serialisation and upscaling (Fig. S18)."""

from __future__ import annotations

import json
import math
import time

import networkx as nx
import numpy as np
import pytest

from pipeline.encoding import cppn
from pipeline.encoding.cppn import Genome, GenomeError
from pipeline.encoding.genotype import (CPPNEncoding, design_from_genotype,
                                        genotype_from_dict, upscale_design)
from pipeline.lattice import is_face_connected

SHAPE = (8, 8, 7)


def hand_genome(style: str = "thesis") -> Genome:
    """material = sin(x - 0.5), contractile = sin(z - 0.5): hand-computable."""
    g = Genome(style=style)
    g.graph.nodes["material"]["fn"] = "sin"
    g.graph.nodes["contractile"]["fn"] = "sin"
    g.graph.add_edge("x", "material", weight=1.0)
    g.graph.add_edge("b", "material", weight=-0.5)
    g.graph.add_edge("z", "contractile", weight=1.0)
    g.graph.add_edge("b", "contractile", weight=-0.5)
    return g


def random_genomes(n: int, seed: int = 0) -> list[Genome]:
    rng = np.random.default_rng(seed)
    return [cppn.random_genome(rng) for _ in range(n)]


# -- inputs and expression -------------------------------------------------
def test_inputs_thesis_range_and_centre_distance():
    inp = cppn.lattice_inputs(SHAPE)
    assert inp["x"].shape == SHAPE
    assert inp["x"].min() == 0.0 and inp["x"].max() == 1.0
    assert inp["z"][0, 0, 6] == 1.0 and inp["y"][0, 3, 0] == pytest.approx(3 / 7)
    # d is distance from the workspace centre scaled to [0, 1]: 1 at a corner
    assert inp["d"][0, 0, 0] == pytest.approx(1.0)
    # nearest cells to the centre: x, y half a cell (of 7) away, z = 3/6 exactly
    assert inp["d"].min() == pytest.approx(math.sqrt(2 * (0.5 / 7) ** 2) / (0.5 * math.sqrt(3)))
    assert (inp["b"] == 1).all()


def test_inputs_code_style():
    inp = cppn.lattice_inputs(SHAPE, "code")
    assert inp["x"].min() == -1.0 and inp["x"].max() == 1.0
    np.testing.assert_allclose(inp["d"], np.sqrt(inp["x"] ** 2 + inp["y"] ** 2 + inp["z"] ** 2))


def test_hand_genome_expresses_hand_computed_body():
    body = cppn.express_body(hand_genome(), SHAPE)
    # sin(i/7 - 0.5) > 0 iff i >= 4; contractile iff k/6 > 0.5 iff k >= 4
    expect = np.zeros(SHAPE, np.int8)
    expect[4:, :, :4] = 1
    expect[4:, :, 4:] = 2
    np.testing.assert_array_equal(body, expect)
    # code style: x = 2i/7 - 1 > 0.5 iff i >= 6; outputs squashed (sign kept)
    body_c = cppn.express_body(hand_genome("code"), SHAPE)
    assert body_c[:6].sum() == 0 and (body_c[6:] > 0).all()


def test_expression_is_deterministic_and_matches_per_cell_reference():
    g = random_genomes(1, seed=3)[0]
    a = cppn.express(g, SHAPE)
    b = cppn.express(Genome.from_dict(g.to_dict()), SHAPE)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    # scalar reference: evaluate the graph cell by cell
    inp = cppn.lattice_inputs(SHAPE)
    for cell in [(0, 0, 0), (3, 5, 2), (7, 7, 6)]:
        val = {n: inp[n][cell] for n in g.inputs}
        for n in nx.topological_sort(g.graph):
            if n in val:
                continue
            s = sum(g.graph.edges[p, n]["weight"] * val[p] for p in g.graph.predecessors(n))
            val[n] = float(cppn.ACTIVATIONS[g.graph.nodes[n]["fn"]](np.float64(s)))
        for o in g.outputs:
            assert a[o][cell] == pytest.approx(val[o], abs=1e-12)


def test_expression_is_vectorised():
    # a 64^3 lattice (262144 cells) in well under a second: no per-cell Python loop
    g = random_genomes(1, seed=4)[0]
    t = time.perf_counter()
    out = cppn.express(g, (64, 64, 64))
    assert time.perf_counter() - t < 2.0
    assert out["material"].shape == (64, 64, 64)


def test_design_is_largest_component():
    for g in random_genomes(10, seed=5):
        body = cppn.express_body(g, SHAPE)
        if body.any():
            assert is_face_connected(body > 0)


# -- initialisation --------------------------------------------------------
def test_random_genome_is_well_formed_and_seeded():
    a, b = random_genomes(5, seed=7), random_genomes(5, seed=7)
    assert [g.to_dict() for g in a] == [g.to_dict() for g in b]
    for g in a:
        assert nx.is_directed_acyclic_graph(g.graph)
        assert cppn.is_well_formed(g)
        assert 0 <= g.n_hidden() <= 10
        for _, _, w in g.graph.edges(data="weight"):
            assert -1.0 <= w <= 1.0
        for n in g.vertices():
            if n not in g.inputs:
                assert g.graph.nodes[n]["fn"] in cppn.ACTIVATION_NAMES


# -- mutation operators ----------------------------------------------------
@pytest.mark.parametrize("op", cppn.OPERATORS)
def test_each_operator_keeps_graph_acyclic_and_connected(op):
    rng = np.random.default_rng(11)
    for g in random_genomes(40, seed=12):
        for _ in range(5):
            cppn.OPERATOR_FUNCS[op](g, rng)
            cppn.prune(g)
            assert nx.is_directed_acyclic_graph(g.graph)
            assert cppn.is_well_formed(g)
            for _, _, w in g.graph.edges(data="weight"):
                assert -1.0 <= w <= 1.0
            # inputs have no in-edges, outputs no out-edges
            assert all(g.graph.in_degree(i) == 0 for i in g.inputs)
            assert all(g.graph.out_degree(o) == 0 for o in g.outputs)


def test_operator_semantics():
    rng = np.random.default_rng(2)
    g = hand_genome()
    assert cppn.add_vertex(g, rng) and g.n_hidden() == 1
    h = g.hidden()[0]
    assert g.graph.in_degree(h) == 1 and g.graph.out_degree(h) == 1
    (succ,) = g.graph.successors(h)
    assert g.graph.edges[h, succ]["weight"] == 1.0
    n_edges = g.graph.number_of_edges()
    assert cppn.add_edge(g, rng) and g.graph.number_of_edges() == n_edges + 1
    old = {n: g.graph.nodes[n]["fn"] for n in g.vertices()}
    cppn.modify_vertex(g, rng)
    changed = [n for n in g.vertices() if g.graph.nodes[n]["fn"] != old[n]]
    assert len(changed) == 1 and changed[0] not in g.inputs
    w0 = {e: g.graph.edges[e]["weight"] for e in g.edges()}
    cppn.modify_edge(g, rng)
    diff = [e for e in g.edges() if g.graph.edges[e]["weight"] != w0[e]]
    assert len(diff) <= 1
    # remove_vertex bridges in -> out with the product of the weights
    g2 = hand_genome()
    cppn.add_vertex(g2, np.random.default_rng(0))
    h = g2.hidden()[0]
    (p,), (s,) = list(g2.graph.predecessors(h)), list(g2.graph.successors(h))
    w = g2.graph.edges[p, h]["weight"] * g2.graph.edges[h, s]["weight"]
    cppn.remove_vertex(g2, np.random.default_rng(0))
    assert g2.n_hidden() == 0 and g2.graph.edges[p, s]["weight"] == pytest.approx(w)


def test_modify_edge_is_clipped_normal():
    rng = np.random.default_rng(0)
    deltas = []
    for _ in range(3000):
        g = Genome()
        g.graph.add_edge("x", "material", weight=0.0)
        cppn.modify_edge(g, rng)
        deltas.append(g.graph.edges["x", "material"]["weight"])
    d = np.array(deltas)
    assert d.min() >= -1 and d.max() <= 1
    assert np.std(d[np.abs(d) < 1]) == pytest.approx(0.5, rel=0.15)  # N(0, 0.5) before clipping
    assert np.mean(np.abs(d) == 1.0) == pytest.approx(2 * (1 - 0.97725), abs=0.015)  # P(|N(0,.5)|>1)


def test_apply_operators_fires_at_least_one():
    rng = np.random.default_rng(0)
    counts = {op: 0 for op in cppn.OPERATORS}
    n_single = 0
    for g in random_genomes(120, seed=1):
        fired = cppn.apply_operators(g, rng)
        assert fired
        n_single += len(fired) == 1
        for f in fired:
            counts[f] += 1
    # each fires with p = 1/6, plus the fallback; every operator is used
    assert all(c > 10 for c in counts.values())


# -- neutral retries -------------------------------------------------------
class Counter:
    """Phenotype that stays neutral for the first ``n`` mutation rounds."""

    def __init__(self, n: int):
        self.n, self.calls = n, 0

    def __call__(self, g):
        self.calls += 1
        return 0 if self.calls <= self.n + 1 else self.calls   # call 1 is the parent


@pytest.mark.parametrize("mode", ["accumulate", "restart"])
def test_neutral_mutation_is_retried(mode):
    g = random_genomes(1, seed=2)[0]
    child, rep = cppn.mutate(g, np.random.default_rng(0), Counter(6), mode=mode)
    assert rep.tries == 7 and not rep.neutral


def test_neutral_mutations_accepted_after_max_tries():
    g = random_genomes(1, seed=2)[0]
    child, rep = cppn.mutate(g, np.random.default_rng(0), lambda _: 0, max_tries=50)
    assert rep.tries == 50 and rep.neutral
    assert len(rep.operators) >= 50          # thesis: the neutral mutations pile up and are kept
    same, rep2 = cppn.mutate(g, np.random.default_rng(0), lambda _: 0, max_tries=50, mode="restart")
    assert rep2.neutral and same.to_dict() == g.to_dict()   # published code: parent unchanged


def test_real_mutation_changes_phenotype():
    enc = CPPNEncoding()
    rng = np.random.default_rng(1)
    g = enc.random(rng)
    for _ in range(5):
        child = enc.mutate(g, rng)
        a, b = enc.express(g), enc.express(child)
        assert a.key() != b.key()
        assert enc.invalid_reason(b) is None     # retry_invalid: child is valid
        np.testing.assert_array_equal(child.phase, g.phase)   # pass 2: offsets inherited unchanged
        g = child


# -- serialisation ---------------------------------------------------------
def test_serialisation_round_trip_identical_phenotype_and_future():
    rng = np.random.default_rng(9)
    enc = CPPNEncoding()
    g = enc.random(rng)
    for _ in range(3):
        g = enc.mutate(g, rng)
    doc = json.loads(json.dumps(enc.to_dict(g)))
    enc2, g2 = genotype_from_dict(doc)
    assert enc2.to_dict(g2) == enc.to_dict(g)
    assert enc.express(g).key() == enc2.express(g2).key()
    # the reloaded genome mutates exactly like the original
    c1 = enc.mutate(g, np.random.default_rng(5))
    c2 = enc.mutate(g2, np.random.default_rng(5))
    assert enc.to_dict(c1) == enc.to_dict(c2)


def test_pass1_phase_cppn_round_trip():
    enc = CPPNEncoding(phase_mode="cppn", validity=CPPNEncoding().validity.__class__(0.25, 1))
    rng = np.random.default_rng(3)
    g = enc.random(rng)
    g = enc.mutate(g, rng)
    ph = enc.express(g)
    assert ph.phase.min() >= -math.pi / 2 - 1e-12 and ph.phase.max() <= math.pi / 2 + 1e-12
    enc2, g2 = genotype_from_dict(json.loads(json.dumps(enc.to_dict(g))))
    assert enc2.express(g2).key() == ph.key()


@pytest.mark.parametrize("mutate,field", [
    (lambda d: d.update(format="nope"), "format"),
    (lambda d: d["edges"].append(["material", "x", 0.1]), "edges["),
    (lambda d: d["edges"].__setitem__(0, [d["edges"][0][0], d["edges"][0][1], 3.0]), "edges[0]"),
    (lambda d: d["vertices"][-1].update(fn="tanh"), "vertices["),
    (lambda d: d.pop("next_id"), "next_id"),
])
def test_bad_genome_names_field(mutate, field):
    d = random_genomes(1, seed=1)[0].to_dict()
    mutate(d)
    with pytest.raises(GenomeError, match=r"field '" + field.replace("[", r"\[")):
        Genome.from_dict(d, source="x.design.json")


def test_cycle_is_rejected():
    g = Genome()
    g.next_id = 2
    d = g.to_dict()
    d["vertices"] += [{"id": 0, "kind": "hidden", "fn": "sin"}, {"id": 1, "kind": "hidden", "fn": "abs"}]
    d["edges"] += [[0, 1, 0.5], [1, 0, 0.5], ["x", 0, 1.0], [1, "material", 1.0]]
    with pytest.raises(GenomeError, match="cycle"):
        Genome.from_dict(d)


# -- upscaling (Fig. S18) --------------------------------------------------
@pytest.mark.parametrize("k", [3, 5])
def test_upscaling_preserves_geometry_odd_k(k):
    for g in random_genomes(5, seed=21):
        coarse = cppn.express_body(g, SHAPE, keep_largest=False)
        fine = cppn.express_body(g, SHAPE, upscale=k, keep_largest=False)
        assert fine.shape == tuple(k * s for s in SHAPE)
        # the centre sub-cell of every coarse cell sees the coarse coordinates
        c = k // 2
        np.testing.assert_array_equal(fine[c::k, c::k, c::k], coarse)


def test_upscaling_even_k_mostly_agrees():
    for g in random_genomes(5, seed=22):
        coarse = cppn.express_body(g, SHAPE, keep_largest=False)
        fine = cppn.express_body(g, SHAPE, upscale=2, keep_largest=False)
        blocks = fine.reshape(8, 2, 8, 2, 7, 2).transpose(0, 2, 4, 1, 3, 5).reshape(*SHAPE, 8)
        agree = (blocks == coarse[..., None]).mean()
        assert agree > 0.8


def test_upscale_design_from_file(tmp_path):
    enc = CPPNEncoding()
    g = enc.random(np.random.default_rng(4))
    d = design_from_genotype(enc, g, "c1-r001", {"cycle": 1})
    d.save(tmp_path / "a.design.json")
    from pipeline.design import load_design
    d2 = load_design(tmp_path / "a.design.json")
    np.testing.assert_array_equal(d2.body, d.body)
    big = upscale_design(d2, 3)
    assert big.body.shape == (24, 24, 21)
    # pass-2 phases: every sub-cell keeps its cell's offset
    np.testing.assert_array_equal(big.phase[1::3, 1::3, 1::3], d.phase)
    assert big.n_voxels > 20 * d.n_voxels
