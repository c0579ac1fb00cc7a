"""The generator's variation (thesis S4.1) is reproducible to the bit: the
same seed gives the same genomes, mutation reports and designs as the
original, unoptimised implementation did.

The golden digests below were computed by the CPPN code before its
mutation step was optimised (caches, memoised expression, block-drawn
add-edge attempts); a change that alters any random draw, genome, operator
sequence or design changes them. They hash only what is exact on every
IEEE-754 machine (genome dicts, whose weights come from +, *, clipping and
NumPy's generator, and the integer design cells); the float outputs are
checked bit for bit against a plain reference evaluation instead, on the
machine at hand, since ``np.sin`` may differ in the last bit between CPUs.
If a change of the results is intended, recompute the digests with
``python tests/test_mutation_golden.py`` and say why in the commit.
"""

from __future__ import annotations

import hashlib
import json

import networkx as nx
import numpy as np
import pytest

from pipeline.encoding import cppn
from pipeline.encoding.genotype import CPPNEncoding

SHAPE = (8, 8, 7)

GOLDEN = {
    "random_genomes": "3d963b60476f0f04b96eabbe53a33be2680dc9bdcfdde0c9f14ded668a39a6a7",
    "mutate_chain": "cb07d0403abf4bb59725ddb26ab33c9893d79325ae9d00e9638cf6d5d80cb0cb",
    "mutate_restart": "2acb71116ba7b378a1979c2520a60fc03b849e7091933f35a0a3d520ca619178",
    "encoding_children": "4dfd1ef6c369d8dcc4bae6cc96879fd57092afd79398341baefc496b24505c44",
    "phase_cppn_children": "eddc5ecbeb10e638680f61749e41d3f9e5f234ab4dd136447cb6fb280cf34406",
}


def _h(*parts: object) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p if isinstance(p, bytes) else json.dumps(p, sort_keys=True).encode())
    return h.hexdigest()


def _body(g: cppn.Genome) -> bytes:
    return cppn.express_body(g, SHAPE).tobytes()


def digest_random_genomes() -> str:
    rng = np.random.default_rng(11)
    return _h([cppn.random_genome(rng).to_dict() for _ in range(6)], rng.bit_generator.state)


def digest_mutate_chain(mode: str = "accumulate", steps: int = 30, max_tries: int = 1500) -> str:
    """Each child is the next parent (as along a lineage)."""
    rng = np.random.default_rng(12)
    g = cppn.random_genome(rng)
    parts: list = []
    for _ in range(steps):
        g, rep = cppn.mutate(g, rng, phenotype=_body, max_tries=max_tries, mode=mode)
        parts += [g.to_dict(), [rep.tries, rep.neutral, rep.operators], _body(g).hex()]
    return _h(parts, rng.bit_generator.state)


def digest_encoding(phase_mode: str = "random", n: int = 8) -> str:
    """As in one AFPO generation: random valid parents, one child each."""
    enc = CPPNEncoding(phase_mode=phase_mode, max_tries=300)
    rng = np.random.default_rng(13)
    parents = [enc.random(rng) for _ in range(n)]
    parts: list = []
    for p in parents:
        child = enc.mutate(p, rng)
        ph = enc.express(child)
        parts += [enc.to_dict(child), ph.body.tobytes().hex(), ph.phase.round(12).tolist()]
    return _h(parts, rng.bit_generator.state)


DIGESTS = {
    "random_genomes": digest_random_genomes,
    "mutate_chain": digest_mutate_chain,
    "mutate_restart": lambda: digest_mutate_chain("restart", steps=15, max_tries=200),
    "encoding_children": digest_encoding,
    "phase_cppn_children": lambda: digest_encoding("cppn", n=4),
}


@pytest.mark.parametrize("name", list(GOLDEN))
def test_seeded_variation_matches_golden_digest(name):
    assert DIGESTS[name]() == GOLDEN[name], f"{name}: seeded variation changed (see module docstring)"


