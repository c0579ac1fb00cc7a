"""The canonical orders of a CPPN genome's graph, cached (thesis S4.1).

Every random choice of the S4.1 mutation operators draws from canonically
sorted vertex and edge lists, and expression walks the network in a
topological order with each vertex's predecessors in summation order. A
generation runs some 2000 mutation tries, nearly all neutral, so these are
computed once per vertex-and-edge set and kept in the graph's
``__networkx_cache__``, which networkx empties on every change of vertices
or edges; the operators carry them across their own changes. A pure speed
measure: every draw and output bit is what the plain algorithm gives
(tests/test_mutation_golden.py).
"""

from __future__ import annotations

import bisect
import heapq
from typing import TYPE_CHECKING, Callable, Hashable

import networkx as nx

if TYPE_CHECKING:
    from pipeline.encoding.cppn import Genome


_STRUCTURE = "xenoloop.cppn.structure"   # key in a graph's __networkx_cache__


def _nx_clears_cache() -> bool:
    """True if this networkx empties ``G.__networkx_cache__`` in every method
    that changes vertices or edges (networkx >= 3.3 does); the structure
    cache relies on it and is switched off otherwise."""
    g = nx.DiGraph()
    changes = (lambda: g.add_node(0), lambda: g.add_nodes_from([1, 2]), lambda: g.add_edge(0, 1),
               lambda: g.add_edges_from([(1, 2)]), lambda: g.add_weighted_edges_from([(0, 2, 1.0)]),
               lambda: g.remove_edge(0, 1), lambda: g.remove_edges_from([(1, 2)]), lambda: g.clear_edges(),
               lambda: g.remove_node(2), lambda: g.remove_nodes_from([1]), lambda: g.clear())
    for change in changes:
        cache = getattr(g, "__networkx_cache__", None)
        if not isinstance(cache, dict):
            return False
        cache["probe"] = True
        change()
        if "probe" in (getattr(g, "__networkx_cache__", None) or {}):
            return False
    return True


_NX_CACHE_CLEARS = _nx_clears_cache()


