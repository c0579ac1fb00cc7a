"""Deterministic headless renderer of a design seen from a 3-D perspective
(thesis S9.1: "the design was lowered/raised in elevation angle ..., spun
around by azimuth angle ..., then the 3D plot was saved as a 2D image and
rotated again").

Orthographic projection of the design's exposed voxel faces with an exact
per-pixel z-buffer (each face is a parallelogram on screen, so coverage and
depth come from solving a 2x2 system per face and pixel). No OpenGL, no
window, same pixels on every machine.

Camera convention (the one of matplotlib's ``view_init``, which the
published script used): the camera looks at the body from the direction
``(cos e cos a, cos e sin a, sin e)``; screen-right is ``(-sin a, cos a, 0)``;
screen-up is the projection of +z. ``rotation`` then turns the picture
counter-clockwise in the image plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.design import CONTRACTILE, EMPTY, PASSIVE

#: face directions (normals) of a voxel, in the order used for ``normal`` maps
DIRECTIONS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])


@dataclass(frozen=True)
class Faces:
    """Exposed faces of a voxel body: one row per face."""

    origin: np.ndarray   # (F, 3) corner of the face parallelogram
    e1: np.ndarray       # (F, 3) first edge (unit, axis-aligned)
    e2: np.ndarray       # (F, 3) second edge
    normal: np.ndarray   # (F,) index into DIRECTIONS
    tissue: np.ndarray   # (F,) 1 passive / 2 contractile
    voxel: np.ndarray    # (F, 3) lattice index of the voxel owning the face


@dataclass(frozen=True)
class Render:
    """A rendered view.

    labels : (H, W) int8, 0 none / 1 passive / 2 contractile
    normal : (H, W) int8, index into DIRECTIONS of the visible face, -1 none
    depth  : (H, W) float, distance toward the camera (larger = nearer), nan none
    extent : (umin, umax, vmin, vmax) of the frame in voxel units (screen coords)
    """

    labels: np.ndarray
    normal: np.ndarray
    depth: np.ndarray
    extent: tuple[float, float, float, float]


def exposed_faces(body: np.ndarray) -> Faces:
    """All voxel faces whose neighbour is empty (or off the lattice)."""
    body = np.asarray(body)
    occ = body != EMPTY
    pad = np.pad(occ, 1)
    origins, e1s, e2s, normals, tissues, voxels = [], [], [], [], [], []
    idx = np.argwhere(occ)
    for k, n in enumerate(DIRECTIONS):
        nb = pad[tuple(slice(1 + d, pad.shape[i] - 1 + d) for i, d in enumerate(n))]
        sel = idx[~nb[tuple(idx.T)]]
        if not len(sel):
            continue
        axis = int(np.flatnonzero(n)[0])
        a1, a2 = [i for i in range(3) if i != axis]
        u1 = np.eye(3)[a1]
        u2 = np.eye(3)[a2]
        o = sel.astype(float) + (n > 0) * np.eye(3)[axis]  # the face's plane
        origins.append(o)
        e1s.append(np.broadcast_to(u1, o.shape))
        e2s.append(np.broadcast_to(u2, o.shape))
        normals.append(np.full(len(sel), k))
        tissues.append(body[tuple(sel.T)])
        voxels.append(sel)
    if not origins:
        z = np.zeros((0, 3))
        return Faces(z, z, z, np.zeros(0, int), np.zeros(0, np.int8), np.zeros((0, 3), int))
    return Faces(np.concatenate(origins), np.concatenate(e1s), np.concatenate(e2s),
                 np.concatenate(normals), np.concatenate(tissues).astype(np.int8),
                 np.concatenate(voxels))


def camera_basis(elevation: float, azimuth: float, rotation: float = 0.0
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, up, toward-camera) unit vectors for a pose in degrees; the
    in-plane ``rotation`` turns the picture counter-clockwise."""
    e, a, r = np.radians([elevation, azimuth, rotation])
    d = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    up = np.cross(d, right)
    # turning the picture CCW by r: a point on +right moves toward +up
    right_r = np.cos(r) * right - np.sin(r) * up
    up_r = np.sin(r) * right + np.cos(r) * up
    return right_r, up_r, d


