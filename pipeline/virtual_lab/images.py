"""Fluorescence-like pictures of a built organism (thesis S9.1, Fig. S8A).

What a real lineage-labelled organism looks like under FITC (green,
epidermis) and TRITC (red, cardiac) filters, and what this imitates:

* the body is not the design's exact shape: a smooth random warp (about a
  third of a voxel) bends its outline and the tissue boundary, as hand
  layering and cautery shaping do (S8.2);
* tissue rounds off: the corners of the voxel design are blurred away and
  narrow concavities close (S7.2: concavities < 100 um close);
* the edge erodes a little (cells slough off after shaping);
* the dorsal epidermis covers the cardiac tissue partly, so red shows
  through green and vice versa (channel bleed);
* the cell texture is speckled, the optics blur, the camera adds noise;
* illumination is uneven (vignetting and a gradient);
* each picture has its own pose, scale and position, a random colour tint
  and a few bright debris specks in the dish.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from pipeline.design import CONTRACTILE, EMPTY, PASSIVE
from pipeline.imaging.render import DIRECTIONS, camera_basis, render


@dataclass(frozen=True)
class PictureTruth:
    """How a virtual picture was made (kept in metadata notes, never read by
    the filter)."""

    elevation: float
    azimuth: float
    rotation: float
    px_per_voxel: float
    center: tuple[float, float]


def layer_cardiac_deeper(body: np.ndarray, shift: int = 2) -> np.ndarray:
    """The paper's anomaly (S9.1): cardiac tissue layered deeper (more
    dorsally) than designed. Same outline; the contractile region moves up
    by ``shift`` voxels inside the body, the rest becomes passive."""
    body = np.asarray(body)
    occ = body != EMPTY
    con = body == CONTRACTILE
    moved = np.zeros_like(con)
    if shift > 0:
        moved[:, :, shift:] = con[:, :, :-shift]
    else:
        moved = con
    out = np.where(occ, PASSIVE, EMPTY).astype(np.int8)
    out[moved & occ] = CONTRACTILE
    if not (out == CONTRACTILE).any():
        out[con] = CONTRACTILE
    return out


def fluorescence_picture(body: np.ndarray, rng: np.random.Generator, *, size: int = 200,
                         pose: tuple[float, float, float] | None = None,
                         fill: tuple[float, float] = (0.35, 0.6), warp: float = 0.35
                         ) -> tuple[np.ndarray, PictureTruth]:
    """An RGB uint8 composite (green FITC = passive, red TRITC = cardiac)."""
    if pose is None:
        pose = (float(rng.uniform(-35, 55)), float(rng.uniform(-115, -65)), float(rng.uniform(0, 30)))
    e, a, r = pose
    length = max(np.ptp(np.argwhere(body != EMPTY), axis=0)) + 1
    ppv = float(size * rng.uniform(*fill) / length)
    margin = 0.5 * length * ppv * 0.9
    cx = float(rng.uniform(margin, size - margin)) if size > 2 * margin else size / 2
    cy = float(rng.uniform(margin, size - margin)) if size > 2 * margin else size / 2
    R = render(body, e, a, r, size=(size, size), fit="scale", px_per_voxel=ppv, center=(cx, cy))
    lab, nmap = R.labels, R.normal
    if warp > 0:  # smooth random displacement field, amplitude ~ warp voxels
        field = [ndimage.gaussian_filter(rng.standard_normal((size, size)), 1.2 * ppv) for _ in range(2)]
        field = [f / (np.abs(f).max() + 1e-12) * warp * ppv for f in field]
        gy, gx = np.mgrid[0:size, 0:size].astype(np.float32)
        mx, my = (gx + field[0]).astype(np.float32), (gy + field[1]).astype(np.float32)
        lab = cv2.remap(lab.astype(np.uint8), mx, my, cv2.INTER_NEAREST, borderValue=0).astype(np.int8)
        nmap = cv2.remap((nmap + 1).astype(np.uint8), mx, my, cv2.INTER_NEAREST, borderValue=0).astype(np.int8) - 1
    occ = lab > 0
    # tissue rounding: blur the silhouette and re-threshold (closes narrow gaps)
    soft = ndimage.gaussian_filter(occ.astype(float), 0.35 * ppv)
    rounded = soft > rng.uniform(0.45, 0.55)
    # erosion at the edges
    er = int(round(rng.uniform(0.0, 0.25) * ppv))
    if er > 0:
        rounded = ndimage.binary_erosion(rounded, iterations=er)
    # every kept pixel takes the tissue of the nearest rendered pixel
    if occ.any():
        _, (iy, ix) = ndimage.distance_transform_edt(~occ, return_indices=True)
        lab = np.where(rounded, lab[iy, ix], 0)
    # lighting: faces toward the camera's upper left are brighter
    right, up, toward = camera_basis(e, a, r)
    light = toward + 0.4 * up - 0.3 * right
    light /= np.linalg.norm(light)
    shade_face = np.clip(DIRECTIONS @ light, 0.0, 1.0) * 0.45 + 0.55
    nm = nmap
    if occ.any():
        nm = nm[iy, ix]
    shade = np.where(lab > 0, shade_face[np.clip(nm, 0, 5)], 0.0)
    shade = ndimage.gaussian_filter(shade, 0.3 * ppv)
    texture = 1.0 + 0.25 * ndimage.gaussian_filter(rng.standard_normal((size, size)), 1.2) * 2.5
    pas = (lab == PASSIVE).astype(float)
    con = (lab == CONTRACTILE).astype(float)
    # smooth the tissue boundary a little (cells mix at the interface)
    pas_s = ndimage.gaussian_filter(pas, 0.15 * ppv)
    con_s = ndimage.gaussian_filter(con, 0.15 * ppv)
    inside = lab > 0
    gain_g = rng.uniform(0.6, 0.95)
    gain_r = rng.uniform(0.6, 0.95)
    green = gain_g * (pas_s + rng.uniform(0.05, 0.2) * con_s) * shade * texture * inside
    red = gain_r * (con_s + rng.uniform(0.0, 0.12) * pas_s) * shade * texture * inside
    blue = rng.uniform(0.0, 0.35) * green + rng.uniform(0.0, 0.15) * red  # filter-set tint
    img = np.stack([red, green, blue], -1)
    # optics blur
    img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.6, 1.6))
    # uneven illumination: gradient + vignette
    yy, xx = np.mgrid[0:size, 0:size] / size - 0.5
    ang = rng.uniform(0, 2 * np.pi)
    illum = 1.0 + rng.uniform(0.1, 0.3) * (np.cos(ang) * xx + np.sin(ang) * yy) * 2 \
        - rng.uniform(0.1, 0.3) * (xx ** 2 + yy ** 2) * 2
    img *= illum[..., None]
    # dish background, debris specks, camera noise
    img += rng.uniform(0.005, 0.025)
    for _ in range(int(rng.integers(0, 6))):
        x0, y0 = rng.integers(0, size, 2)
        rad = rng.uniform(0.5, 1.8)
        spot = np.exp(-(((np.arange(size)[None, :] - x0) ** 2 + (np.arange(size)[:, None] - y0) ** 2)
                        / (2 * rad ** 2)))
        img += spot[..., None] * rng.uniform(0.1, 0.5) * rng.uniform(0.3, 1.0, 3)
    img += rng.normal(0.0, rng.uniform(0.005, 0.02), img.shape)
    out = np.clip(img * 255.0, 0, 255).round().astype(np.uint8)
    return out, PictureTruth(e, a, r, ppv, (cx, cy))