class _Structure:
    """Canonical orders of one vertex and edge set (S4.1: every random
    choice draws from canonically sorted lists). Immutable once computed:
    a change of vertices or edges drops it (networkx empties the graph's
    cache) and the next query builds a new one. The lazy parts are pure
    functions of the vertex and edge sets, and of the vertices' ``kind``,
    which is fixed when a vertex is added. ``pos`` maps a vertex to its rank
    in ``verts``, so comparing ranks is comparing ``Genome._key``.
    ``pruned``: known that :func:`prune` has nothing to remove and that
    every edge leaves an input or a vertex reached from one and enters an
    output or a vertex that reaches one (set by :func:`prune` and
    :func:`apply_operators`)."""

    __slots__ = ("inputs", "outputs", "verts", "pos", "pruned", "_edges", "_hidden", "_order", "_plan",
                 "_non_input")

    def __init__(self, genome: "Genome") -> None:
        node = genome.graph._node
        self.inputs, self.outputs = genome.inputs, genome.outputs
        ins = [n for n in genome.inputs if n in node]
        outs = [n for n in genome.outputs if n in node]
        hid = [n for n in node if n.__class__ is int]
        hid.sort()
        verts = ins + hid + outs
        if len(verts) != len(node):      # a vertex that is none of these: the general rule (or its error)
            verts = sorted(node, key=genome._key)
        self.verts = verts
        self.pos = dict(zip(verts, range(len(verts))))
        self._edges = self._hidden = self._order = self._plan = self._non_input = None
        self.pruned = False

    def edges(self, g: nx.DiGraph) -> list[tuple[Hashable, Hashable]]:
        if self._edges is None:
            succ, rank = g._succ, self.pos.__getitem__
            out: list[tuple[Hashable, Hashable]] = []
            for u in self.verts:
                s = succ[u]
                if len(s) == 1:
                    out.append((u, next(iter(s))))
                elif s:
                    out.extend((u, v) for v in sorted(s, key=rank))
            self._edges = out
        return self._edges

    def hidden(self, g: nx.DiGraph) -> list[Hashable]:
        if self._hidden is None:
            self._hidden = sorted(n for n, d in g._node.items() if d.get("kind") == "hidden")
        return self._hidden

    def non_input(self, g: nx.DiGraph) -> list[Hashable]:
        if self._non_input is None:
            node = g._node
            self._non_input = [n for n in self.verts if node[n]["kind"] != "input"]
        return self._non_input

    def order(self, g: nx.DiGraph) -> list[Hashable]:
        """Kahn's algorithm over a heap of ranks: the lexicographically
        smallest topological order by ``_key``."""
        if self._order is None:
            pred, succ, pos, verts = g._pred, g._succ, self.pos, self.verts
            indeg = [len(pred[n]) for n in verts]
            heap = [i for i, d in enumerate(indeg) if d == 0]   # ascending: already a heap
            out = []
            while heap:
                n = verts[heapq.heappop(heap)]
                out.append(n)
                for m in succ[n]:
                    j = pos[m]
                    indeg[j] -= 1
                    if indeg[j] == 0:
                        heapq.heappush(heap, j)
            if len(out) != len(verts):
                raise nx.NetworkXUnfeasible("graph contains a cycle")
            self._order = out
        return self._order

    def plan(self, g: nx.DiGraph) -> tuple[list[Hashable], list[tuple[Hashable, tuple[Hashable, ...]]],
                                           dict[Hashable, int]]:
        """What :func:`express` walks: the input vertices; every other
        vertex, in a topological order, with its predecessors sorted by
        ``_key`` (the summation order); and each such vertex's index in that
        list. (The order need not be :meth:`order`'s: any topological order
        gives the same values.)"""
        if self._plan is None:
            node, pred, rank = g._node, g._pred, self.pos.__getitem__
            ins, rest = [], []
            for n in self.order(g):
                if node[n]["kind"] == "input":
                    ins.append(n)
                    continue
                pn = pred[n]
                rest.append((n, tuple(sorted(pn, key=rank)) if len(pn) > 1 else tuple(pn)))
            self._plan = (ins, rest, {n: i for i, (n, _) in enumerate(rest)})
        return self._plan

    # -- the same structure after one operator's change, without rebuilding it
    def _successor(self) -> "_Structure":
        s = _Structure.__new__(_Structure)
        s.inputs, s.outputs, s.verts, s.pos = self.inputs, self.outputs, self.verts, self.pos
        s._edges = s._hidden = s._order = s._plan = s._non_input = None
        s.pruned = False
        return s

    def _edge_key(self) -> Callable[[tuple], tuple[int, int]]:
        pos = self.pos
        return lambda e: (pos[e[0]], pos[e[1]])

    def _new_preds(self, g: nx.DiGraph, rest: list, where: dict, v: Hashable) -> None:
        """Replace ``v``'s entry of ``rest`` (in place) after its in-edges changed."""
        pn = g._pred[v]
        rest[where[v]] = (v, tuple(sorted(pn, key=self.pos.__getitem__)) if len(pn) > 1 else tuple(pn))

    def after_edge_change(self, genome: "Genome", u: Hashable, v: Hashable, added: bool) -> None:
        """Install the structure of ``genome`` after the edge ``u -> v`` was
        added (``added``) or removed: the vertices are the same, the edge
        list gains or loses one entry, and only ``v``'s predecessors change
        (an added edge keeps the plan's order only if ``u`` comes first)."""
        g = genome.graph
        s = self._successor()
        s._hidden, s._non_input = self._hidden, self._non_input
        if self._edges is not None:
            e = self._edges.copy()
            if added:
                bisect.insort(e, (u, v), key=self._edge_key())
            else:
                e.remove((u, v))
            s._edges = e
        if self._plan is not None:
            ins, rest, where = self._plan
            if v in where and (not added or where.get(u, -1) < where[v]):
                rest = rest.copy()
                s._new_preds(g, rest, where, v)
                s._plan = (ins, rest, where)
        _install(genome, s)

    def after_split(self, genome: "Genome", u: Hashable, n: Hashable, v: Hashable) -> None:
        """Install the structure of ``genome`` after add-vertex replaced the
        edge ``u -> v`` by ``u -> n -> v`` (``n`` a new hidden vertex)."""
        g = genome.graph
        key = genome._key
        verts = self.verts
        i = len(verts) - sum(1 for o in genome.outputs if o in self.pos)   # before the outputs
        kn = key(n)
        if not ((i == 0 or key(verts[i - 1]) < kn) and (i == len(verts) or kn < key(verts[i]))):
            return                                   # not the usual layout: rebuilt when next needed
        s = self._successor()
        s.verts = verts[:i] + [n] + verts[i:]
        s.pos = dict(zip(s.verts, range(len(s.verts))))
        if self._hidden is not None and (not self._hidden or self._hidden[-1] < n):
            s._hidden = self._hidden + [n]
        if self._edges is not None:
            e = self._edges.copy()
            e.remove((u, v))
            ek = s._edge_key()
            bisect.insort(e, (u, n), key=ek)
            bisect.insort(e, (n, v), key=ek)
            s._edges = e
        if self._plan is not None and v in self._plan[2]:
            ins, rest, where = self._plan
            k = where[u] + 1 if u in where else 0      # right after u: before v
            rest = rest[:k] + [(n, (u,))] + rest[k:]
            where = {m: j for j, (m, _) in enumerate(rest)}
            s._new_preds(g, rest, where, v)
            s._plan = (ins, rest, where)
        _install(genome, s)

    def after_removal(self, genome: "Genome", n: Hashable, preds: list, succs: list) -> None:
        """Install the structure of ``genome`` after remove-vertex deleted
        ``n`` and bridged each of ``preds`` to each of ``succs`` (a
        predecessor precedes ``n``, which precedes a successor, in any
        topological order, so the plan's order stays valid)."""
        g = genome.graph
        s = self._successor()
        s.verts = [m for m in self.verts if m != n]
        s.pos = dict(zip(s.verts, range(len(s.verts))))
        if self._hidden is not None:
            s._hidden = [m for m in self._hidden if m != n]
        if self._non_input is not None:
            s._non_input = [m for m in self._non_input if m != n]
        if self._plan is not None and n in self._plan[2]:
            ins, rest, where = self._plan
            rest = [e for e in rest if e[0] != n]
            where = {m: j for j, (m, _) in enumerate(rest)}
            if all(v in where for v in succs):
                for v in succs:
                    s._new_preds(g, rest, where, v)
                s._plan = (ins, rest, where)
        _install(genome, s)


def _install(genome: "Genome", s: _Structure) -> None:
    cache = getattr(genome.graph, "__networkx_cache__", None) if _NX_CACHE_CLEARS else None
    if isinstance(cache, dict):
        cache[_STRUCTURE] = s


def _copy_graph(g: nx.DiGraph) -> nx.DiGraph:
    """``g.copy()`` (independent attribute dicts, the same insertion orders)
    without networkx's generic per-item bookkeeping: a mutation copies the
    parent's genome once per child (in restart mode once per try)."""
    if type(g) is not nx.DiGraph:
        return g.copy()
    h = nx.DiGraph()
    h.graph.update(g.graph)
    h._node = {n: d.copy() for n, d in g._node.items()}
    pred: dict = {n: {} for n in g._node}
    succ: dict = {}
    for u, nbrs in g._succ.items():
        out = {}
        for v, d in nbrs.items():
            pred[v][u] = out[v] = d.copy()
        succ[u] = out
    h._succ = succ      # networkx's setter keeps _adj the same dict
    h._pred = pred
    return h
