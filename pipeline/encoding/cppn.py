"""Compositional pattern-producing networks: the generator's genome (thesis S4.1).

A CPPN is a directed acyclic graph (``networkx.DiGraph``) whose input
vertices are the lattice coordinates ``x, y, z``, the radial distance ``d``
from the workspace centre and a bias ``b = 1``. Regulatory (hidden) and
structural (output) vertices sum their weighted incoming edges (weights in
[-1, 1]) and apply an interaction function from ``{sin, abs, square,
sqrt∘abs}`` or one of their negations. The body CPPN has two structural
outputs, each thresholded at 0:

``material``     > 0: the cell holds tissue
``contractile``  > 0: that tissue is contractile (cardiomyocyte), else passive

The genome is scale-free: :func:`express` samples it on any lattice, and
``upscale=k`` samples a k-times finer lattice of the same workspace
(Fig. 7.2H, Fig. S18) at the centres of the sub-cells, so geometry is
preserved (for odd k the central sub-cell of every coarse cell sees exactly
the coarse cell's coordinates).

Expression is vectorised over the whole lattice: one NumPy array operation
per vertex, in topological order; there is no Python loop over cells.

Variation (S4.1): :func:`mutate` applies each of six operators (add / remove
/ modify vertex, add / remove / modify edge) with probability 1/6, or one at
random when none fired; a mutation that leaves the phenotype unchanged is
followed by another (up to 1500 tries, after which the neutral result is
accepted), and the graph is pruned of vertices that no longer lie on an
input -> output path. :func:`random_genome` is the S4.1 initialisation.

Two input conventions (SPEC "Where the published code and the thesis text
differ"): ``style="thesis"`` (default) normalises coordinates to [0, 1] and
measures ``d`` from the workspace centre, scaled to [0, 1]; ``style="code"``
reproduces reconfigurable_organisms: coordinates in [-1, 1], ``d`` their
Euclidean norm, and outputs squashed by 2/(1+e^-x) - 1 before thresholding
(which does not change the sign, so only the inputs differ in effect).

Genomes serialise losslessly to a JSON-able dict (:meth:`Genome.to_dict`,
format ``xenoloop.cppn/1``); JSON keeps Python floats exactly, so a
re-loaded genome expresses the identical phenotype and mutates identically.
"""

from __future__ import annotations

import heapq

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Callable, Hashable, Iterable

import networkx as nx
import numpy as np

from pipeline.design import CONTRACTILE, EMPTY, PASSIVE
from pipeline.errors import InputError
from pipeline.lattice import largest_component

FORMAT = "xenoloop.cppn/1"
INPUTS: tuple[str, ...] = ("x", "y", "z", "d", "b")
BODY_OUTPUTS: tuple[str, ...] = ("material", "contractile")
STYLES = ("thesis", "code")


def _neg(f: Callable[[np.ndarray], np.ndarray]) -> Callable[[np.ndarray], np.ndarray]:
    return lambda a: -f(a)


def _sqrt_abs(a: np.ndarray) -> np.ndarray:
    return np.sqrt(np.abs(a))


#: interaction functions of hidden and output vertices (S4.1): the four and
#: their negations
ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "sin": np.sin, "neg_sin": _neg(np.sin),
    "abs": np.abs, "neg_abs": _neg(np.abs),
    "square": np.square, "neg_square": _neg(np.square),
    "sqrt_abs": _sqrt_abs, "neg_sqrt_abs": _neg(_sqrt_abs),
}
ACTIVATION_NAMES: tuple[str, ...] = tuple(ACTIVATIONS)

#: the six mutation operators, in the fixed order they are applied (S4.1)
OPERATORS: tuple[str, ...] = ("add_vertex", "remove_vertex", "modify_vertex",
                              "add_edge", "remove_edge", "modify_edge")

WEIGHT_SIGMA = 0.5        # S4.1: modify-edge adds N(0, 0.5), clipped to [-1, 1]
MAX_NEUTRAL_TRIES = 1500  # S4.1
MAX_EDGE_TRIES = 1000     # S4.1: "erase it and retry, 999 times"


class GenomeError(InputError):
    """A malformed serialised genome; the message names the field."""

    noun, default_source = "field", "<genome>"