def render(body: np.ndarray, elevation: float, azimuth: float, rotation: float = 0.0, *,
           size: tuple[int, int] = (50, 50), fit: str = "bbox", px_per_voxel: float = 10.0,
           center: tuple[float, float] | None = None, faces: Faces | None = None) -> Render:
    """Render a body (X, Y, Z int grid) from one perspective (S9.1).

    Parameters
    ----------
    size : (H, W) of the output picture
    fit : ``"bbox"`` stretches the silhouette's bounding box onto the whole
        frame, exactly what autocrop + resize does to a photograph (S9.1), so
        silico and vivo pictures share a frame; ``"scale"`` uses
        ``px_per_voxel`` with the body centred (or at ``center``, in pixels).
    """
    body = np.asarray(body)
    H, W = size
    faces = exposed_faces(body) if faces is None else faces
    right, up, toward = camera_basis(elevation, azimuth, rotation)
    front = (DIRECTIONS[faces.normal] @ toward) > 1e-9
    o, e1, e2 = faces.origin[front], faces.e1[front], faces.e2[front]
    tissue, normal = faces.tissue[front], faces.normal[front]
    labels = np.zeros((H, W), np.int8)
    nmap = np.full((H, W), -1, np.int8)
    depth = np.full((H, W), np.nan)
    if not len(o):
        return Render(labels, nmap, depth, (0.0, 1.0, 0.0, 1.0))
    P = np.stack([o @ right, o @ up], -1)          # (F, 2) screen corner
    E1 = np.stack([e1 @ right, e1 @ up], -1)
    E2 = np.stack([e2 @ right, e2 @ up], -1)
    corners = np.concatenate([P, P + E1, P + E2, P + E1 + E2])
    if fit == "bbox":
        umin, vmin = corners.min(0)
        umax, vmax = corners.max(0)
    elif fit == "scale":
        cu, cv = corners.mean(0) if center is None else (0.0, 0.0)
        span_u, span_v = W / px_per_voxel, H / px_per_voxel
        umin, umax = cu - span_u / 2, cu + span_u / 2
        vmin, vmax = cv - span_v / 2, cv + span_v / 2
        if center is not None:  # place the body's screen centre at pixel `center`
            mu, mv = corners.mean(0)
            cx, cy = center
            umin, umax = mu - cx / px_per_voxel, mu + (W - cx) / px_per_voxel
            vmax, vmin = mv + cy / px_per_voxel, mv - (H - cy) / px_per_voxel
    else:
        raise ValueError(f"render: fit must be 'bbox' or 'scale', not {fit!r}")
    du, dv = (umax - umin) / W, (vmax - vmin) / H
    det = E1[:, 0] * E2[:, 1] - E1[:, 1] * E2[:, 0]
    ok = np.abs(det) > 1e-9                         # edge-on faces cover nothing
    P, E1, E2, det = P[ok], E1[ok], E2[ok], det[ok]
    near0 = o[ok] @ toward
    dn1, dn2 = e1[ok] @ toward, e2[ok] @ toward
    tissue, normal = tissue[ok], normal[ok]
    # per face, only the pixels of its bounding box are tested (F x K pairs)
    cs = np.stack([P, P + E1, P + E2, P + E1 + E2], 1)          # (F, 4, 2)
    c_lo = np.ceil((cs[..., 0].min(1) - umin) / du - 0.5).astype(int)
    c_hi = np.floor((cs[..., 0].max(1) - umin) / du - 0.5).astype(int)
    r_lo = np.ceil((vmax - cs[..., 1].max(1)) / dv - 0.5).astype(int)
    r_hi = np.floor((vmax - cs[..., 1].min(1)) / dv - 0.5).astype(int)
    c_lo, r_lo = np.maximum(c_lo, 0), np.maximum(r_lo, 0)
    c_hi, r_hi = np.minimum(c_hi, W - 1), np.minimum(r_hi, H - 1)
    bw = np.maximum(c_hi - c_lo + 1, 0)
    bh = np.maximum(r_hi - r_lo + 1, 0)
    KW, KH = int(bw.max(initial=0)), int(bh.max(initial=0))
    lab = np.zeros(H * W, np.int8)
    nm = np.full(H * W, -1, np.int8)
    dep = np.full(H * W, np.nan)
    if KW and KH:
        oc, orow = np.meshgrid(np.arange(KW), np.arange(KH))
        oc, orow = oc.ravel(), orow.ravel()
        cols = c_lo[:, None] + oc[None, :]                        # (F, K)
        rows = r_lo[:, None] + orow[None, :]
        valid = (oc[None, :] < bw[:, None]) & (orow[None, :] < bh[:, None])
        qu = umin + (cols + 0.5) * du - P[:, 0:1]
        qv = vmax - (rows + 0.5) * dv - P[:, 1:2]
        s = (qu * E2[:, 1:2] - qv * E2[:, 0:1]) / det[:, None]
        t = (E1[:, 0:1] * qv - E1[:, 1:2] * qu) / det[:, None]
        inside = valid & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
        fi, ki = np.nonzero(inside)
        pix = rows[fi, ki] * W + cols[fi, ki]
        d = near0[fi] + s[fi, ki] * dn1[fi] + t[fi, ki] * dn2[fi]
        order = np.lexsort((d, pix))                              # nearest last per pixel
        pix, d, fi = pix[order], d[order], fi[order]
        last = np.ones(len(pix), bool)
        last[:-1] = pix[1:] != pix[:-1]
        pix, d, fi = pix[last], d[last], fi[last]
        lab[pix] = tissue[fi]
        nm[pix] = normal[fi]
        dep[pix] = d
    return Render(lab.reshape(H, W), nm.reshape(H, W), dep.reshape(H, W),
                  (float(umin), float(umax), float(vmin), float(vmax)))


def projected_extent(body: np.ndarray) -> float:
    """Largest horizontal extent of the body in voxels (its body length,
    used to turn a body length in um into um per voxel)."""
    nz = np.argwhere(np.asarray(body) != EMPTY)
    if not len(nz):
        return 0.0
    ext = nz.max(0) - nz.min(0) + 1
    return float(max(ext[0], ext[1]))


__all__ = ["DIRECTIONS", "Faces", "Render", "exposed_faces", "camera_basis", "render",
           "projected_extent", "PASSIVE", "CONTRACTILE"]
