"""What ``xenoloop track`` writes per video (thesis S9.1): the track CSV in
the lab-data track format (``lab_data/README.md``: ``t_s`` plus
``x_px, y_px`` and, with a scale, ``x_um, y_um``; lost frames have empty
x and y) and an overlay PNG of the track on the first frame for the lab
to check by eye.

A video that could not be tracked gets, with ``record_errors``, a track
file holding only its error (comment lines and the header), so that the
transfer stage reports that video by name and scores the others.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pipeline.io import atomic_path, write_text_atomic
from pipeline.protocol.imaging_plan import VIDEO_OVERLAY_SUFFIX as OVERLAY_SUFFIX
from pipeline.protocol.imaging_plan import VIDEO_TRACK_SUFFIX as TRACK_SUFFIX

if TYPE_CHECKING:
    from pipeline.tracking.tracker import TrackResult

#: first line of a track file that records a tracking error
ERROR_MARK = "# xenoloop track: ERROR"


def track_name(video: str | os.PathLike) -> str:
    return Path(video).stem + TRACK_SUFFIX


def overlay_name(video: str | os.PathLike) -> str:
    return Path(video).stem + OVERLAY_SUFFIX


def _f(v: float, nd: int) -> str:
    return "" if not np.isfinite(v) else f"{v:.{nd}f}"


def write_track_csv(path: str | os.PathLike, res: TrackResult, um_per_px: float | None = None) -> Path:
    """One row per frame: ``frame, t_s, x_px, y_px[, x_um, y_um], angle_deg, area_px``."""
    lost = int(res.lost.sum())
    head = [f"# xenoloop track: {Path(res.video).name} (thesis S9.1 tracks from the lab's video)",
            f"# fps {res.fps:g} ({res.fps_source}); {res.n_frames} frames, {lost} lost "
            f"(empty x, y); frame {res.width}x{res.height} px; body length ~{res.body_length_px:.1f} px",
            "# x to the right, y up (y_px = height - 1 - row); angle_deg: body axis, counter-clockwise, in [0, 180)"]
    if res.roi:
        head.append("# roi x,y,w,h = " + ",".join(str(v) for v in res.roi))
    cols = ["frame", "t_s", "x_px", "y_px"] + (["x_um", "y_um"] if um_per_px else []) + ["angle_deg", "area_px"]
    lines = head + [",".join(cols)]
    t = res.t_s
    for i in range(res.n_frames):
        x, y = res.x_px[i], res.y_px[i]
        row = [str(i), f"{t[i]:.6f}", _f(x, 3), _f(y, 3)]
        if um_per_px:
            row += [_f(x * um_per_px, 3), _f(y * um_per_px, 3)]
        row += [_f(res.angle_deg[i], 2), str(int(res.area_px[i]))]
        lines.append(",".join(row))
    return write_text_atomic(path, "\n".join(lines) + "\n")


def write_error_csv(path: str | os.PathLike, video: str | os.PathLike, field: str, problem: str) -> Path:
    """A track file that records why ``video`` could not be tracked."""
    one_line = " ".join(str(problem).split())
    text = (f"{ERROR_MARK}\n# video: {Path(video).name}\n# field: {field}\n# problem: {one_line}\n"
            "frame,t_s,x_px,y_px,angle_deg,area_px\n")
    return write_text_atomic(path, text)


def read_error(path: str | os.PathLike) -> tuple[str, str] | None:
    """(field, problem) when ``path`` is a recorded tracking error, else None."""
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            head = [fh.readline().rstrip("\n") for _ in range(4)]
    except OSError:
        return None
    if head[0] != ERROR_MARK:
        return None
    kv = dict(line[2:].split(": ", 1) for line in head[1:] if line.startswith("# ") and ": " in line)
    return kv.get("field", "video"), kv.get("problem", "could not be tracked")


def write_overlay(path: str | os.PathLike, res: TrackResult) -> Path:
    """The track drawn on the first frame: a line from blue (start) to
    yellow (end), a green start and a red end mark, the body axis (purple)
    every 5 s, and the ROI."""
    import cv2

    img = res.first_frame
    if img is None:
        img = np.zeros((res.height, res.width, 3), np.uint8)
    img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR) if img.ndim == 2 else img.copy()
    # stretch a dim frame so the lab can see the dish
    hi = float(np.percentile(img, 99.5)) or 1.0
    img = np.clip(img.astype(np.float32) * (200.0 / hi), 0, 255).astype(np.uint8)
    H = res.height
    lw = max(1, round(min(res.width, H) / 300))
    ok = np.isfinite(res.x_px)
    pts = np.stack([res.x_px, (H - 1) - res.y_px], -1)
    n = len(pts)
    idx = np.nonzero(ok)[0]
    step = max(1, int(round(res.fps * 5)))
    half = 0.3 * (res.body_length_px if np.isfinite(res.body_length_px) else 10.0)
    for i in idx[::step]:   # the body axis every 5 s, under the track
        a = np.radians(res.angle_deg[i])
        if np.isfinite(a):
            d = np.array([np.cos(a), -np.sin(a)]) * half
            cv2.line(img, tuple(np.round(pts[i] - d).astype(int)), tuple(np.round(pts[i] + d).astype(int)),
                     (160, 60, 160), lw, cv2.LINE_AA)
    for i in range(1, n):
        if ok[i] and ok[i - 1]:
            f = i / max(1, n - 1)
            colour = (int(255 * (1 - f)), int(255 * f), int(255 * f))   # BGR: blue -> yellow
            cv2.line(img, tuple(np.round(pts[i - 1]).astype(int)), tuple(np.round(pts[i]).astype(int)),
                     colour, lw, cv2.LINE_AA)
    if len(idx):
        r = max(3, 3 * lw)
        cv2.circle(img, tuple(np.round(pts[idx[0]]).astype(int)), r, (0, 255, 0), lw, cv2.LINE_AA)
        cv2.circle(img, tuple(np.round(pts[idx[-1]]).astype(int)), r, (0, 0, 255), lw, cv2.LINE_AA)
    if res.roi:
        x, y, w, h = res.roi
        cv2.rectangle(img, (x, y), (x + w - 1, y + h - 1), (0, 200, 255), lw)
    lost = int((~ok).sum())
    text = f"{Path(res.video).name}: {n} frames, {lost} lost"
    (tw, th), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, 1.0, 1)
    fs = min(0.35 * lw, (res.width - 8) / max(1, tw))
    cv2.putText(img, text, (4, 4 + int(th * fs) + 2), cv2.FONT_HERSHEY_SIMPLEX, fs, (255, 255, 255), 1, cv2.LINE_AA)
    with atomic_path(path, suffix=".png") as tmp:
        cv2.imwrite(str(tmp), img)
    return Path(path)


def write_error_overlay(path: str | os.PathLike, text: str) -> Path:
    """The overlay of a video that could not be tracked: a dark placeholder
    saying why (the overlay is a declared output of the workflow's track rule
    too, so it exists even then)."""
    import cv2

    img = np.zeros((120, 640, 3), np.uint8)
    for i, chunk in enumerate([text[k:k + 90] for k in range(0, len(text), 90)][:6]):
        cv2.putText(img, chunk, (6, 18 + 18 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (80, 80, 255), 1, cv2.LINE_AA)
    with atomic_path(path, suffix=".png") as tmp:
        cv2.imwrite(str(tmp), img)
    return Path(path)
