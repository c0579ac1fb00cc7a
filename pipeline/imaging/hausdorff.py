"""Hausdorff distance between two pixel sets (thesis S9.1).

H = max{ sup_s inf_v d(s, v), sup_v inf_s d(s, v) } with d Euclidean, here
computed with ``scipy.spatial.distance.directed_hausdorff`` in both
directions (OpenCV wheels have no Hausdorff extractor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import directed_hausdorff


@dataclass(frozen=True)
class Hausdorff:
    """Symmetric Hausdorff distance and where it is attained.

    distance : max(forward, backward); ``inf`` if exactly one set is empty,
        0 if both are
    forward : sup over a of the distance to the nearest b
    backward : sup over b of the distance to the nearest a
    worst : the pair (point of a, point of b) attaining ``distance``, or None
    """

    distance: float
    forward: float
    backward: float
    worst: tuple[tuple[float, float], tuple[float, float]] | None


def hausdorff(a: np.ndarray, b: np.ndarray, seed: int = 0) -> Hausdorff:
    """Hausdorff distance between point sets a (N, 2) and b (M, 2)."""
    a = np.asarray(a, float).reshape(-1, 2)
    b = np.asarray(b, float).reshape(-1, 2)
    if not len(a) and not len(b):
        return Hausdorff(0.0, 0.0, 0.0, None)
    if not len(a) or not len(b):
        return Hausdorff(math.inf, math.inf, math.inf, None)
    f, ia, jb = directed_hausdorff(a, b, seed=seed)
    r, jb2, ia2 = directed_hausdorff(b, a, seed=seed)
    if f >= r:
        worst = (tuple(a[ia]), tuple(b[jb]))
    else:
        worst = (tuple(a[ia2]), tuple(b[jb2]))
    return Hausdorff(float(max(f, r)), float(f), float(r), worst)  # type: ignore[arg-type]


def pixel_points(mask: np.ndarray, um_per_px: tuple[float, float] = (1.0, 1.0)) -> np.ndarray:
    """Centres of the True pixels of a mask as (x, y) in physical units;
    ``um_per_px`` = (along x / columns, along y / rows), since a crop resized
    to a square frame has different scales along its two axes."""
    rows, cols = np.nonzero(np.asarray(mask))
    sx, sy = um_per_px
    return np.stack([(cols + 0.5) * sx, (rows + 0.5) * sy], -1)