# ---------------------------------------------------------------------------
# the genome
# ---------------------------------------------------------------------------
class Genome:
    """One CPPN (S4.1).

    Vertices are input names (``"x"``...), output names and integer ids for
    hidden vertices. Vertex attributes: ``kind`` (input | hidden | output) and
    ``fn`` (activation name, None for inputs). Edge attribute: ``weight``.

    Every random choice draws from *canonically sorted* vertex and edge
    lists, so behaviour never depends on networkx insertion order and a
    deserialised genome mutates exactly like the original.
    """

    __slots__ = ("graph", "inputs", "outputs", "style", "next_id")

    def __init__(self, inputs: Iterable[str] = INPUTS, outputs: Iterable[str] = BODY_OUTPUTS,
                 style: str = "thesis") -> None:
        if style not in STYLES:
            raise GenomeError(None, "style", f"must be one of {STYLES}, got {style!r}")
        self.inputs = tuple(inputs)
        self.outputs = tuple(outputs)
        self.style = style
        self.graph = nx.DiGraph()
        self.next_id = 0
        for n in self.inputs:
            self.graph.add_node(n, kind="input", fn=None)
        for n in self.outputs:
            self.graph.add_node(n, kind="output", fn="sin")

    # -- canonical orders ---------------------------------------------------
    def _key(self, n: Hashable) -> tuple[int, int]:
        if isinstance(n, str):
            if n in self.inputs:
                return (0, self.inputs.index(n))
            return (2, self.outputs.index(n))
        return (1, int(n))

    def vertices(self) -> list[Hashable]:
        return sorted(self.graph.nodes, key=self._key)

    def hidden(self) -> list[int]:
        return sorted(n for n, k in self.graph.nodes(data="kind") if k == "hidden")

    def edges(self) -> list[tuple[Hashable, Hashable]]:
        return sorted(self.graph.edges, key=lambda e: (self._key(e[0]), self._key(e[1])))

    def order(self) -> list[Hashable]:
        """Topological order, ties broken canonically (deterministic): the
        lexicographically smallest order by ``_key``, as
        ``nx.lexicographical_topological_sort`` defines it. Kahn's algorithm
        over a heap of keys, written out because this runs for every
        expression of every mutation try (several thousand per generation)
        and networkx's generic version costs ~4x more on these small graphs."""
        g = self.graph
        pred = g._pred
        indeg = {n: len(pred[n]) for n in g}
        heap = [(self._key(n), n) for n, d in indeg.items() if d == 0]
        heapq.heapify(heap)
        out = []
        succ = g._succ
        while heap:
            _, n = heapq.heappop(heap)
            out.append(n)
            for m in succ[n]:
                indeg[m] -= 1
                if indeg[m] == 0:
                    heapq.heappush(heap, (self._key(m), m))
        if len(out) != len(indeg):
            raise nx.NetworkXUnfeasible("graph contains a cycle")
        return out

    # -- housekeeping -------------------------------------------------------
    def copy(self) -> "Genome":
        g = Genome.__new__(Genome)
        g.inputs, g.outputs, g.style, g.next_id = self.inputs, self.outputs, self.style, self.next_id
        g.graph = self.graph.copy()
        return g

    def n_hidden(self) -> int:
        return sum(1 for _, k in self.graph.nodes(data="kind") if k == "hidden")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Genome) and self.to_dict() == other.to_dict()

    def __repr__(self) -> str:
        return (f"Genome(outputs={self.outputs}, hidden={self.n_hidden()}, "
                f"edges={self.graph.number_of_edges()}, style={self.style!r})")

    # -- serialisation ------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Lossless JSON-able form (format ``xenoloop.cppn/1``)."""
        return {
            "format": FORMAT,
            "style": self.style,
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "next_id": int(self.next_id),
            "vertices": [{"id": n, "kind": self.graph.nodes[n]["kind"], "fn": self.graph.nodes[n]["fn"]}
                         for n in self.vertices()],
            "edges": [[u, v, float(self.graph.edges[u, v]["weight"])] for u, v in self.edges()],
        }

    @classmethod
    def from_dict(cls, data: Any, source: str | None = None) -> "Genome":
        """Inverse of :meth:`to_dict`; raises :class:`GenomeError` naming the
        offending field."""
        if not isinstance(data, dict):
            raise GenomeError(source, "<genome>", "must be an object")
        if data.get("format") != FORMAT:
            raise GenomeError(source, "format", f"expected {FORMAT!r}, got {data.get('format')!r}")
        for k in ("inputs", "outputs", "vertices", "edges", "next_id"):
            if k not in data:
                raise GenomeError(source, k, "missing")
        style = data.get("style", "thesis")
        if style not in STYLES:
            raise GenomeError(source, "style", f"must be one of {STYLES}, got {style!r}")
        inputs, outputs = data["inputs"], data["outputs"]
        if not (isinstance(inputs, list) and all(isinstance(s, str) for s in inputs)):
            raise GenomeError(source, "inputs", "must be a list of names")
        if not (isinstance(outputs, list) and outputs and all(isinstance(s, str) for s in outputs)):
            raise GenomeError(source, "outputs", "must be a non-empty list of names")
        g = cls(inputs, outputs, style)
        g.graph.clear()
        if not isinstance(data["next_id"], int) or isinstance(data["next_id"], bool):
            raise GenomeError(source, "next_id", "must be an integer")
        g.next_id = data["next_id"]
        seen = set()
        for i, v in enumerate(data["vertices"]):
            f = f"vertices[{i}]"
            if not isinstance(v, dict) or "id" not in v or "kind" not in v:
                raise GenomeError(source, f, "must be {id, kind, fn}")
            nid, kind, fn = v["id"], v["kind"], v.get("fn")
            if kind == "input":
                if nid not in inputs or fn is not None:
                    raise GenomeError(source, f, f"input vertex {nid!r} unknown or has a function")
            elif kind == "output":
                if nid not in outputs:
                    raise GenomeError(source, f, f"output vertex {nid!r} is not in 'outputs'")
            elif kind == "hidden":
                if not isinstance(nid, int) or isinstance(nid, bool) or nid < 0 or nid >= g.next_id:
                    raise GenomeError(source, f, f"hidden vertex id {nid!r} must be an int in [0, next_id)")
            else:
                raise GenomeError(source, f, f"kind must be input|hidden|output, got {kind!r}")
            if kind != "input" and fn not in ACTIVATIONS:
                raise GenomeError(source, f, f"fn must be one of {ACTIVATION_NAMES}, got {fn!r}")
            if nid in seen:
                raise GenomeError(source, f, f"duplicate vertex {nid!r}")
            seen.add(nid)
            g.graph.add_node(nid, kind=kind, fn=fn)
        missing = [n for n in list(inputs) + list(outputs) if n not in seen]
        if missing:
            raise GenomeError(source, "vertices", f"missing input/output vertices {missing}")
        for i, e in enumerate(data["edges"]):
            f = f"edges[{i}]"
            if not (isinstance(e, list) and len(e) == 3):
                raise GenomeError(source, f, "must be [source, target, weight]")
            u, v, w = e
            if u not in seen or v not in seen:
                raise GenomeError(source, f, f"unknown vertex in edge {u!r} -> {v!r}")
            if not isinstance(w, (int, float)) or isinstance(w, bool) or not (-1.0 <= w <= 1.0):
                raise GenomeError(source, f, f"weight must be a number in [-1, 1], got {w!r}")
            if g.graph.nodes[u]["kind"] == "output" or g.graph.nodes[v]["kind"] == "input":
                raise GenomeError(source, f, f"edge {u!r} -> {v!r} leaves an output or enters an input")
            g.graph.add_edge(u, v, weight=float(w))
        if not nx.is_directed_acyclic_graph(g.graph):
            raise GenomeError(source, "edges", "graph has a cycle")
        return g


