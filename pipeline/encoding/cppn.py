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

Speed, with the same results: one generation runs some 2000 mutation
tries, nearly all neutral. The canonical vertex and edge orders and the
expression plan are cached per vertex-and-edge set
(:mod:`pipeline.encoding.cppn_structure`) and carried across the
operators' own changes; vertex values are
memoised by (function, predecessor values, weights), so a try recomputes
only what it changed; the largest component is memoised by the thresholded
cells; add-edge judges late attempts against the acceptable pairs and draws
them in blocks with the identical random stream. Every random draw, genome
and output bit is what the plain algorithm gives
(``tests/test_mutation_golden.py``).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Callable, Hashable, Iterable

import networkx as nx
import numpy as np

from pipeline.design import CONTRACTILE, EMPTY, PASSIVE
from pipeline.errors import InputError
from pipeline.lattice import largest_component
from pipeline.encoding.cppn_structure import (_NX_CACHE_CLEARS, _STRUCTURE, _Structure,
                                              _copy_graph)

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

    def _structure(self) -> "_Structure":
        """The canonical orders of the current vertex and edge sets, cached
        in the graph's ``__networkx_cache__`` (which networkx empties on
        every change of vertices or edges) so the many calls of one
        mutation try share one computation."""
        cache = getattr(self.graph, "__networkx_cache__", None) if _NX_CACHE_CLEARS else None
        s = cache.get(_STRUCTURE) if cache is not None else None
        if s is None or s.inputs is not self.inputs or s.outputs is not self.outputs:
            s = _Structure(self)
            if cache is not None:
                cache[_STRUCTURE] = s
        return s

    def vertices(self) -> list[Hashable]:
        """Vertices sorted by ``_key``: inputs, hidden ids, outputs."""
        return list(self._structure().verts)

    def hidden(self) -> list[int]:
        return list(self._structure().hidden(self.graph))

    def edges(self) -> list[tuple[Hashable, Hashable]]:
        """Edges sorted by the ``_key`` of their source, then of their target."""
        return list(self._structure().edges(self.graph))

    def order(self) -> list[Hashable]:
        """Topological order, ties broken canonically (deterministic): the
        lexicographically smallest order by ``_key``, as
        ``nx.lexicographical_topological_sort`` defines it."""
        return list(self._structure().order(self.graph))

    # -- housekeeping -------------------------------------------------------
    def copy(self) -> "Genome":
        g = Genome.__new__(Genome)
        g.inputs, g.outputs, g.style, g.next_id = self.inputs, self.outputs, self.style, self.next_id
        g.graph = _copy_graph(self.graph)
        # same vertices and edges: the copy shares the (immutable) structure cache
        cache = getattr(self.graph, "__networkx_cache__", None) if _NX_CACHE_CLEARS else None
        s = cache.get(_STRUCTURE) if cache else None
        new_cache = getattr(g.graph, "__networkx_cache__", None)
        if s is not None and isinstance(new_cache, dict):
            new_cache[_STRUCTURE] = s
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


