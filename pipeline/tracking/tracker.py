"""The organism's x-y track from a video of the dish (thesis S9.1: "XY
movement tracks were extracted for each run using Noldus Ethovision 14
software"; this replaces that commercial tracker).

Method, frame by frame on a working copy at most ``work_width`` px wide:

1. **Dish background** (once per video): the per-pixel median of the
   first ``background_frames`` frames, and under it the
   dish's uneven illumination as a smooth (quadratic) surface fitted
   robustly to that median: the organism, debris and rim are outliers of
   the fit, so an organism that hardly moves (an inverted one, S9.1)
   is never taken for background, and a still organism's ghost in the
   median is never subtracted from it.
2. **Dish rim**: thin structures of the median that stay put and span a
   large part of the frame (the dish wall) are masked out, so an
   organism touching the rim is not merged with it.
3. **Blobs**: frame minus background, lightly smoothed, above a threshold
   set by the camera noise (``threshold_sigma`` x robust sigma); connected
   components.
4. **Identity**: the largest blob of the first frame is the organism; in
   each later frame, the blob of similar area (``area_range`` x the
   organism's) nearest to where it is predicted to be, within a gate that
   grows while the organism is lost. Debris (small) never passes the area
   test; a second organism further than the gate is never taken for it.
   No blob passes: the frame is **lost** (empty x, y in the CSV).
5. **Position and body axis** at full resolution: the intensity-weighted
   centroid of the organism's pixels (background subtracted), and the
   direction of the major axis of their second moments (an axis, in
   [0, 180) degrees: theta and theta + 180 are the same).

Coordinates: x to the right, **y up** (``y_px = height - 1 - row``), angles
counter-clockwise as seen on the video, so the track's frame is the
video's frame, not its mirror image (``body_axis_deg`` of
``metadata.yaml`` is measured in it).
"""

from __future__ import annotations

import itertools
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from pipeline.tracking.video import VideoError, VideoInfo, frames, open_video, resolve_fps


@dataclass(frozen=True)
class TrackerConfig:
    """Every tracking default lives here (one home)."""

    work_width: int = 640               # detection runs on a copy at most this wide (px)
    background_frames: int = 15         # first frames whose median is the dish background
    illumination_grid: int = 64         # illumination surface fitted on a grid this many cells wide
    threshold_sigma: float = 5.0        # blob threshold, in robust noise sigmas
    min_threshold: float = 4.0          # ... but at least this many grey levels
    weight_sigma: float = 2.0           # centroid weights: grey minus background minus this x sigma
    min_area_px: int = 6                # smaller blobs (working px) are noise or debris, never the organism
    area_range: tuple[float, float] = (0.3, 3.0)   # a blob this many times the organism's area can be it
    gate_body_lengths: float = 0.5      # nearest blob must lie within this many body lengths ...
    gate_growth: float = 0.1            # ... plus this many per frame the organism was lost
    rim_span_frac: float = 0.4          # a static thin structure spanning this share of the frame is the rim
    rim_max_width_px: int = 11          # ... and is at most this wide (working px)
    progress_min_frames: int = 300      # show a progress bar (stderr) on videos at least this long


@dataclass
class TrackResult:
    """One video's track: per frame, x and y (px, NaN where lost), the body
    axis (deg, NaN where lost) and the blob area (px, 0 where lost)."""

    video: str
    fps: float
    fps_source: str                     # "given" (--fps / metadata.yaml) or "file"
    width: int
    height: int
    x_px: np.ndarray = field(repr=False)
    y_px: np.ndarray = field(repr=False)
    angle_deg: np.ndarray = field(repr=False)
    area_px: np.ndarray = field(repr=False)
    body_length_px: float = float("nan")
    rim_found: bool = False
    roi: tuple[int, int, int, int] | None = None
    first_frame: np.ndarray | None = field(default=None, repr=False)
    warnings: list[str] = field(default_factory=list)

    @property
    def n_frames(self) -> int:
        return len(self.x_px)

    @property
    def t_s(self) -> np.ndarray:
        return np.arange(self.n_frames) / self.fps

    @property
    def lost(self) -> np.ndarray:
        return ~np.isfinite(self.x_px)