# ---------------------------------------------------------------------------
# expression (vectorised over the whole lattice)
# ---------------------------------------------------------------------------
@lru_cache(maxsize=32)
def lattice_inputs(shape: tuple[int, int, int], style: str = "thesis",
                   upscale: int = 1) -> dict[str, np.ndarray]:
    """Input arrays x, y, z, d, b on a lattice of ``shape`` cells, sampled
    ``upscale`` times finer (S4.1, Fig. S18). Read-only, cached."""
    if style not in STYLES:
        raise GenomeError(None, "style", f"must be one of {STYLES}, got {style!r}")
    k = int(upscale)
    if k < 1:
        raise ValueError(f"upscale must be a positive integer, got {upscale!r}")
    axes = []
    for n in shape:
        # centres of the k sub-cells of every coarse cell, in coarse index units
        u = (np.arange(n * k) + 0.5) / k - 0.5
        t = u / (n - 1) if n > 1 else np.full(n * k, 0.5)   # 0..1 across the coarse cell centres
        axes.append(t if style == "thesis" else 2.0 * t - 1.0)
    x, y, z = np.meshgrid(*axes, indexing="ij")
    if style == "thesis":
        d = np.sqrt((x - 0.5) ** 2 + (y - 0.5) ** 2 + (z - 0.5) ** 2) / (0.5 * math.sqrt(3.0))
    else:
        d = np.sqrt(x ** 2 + y ** 2 + z ** 2)
    out = {"x": x, "y": y, "z": z, "d": d, "b": np.ones_like(x)}
    for a in out.values():
        a.setflags(write=False)
    return out


