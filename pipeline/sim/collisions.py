"""Self-collision between surface voxels (thesis S3; docs/physics.md 2.9 and 4).

Candidates are pairs of surface voxels (fewer than 6 links) of the same
design that are more than 5 links apart along the link graph (or not
connected at all). That exclusion is static, so it is computed once per
design (neighbourhoods grown hop by hop). The watched pair list is a broad phase
only: a design's list is rebuilt when any of its surface voxels has moved
more than 0.5 L since that design's last rebuild, and holds the candidate
pairs whose centres are closer than the list radius R =
:func:`pipeline.sim.contacts.list_radius` (2.5 L at the default amplitude,
more for amplitudes above 0.2). Between rebuilds an unlisted pair stays
>= R - 1 L apart, more than the largest contact distance
r0_max = 1.25 L (1 + A) (the argument is in :mod:`pipeline.sim.contacts`),
so the list never misses a contact and the forces do not depend on when
lists are rebuilt - which is also why a design gives identical results
alone or in a batch.

A listed pair in contact (r0 - d > 0, tested in float32 as Voxelyze does)
pushes its voxels apart along the centre line with a spring-dashpot:
f = k_c (r0 - d) + c_c (v1 - v2).n, r0 = 0.625 (s1 + s2), no tangential term
and no moment.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix, identity

#: pairs at most this many links apart never collide
EXCLUDE_HOPS = 5
from pipeline.sim import contacts  # one broad-phase rule for both backends and for scenes
from pipeline.sim.contacts import R0_PER_EDGE, InterContacts


def _within_hops(a: np.ndarray, c: np.ndarray, n: int, hops: int):
    """Boolean sparse (n x n): pairs joined by a path of at most ``hops``
    links (a voxel reaches itself in 0). Grown one hop at a time by a
    sparse product, so it costs what the neighbourhoods hold, not n^2 as an
    all-pairs search does."""
    adj = csr_matrix((np.ones(2 * len(a), bool), (np.concatenate([a, c]), np.concatenate([c, a]))),
                     shape=(n, n))
    reach = identity(n, dtype=bool, format="csr")
    for _ in range(hops):
        reach = reach + reach @ adj
    return reach


def candidate_pairs(topo) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, design) of all candidate pairs, i < j, grouped by design.

    Candidates are surface voxels (fewer than six links) of the same design
    more than ``EXCLUDE_HOPS`` links apart (docs/physics.md 2.9).

    Parameters
    ----------
    topo : Topology
        The batch's voxels and links (:func:`pipeline.sim.topology.build_topology`).

    Returns
    -------
    i, j, design : ndarray of int64
        Global voxel indices with i < j, and the design index of each pair,
        grouped by design.
    """
    ci, cj, cd = [], [], []
    surface = topo.n_links_of < 6
    for b in range(topo.n_designs):
        lo, hi = int(topo.offsets[b]), int(topo.offsets[b + 1])
        n = hi - lo
        if n < 2:
            continue
        sel = (topo.link_design == b)
        a, c = topo.neg[sel] - lo, topo.pos[sel] - lo
        surf = np.flatnonzero(surface[lo:hi])
        if len(surf) < 2:
            continue
        near = _within_hops(a, c, n, EXCLUDE_HOPS)[surf][:, surf].toarray()
        ii, jj = np.nonzero(np.triu(~near, k=1))
        ci.append(surf[ii] + lo)
        cj.append(surf[jj] + lo)
        cd.append(np.full(len(ii), b))
    if not ci:
        z = np.zeros(0, np.int64)
        return z, z, z
    return np.concatenate(ci), np.concatenate(cj), np.concatenate(cd)