def _grey(frame: np.ndarray) -> np.ndarray:
    return frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)


def parse_roi(text: str | list | tuple | None, width: int, height: int, path: str = "--roi"
              ) -> tuple[int, int, int, int] | None:
    """``x,y,w,h`` (pixels of the video, rows from the top) inside the frame."""
    if text is None:
        return None
    parts = text.split(",") if isinstance(text, str) else list(text)
    try:
        x, y, w, h = (int(round(float(v))) for v in parts)
    except (TypeError, ValueError):
        raise VideoError(path, "roi", f"must be x,y,w,h (four numbers), got {text!r}") from None
    if w <= 0 or h <= 0 or x < 0 or y < 0 or x + w > width or y + h > height:
        raise VideoError(path, "roi", f"{x},{y},{w},{h} is not inside the {width}x{height} px frame")
    return x, y, w, h


def illumination(med: np.ndarray, grid: int = 64, iterations: int = 6) -> np.ndarray:
    """The dish's smooth illumination under everything on it: a quadratic
    surface fitted to the background median on a coarse grid, refitted
    without the points it does not explain (the organism, wherever it sat,
    debris, the rim, the dark outside of the dish)."""
    h, w = med.shape
    gw = max(8, min(grid, w))
    gh = max(6, round(gw * h / w))
    v = cv2.resize(med, (gw, gh), interpolation=cv2.INTER_AREA).astype(np.float64).ravel()
    yy, xx = np.mgrid[0:gh, 0:gw]
    u, q = (xx.ravel() + 0.5) / gw - 0.5, (yy.ravel() + 0.5) / gh - 0.5
    A = np.stack([np.ones_like(u), u, q, u * u, u * q, q * q], -1)
    keep = np.ones(len(v), bool)
    for _ in range(iterations):
        coef, *_ = np.linalg.lstsq(A[keep], v[keep], rcond=None)
        r = v - A @ coef
        s = 1.4826 * np.median(np.abs(r[keep] - np.median(r[keep]))) + 0.5
        new = np.abs(r) < 3.0 * s
        if new.sum() < A.shape[1] * 3 or (new == keep).all():
            break
        keep = new
    Y, X = np.mgrid[0:h, 0:w]
    U, Q = (X + 0.5) / w - 0.5, (Y + 0.5) / h - 0.5
    out = coef[0] + coef[1] * U + coef[2] * Q + coef[3] * U * U + coef[4] * U * Q + coef[5] * Q * Q
    return np.clip(out, 0, 255).astype(np.float32)


class _Background:
    """Illumination, rim mask, noise level and ROI mask at working scale."""

    def __init__(self, samples: list[np.ndarray], scale: float, roi, cfg: TrackerConfig):
        small = [self.work(_grey(f), scale) for f in samples]
        med = np.median(np.stack(small), axis=0).astype(np.uint8)
        h, w = med.shape
        self.illum = illumination(med, cfg.illumination_grid)
        self.illum_u8 = np.clip(np.round(self.illum), 0, 255).astype(np.uint8)
        first = cv2.GaussianBlur(small[0], (5, 5), 1.0)
        d = first.astype(np.float32) - self.illum
        self.sigma = float(1.4826 * np.median(np.abs(d - np.median(d)))) or 1.0
        self.threshold = max(cfg.min_threshold, cfg.threshold_sigma * self.sigma)
        # the rim: thin, static and long
        static = (cv2.GaussianBlur(med, (5, 5), 1.0).astype(np.float32) - self.illum) > self.threshold
        static = static.astype(np.uint8)
        r = cfg.rim_max_width_px
        thick = cv2.morphologyEx(static, cv2.MORPH_OPEN,
                                 cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (r, r)))
        thin = static & (1 - thick)
        n, lab, stats, _ = cv2.connectedComponentsWithStats(thin, connectivity=8)
        span = cfg.rim_span_frac * min(h, w)
        rim = np.zeros_like(static)
        for i in range(1, n):
            if max(stats[i, cv2.CC_STAT_WIDTH], stats[i, cv2.CC_STAT_HEIGHT]) >= span:
                rim[lab == i] = 1
        self.rim_found = bool(rim.any())
        rim = cv2.dilate(rim, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5)))
        allowed = (1 - rim).astype(np.uint8)
        if roi is not None:
            x, y, rw, rh = (int(round(v * scale)) for v in roi)
            m = np.zeros_like(allowed)
            m[y:y + max(1, rh), x:x + max(1, rw)] = 1
            allowed &= m
        self.allowed = allowed
        self.scale = scale

    @staticmethod
    def work(img: np.ndarray, scale: float) -> np.ndarray:
        if scale == 1.0:
            return img
        h, w = img.shape[:2]
        return cv2.resize(img, (max(1, round(w * scale)), max(1, round(h * scale))), interpolation=cv2.INTER_AREA)


