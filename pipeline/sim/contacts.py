"""Contacts between the components of a scene: bodies and free objects that
are not bonded to each other (thesis S10, S11; docs/scenes.md), and the
broad-phase rule shared with self-collision (:func:`list_radius`).

Every pair of surface voxels (fewer than 6 links) of two *different*
components is a candidate - there is no hop exclusion between components,
as no links join them. The force is self-collision's (docs/physics.md 2.9,
:mod:`pipeline.sim.collisions`); what differs is the broad phase. The thesis
(S11) notes that the all-pairs surface test costs O(s^2); here a uniform
grid of cells of edge the list radius bins the surface voxels, and each
voxel is paired with those of its own and the 26 neighbouring cells, so a
rebuild costs O(s + pairs). The list holds the candidate pairs closer than
the list radius and is rebuilt when any surface voxel has moved more than
``REBUILD_MOVE`` L since the last rebuild - the same rule as the
self-collision lists.

Why no contact is missed: a pair unlisted at a rebuild was >= R apart, and
until the next rebuild each of its voxels moves at most ``REBUILD_MOVE`` L,
so it stays >= R - 2 ``REBUILD_MOVE`` L apart. Contact needs
d < r0 = ``R0_PER_EDGE`` (s1 + s2), and a voxel's edge s is only changed by
actuation, s = L (1 + A sin(.)) <= L (1 + A) (Poisson effects change the
link forces, not s; every material of a scene actuates with the one
environment's A). So R = r0_max + 2 ``REBUILD_MOVE`` L with
r0_max = 2 ``R0_PER_EDGE`` L (1 + A), widened by a float32 slack for the
contact test, suffices; it is never below ``LIST_RADIUS`` L, so batches at
the default A = 0.144714 (r0_max = 1.43 L, R = 2.43 L) keep the 2.5 L lists.
"""

from __future__ import annotations

import numpy as np

#: broad phase (self-collision and contacts between components): list pairs
#: closer than list_radius(A) L, never less than this (in L) ...
LIST_RADIUS = 2.5
#: ... and rebuild once any surface voxel moved this far (in L)
REBUILD_MOVE = 0.5
#: contact when d < R0_PER_EDGE (s1 + s2) (docs/physics.md 2.9)
R0_PER_EDGE = 0.625
#: relative widening of r0_max: the contact test runs in float32 (a few ulp,
#: ~1e-7 relative), the list test in float64
F32_SLACK = 1e-6


def list_radius(edge_amplitude: float) -> float:
    """The broad-phase list radius in L for a batch actuated with linear
    edge amplitude A (environment ``edge_amplitude``): the largest contact
    distance r0_max = 2 R0_PER_EDGE (1 + |A|), widened by F32_SLACK, plus
    2 REBUILD_MOVE for the motion of both voxels between rebuilds; at least
    LIST_RADIUS. The module docstring gives the argument.

    Parameters
    ----------
    edge_amplitude : float
        The environment's linear edge amplitude A (0 <= A < 0.5).

    Returns
    -------
    float
        The list radius in voxel lengths L (2.5 at the default A = 0.1447).
    """
    r0_max = 2.0 * R0_PER_EDGE * (1.0 + abs(float(edge_amplitude)))
    return max(LIST_RADIUS, r0_max * (1.0 + F32_SLACK) + 2.0 * REBUILD_MOVE)

#: the 27 cell offsets (dx, dy, dz) of a cell and its neighbours
_NEIGHBOURS = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)], np.int64)


def grid_pairs(x: np.ndarray, cand: np.ndarray, comp: np.ndarray, radius: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i, j), i < j, of the voxels ``cand`` (ascending indices into
    x (3, N)) that belong to different components (``comp`` per voxel) and
    whose centres are closer than ``radius``; sorted by (i, j). A uniform
    grid of cells of edge ``radius``: O(len(cand) + pairs).

    Parameters
    ----------
    x : ndarray, shape (3, N)
        Voxel positions.
    cand : ndarray of int
        The candidate voxels, ascending indices into ``x``.
    comp : ndarray of int, shape (N,)
        Component of every voxel; pairs within one component are left out.
    radius : float
        Centre distance below which a pair is listed (also the cell edge).

    Returns
    -------
    i, j : ndarray of int
        The pairs, ``i < j``, sorted by (i, j); empty when there are none.
    """
    z = np.zeros(0, np.int64)
    n = len(cand)
    if n < 2:
        return z, z
    pts = x[:, cand]
    cell = np.floor(pts / radius).astype(np.int64)
    cell -= cell.min(axis=1, keepdims=True)
    cell += 1                                  # neighbours of the border cells stay >= 0
    dims = cell.max(axis=1) + 2
    stride = np.array([dims[1] * dims[2], dims[2], 1], np.int64)
    key = stride @ cell
    order = np.argsort(key, kind="stable")
    uniq, start, count = np.unique(key[order], return_index=True, return_counts=True)
    ai, bi = [], []
    for off in _NEIGHBOURS:
        nkey = key + stride @ off
        at = np.searchsorted(uniq, nkey)
        at[at == len(uniq)] = 0
        hit = np.flatnonzero(uniq[at] == nkey)
        if not hit.size:
            continue
        c = count[at[hit]]
        a = np.repeat(hit, c)
        first = np.repeat(np.cumsum(c) - c, c)
        b = order[np.repeat(start[at[hit]], c) + (np.arange(len(a)) - first)]
        keep = a < b
        ai.append(a[keep])
        bi.append(b[keep])
    a = np.concatenate(ai)
    b = np.concatenate(bi)
    gi, gj = cand[a], cand[b]
    keep = comp[gi] != comp[gj]
    gi, gj = gi[keep], gj[keep]
    dv = x[:, gj] - x[:, gi]
    close = (dv * dv).sum(0) < radius * radius
    gi, gj = gi[close], gj[close]
    o = np.lexsort((gj, gi))
    return gi[o], gj[o]


class InterContacts:
    """The watched list of contact candidates between different components."""

    def __init__(self, topo, L: float, edge_amplitude: float) -> None:
        self.surface = np.flatnonzero(topo.n_links_of < 6)
        self.comp = topo.design_of
        self.radius = list_radius(edge_amplitude) * L
        self.move_r2 = (REBUILD_MOVE * L) ** 2
        self.ref_pos: np.ndarray | None = None
        self.pi = self.pj = np.zeros(0, np.int64)
        self.rebuilds = 0

    def pairs(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """This step's listed pairs, rebuilt first if any surface voxel moved
        more than REBUILD_MOVE L since the last rebuild (or none yet)."""
        s = self.surface
        if self.ref_pos is not None:
            d = x[:, s] - self.ref_pos
            if not ((d * d).sum(0) > self.move_r2).any():
                return self.pi, self.pj
        self.pi, self.pj = grid_pairs(x, s, self.comp, self.radius)
        self.ref_pos = x[:, s].copy()
        self.rebuilds += 1
        return self.pi, self.pj
