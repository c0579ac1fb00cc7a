"""Contacts between the components of a scene: bodies and free objects that
are not bonded to each other (thesis S10, S11; docs/scenes.md).

Every pair of surface voxels (fewer than 6 links) of two *different*
components is a candidate - there is no hop exclusion between components,
as no links join them. The force is self-collision's (docs/physics.md 2.9,
:mod:`pipeline.sim.collisions`); what differs is the broad phase. The thesis
(S11) notes that the all-pairs surface test costs O(s^2); here a uniform
grid of cells of edge ``LIST_RADIUS`` L bins the surface voxels, and each
voxel is paired with those of its own and the 26 neighbouring cells, so a
rebuild costs O(s + pairs). The list holds the candidate pairs closer than
``LIST_RADIUS`` L and is rebuilt when any surface voxel has moved more
than ``REBUILD_MOVE`` L since the last rebuild - the same rule as the
self-collision lists, so between rebuilds an unlisted pair stays >= 1.5 L
apart while contact needs d < r0 <= 1.43 L, and no contact is missed.
"""

from __future__ import annotations

import numpy as np

#: broad phase (self-collision and contacts between components): list pairs
#: closer than this (in L) ...
LIST_RADIUS = 2.5
#: ... and rebuild once any surface voxel moved this far (in L)
REBUILD_MOVE = 0.5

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

    def __init__(self, topo, L: float) -> None:
        self.surface = np.flatnonzero(topo.n_links_of < 6)
        self.comp = topo.design_of
        self.radius = LIST_RADIUS * L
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