def _moments(weights: np.ndarray) -> tuple[float, float, float, float] | None:
    """Centroid (col, row), axis angle (image frame, rad) and largest
    variance of a weight image."""
    m = cv2.moments(weights)
    if m["m00"] <= 0:
        return None
    cx, cy = m["m10"] / m["m00"], m["m01"] / m["m00"]
    mu20, mu02, mu11 = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    theta = 0.5 * math.atan2(2 * mu11, mu20 - mu02)
    lam = 0.5 * (mu20 + mu02) + math.sqrt(0.25 * (mu20 - mu02) ** 2 + mu11 ** 2)
    return cx, cy, theta, lam


def track_video(path: str | os.PathLike, *, fps: float | None = None, roi=None,
                cfg: TrackerConfig = TrackerConfig(), progress: bool = True) -> TrackResult:
    """Track the organism through one video (S9.1). Raises
    :class:`~pipeline.tracking.video.VideoError` naming the file for an
    unreadable, truncated or empty video, or one without a frame rate."""
    path = str(path)
    cap, info = open_video(path)
    try:
        rate, source = resolve_fps(info, fps)
        roi = parse_roi(roi, info.width, info.height, path)
    except VideoError:
        cap.release()
        raise
    warnings = []
    if source == "given" and info.fps_file is not None and abs(info.fps_file - rate) > 0.01 * rate:
        warnings.append(f"{path}: fps: the file says {info.fps_file:g} fps, metadata/--fps {rate:g} fps; "
                        f"using {rate:g}")
    scale = min(1.0, cfg.work_width / info.width)
    # the background model is built from the first frames, which are then tracked
    # like the rest (decoded once; seeking costs more than it buys here)
    stream = frames(cap, info)
    samples = list(itertools.islice(stream, cfg.background_frames))
    if not samples:   # (the generator itself raises the named error for an empty video)
        raise VideoError(path, "frames", "the video has no frames (zero frames decoded)")
    bg = _Background(samples, scale, roi, cfg)
    illum_full = bg.illum if scale == 1.0 else cv2.resize(bg.illum, (info.width, info.height),
                                                          interpolation=cv2.INTER_LINEAR)
    # camera noise at full resolution (the working copy is averaged, so quieter)
    d = _grey(samples[0])[::4, ::4].astype(np.float32) - illum_full[::4, ::4]
    floor = cfg.weight_sigma * (float(1.4826 * np.median(np.abs(d - np.median(d)))) or 1.0)
    allowed = bg.allowed * 255
    H = info.height
    xs, ys, angs, areas = [], [], [], []
    ref_area = body_len = None
    last = vel = None
    n_lost = 0
    first_frame = None
    bar = None
    if progress and info.frames >= cfg.progress_min_frames:
        from tqdm import tqdm

        bar = tqdm(total=info.frames, desc=Path(path).name, unit="frame", file=sys.stderr,
                   mininterval=0.5 if sys.stderr.isatty() else 15.0, leave=False)
    inv = 1.0 / scale
    dil = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
    for frame in itertools.chain(samples, stream):
        if first_frame is None:
            first_frame = frame.copy()
        g = cv2.GaussianBlur(bg.work(_grey(frame), scale), (5, 5), 1.0)   # grey, then shrink: the cheaper order
        fg = cv2.subtract(g, bg.illum_u8)
        mask = cv2.compare(fg, bg.threshold, cv2.CMP_GT)
        mask &= allowed
        n, lab, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
        pick = None
        if n > 1:
            area = stats[1:, cv2.CC_STAT_AREA].astype(float)
            ok = area >= cfg.min_area_px
            if ref_area is None:
                if ok.any():
                    pick = int(np.argmax(np.where(ok, area, -1))) + 1
            else:
                ok &= (area >= cfg.area_range[0] * ref_area) & (area <= cfg.area_range[1] * ref_area)
                pred = last + vel * (n_lost + 1)
                dist = np.hypot(cents[1:, 0] - pred[0], cents[1:, 1] - pred[1])
                gate = body_len * (cfg.gate_body_lengths + cfg.gate_growth * n_lost) + 2.0
                ok &= dist <= gate
                if ok.any():
                    pick = int(np.argmin(np.where(ok, dist, np.inf))) + 1
        if pick is None:
            xs.append(np.nan), ys.append(np.nan), angs.append(np.nan), areas.append(0)
            n_lost += 1
            if bar is not None:
                bar.update(1)
            continue
        x0, y0, w0, h0, a0 = stats[pick]
        # full-resolution refinement in the blob's box (+1 working px)
        X0, Y0 = max(0, int((x0 - 1) * inv)), max(0, int((y0 - 1) * inv))
        X1, Y1 = min(info.width, int(math.ceil((x0 + w0 + 1) * inv))), min(H, int(math.ceil((y0 + h0 + 1) * inv)))
        blob = cv2.dilate((lab[max(0, y0 - 1):y0 + h0 + 1, max(0, x0 - 1):x0 + w0 + 1] == pick).astype(np.uint8), dil)
        if scale != 1.0:
            blob = cv2.resize(blob, (X1 - X0, Y1 - Y0), interpolation=cv2.INTER_NEAREST)
        w = _grey(frame[Y0:Y1, X0:X1]).astype(np.float32) - illum_full[Y0:Y1, X0:X1] - floor
        np.maximum(w, 0, out=w)
        w *= blob[: w.shape[0], : w.shape[1]]
        mom = _moments(w)
        if mom is None:   # all weight below the floor: fall back to the working-scale centroid
            cx, cy = (cents[pick][0] + 0.5) * inv - 0.5, (cents[pick][1] + 0.5) * inv - 0.5
            theta, lam = math.nan, math.nan
        else:
            cx, cy, theta, lam = mom[0] + X0, mom[1] + Y0, mom[2], mom[3]
        if ref_area is None:
            ref_area = float(a0)
            m = _moments((lab == pick).astype(np.float32))
            body_len = max(2.0, math.sqrt(12.0 * m[3])) if m else 2.0
            vel = np.zeros(2)
        else:
            ref_area = 0.9 * ref_area + 0.1 * float(a0)
            step = (np.array(cents[pick]) - last) / (n_lost + 1)
            vel = 0.7 * vel + 0.3 * step
        last = np.array(cents[pick], float)
        n_lost = 0
        ang = (-math.degrees(theta)) % 180.0 if math.isfinite(theta) else math.nan
        xs.append(cx), ys.append((H - 1) - cy), angs.append(ang), areas.append(int(round(a0 * inv * inv)))
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    res = TrackResult(video=path, fps=rate, fps_source=source, width=info.width, height=info.height,
                      x_px=np.asarray(xs, float), y_px=np.asarray(ys, float), angle_deg=np.asarray(angs, float),
                      area_px=np.asarray(areas, int),
                      body_length_px=float(body_len * inv) if body_len else float("nan"),
                      rim_found=bg.rim_found, roi=roi, first_frame=first_frame, warnings=warnings)
    if not np.isfinite(res.x_px).any():
        raise VideoError(path, "organism", "no organism found in any frame (nothing brighter than the dish "
                                           "background; check --roi and the exposure)")
    return res
