"""Tissue classification of a cropped picture (thesis S9.1, Fig. S8B).

K-means with k = 3 classifies every pixel of the autocropped picture as one
of three tissue types; the cluster labels are arbitrary, so they are matched
to the rendered design's none/passive/contractile by the assignment with the
LARGEST total overlap. (The published script matched by least overlap, a
bug; docs/architecture.md "Where the published code and the thesis text differ".)

The overlap rule alone cannot tell a design from the same shape with its
tissues swapped (S9.1 admits "similarly shaped but different tissue types
aligning"). Because the composite has a fixed channel convention (green =
FITC epidermis, red = TRITC cardiac; lab_data/README.md), the matching may
use colour as a constraint (``use_colour=True``, the default): the darkest
cluster is "none", and when the two other clusters clearly differ in hue
the greener is passive, the redder contractile. When they do not differ
clearly (one tissue hidden, odd tints) only the overlap decides.

Clustering uses the RGB values after scaling each channel to its 99th
percentile inside the organism, so a dim channel, a tint or a different gain
on the TRITC camera does not decide the clusters.
"""

from __future__ import annotations

import itertools

import numpy as np
from sklearn.cluster import KMeans

NONE, PASSIVE, CONTRACTILE = 0, 1, 2
_PERMS = list(itertools.permutations(range(3)))


def kmeans_clusters(rgb: np.ndarray, mask: np.ndarray | None = None, *, k: int = 3,
                    seed: int = 0) -> np.ndarray:
    """Cluster index (0..k-1, arbitrary) per pixel of an (H, W, 3) crop."""
    x = np.asarray(rgb, np.float64).reshape(-1, 3).copy()
    if mask is not None and mask.any():
        ref = x[np.asarray(mask).ravel()]
        scale = np.percentile(ref, 99, axis=0)
        x /= np.where(scale > 1e-6, scale, 1.0)
        x[~np.asarray(mask).ravel()] = 0.0
    n_unique = len(np.unique(np.round(x, 4), axis=0))
    kk = min(k, max(1, n_unique))
    km = KMeans(n_clusters=kk, n_init=4, random_state=seed).fit(x)
    return km.labels_.reshape(np.asarray(rgb).shape[:2]).astype(np.int8)


def clean_clusters(clusters: np.ndarray, min_px: int = 6) -> np.ndarray:
    """Remove salt-and-pepper from a cluster image: a 3x3 majority (mode)
    filter, then every connected region smaller than ``min_px`` pixels
    takes the commonest id around it. The Hausdorff distance is a maximum,
    so a few stray pixels (blurred, dim edges of a real picture) would
    otherwise decide the structural error alone. Not in the paper."""
    from scipy import ndimage

    c = np.asarray(clusters).astype(np.int64)
    ids = np.unique(c)
    if len(ids) < 2:
        return c.astype(np.int8)
    votes = np.stack([ndimage.uniform_filter((c == i).astype(float), 3, mode="nearest") for i in ids])
    winner = ids[np.argmax(votes, axis=0)]
    keep = votes[np.searchsorted(ids, c), np.arange(c.shape[0])[:, None], np.arange(c.shape[1])[None, :]] \
        >= votes.max(axis=0) - 1e-12
    out = np.where(keep, c, winner)
    for i in ids:
        lab, n = ndimage.label(out == i)
        if n < 2:
            continue
        sizes = ndimage.sum(np.ones_like(lab), lab, index=np.arange(1, n + 1))
        for k in np.flatnonzero(sizes < min_px) + 1:
            region = lab == k
            ring = ndimage.binary_dilation(region) & ~region
            if ring.any():
                vals, counts = np.unique(out[ring], return_counts=True)
                out[region] = vals[np.argmax(counts)]
    return out.astype(np.int8)


def colour_roles(rgb: np.ndarray, clusters: np.ndarray, mask: np.ndarray | None = None,
                 min_hue_gap: float = 0.2) -> tuple[int | None, int | None, int | None]:
    """(none, passive, contractile) cluster ids implied by the channel
    convention, each None where the colours do not decide it."""
    x = np.asarray(rgb, np.float64).reshape(-1, 3)
    if mask is not None and np.asarray(mask).any():
        scale = np.percentile(x[np.asarray(mask).ravel()], 99, axis=0)
        x = x / np.where(scale > 1e-6, scale, 1.0)
    c = np.asarray(clusters).ravel()
    ids = [i for i in range(3) if np.any(c == i)]
    if len(ids) < 3:
        return None, None, None
    means = np.array([x[c == i].mean(0) for i in ids])
    bright = means.max(1)
    none = ids[int(np.argmin(bright))]
    rest = [i for i in ids if i != none]
    hue = {}
    for i in rest:
        m = means[ids.index(i)]
        hue[i] = (m[1] - m[0]) / max(m[1] + m[0], 1e-9)   # +1 pure green, -1 pure red
    a, b = rest
    if abs(hue[a] - hue[b]) < min_hue_gap:
        return none, None, None
    passive, contractile = (a, b) if hue[a] > hue[b] else (b, a)
    return none, passive, contractile


def allowed_permutations(roles: tuple[int | None, int | None, int | None]) -> list[tuple[int, ...]]:
    """Cluster-to-tissue mappings consistent with :func:`colour_roles`."""
    out = []
    for p in _PERMS:
        if all(r is None or p[r] == tissue for tissue, r in enumerate(roles)):
            out.append(p)
    return out or list(_PERMS)


def confusion(clusters: np.ndarray, silico: np.ndarray, k: int = 3) -> np.ndarray:
    """(k, 3) counts of pixels in cluster c that are tissue s in silico."""
    idx = clusters.astype(np.int64).ravel() * 3 + silico.astype(np.int64).ravel()
    return np.bincount(idx, minlength=k * 3).reshape(k, 3)


def match_labels(clusters: np.ndarray, silico: np.ndarray,
                 allowed: list[tuple[int, ...]] | None = None) -> tuple[np.ndarray, tuple[int, ...]]:
    """Map arbitrary cluster ids to none/passive/contractile by the
    one-to-one assignment with the largest total overlap with ``silico``.

    Returns (labels image, mapping) where ``mapping[c]`` is the tissue of
    cluster ``c``. Ties go to the first permutation in lexicographic order,
    so the result is deterministic. ``allowed`` restricts the candidate
    mappings (see :func:`allowed_permutations`).
    """
    m = confusion(clusters, silico)
    best = max(allowed or _PERMS, key=lambda p: (sum(m[c, p[c]] for c in range(3)), [-v for v in p]))
    lut = np.array(best, np.int8)
    return lut[clusters], tuple(int(v) for v in best)