# -- bit-exact against plain reference implementations --------------------
def _reference_express(g: cppn.Genome, shape=SHAPE) -> dict[str, np.ndarray]:
    """The expression rule written out plainly: topological order by key,
    predecessors summed in key order from a zero array, no memo."""
    inputs = cppn.lattice_inputs(shape, g.style)
    state = {}
    for n in nx.lexicographical_topological_sort(g.graph, key=g._key):
        if g.graph.nodes[n]["kind"] == "input":
            state[n] = inputs[n]
            continue
        acc = np.zeros_like(inputs["x"])
        for p in sorted(g.graph.predecessors(n), key=g._key):
            acc = acc + g.graph.edges[p, n]["weight"] * state[p]
        state[n] = cppn.ACTIVATIONS[g.graph.nodes[n]["fn"]](acc)
    if g.style == "code":
        return {o: 2.0 / (1.0 + np.exp(-state[o])) - 1.0 for o in g.outputs}
    return {o: state[o] for o in g.outputs}


@pytest.mark.parametrize("style", ["thesis", "code"])
def test_memoised_expression_is_bit_identical_to_plain_evaluation(style):
    rng = np.random.default_rng(21)
    g = cppn.random_genome(rng, style=style)
    for _ in range(40):            # a lineage: most vertices' values come from the memo
        g, _ = cppn.mutate(g, rng, phenotype=_body, max_tries=50)
        got, want = cppn.express(g, SHAPE), _reference_express(g)
        for k in want:
            assert got[k].tobytes() == want[k].tobytes()
            assert not got[k].flags.writeable     # shared with the memo


def _reference_add_edge(g: cppn.Genome, rng: np.random.Generator, max_tries: int) -> bool:
    """S4.1 add-edge drawn pair by pair, as first written."""
    verts = sorted(g.graph.nodes, key=g._key)
    for _ in range(max_tries):
        u, v = verts[int(rng.integers(len(verts)))], verts[int(rng.integers(len(verts)))]
        gr = g.graph
        if (u == v or gr.nodes[u]["kind"] == "output" or gr.nodes[v]["kind"] == "input"
                or gr.has_edge(u, v) or gr.has_edge(v, u)):
            continue
        if nx.has_path(gr, v, u):
            continue
        gr.add_edge(u, v, weight=float(rng.uniform(-1.0, 1.0)))
        return True
    return False


@pytest.mark.parametrize("max_tries", [1, 8, 9, 70, 1000])
def test_add_edge_draws_exactly_like_pair_by_pair(max_tries):
    """Block-drawn attempts (after the first few) give the same edges and
    leave the generator where drawing pair by pair would, including when
    the graph fills up and no pair is acceptable any more."""
    for seed in range(6):
        g = cppn.random_genome(np.random.default_rng(seed))
        ref = g.copy()
        a, b = np.random.default_rng(100 + seed), np.random.default_rng(100 + seed)
        for _ in range(25):       # until the DAG is (nearly) complete
            assert cppn.add_edge(g, a, max_tries) == _reference_add_edge(ref, b, max_tries)
            assert g.to_dict() == ref.to_dict()
            assert a.bit_generator.state == b.bit_generator.state


def test_structure_cache_follows_direct_graph_edits():
    """Vertex and edge orders stay right when the graph is changed through
    networkx directly (as tests and tools do), not only by the operators."""
    g = cppn.random_genome(np.random.default_rng(3))
    before = g.edges()
    h = g.hidden()[0]
    g.graph.remove_node(h)
    g.graph.add_edge("y", "contractile", weight=0.25)
    assert g.vertices() == sorted(g.graph.nodes, key=g._key)
    assert g.edges() == sorted(g.graph.edges, key=lambda e: (g._key(e[0]), g._key(e[1])))
    assert g.hidden() == sorted(n for n, k in g.graph.nodes(data="kind") if k == "hidden")
    assert g.order() == list(nx.lexicographical_topological_sort(g.graph, key=g._key))
    assert g.edges() != before


if __name__ == "__main__":
    for k, f in DIGESTS.items():
        print(f'    "{k}": "{f()}",')


def _fresh(g: cppn.Genome):
    return cppn._Structure(g)


