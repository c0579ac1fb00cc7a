"""Videos of a simulated organism in its dish, as the lab's camera would
take them (thesis S9.1: 30 fps videos of the organisms; Fig. 7.4), so the
tracker (``pipeline/tracking``) can be tested end to end with known tracks.

Every frame draws the simulated body's *pose* (each voxel's position at
that instant, seen from above) along its track, with the fluorescence
look of the virtual lab's pictures: green FITC epidermis, red TRITC
cardiac tissue, optics blur, camera noise, uneven illumination (gradient
and vignette), the dish rim as a bright ring and debris specks, some
stuck to the dish and some drifting across it.

Every voxel has the same grey value (after OpenCV's BGR-to-grey weights),
so the intensity-weighted centroid of the drawn body is exactly the
body's centre of mass: the truth the tracker is scored against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from pipeline.design import CONTRACTILE
from pipeline.tracking.video import write_video

#: BGR colour of each tissue before the grey normalisation
_CARDIAC_BGR = np.array([0.10, 0.25, 1.00])
_PASSIVE_BGR = np.array([0.30, 1.00, 0.10])
_GREY = np.array([0.114, 0.587, 0.299])   # OpenCV's BGR -> grey weights


@dataclass(frozen=True)
class VideoLook:
    """How a virtual-lab video looks; small by default so tests stay fast."""

    width: int = 160
    height: int = 120
    suffix: str = ".mp4"
    max_body_frac: float = 0.3      # body length at most this share of the frame width
    dish_radius_frac: float = 0.52  # dish rim radius, share of the frame height (arcs left and right)
    peak_grey: float = 170.0        # brightest tissue (grey levels)
    background: float = 14.0        # dish background level
    noise: float = 3.0              # camera noise sigma (grey levels)
    blur_px: float = 0.7            # optics blur sigma
    static_debris: int = 4
    drifting_debris: int = 2


@dataclass
class VideoTruth:
    """Where the organism really was in each frame (px, y up) and the scale."""

    x_px: np.ndarray
    y_px: np.ndarray
    angle_deg: np.ndarray
    um_per_px: float
    body_length_px: float


def _axis_deg(x: np.ndarray, y: np.ndarray) -> float:
    """Major axis of points (y up), degrees counter-clockwise in [0, 180)."""
    dx, dy = x - x.mean(), y - y.mean()
    return math.degrees(0.5 * math.atan2(2 * (dx * dy).mean(), (dx * dx).mean() - (dy * dy).mean())) % 180.0


def render_video(path: str | Path, xy_um: np.ndarray, tissue: np.ndarray, fps: float, voxel_um: float,
                 rng: np.random.Generator, look: VideoLook = VideoLook()) -> VideoTruth:
    """Write a video of voxel positions ``xy_um`` (frames, voxels, 2; y up)
    whose tissues are ``tissue`` (voxels,); returns the truth per frame."""
    W, H = look.width, look.height
    T = xy_um.shape[0]
    flat = xy_um.reshape(-1, 2)
    centre = 0.5 * (flat.min(0) + flat.max(0))
    reach = float(np.max(np.hypot(*(flat - centre).T))) + 0.5 * voxel_um
    body_um = float(np.max(np.ptp(xy_um[0], axis=0))) + voxel_um
    dish_px = look.dish_radius_frac * H
    um_px = max(reach / (dish_px - 4.0), body_um / (look.max_body_frac * W))
    # pixel coordinates: col = x / s + c0, row = (H - 1) - (y / s + r0)
    c0, r0 = W / 2 - centre[0] / um_px, H / 2 - centre[1] / um_px
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    u, v = xx / W - 0.5, yy / H - 0.5
    ang = rng.uniform(0, 2 * math.pi)
    illum = (1.0 + rng.uniform(0.1, 0.25) * (math.cos(ang) * u + math.sin(ang) * v) * 2
             - rng.uniform(0.1, 0.3) * (u ** 2 + v ** 2) * 2).astype(np.float32)
    dcx, dcy = W / 2 + rng.uniform(-2, 2), H / 2 + rng.uniform(-2, 2)
    rdist = np.hypot(xx - dcx, yy - dcy)
    base = look.background * illum * np.where(rdist < dish_px, 1.0, 0.6)
    rim = 90.0 * np.exp(-0.5 * ((rdist - dish_px) / 1.0) ** 2)
    static = base + rim
    for _ in range(look.static_debris):   # stuck specks inside the dish
        a, r = rng.uniform(0, 2 * math.pi), rng.uniform(0, 0.85 * dish_px)
        static += rng.uniform(50, 140) * np.exp(-((xx - dcx - r * math.cos(a)) ** 2 + (yy - dcy - r * math.sin(a)) ** 2)
                                                / (2 * rng.uniform(0.6, 1.3) ** 2))
    drift = []
    for _ in range(look.drifting_debris):  # specks drifting across the organism's path
        k = int(rng.integers(0, T))
        cx, cy = xy_um[k].mean(0) / um_px + (c0, r0)
        p0 = np.array([cx, (H - 1) - cy]) + rng.normal(0, 0.1 * body_um / um_px, 2)
        vel = rng.normal(0, 1, 2)
        vel *= 0.6 * body_um / um_px / max(1e-9, np.linalg.norm(vel)) / max(1.0, T / fps) * 2
        drift.append((p0, vel, k, rng.uniform(60, 140), rng.uniform(0.8, 1.5)))
    card = tissue == CONTRACTILE
    tone = np.where(card[:, None], _CARDIAC_BGR / (_CARDIAC_BGR @ _GREY), _PASSIVE_BGR / (_PASSIVE_BGR @ _GREY))
    voxel_px = voxel_um / um_px
    sig = max(0.5, 0.45 * voxel_px)
    tx, ty, ta = np.empty(T), np.empty(T), np.empty(T)
    gain = None

    def frame(i: int) -> np.ndarray:
        nonlocal gain
        cols = xy_um[i, :, 0] / um_px + c0
        ys = xy_um[i, :, 1] / um_px + r0
        rows = (H - 1) - ys
        tx[i], ty[i], ta[i] = cols.mean(), ys.mean(), _axis_deg(cols, ys)
        # the body, drawn in its own box (4 blur sigmas of margin) and pasted on the dish
        m = int(math.ceil(4 * sig)) + 2
        x0, y0 = max(0, int(cols.min()) - m), max(0, int(rows.min()) - m)
        x1, y1 = min(W, int(cols.max()) + m + 2), min(H, int(rows.max()) + m + 2)
        body = np.empty((y1 - y0, x1 - x0, 3), np.float32)
        for ch in range(3):
            body[..., ch] = cv2.GaussianBlur(_splat(cols - x0, rows - y0, tone[:, ch], body.shape[:2]), (0, 0), sig)
        if gain is None:
            gain = look.peak_grey / max(1e-9, float((body @ _GREY.astype(np.float32)).max()) * 1.15)
        img = np.repeat(static[..., None], 3, axis=2)
        img[y0:y1, x0:x1] += body * (gain * illum[y0:y1, x0:x1, None])
        for p0, vel, k, amp, rad in drift:   # drawn in a small window around each speck
            p = p0 + vel * (i - k) / fps
            r = int(4 * rad) + 1
            a0, b0 = max(0, int(p[0]) - r), max(0, int(p[1]) - r)
            a1, b1 = min(W, int(p[0]) + r + 1), min(H, int(p[1]) + r + 1)
            if a1 > a0 and b1 > b0:
                spot = amp * np.exp(-((xx[b0:b1, a0:a1] - p[0]) ** 2 + (yy[b0:b1, a0:a1] - p[1]) ** 2) / (2 * rad ** 2))
                img[b0:b1, a0:a1] += spot[..., None]
        img = cv2.GaussianBlur(img, (0, 0), look.blur_px)
        img += rng.standard_normal(img.shape, dtype=np.float32) * np.float32(look.noise)
        return np.clip(img, 0, 255).round().astype(np.uint8)

    write_video(path, (frame(i) for i in range(T)), fps, (W, H))
    return VideoTruth(tx, ty, ta, float(um_px), body_um / um_px)


def _splat(cols: np.ndarray, rows: np.ndarray, weight: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Bilinear splat of ``weight`` per point (keeps the weighted centroid)."""
    h, w = shape
    img = np.zeros(h * w + 1, np.float64)
    c0, r0 = np.floor(cols).astype(int), np.floor(rows).astype(int)
    fc, fr = cols - c0, rows - r0
    for dc, dr, wt in ((0, 0, (1 - fc) * (1 - fr)), (1, 0, fc * (1 - fr)), (0, 1, (1 - fc) * fr), (1, 1, fc * fr)):
        c, r = c0 + dc, r0 + dr
        inside = (c >= 0) & (c < w) & (r >= 0) & (r < h)
        np.add.at(img, np.where(inside, r * w + c, h * w), wt * weight)
    return img[:-1].reshape(h, w).astype(np.float32)