def express(genome: Genome, shape: tuple[int, int, int], upscale: int = 1) -> dict[str, np.ndarray]:
    """Evaluate every output of ``genome`` on the whole lattice at once.

    Returns ``{output_name: float array of shape (k*X, k*Y, k*Z)}``. A vertex
    without incoming edges receives 0 (then its interaction function)."""
    inputs = lattice_inputs(tuple(int(s) for s in shape), genome.style, int(upscale))
    g = genome.graph
    state: dict[Hashable, np.ndarray] = {}
    zero = np.zeros_like(inputs["x"])
    for n in genome.order():
        kind = g.nodes[n]["kind"]
        if kind == "input":
            state[n] = inputs[n]
            continue
        # sum predecessors in canonical order so floating point is reproducible
        preds = sorted(g.predecessors(n), key=genome._key)
        acc = zero
        for p in preds:
            acc = acc + g.edges[p, n]["weight"] * state[p]
        state[n] = ACTIVATIONS[g.nodes[n]["fn"]](acc)
    out = {}
    for name in genome.outputs:
        v = state[name]
        if genome.style == "code":
            v = 2.0 / (1.0 + np.exp(-v)) - 1.0
        out[name] = v
    return out


def body_from_outputs(outputs: dict[str, np.ndarray], keep_largest: bool = True) -> np.ndarray:
    """Threshold the two structural outputs at 0 (S4.1) and keep the largest
    face-connected component (S2). int8, 0 empty / 1 passive / 2 contractile."""
    material = outputs["material"] > 0
    body = np.where(material, np.where(outputs["contractile"] > 0, CONTRACTILE, PASSIVE), EMPTY)
    body = body.astype(np.int8)
    if keep_largest and material.any():
        body[~largest_component(material)] = EMPTY
    return body


def express_body(genome: Genome, shape: tuple[int, int, int], upscale: int = 1,
                 keep_largest: bool = True) -> np.ndarray:
    """Genome -> design body (S4.1 + S2)."""
    return body_from_outputs(express(genome, shape, upscale), keep_largest)


# ---------------------------------------------------------------------------
# the six mutation operators (S4.1); each returns True if it changed the graph
# ---------------------------------------------------------------------------
def _choice(rng: np.random.Generator, seq: list) -> Any:
    return seq[int(rng.integers(len(seq)))]


def _random_fn(rng: np.random.Generator) -> str:
    return ACTIVATION_NAMES[int(rng.integers(len(ACTIVATION_NAMES)))]


def add_vertex(genome: Genome, rng: np.random.Generator) -> bool:
    """Split a random edge u -> v into u -> new -> v; u -> new keeps the old
    weight and new -> v gets weight 1, so the change is small."""
    edges = genome.edges()
    if not edges:
        return False
    u, v = _choice(rng, edges)
    w = genome.graph.edges[u, v]["weight"]
    n = genome.next_id
    genome.next_id += 1
    genome.graph.add_node(n, kind="hidden", fn=_random_fn(rng))
    genome.graph.remove_edge(u, v)
    genome.graph.add_edge(u, n, weight=w)
    genome.graph.add_edge(n, v, weight=1.0)
    return True


