"""Layering plans for the two build methods (thesis S8.2, 7.4, Fig. S6 B-C).

The design is in build orientation: z = 0 is the ventral (bottom) slice.

(a) **Stacked tissue layers** (the method used for the movement assays): tissue
    sheets are stacked ventral to dorsal. Consecutive z-slices holding the same
    set of tissues form one *band*: an epidermis band is an animal cap, a band
    with contractile voxels is presumptive heart tissue laid on (and covered
    by) epidermis. For each band the plan gives its z-range and thickness and
    where the cardiac tissue sits (extent, centroid, a top-view map).
(b) **Dissociated cells** placed into a 1 mm well by design location, slice by
    slice: per-slice placement maps with estimated cell counts.

Layers heal for 1 h at 22 °C between additions (7.4: "the three layers were
allowed to heal for one hour at 22°C").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.design import CONTRACTILE, PASSIVE

EPIDERMIS, CARDIAC, MIXED = "epidermis", "cardiac", "cardiac in epidermis"
DONOR = {EPIDERMIS: "animal cap (Notch ICD)",
         CARDIAC: "presumptive heart field (tdTomato)",
         MIXED: "heart field (tdTomato) on/in animal cap (Notch ICD)"}


def slice_tissue(body_slice: np.ndarray) -> str:
    """Tissue kind of one z-slice: epidermis, cardiac, or both."""
    has_p = bool((body_slice == PASSIVE).any())
    has_c = bool((body_slice == CONTRACTILE).any())
    if has_p and has_c:
        return MIXED
    if has_c:
        return CARDIAC
    if has_p:
        return EPIDERMIS
    return "empty"


def top_view(body: np.ndarray) -> np.ndarray:
    """(X, Y) map seen from dorsal: 2 where any contractile voxel lies in the
    column, else 1 where any passive, else 0."""
    b = np.asarray(body)
    out = np.zeros(b.shape[:2], np.int8)
    out[(b == PASSIVE).any(axis=2)] = PASSIVE
    out[(b == CONTRACTILE).any(axis=2)] = CONTRACTILE
    return out


def map_text(m: np.ndarray) -> str:
    """A top-view map as text rows (y from high to low, x left to right):
    '.' empty, 'P' passive, 'C' contractile; rows joined by '/'."""
    ch = np.array([".", "P", "C"])
    return "/".join("".join(ch[m[:, y]]) for y in range(m.shape[1] - 1, -1, -1))


@dataclass(frozen=True)
class Band:
    """One stacked tissue layer (S8.2, second method)."""

    index: int                 # 1 = ventral-most
    z_first: int
    z_last: int
    tissue: str
    donor: str
    passive_voxels: int
    contractile_voxels: int
    thickness_um: float
    z_bottom_um: float
    z_top_um: float
    cardiac_min_um: tuple[float, float, float] | None   # extent of cardiac tissue (voxel faces)
    cardiac_max_um: tuple[float, float, float] | None
    cardiac_centroid_um: tuple[float, float, float] | None
    map: np.ndarray            # (X, Y) top view of the band

    @property
    def thickness_vox(self) -> int:
        return self.z_last - self.z_first + 1


def crop_design(body: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Crop to the occupied bounding box; returns (cropped, lower corner)."""
    b = np.asarray(body)
    occ = np.argwhere(b > 0)
    lo, hi = occ.min(0), occ.max(0) + 1
    return b[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]], lo


def _band(b: np.ndarray, z0: int, z1: int, index: int, h: float) -> Band:
    sub = b[:, :, z0:z1 + 1]
    kind = slice_tissue(sub)
    cidx = np.argwhere(sub == CONTRACTILE)
    if len(cidx):
        cidx = cidx + np.array([0, 0, z0])
        cmin = tuple(float(v) * h for v in cidx.min(0))
        cmax = tuple(float(v + 1) * h for v in cidx.max(0))
        ccen = tuple(float(v) for v in (cidx.mean(0) + 0.5) * h)
    else:
        cmin = cmax = ccen = None
    return Band(index=index, z_first=z0, z_last=z1, tissue=kind, donor=DONOR.get(kind, ""),
                passive_voxels=int((sub == PASSIVE).sum()), contractile_voxels=int((sub == CONTRACTILE).sum()),
                thickness_um=(z1 - z0 + 1) * h, z_bottom_um=z0 * h, z_top_um=(z1 + 1) * h,
                cardiac_min_um=cmin, cardiac_max_um=cmax, cardiac_centroid_um=ccen, map=top_view(sub))


def stacked_bands(body: np.ndarray, um_per_voxel: float) -> list[Band]:
    """(a) Stacked layers: bands of consecutive z-slices (bottom to top) with
    the same tissue kind. ``body`` should be cropped to content; coordinates
    are µm from the lower corner of the bounding box (z = 0: ventral surface)."""
    b = np.asarray(body)
    kinds = [slice_tissue(b[:, :, z]) for z in range(b.shape[2])]
    bands: list[Band] = []
    z = 0
    while z < len(kinds):
        z2 = z
        while z2 + 1 < len(kinds) and kinds[z2 + 1] == kinds[z]:
            z2 += 1
        bands.append(_band(b, z, z2, len(bands) + 1, float(um_per_voxel)))
        z = z2 + 1
    return bands


def dissociated_slices(body: np.ndarray, um_per_voxel: float) -> list[Band]:
    """(b) Dissociated cells: one placement map per z-slice, bottom to top
    (the map of a single slice is the slice itself)."""
    b = np.asarray(body)
    return [_band(b, z, z, z + 1, float(um_per_voxel)) for z in range(b.shape[2])]


def footprint_diagonal_um(body: np.ndarray, um_per_voxel: float) -> float:
    """Diagonal of the x-y footprint: what must fit into the 1 mm well (S8.2)."""
    occ = np.argwhere(np.asarray(body) > 0)
    ext = occ.max(0) - occ.min(0) + 1
    return float(np.hypot(ext[0], ext[1]) * um_per_voxel)
