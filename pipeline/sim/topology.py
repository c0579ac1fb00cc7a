"""Batch topology: voxels and links of many designs as flat arrays
(docs/physics.md 1; docs/architecture.md "one simulator, batched").

Voxels of design b occupy a contiguous block of the flat voxel arrays, in
body order. Links are sorted by axis (all X links, then Y, then Z; within an
axis by design, then by the Neg voxel), so the fixed 90-degree relabelling
of each axis (docs/physics.md 2.2 step 1) is a slice, and the link-to-voxel
scatter is one sparse incidence product (built by the engine) whose per-voxel
summation order does not depend on what else is in the batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.design import CONTRACTILE, Design, phase_to_cycles
from pipeline.lattice import exposed_faces


@dataclass
class Topology:
    n_designs: int
    n_voxels: int
    offsets: np.ndarray        # (B+1,) voxel offsets per design
    design_of: np.ndarray      # (N,) design index per voxel
    lattice: np.ndarray        # (N, 3) lattice index per voxel
    actuated: np.ndarray       # (N,) bool: contractile
    phase_cycles: np.ndarray   # (N,) phase offset in cycles
    fixed: np.ndarray          # (N,) bool: clamped (all six dof)
    exposed: np.ndarray        # (6, N) bool faces +x -x +y -y +z -z without neighbour
    n_links_of: np.ndarray     # (N,) links per voxel
    neg: np.ndarray            # (L,) Neg voxel per link
    pos: np.ndarray            # (L,) Pos voxel per link
    axis_slices: tuple[slice, slice, slice]
    link_design: np.ndarray    # (L,) design index per link
    # scenes (pipeline.sim.scene): per-design materials (None: the
    # environment's for all) and contacts between different designs
    materials: tuple | None = None              # scene.Material per material index
    material_of_design: np.ndarray | None = None  # (B,) material index per design
    interacting: bool = False                   # designs collide with each other


def build_topology(designs: list[Design]) -> Topology:
    """Flatten a batch of designs into one voxel list and one link list.

    Voxels are numbered design by design in C order of their lattice cells;
    links join face-adjacent voxels, grouped by axis (docs/physics.md 1).

    Parameters
    ----------
    designs : list of Design
        The batch.

    Returns
    -------
    Topology
        Offsets, lattice cells, tissue, phases (cycles), clamped voxels,
        exposed faces and the link end points of the whole batch.
    """
    offsets = [0]
    lat, act, ph, fixed, exposed, dof = [], [], [], [], [], []
    links = {0: [], 1: [], 2: []}
    for b, d in enumerate(designs):
        mask = d.body > 0
        idx = np.argwhere(mask)                       # body order (C order)
        n = len(idx)
        gid = np.full(d.body.shape, -1, np.int64)
        gid[tuple(idx.T)] = np.arange(n) + offsets[-1]
        lat.append(idx)
        act.append(d.body[tuple(idx.T)] == CONTRACTILE)
        ph.append(phase_to_cycles(d.phase[tuple(idx.T)]))
        fx = np.zeros(n, bool)
        for c in d.fixed:
            fx[gid[c] - offsets[-1]] = True
        fixed.append(fx)
        ex = exposed_faces(mask)[tuple(idx.T)]        # (n, 6)
        exposed.append(ex)
        dof.append(b)
        for a in range(3):
            lo = [slice(None)] * 3
            hi = [slice(None)] * 3
            lo[a] = slice(0, -1)
            hi[a] = slice(1, None)
            both = mask[tuple(lo)] & mask[tuple(hi)]
            g_lo = gid[tuple(lo)][both]
            g_hi = gid[tuple(hi)][both]
            order = np.argsort(g_lo, kind="stable")
            links[a].append(np.stack([g_lo[order], g_hi[order], np.full(len(order), b)], 1))
        offsets.append(offsets[-1] + n)
    N = offsets[-1]
    all_links = []
    slices = []
    start = 0
    for a in range(3):
        arr = np.concatenate(links[a]) if links[a] else np.zeros((0, 3), np.int64)
        all_links.append(arr)
        slices.append(slice(start, start + len(arr)))
        start += len(arr)
    L = np.concatenate(all_links).astype(np.int64) if start else np.zeros((0, 3), np.int64)
    neg, pos, ldes = L[:, 0], L[:, 1], L[:, 2]
    n_links = np.bincount(neg, minlength=N) + np.bincount(pos, minlength=N)
    design_of = np.repeat(np.arange(len(designs)), np.diff(offsets))
    return Topology(
        n_designs=len(designs), n_voxels=N, offsets=np.asarray(offsets),
        design_of=design_of,
        lattice=np.concatenate(lat) if lat else np.zeros((0, 3), int),
        actuated=np.concatenate(act) if act else np.zeros(0, bool),
        phase_cycles=np.concatenate(ph) if ph else np.zeros(0),
        fixed=np.concatenate(fixed) if fixed else np.zeros(0, bool),
        exposed=(np.concatenate(exposed).T.copy() if exposed else np.zeros((6, 0), bool)),
        n_links_of=n_links, neg=neg, pos=pos, axis_slices=tuple(slices),  # type: ignore[arg-type]
        link_design=ldes)