def remove_vertex(genome: Genome, rng: np.random.Generator) -> bool:
    """Remove a random hidden vertex, bridging each of its inputs to each of
    its outputs with the product of the two weights (added to an existing
    bridge edge, clipped to [-1, 1]) so paths through it stay connected."""
    hidden = genome.hidden()
    if not hidden:
        return False
    n = _choice(rng, hidden)
    g = genome.graph
    preds = sorted(g.predecessors(n), key=genome._key)
    succs = sorted(g.successors(n), key=genome._key)
    for p in preds:
        for s in succs:
            w = g.edges[p, n]["weight"] * g.edges[n, s]["weight"]
            if g.has_edge(p, s):
                w = g.edges[p, s]["weight"] + w
            g.add_edge(p, s, weight=float(np.clip(w, -1.0, 1.0)))
    g.remove_node(n)
    return True


def modify_vertex(genome: Genome, rng: np.random.Generator) -> bool:
    """Give a random hidden or output vertex a different interaction function."""
    cand = [n for n in genome.vertices() if genome.graph.nodes[n]["kind"] != "input"]
    n = _choice(rng, cand)
    old = genome.graph.nodes[n]["fn"]
    others = [f for f in ACTIVATION_NAMES if f != old]
    genome.graph.nodes[n]["fn"] = _choice(rng, others)
    return True


def _edge_ok(genome: Genome, u: Hashable, v: Hashable) -> bool:
    g = genome.graph
    return (u != v and g.nodes[u]["kind"] != "output" and g.nodes[v]["kind"] != "input"
            and not g.has_edge(u, v) and not g.has_edge(v, u))


def add_edge(genome: Genome, rng: np.random.Generator, max_tries: int = MAX_EDGE_TRIES) -> bool:
    """Join a random pair of unconnected vertices with weight ~ U(-1, 1);
    a pair whose edge would close a cycle is rejected and redrawn (up to
    1000 attempts in all, S4.1)."""
    verts = genome.vertices()
    for _ in range(max_tries):
        u, v = _choice(rng, verts), _choice(rng, verts)
        if not _edge_ok(genome, u, v):
            continue
        if nx.has_path(genome.graph, v, u):   # u -> v would close a cycle
            continue
        genome.graph.add_edge(u, v, weight=float(rng.uniform(-1.0, 1.0)))
        return True
    return False


def remove_edge(genome: Genome, rng: np.random.Generator) -> bool:
    edges = genome.edges()
    if not edges:
        return False
    genome.graph.remove_edge(*_choice(rng, edges))
    return True


def modify_edge(genome: Genome, rng: np.random.Generator, sigma: float = WEIGHT_SIGMA) -> bool:
    """Add N(0, sigma) to a random edge's weight, clipped to [-1, 1] (S4.1)."""
    edges = genome.edges()
    if not edges:
        return False
    u, v = _choice(rng, edges)
    old = genome.graph.edges[u, v]["weight"]
    new = float(np.clip(old + rng.normal(0.0, sigma), -1.0, 1.0))
    genome.graph.edges[u, v]["weight"] = new
    return new != old


OPERATOR_FUNCS: dict[str, Callable[[Genome, np.random.Generator], bool]] = {
    "add_vertex": add_vertex, "remove_vertex": remove_vertex, "modify_vertex": modify_vertex,
    "add_edge": add_edge, "remove_edge": remove_edge, "modify_edge": modify_edge,
}


def _reach(adj, starts) -> set:
    """Every vertex reachable from ``starts`` along ``adj`` (starts excluded
    unless reached again), one search from all of them together."""
    seen: set = set()
    stack = [m for n in starts for m in adj[n]]
    while stack:
        n = stack.pop()
        if n not in seen:
            seen.add(n)
            stack.extend(adj[n])
    return seen


def prune(genome: Genome) -> int:
    """Remove hidden vertices (and their edges) that no longer lie on a path
    from an input to an output (S4.1). Returns the number removed."""
    g = genome.graph
    from_inputs = _reach(g._succ, genome.inputs)       # descendants of the inputs
    to_outputs = _reach(g._pred, genome.outputs)       # ancestors of the outputs
    dead = [n for n in genome.hidden() if n not in from_inputs or n not in to_outputs]
    g.remove_nodes_from(dead)
    return len(dead)