def pair_constants(c, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Contact stiffness and damping of pairs (i, j) with per-voxel constants
    c: k_c the harmonic mean of the two 2EL values (exactly 2EL for equal
    ones), c_c the mean of the two zeta_c cM (docs/physics.md 2.9).

    Parameters
    ----------
    c : constants
        Per-voxel constants with arrays ``k_collision`` (2EL) and
        ``c_collision`` (zeta_c cM), indexed by voxel.
    i, j : ndarray of int
        Voxel indices of the pairs, one entry per pair.

    Returns
    -------
    k_c : ndarray
        Contact stiffness per pair.
    c_c : ndarray
        Contact damping per pair.
    """
    ki, kj = c.k_collision[i], c.k_collision[j]
    with np.errstate(divide="ignore", invalid="ignore"):
        kc = np.where(ki == kj, ki, 2.0 * ki * kj / (ki + kj))
    return kc, 0.5 * (c.c_collision[i] + c.c_collision[j])


class Collider:
    """Per-batch collision state: candidates, watched lists, forces."""

    def __init__(self, st) -> None:
        self.st = st
        topo = st.topo
        if st.env.collisions:
            self.ci, self.cj, self.cd = candidate_pairs(topo)
        else:        # a scene without self-collision: only contacts between components
            self.ci = self.cj = self.cd = np.zeros(0, np.int64)
        self.inter = None
        if topo.interacting:
            self.inter = InterContacts(topo, st.c.L, st.env.edge_amplitude)
        B = topo.n_designs
        self.cand_off = np.searchsorted(self.cd, np.arange(B + 1))
        self.surface = topo.n_links_of < 6
        self.has_cand = np.diff(self.cand_off) > 0
        self.ref_pos = st.x.copy()
        self.lists: list[np.ndarray] = [np.zeros(0, np.int64) for _ in range(B)]
        self.built = np.zeros(B, bool)
        self.pi = np.zeros(0, np.int64)
        self.pj = np.zeros(0, np.int64)
        self.rebuilds = 0
        L = st.c.L
        self.list_r2 = (contacts.list_radius(st.env.edge_amplitude) * L) ** 2
        self.move_r2 = (contacts.REBUILD_MOVE * L) ** 2

    def _refresh(self) -> None:
        st, topo = self.st, self.st.topo
        if not self.has_cand.any():
            return
        moved = ((st.x - self.ref_pos) ** 2).sum(0) > self.move_r2
        moved &= self.surface
        need = np.zeros(topo.n_designs, bool)
        if moved.any():
            need[np.unique(topo.design_of[moved])] = True
        need |= ~self.built
        need &= self.has_cand
        if not need.any():
            return
        x = st.x
        for b in np.flatnonzero(need):
            lo, hi = self.cand_off[b], self.cand_off[b + 1]
            i, j = self.ci[lo:hi], self.cj[lo:hi]
            dv = x[:, j] - x[:, i]
            close = (dv * dv).sum(0) < self.list_r2
            self.lists[b] = np.flatnonzero(close) + lo
            v0, v1 = topo.offsets[b], topo.offsets[b + 1]
            self.ref_pos[:, v0:v1] = x[:, v0:v1]
            self.built[b] = True
            self.rebuilds += 1
        idx = np.concatenate(self.lists) if self.lists else np.zeros(0, np.int64)
        self.pi, self.pj = self.ci[idx], self.cj[idx]

    def add_forces(self, out: np.ndarray) -> None:
        """Add contact forces of this step's start-of-step state to out (3, N)."""
        self._refresh()
        i, j = self.pi, self.pj
        if self.inter is not None:       # contacts between components (scenes)
            ii, jj = self.inter.pairs(self.st.x)
            if ii.size:
                i, j = np.concatenate([i, ii]), np.concatenate([j, jj])
        if i.size == 0:
            return
        st = self.st
        c = st.c
        xi, xj = st.x[:, i], st.x[:, j]
        r0 = R0_PER_EDGE * (st.s[i] + st.s[j])
        # contact test in float32, as Voxelyze evaluates it (docs/physics.md 2.9)
        off32 = (xj - xi).astype(np.float32)
        d32 = np.sqrt(off32[0] * off32[0] + off32[1] * off32[1] + off32[2] * off32[2])
        touch = (r0.astype(np.float32) - d32) > np.float32(0.0)
        if not touch.any():
            return
        k = np.flatnonzero(touch)
        i, j = i[k], j[k]
        dv = xj[:, k] - xi[:, k]
        d = np.sqrt((dv * dv).sum(0))
        n = dv / d
        if np.ndim(c.m) == 0:
            vrel = (st.p[:, i] - st.p[:, j]) / c.m
            f = c.k_collision * (r0[k] - d) + c.c_collision * (vrel * n).sum(0)
        else:    # per-voxel materials (scenes)
            vrel = st.p[:, i] / c.m[i] - st.p[:, j] / c.m[j]
            kc, cc = pair_constants(c, i, j)
            f = kc * (r0[k] - d) + cc * (vrel * n).sum(0)
        N = st.topo.n_voxels
        for a in range(3):
            fa = f * n[a]
            out[a] += np.bincount(j, weights=fa, minlength=N) - np.bincount(i, weights=fa, minlength=N)
