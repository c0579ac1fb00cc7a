"""Reading and writing the lab's videos with OpenCV (thesis S9.1: "videos
were captured using a Sony IMX234 at a sample rate of 30fps").

What this OpenCV wheel (opencv-python-headless, FFmpeg backend, no
GStreamer) can do here, checked by ``tests/test_tracking.py``:

* write and read: ``mp4v`` (MPEG-4 part 2) in ``.mp4`` and ``.mov``,
  ``MJPG`` in ``.avi`` (also XVID/DIVX/FFV1 in ``.avi``);
* write: **no H.264** (``avc1``/``H264`` do not open: the wheel ships no
  H.264 encoder). Reading depends on FFmpeg's decoders, which the wheel
  bundles; a file that does not decode is a :class:`VideoError`.

Problems with a video are :class:`VideoError` naming the file and the field
(``file``, ``frames``, ``fps``, ``roi``), so one bad video never stops the
others.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from pipeline.errors import InputError

from pipeline.protocol.imaging_plan import VIDEO_SUFFIXES  # the video files a lab folder may hold

#: the codec the virtual lab and the benchmark write per suffix (what this
#: wheel can both write and read)
WRITE_FOURCC = {".mp4": "mp4v", ".mov": "mp4v", ".avi": "MJPG"}
#: frame rates outside this range are a container's placeholder, not a camera's
FPS_RANGE = (0.01, 1000.0)
#: a video that decodes fewer than this share of the frames its header
#: announces (less a couple of frames of slack) was cut short
MIN_DECODED_SHARE = 0.98


class VideoError(InputError):
    """A video that cannot be tracked; the message names file and field."""

    noun = ""


@dataclass(frozen=True)
class VideoInfo:
    """What the container says about a video."""

    path: str
    width: int
    height: int
    frames: int          # announced by the header (0 when it does not say)
    fps_file: float | None   # None when the file carries no usable frame rate
    backend: str


def _file_fps(cap: cv2.VideoCapture) -> float | None:
    f = float(cap.get(cv2.CAP_PROP_FPS))
    if not math.isfinite(f) or not FPS_RANGE[0] <= f <= FPS_RANGE[1]:
        return None
    return f


def open_video(path: str | os.PathLike) -> tuple[cv2.VideoCapture, VideoInfo]:
    """Open a video; raises :class:`VideoError` if it is missing, empty, of
    an unknown type or not decodable."""
    p = Path(path)
    if not p.exists():
        raise VideoError(p, "file", "does not exist")
    if p.is_dir():
        raise VideoError(p, "file", "is a folder, not a video")
    if p.stat().st_size == 0:
        raise VideoError(p, "file", "is empty (0 bytes)")
    if p.suffix.lower() not in VIDEO_SUFFIXES:
        raise VideoError(p, "file", f"unsupported video type {p.suffix!r} (use {', '.join(VIDEO_SUFFIXES)})")
    cap = cv2.VideoCapture(str(p))
    if not cap.isOpened():
        raise VideoError(p, "file", "is not a readable video (corrupt, cut short before its index was written, "
                                    "or a codec this OpenCV cannot decode)")
    w, h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    n = cap.get(cv2.CAP_PROP_FRAME_COUNT)
    frames = int(n) if math.isfinite(n) and n > 0 else 0
    if w <= 0 or h <= 0:
        cap.release()
        raise VideoError(p, "file", f"reports a frame size of {w}x{h} px")
    return cap, VideoInfo(str(p), w, h, frames, _file_fps(cap), cap.getBackendName())


def resolve_fps(info: VideoInfo, given: float | None) -> tuple[float, str]:
    """The frame rate to time the track with, and where it came from: the
    one given (``--fps`` / ``metadata.yaml``) wins over the file's; neither
    is a :class:`VideoError`."""
    if given is not None:
        if not (math.isfinite(given) and given > 0):
            raise VideoError(info.path, "fps", f"must be a positive number, got {given!r}")
        return float(given), "given"
    if info.fps_file is None:
        raise VideoError(info.path, "fps", "frame rate missing from both the file and metadata.yaml "
                                           "(give fps: in the video's entry, or --fps)")
    return info.fps_file, "file"


def frames(cap: cv2.VideoCapture, info: VideoInfo) -> Iterator[np.ndarray]:
    """Decoded frames (BGR uint8, or grey for single-channel videos). Raises
    :class:`VideoError` after the last frame if there were none, or far
    fewer than the header announced (a truncated file)."""
    n = 0
    try:
        while True:
            ok, frame = cap.read()
            if not ok or frame is None:
                break
            n += 1
            yield frame
    finally:
        cap.release()
    if n == 0:
        raise VideoError(info.path, "frames", "the video has no frames (zero frames decoded)")
    if info.frames and n < MIN_DECODED_SHARE * info.frames - 2:
        raise VideoError(info.path, "frames", f"truncated: the header announces {info.frames} frames but only "
                                              f"{n} could be decoded (copy or export the file again)")


def write_video(path: str | os.PathLike, frames_bgr: Iterator[np.ndarray] | list[np.ndarray], fps: float,
                size: tuple[int, int]) -> Path:
    """Write frames (BGR uint8, ``size`` = (width, height)) with the codec of
    :data:`WRITE_FOURCC` for the suffix; atomic (temp name, then rename)."""
    from pipeline.io import atomic_path

    p = Path(path)
    fourcc = WRITE_FOURCC.get(p.suffix.lower())
    if fourcc is None:
        raise VideoError(p, "file", f"cannot write {p.suffix!r} videos (use {', '.join(WRITE_FOURCC)})")
    with atomic_path(p) as tmp:
        w = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*fourcc), float(fps), tuple(size))
        if not w.isOpened():
            raise VideoError(p, "file", f"this OpenCV cannot write {fourcc} into {p.suffix}")
        try:
            for f in frames_bgr:
                w.write(f)
        finally:
            w.release()
    return p