def is_well_formed(genome: Genome) -> bool:
    """Acyclic, and every hidden vertex lies on an input -> output path."""
    if not nx.is_directed_acyclic_graph(genome.graph):
        return False
    probe = genome.copy()
    return prune(probe) == 0


def apply_operators(genome: Genome, rng: np.random.Generator) -> list[str]:
    """One round of S4.1 variation: each operator fires with probability
    1/6; if none fired, one is chosen at random. Applied in place in the
    fixed order of :data:`OPERATORS`, then pruned. Returns the names fired."""
    fired = rng.random(len(OPERATORS)) < 1.0 / len(OPERATORS)
    if not fired.any():
        fired[int(rng.integers(len(OPERATORS)))] = True
    names = [op for op, f in zip(OPERATORS, fired) if f]
    for op in names:
        OPERATOR_FUNCS[op](genome, rng)
    prune(genome)
    return names


@dataclass
class MutationReport:
    tries: int          # rounds of variation applied
    neutral: bool       # True if no non-neutral mutation was found in max_tries
    operators: list[str]


def mutate(genome: Genome, rng: np.random.Generator, phenotype: Callable[[Genome], Any],
           accept: Callable[[Any], bool] | None = None, max_tries: int = MAX_NEUTRAL_TRIES,
           mode: str = "accumulate") -> tuple[Genome, MutationReport]:
    """Mutate a copy of ``genome`` until its phenotype changes (S4.1).

    ``phenotype(genome)`` returns something comparable with ``==`` (e.g. the
    body bytes). ``accept(ph)``, if given, must also hold for the mutation to
    count (the published code also retries mutations that make an invalid
    design). ``mode``:

    ``accumulate`` (thesis): a neutral mutation is kept and another applied
        on top; after ``max_tries`` rounds the neutral result is accepted.
    ``restart`` (published code): every try starts again from the parent;
        after ``max_tries`` failures the child is an unchanged copy.
    """
    if mode not in ("accumulate", "restart"):
        raise ValueError(f"mutation mode must be 'accumulate' or 'restart', got {mode!r}")
    parent_ph = phenotype(genome)
    child = genome.copy()
    ops: list[str] = []
    for t in range(1, max_tries + 1):
        if mode == "restart":
            child = genome.copy()
            ops = []
        ops += apply_operators(child, rng)
        ph = phenotype(child)
        if ph != parent_ph and (accept is None or accept(ph)):
            return child, MutationReport(t, False, ops)
    if mode == "restart":
        return genome.copy(), MutationReport(max_tries, True, [])
    return child, MutationReport(max_tries, True, ops)


# ---------------------------------------------------------------------------
# initialisation (S4.1)
# ---------------------------------------------------------------------------
def random_genome(rng: np.random.Generator, outputs: Iterable[str] = BODY_OUTPUTS,
                  style: str = "thesis") -> Genome:
    """S4.1 initialisation: inputs fully connected to the outputs; 10 random
    vertices added; 10 random edges between unconnected vertices (cycles
    rejected, 1000 attempts each); 5 random edges removed; 100 edges chosen
    with replacement get N(0, 0.5) added (clipped); 100 vertices chosen with
    replacement get a random interaction function; then pruned. Neutral
    mutations are allowed here."""
    g = Genome(INPUTS, outputs, style)
    for n in g.outputs:
        g.graph.nodes[n]["fn"] = _random_fn(rng)
    for i in g.inputs:
        for o in g.outputs:
            g.graph.add_edge(i, o, weight=0.0)
    for _ in range(10):
        add_vertex(g, rng)
    for _ in range(10):
        add_edge(g, rng)
    for _ in range(5):
        remove_edge(g, rng)
    edges = g.edges()          # the edge set is fixed while weights are perturbed
    for _ in range(100 if edges else 0):
        u, v = _choice(rng, edges)
        w = g.graph.edges[u, v]["weight"]
        g.graph.edges[u, v]["weight"] = float(np.clip(w + rng.normal(0.0, WEIGHT_SIGMA), -1.0, 1.0))
    cand = [n for n in g.vertices() if g.graph.nodes[n]["kind"] != "input"]
    for _ in range(100):
        g.graph.nodes[_choice(rng, cand)]["fn"] = _random_fn(rng)
    prune(g)
    return g