class _ValueMemo:
    """Vertex values already computed on one lattice (one entry of
    :data:`_MEMOS`). A vertex's value is a pure function of its interaction
    function and of its predecessors' values and weights in summation
    order, so it is keyed by ``(fn, predecessor ids, weights)``, where an
    id names a value (:data:`_VALUE_IDS` never repeats one). A neutral
    mutation try changes a few vertices; the rest of the network is looked
    up, not recomputed, and a hit is the very array the same arithmetic
    gave before (bit-identical). Weights +0.0 and -0.0 share a key: both
    add a zero term to a sum that starts at +0.0 and so give equal bits."""

    __slots__ = ("inputs", "names", "input_ids", "zero", "table", "cap")

    def __init__(self, inputs: dict[str, np.ndarray]) -> None:
        self.inputs = inputs
        self.names = frozenset(inputs)
        self.input_ids = {n: next(_VALUE_IDS) for n in inputs}
        self.zero = np.zeros_like(inputs["x"])
        self.zero.setflags(write=False)
        self.table: dict[tuple, tuple[int, np.ndarray]] = {}
        self.cap = max(1, MEMO_BYTES // max(1, self.zero.nbytes))


MEMO_BYTES = 8 * 2 ** 20       # per lattice: bounds the memo's arrays (~2300 on the 8x8x7 lattice)
MEMO_LATTICES = 4              # lattices (shape, style, upscale) memoised at once
_VALUE_IDS = itertools.count()
_MEMOS: dict[tuple, _ValueMemo] = {}


def _memo(shape: tuple[int, int, int], style: str, upscale: int) -> _ValueMemo:
    key = (shape, style, upscale)
    m = _MEMOS.get(key)
    if m is None:
        if len(_MEMOS) >= MEMO_LATTICES:
            del _MEMOS[next(iter(_MEMOS))]          # the oldest lattice
        m = _MEMOS[key] = _ValueMemo(lattice_inputs(shape, style, upscale))
    elif len(m.table) > m.cap:
        m.table.clear()                             # only here, before any lookup of this call
    return m


def express(genome: Genome, shape: tuple[int, int, int], upscale: int = 1) -> dict[str, np.ndarray]:
    """Evaluate every output of ``genome`` on the whole lattice at once.

    Returns ``{output_name: float array of shape (k*X, k*Y, k*Z)}``
    (read-only: the arrays are shared with the expression memo). A vertex
    without incoming edges receives 0 (then its interaction function)."""
    memo = _MEMOS.get((shape, genome.style, upscale)) if shape.__class__ is tuple else None
    if memo is None or len(memo.table) > memo.cap:
        memo = _memo(tuple(int(s) for s in shape), genome.style, int(upscale))
    g = genome.graph
    node, pred = g._node, g._pred
    inputs, rest, _ = genome._structure().plan(g)
    if not memo.names.issuperset(inputs):
        raise KeyError(f"input vertices {sorted(set(inputs) - memo.names)} have no lattice input")
    get, zero = memo.table.get, memo.zero
    state = memo.inputs.copy()
    ids = memo.input_ids.copy()
    for n, ps in rest:
        fn = node[n]["fn"]
        pn = pred[n]
        if len(ps) == 1:
            p = ps[0]
            w = pn[p]["weight"]
            key = (fn, ids[p], w)
            ws: tuple = (w,)
        else:
            ws = tuple([pn[p]["weight"] for p in ps])
            key = (fn, tuple([ids[p] for p in ps]), ws)
        hit = get(key)
        if hit is None:
            # sum predecessors in canonical order so floating point is reproducible
            acc = zero
            for p, w in zip(ps, ws):
                acc = acc + w * state[p]
            v = ACTIVATIONS[fn](acc)
            v.setflags(write=False)
            hit = memo.table[key] = (next(_VALUE_IDS), v)
        ids[n], state[n] = hit
    if genome.style != "code":
        return {name: state[name] for name in genome.outputs}
    out = {}
    for name in genome.outputs:
        key = ("code", ids[name])
        hit = get(key)
        if hit is None:
            v = 2.0 / (1.0 + np.exp(-state[name])) - 1.0
            v.setflags(write=False)
            hit = memo.table[key] = (next(_VALUE_IDS), v)
        out[name] = hit[1]
    return out


BODY_MEMO_BYTES = 8 * 2 ** 20    # bounds the memo of largest components
_BODIES: dict[tuple, np.ndarray] = {}


def body_from_outputs(outputs: dict[str, np.ndarray], keep_largest: bool = True) -> np.ndarray:
    """Threshold the two structural outputs at 0 (S4.1) and keep the largest
    face-connected component (S2). int8, 0 empty / 1 passive / 2 contractile.

    The largest component is memoised by the thresholded cells (most
    mutation tries are neutral: they threshold to cells seen before)."""
    material = outputs["material"] > 0
    if not keep_largest:
        body = np.where(material, np.where(outputs["contractile"] > 0, CONTRACTILE, PASSIVE), EMPTY)
        return body.astype(np.int8)
    contractile = material & (outputs["contractile"] > 0)
    key = (material.shape, material.tobytes(), contractile.tobytes())
    hit = _BODIES.get(key)
    if hit is None:
        body = np.where(material, np.where(contractile, CONTRACTILE, PASSIVE), EMPTY).astype(np.int8)
        if material.any():
            body[~largest_component(material)] = EMPTY
        if len(_BODIES) * body.nbytes > BODY_MEMO_BYTES:
            _BODIES.clear()
        hit = _BODIES[key] = body
        body.setflags(write=False)
    return hit.copy()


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


def _clip_weight(w: float) -> float:
    """``float(np.clip(w, -1.0, 1.0))`` for a scalar, without NumPy's
    per-call overhead (the same value: clipping selects one of the three)."""
    return -1.0 if w < -1.0 else 1.0 if w > 1.0 else float(w)


#: for each interaction function, the others (modify-vertex draws from these)
_OTHER_FNS: dict[str, list[str]] = {f: [h for h in ACTIVATION_NAMES if h != f] for f in ACTIVATION_NAMES}


def add_vertex(genome: Genome, rng: np.random.Generator) -> bool:
    """Split a random edge u -> v into u -> new -> v; u -> new keeps the old
    weight and new -> v gets weight 1, so the change is small."""
    st = genome._structure()
    edges = st.edges(genome.graph)
    if not edges:
        return False
    u, v = _choice(rng, edges)
    w = genome.graph._succ[u][v]["weight"]
    n = genome.next_id
    genome.next_id += 1
    genome.graph.add_node(n, kind="hidden", fn=_random_fn(rng))
    genome.graph.remove_edge(u, v)
    genome.graph.add_edge(u, n, weight=w)
    genome.graph.add_edge(n, v, weight=1.0)
    st.after_split(genome, u, n, v)
    return True


def remove_vertex(genome: Genome, rng: np.random.Generator) -> bool:
    """Remove a random hidden vertex, bridging each of its inputs to each of
    its outputs with the product of the two weights (added to an existing
    bridge edge, clipped to [-1, 1]) so paths through it stay connected."""
    st = genome._structure()
    hidden = st.hidden(genome.graph)
    if not hidden:
        return False
    n = _choice(rng, hidden)
    g = genome.graph
    rank = st.pos.__getitem__
    preds = sorted(g._pred[n], key=rank)
    succs = sorted(g._succ[n], key=rank)
    succ = g._succ
    for p in preds:
        for s in succs:
            w = succ[p][n]["weight"] * succ[n][s]["weight"]
            if s in succ[p]:
                w = succ[p][s]["weight"] + w
            g.add_edge(p, s, weight=_clip_weight(w))
    g.remove_node(n)
    st.after_removal(genome, n, preds, succs)
    return True


def modify_vertex(genome: Genome, rng: np.random.Generator) -> bool:
    """Give a random hidden or output vertex a different interaction function."""
    n = _choice(rng, genome._structure().non_input(genome.graph))
    attrs = genome.graph._node[n]
    old = attrs["fn"]
    others = _OTHER_FNS.get(old) or [f for f in ACTIVATION_NAMES if f != old]
    attrs["fn"] = _choice(rng, others)
    return True


def _edge_ok(genome: Genome, u: Hashable, v: Hashable) -> bool:
    node, succ = genome.graph._node, genome.graph._succ
    return (u != v and node[u]["kind"] != "output" and node[v]["kind"] != "input"
            and v not in succ[u] and u not in succ[v])


def _reaches(succ: dict, a: Hashable, b: Hashable) -> bool:
    """Whether a directed path leads from ``a`` to ``b`` (``nx.has_path``)."""
    if a == b:
        return True
    seen, stack = {a}, [a]
    while stack:
        for m in succ[stack.pop()]:
            if m == b:
                return True
            if m not in seen:
                seen.add(m)
                stack.append(m)
    return False


EDGE_SINGLE_TRIES = 8   # add-edge attempts drawn one pair at a time before drawing in blocks
EDGE_BLOCK = 64         # pairs per block after that


def _open_pairs(genome: Genome, st: "_Structure") -> set[tuple[int, int]]:
    """Rank pairs (i, j) for which add-edge accepts ``verts[i] -> verts[j]``:
    :func:`_edge_ok` and no path back from the target to the source."""
    g = genome.graph
    succ, verts = g._succ, st.verts
    below: dict[Hashable, set] = {}        # descendants, from the sinks up
    for n in reversed(st.order(g)):
        d: set = set()
        for m in succ[n]:
            d.add(m)
            d |= below[m]
        below[n] = d
    # _edge_ok written out over all pairs (u -> v back would be in below[v])
    node = g._node
    sources = [(i, u, succ[u]) for i, u in enumerate(verts) if node[u]["kind"] != "output"]
    targets = [(j, v, below[v]) for j, v in enumerate(verts) if node[v]["kind"] != "input"]
    return {(i, j) for i, u, su in sources for j, v, bv in targets
            if i != j and v not in su and u not in bv}


def add_edge(genome: Genome, rng: np.random.Generator, max_tries: int = MAX_EDGE_TRIES) -> bool:
    """Join a random pair of unconnected vertices with weight ~ U(-1, 1);
    a pair whose edge would close a cycle is rejected and redrawn (up to
    1000 attempts in all, S4.1).

    Most calls succeed within a few attempts, drawn one pair at a time.
    Later attempts are judged against the set of acceptable pairs and drawn
    in blocks: NumPy's ``integers(n, size=k)`` yields the same values and
    leaves the same generator state as ``k`` calls of ``integers(n)``; the
    generator is rewound and advanced by exactly the pairs used, and when no
    pair is acceptable all remaining attempts are drawn at once. So the
    random stream, and the result, are those of drawing pair by pair."""
    st = genome._structure()
    verts = st.verts
    succ = genome.graph._succ
    tries = 0
    single = max_tries if not isinstance(rng, np.random.Generator) else min(max_tries, EDGE_SINGLE_TRIES)
    while tries < single:
        tries += 1
        u, v = _choice(rng, verts), _choice(rng, verts)
        if not _edge_ok(genome, u, v):
            continue
        if _reaches(succ, v, u):   # u -> v would close a cycle
            continue
        genome.graph.add_edge(u, v, weight=float(rng.uniform(-1.0, 1.0)))
        st.after_edge_change(genome, u, v, added=True)
        return True
    left = max_tries - tries
    if left <= 0:
        return False
    accept = _open_pairs(genome, st)
    n = len(verts)
    if not accept:
        rng.integers(n, size=2 * left)      # every remaining attempt fails
        return False
    bg = rng.bit_generator
    while left > 0:
        k = min(left, EDGE_BLOCK)
        saved = bg.state
        d = rng.integers(n, size=2 * k).tolist()
        for j in range(k):
            pair = (d[2 * j], d[2 * j + 1])
            if pair in accept:
                bg.state = saved
                rng.integers(n, size=2 * (j + 1))   # exactly the attempts made
                u, v = verts[pair[0]], verts[pair[1]]
                genome.graph.add_edge(u, v, weight=float(rng.uniform(-1.0, 1.0)))
                st.after_edge_change(genome, u, v, added=True)
                return True
        left -= k
    return False


def remove_edge(genome: Genome, rng: np.random.Generator) -> bool:
    st = genome._structure()
    edges = st.edges(genome.graph)
    if not edges:
        return False
    u, v = _choice(rng, edges)
    g = genome.graph
    g.remove_edge(u, v)
    st.after_edge_change(genome, u, v, added=False)
    if st.pruned and g._succ[u] and g._pred[v]:
        # u still reaches the outputs through another successor and v is still reached
        # through another predecessor (neither path can use u -> v in a DAG): still pruned
        genome._structure().pruned = True
    return True


def modify_edge(genome: Genome, rng: np.random.Generator, sigma: float = WEIGHT_SIGMA) -> bool:
    """Add N(0, sigma) to a random edge's weight, clipped to [-1, 1] (S4.1)."""
    edges = genome._structure().edges(genome.graph)
    if not edges:
        return False
    u, v = _choice(rng, edges)
    attrs = genome.graph._succ[u][v]
    old = attrs["weight"]
    new = _clip_weight(old + rng.normal(0.0, sigma))
    attrs["weight"] = new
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
    st = genome._structure()
    if st.pruned:
        return 0
    from_inputs = _reach(g._succ, genome.inputs)       # descendants of the inputs
    to_outputs = _reach(g._pred, genome.outputs)       # ancestors of the outputs
    dead = [n for n in st.hidden(g) if n not in from_inputs or n not in to_outputs]
    if dead:     # (removing nothing would still drop the structure cache)
        g.remove_nodes_from(dead)
        return len(dead)
    ins, outs = set(genome.inputs), set(genome.outputs)
    st.pruned = all((u in ins or u in from_inputs) and (v in outs or v in to_outputs) for u, v in g.edges)
    return 0


def is_well_formed(genome: Genome) -> bool:
    """Acyclic, and every hidden vertex lies on an input -> output path."""
    if not nx.is_directed_acyclic_graph(genome.graph):
        return False
    probe = genome.copy()
    return prune(probe) == 0


#: operators after which a pruned graph (see ``_Structure``) is still pruned: a
#: new vertex splits an edge between vertices that are reached from the
#: inputs and reach the outputs; a removed vertex's paths are bridged; an
#: added edge joins such vertices (it may not leave an output or enter an
#: input); weights and functions are not structure. Removing an edge can
#: strand vertices (:func:`remove_edge` tells when it cannot).
_KEEP_PRUNED = frozenset({add_vertex, remove_vertex, modify_vertex, add_edge, modify_edge})


def apply_operators(genome: Genome, rng: np.random.Generator) -> list[str]:
    """One round of S4.1 variation: each operator fires with probability
    1/6; if none fired, one is chosen at random. Applied in place in the
    fixed order of :data:`OPERATORS`, then pruned. Returns the names fired."""
    fired = (rng.random(len(OPERATORS)) < 1.0 / len(OPERATORS)).tolist()
    if not any(fired):
        fired[int(rng.integers(len(OPERATORS)))] = True
    names = [op for op, f in zip(OPERATORS, fired) if f]
    pruned = genome._structure().pruned
    for op in names:
        f = OPERATOR_FUNCS[op]
        f(genome, rng)
        if f is remove_edge:      # it says itself whether the graph is still pruned
            pruned = pruned and genome._structure().pruned
        elif f not in _KEEP_PRUNED:
            pruned = False
    if pruned:
        genome._structure().pruned = True    # nothing to prune: skip the two graph searches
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
        g.graph.edges[u, v]["weight"] = _clip_weight(w + rng.normal(0.0, WEIGHT_SIGMA))
    cand = [n for n in g.vertices() if g.graph.nodes[n]["kind"] != "input"]
    for _ in range(100):
        g.graph.nodes[_choice(rng, cand)]["fn"] = _random_fn(rng)
    prune(g)
    return g
