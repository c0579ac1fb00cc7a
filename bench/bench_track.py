#!/usr/bin/env python
"""Tracking throughput on 1080p video (thesis S9.1: the lab films at 30 fps).

Writes a seeded 1920x1080 virtual-lab-style video (a blob design moving
and turning across the dish, with noise, uneven illumination, the dish rim
and debris; codec mp4v in .mp4 and/or MJPG in .avi), then times
``xenoloop track VIDEO --out DIR`` as a **whole process** (interpreter
start-up, imports, background model, every frame, CSV and overlay),
``--repeats`` times, and reports frames per second = frames / median wall
seconds. Beside it, the same measurement for a process that only decodes
the video (``cv2.VideoCapture.read`` in a loop), so the share of decoding
is visible. With ``--cores 1`` (default) every process is pinned to one
CPU with ``taskset`` (when present) and OpenCV is told to use one thread.

Goal: faster than real time at 30 fps on one core.

    python bench/bench_track.py                     # mp4 and avi, 300 frames, 5 repeats
    python bench/bench_track.py --formats avi --frames 150 --repeats 3

Output: one JSON line per measurement.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DECODE_ONLY = """
import sys, cv2
cv2.setNumThreads(int(sys.argv[2]))
c = cv2.VideoCapture(sys.argv[1]); n = 0
while c.read()[0]:
    n += 1
print(n)
"""


def make_video(path: Path, frames: int, fps: float, seed: int) -> None:
    import numpy as np

    from pipeline.design import EMPTY, load_design
    from pipeline.lattice import VOXEL_UM
    from pipeline.virtual_lab.videos import VideoLook, render_video

    d = load_design(ROOT / "examples/designs/blob-example.design.json")
    body = np.asarray(d.body)
    idx = np.argwhere(body != EMPTY).astype(float)
    voxel_um = VOXEL_UM
    xy0 = (idx[:, :2] - idx[:, :2].mean(0)) * voxel_um
    t = np.arange(frames) / fps
    ang = 0.05 * t                                  # slow turn
    c, s = np.cos(ang)[:, None], np.sin(ang)[:, None]
    xy = np.stack([c * xy0[None, :, 0] - s * xy0[None, :, 1], s * xy0[None, :, 0] + c * xy0[None, :, 1]], -1)
    xy += np.stack([40.0 * t, 15.0 * np.sin(0.3 * t)], -1)[:, None, :]      # um/s drift
    look = VideoLook(width=1920, height=1080, suffix=path.suffix, max_body_frac=0.08)
    render_video(path, xy, body[body != EMPTY], fps, voxel_um, np.random.default_rng(seed), look)


def _timed(cmd: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--formats", nargs="+", default=["mp4", "avi"], choices=["mp4", "avi", "mov"])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cores", type=int, default=1)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--keep", type=Path, default=None, help="keep the videos and tracks here")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    work = Path(args.keep or tempfile.mkdtemp(prefix="bench_track_"))
    work.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
               OMP_NUM_THREADS=str(args.cores), OPENCV_FOR_THREADS_NUM=str(args.cores))
    pin = ["taskset", "-c", ",".join(str(i) for i in range(args.cores))] if shutil.which("taskset") else []
    try:
        for fmt in args.formats:
            video = work / f"bench_1080p.{fmt}"
            t0 = time.perf_counter()
            make_video(video, args.frames, args.fps, args.seed)
            gen = time.perf_counter() - t0
            track = [*pin, sys.executable, "-c",
                     f"import cv2, sys; cv2.setNumThreads({args.cores}); from stages.cli import main; "
                     "sys.exit(main(sys.argv[1:]))",
                     "track", str(video), "--out", str(work / f"tracks_{fmt}"), "--no-progress"]
            decode = [*pin, sys.executable, "-c", DECODE_ONLY, str(video), str(args.cores)]
            for name, cmd in (("track", track), ("decode_only", decode)):
                walls = [_timed(cmd, env) for _ in range(args.repeats)]
                med = statistics.median(walls)
                print(json.dumps({"bench": name, "format": fmt, "size": "1920x1080", "frames": args.frames,
                                  "cores": args.cores, "pinned": bool(pin), "repeats": args.repeats,
                                  "wall_s": [round(w, 3) for w in walls], "median_wall_s": round(med, 3),
                                  "fps": round(args.frames / med, 1),
                                  "realtime_x": round(args.frames / med / args.fps, 2),
                                  "video_bytes": video.stat().st_size, "generate_s": round(gen, 1)}), flush=True)
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