def test_structure_kept_across_operators_equals_a_fresh_one():
    """After add-edge, remove-edge, add- and remove-vertex the cached orders are
    updated rather than rebuilt; they must equal a fresh computation (and
    the expression plan must stay a topological order)."""
    rng = np.random.default_rng(31)
    ops = [cppn.add_edge, cppn.remove_edge, cppn.add_vertex, cppn.modify_edge, cppn.remove_vertex]
    derived = 0
    for _ in range(12):
        g = cppn.random_genome(rng)
        for _ in range(30):
            st = g._structure()
            st.edges(g.graph), st.hidden(g.graph), st.plan(g.graph)    # fill the lazy parts
            ops[int(rng.integers(len(ops)))](g, rng)
            cur, new = g._structure(), _fresh(g)
            derived += cur is not st and cur._plan is not None     # updated, not rebuilt
            assert cur.verts == new.verts and cur.pos == new.pos
            assert cur.edges(g.graph) == new.edges(g.graph)
            assert cur.hidden(g.graph) == new.hidden(g.graph)
            assert cur.non_input(g.graph) == new.non_input(g.graph)
            assert cur.order(g.graph) == new.order(g.graph)
            ins, rest, where = cur.plan(g.graph)
            ins2, rest2, _ = new.plan(g.graph)
            assert ins == ins2 and dict(rest) == dict(rest2) and len(rest) == len(rest2)
            assert where == {n: i for i, (n, _) in enumerate(rest)}
            for i, (n, ps) in enumerate(rest):
                assert all(p in ins or where[p] < i for p in ps)
    assert derived > 100


def test_genome_copy_equals_networkx_copy():
    """The genome's own graph copy: the same vertices, edges, attributes and
    insertion orders as ``DiGraph.copy``, with independent attribute dicts."""
    g = cppn.random_genome(np.random.default_rng(4))
    g.graph.graph["note"] = "kept"
    ref, c = g.graph.copy(), g.copy().graph
    assert c._adj is c._succ
    for a, b in ((ref._node, c._node), (ref._succ, c._succ), (ref._pred, c._pred)):
        assert list(a) == list(b) and a == b
        assert all(list(a[k]) == list(b[k]) for k in a)
    assert c.graph == {"note": "kept"} and list(c.edges(data=True)) == list(ref.edges(data=True))
    u, v = next(iter(c.edges))
    c.edges[u, v]["weight"] = 0.123
    assert c._pred[v][u]["weight"] == 0.123 and g.graph.edges[u, v]["weight"] != 0.123
    c.nodes["material"]["fn"] = "abs" if g.graph.nodes["material"]["fn"] != "abs" else "sin"
    assert c.nodes["material"]["fn"] != g.graph.nodes["material"]["fn"]
    c.add_edge("x", 10 ** 6, weight=0.5)
    assert 10 ** 6 not in g.graph and c.has_edge("x", 10 ** 6) and c.pred[10 ** 6] == {"x": {"weight": 0.5}}


def test_pruned_flag_is_only_kept_when_prune_would_remove_nothing():
    """Where the operators let prune skip its graph searches, a full prune
    of a copy (without the flag) removes nothing either."""
    rng = np.random.default_rng(41)
    kept = 0
    for _ in range(15):
        g = cppn.random_genome(rng)
        for _ in range(40):
            cppn.apply_operators(g, rng)
            if g._structure().pruned:
                kept += 1
                probe = cppn.Genome.from_dict(g.to_dict())       # no cached structure
                assert cppn.prune(probe) == 0
    assert kept > 300


def test_results_do_not_depend_on_the_memos(monkeypatch):
    """With memos so small that they are cleared on almost every call the
    seeded lineage is the same (the memos only save time)."""
    monkeypatch.setattr(cppn, "MEMO_BYTES", 1)
    monkeypatch.setattr(cppn, "BODY_MEMO_BYTES", 1)
    cppn._MEMOS.clear()
    try:
        assert digest_mutate_chain() == GOLDEN["mutate_chain"]
    finally:
        cppn._MEMOS.clear()
