"""Lattice helpers shared by the encoding, the simulator and the filters
(thesis S2, S7.2): face connectivity, surface cells, axis-aligned rotations,
and the lattice's size in the lab."""

from __future__ import annotations

import itertools
from functools import lru_cache

import numpy as np

# Lab scale (thesis S7.2): the design's longest axis, 8 voxels of the 8x8x7
# lattice, is the organism's body length after four days of healing,
# 850 +- 100 um; so one voxel is 850 / 8 = 106.25 um. Every module that
# turns voxels into micrometres (or back) takes these from here.
#: body length of a built organism after four days of healing (um, S7.2)
BODY_LENGTH_UM = 850.0
#: voxels along the design lattice's longest axis (S7.2: 8x8x7)
LATTICE_LENGTH_VOXELS = 8
#: micrometres per voxel at the lab scale (106.25 um)
VOXEL_UM = BODY_LENGTH_UM / LATTICE_LENGTH_VOXELS


def voxel_um(body_length_um: float | None = None) -> float:
    """Micrometres per voxel for a body length (default :data:`BODY_LENGTH_UM`)
    spread over the lattice's :data:`LATTICE_LENGTH_VOXELS` voxels."""
    return float(body_length_um if body_length_um else BODY_LENGTH_UM) / LATTICE_LENGTH_VOXELS


#: 6-neighbourhood (face adjacency) structuring element
FACE_STRUCTURE = np.array([[[0, 0, 0], [0, 1, 0], [0, 0, 0]],
                           [[0, 1, 0], [1, 1, 1], [0, 1, 0]],
                           [[0, 0, 0], [0, 1, 0], [0, 0, 0]]], bool)


def label_components(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """Face-connected components of a boolean 3-D mask (labels 1..n)."""
    from scipy import ndimage  # deferred: keeps `xenoloop` start-up fast
    labels, n = ndimage.label(np.asarray(mask, bool), structure=FACE_STRUCTURE)
    return labels, int(n)


def largest_component(mask: np.ndarray) -> np.ndarray:
    """Boolean mask of the largest face-connected component (S2: the design
    is the largest polycube). Ties go to the component whose first cell in C
    order comes first, so the choice is deterministic."""
    labels, n = label_components(mask)
    if n <= 1:
        return labels > 0
    counts = np.bincount(labels.ravel())[1:]
    return labels == (int(np.argmax(counts)) + 1)


def is_face_connected(mask: np.ndarray) -> bool:
    return label_components(mask)[1] == 1


def exposed_faces(mask: np.ndarray) -> np.ndarray:
    """(X, Y, Z, 6) bool: face k of the cell has no occupied neighbour, with
    faces ordered +x, -x, +y, -y, +z, -z."""
    m = np.asarray(mask, bool)
    p = np.pad(m, 1)
    out = np.zeros(m.shape + (6,), bool)
    sl = slice(1, -1)
    out[..., 0] = m & ~p[2:, sl, sl]
    out[..., 1] = m & ~p[:-2, sl, sl]
    out[..., 2] = m & ~p[sl, 2:, sl]
    out[..., 3] = m & ~p[sl, :-2, sl]
    out[..., 4] = m & ~p[sl, sl, 2:]
    out[..., 5] = m & ~p[sl, sl, :-2]
    return out


@lru_cache(maxsize=None)
def rotation_matrices() -> tuple[np.ndarray, ...]:
    """The 24 proper axis-aligned rotations of the cube, as integer 3x3
    matrices, in a fixed order starting with the identity (S7.2, B1)."""
    mats = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = np.zeros((3, 3), int)
            for i, (j, s) in enumerate(zip(perm, signs)):
                m[i, j] = s
            if round(np.linalg.det(m)) == 1:
                mats.append(m)
    mats.sort(key=lambda m: (not np.array_equal(m, np.eye(3, dtype=int)), m.ravel().tolist()[::-1]))
    return tuple(mats)


def rotate_grid(grid: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Apply an axis-aligned rotation matrix to a 3-D grid (cells move with
    the rotation; the result is tight to the rotated bounding box of the
    whole lattice). Works for any dtype; phases travel with their cells."""
    g = np.asarray(grid)
    idx = np.argwhere(np.ones(g.shape, bool))
    new = idx @ np.asarray(rot).T
    new -= new.min(axis=0)
    shape = tuple(int(s) for s in new.max(axis=0) + 1)
    out = np.zeros(shape, dtype=g.dtype)
    out[tuple(new.T)] = g[tuple(idx.T)]
    return out


def crop_to_content(*grids: np.ndarray, mask: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """Crop grids to the bounding box of ``mask`` (default: first grid > 0)."""
    m = (grids[0] > 0) if mask is None else mask
    if not m.any():
        return grids
    nz = np.argwhere(m)
    lo, hi = nz.min(0), nz.max(0) + 1
    sl = tuple(slice(a, b) for a, b in zip(lo, hi))
    return tuple(g[sl] for g in grids)
