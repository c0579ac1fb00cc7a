"""Lab tracks: smoothing, net displacement and heading (thesis S9.1).

"Each trajectory was then smoothed using a one-dimensional gaussian filter
with a kernel standard deviation of 30 seconds." The filter works in
frames, so sigma_frames = sigma_s x fps; tracks with dropped frames are
first resampled onto a uniform time grid at their frame rate. Edges use
``mode="nearest"`` (the track holds still beyond its ends), so on a track
shorter than about 6 sigma the smoothing pulls the end points in; such
tracks are flagged ``short``.

Headings are measured in the *design frame*: the lab states in
``body_axis_deg`` the direction of the design's +x axis in track
coordinates (0 when the tracks are already aligned with the design).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d

from pipeline.labdata.loader import Track

DIRECTIONS4 = ("forward", "left", "backward", "right")


@dataclass(frozen=True)
class TrackSummary:
    name: str
    orientation: str
    trial: int | None
    n_frames: int
    duration_s: float
    displacement_um: float
    heading_deg: float           # design frame, degrees in (-180, 180]
    short: bool
    xy_um: np.ndarray            # smoothed, design frame, starting at the origin


def smooth_xy(t: np.ndarray, x: np.ndarray, y: np.ndarray, fps: float, sigma_s: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Uniformly resample at ``fps`` and Gaussian-smooth x and y (S9.1)."""
    t = np.asarray(t, float)
    n = max(2, int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1)
    tu = t[0] + np.arange(n) / fps
    xu, yu = np.interp(tu, t, x), np.interp(tu, t, y)
    sig = sigma_s * fps
    if sig > 0:
        xu = gaussian_filter1d(xu, sig, mode="nearest")
        yu = gaussian_filter1d(yu, sig, mode="nearest")
    return tu, xu, yu


def rotate_xy(x: np.ndarray, y: np.ndarray, deg: float) -> tuple[np.ndarray, np.ndarray]:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return c * x - s * y, s * x + c * y


def summarise(track: Track, sigma_s: float = 30.0) -> TrackSummary:
    """Net displacement and heading of one smoothed track (S9.1)."""
    tu, xs, ys = smooth_xy(track.t, track.x_um, track.y_um, track.fps, sigma_s)
    xs, ys = xs - xs[0], ys - ys[0]
    xd, yd = rotate_xy(xs, ys, -track.body_axis_deg)
    dx, dy = float(xd[-1]), float(yd[-1])
    duration = float(track.t[-1] - track.t[0])
    return TrackSummary(name=track.name, orientation=track.orientation, trial=track.trial,
                        n_frames=len(track.t), duration_s=duration,
                        displacement_um=math.hypot(dx, dy),
                        heading_deg=math.degrees(math.atan2(dy, dx)),
                        short=duration < 6 * sigma_s, xy_um=np.stack([xd, yd], -1))


def wrap_deg(a: float) -> float:
    """Angle in (-180, 180]."""
    a = (a + 180.0) % 360.0 - 180.0
    return 180.0 if a == -180.0 else a


def direction4(heading_deg: float, predicted_deg: float) -> str:
    """Discretise a heading into forward/left/backward/right around the
    predicted heading (S9.1: "four directions of possible movement")."""
    d = wrap_deg(heading_deg - predicted_deg)
    if -45.0 <= d < 45.0:
        return "forward"
    if 45.0 <= d < 135.0:
        return "left"
    if -135.0 <= d < -45.0:
        return "right"
    return "backward"


def mean_heading(vectors: np.ndarray) -> float:
    """Direction (deg) of the mean of displacement vectors (N, 2)."""
    v = np.asarray(vectors, float).reshape(-1, 2).mean(0)
    return math.degrees(math.atan2(v[1], v[0]))
