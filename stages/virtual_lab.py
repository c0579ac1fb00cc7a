"""``xenoloop virtual-lab``: make synthetic lab data from a design (thesis
S9; layout in ``lab_data/README.md``).

There are no public xenobot pictures or tracks; this writes realistic
stand-ins (fluorescence-like pictures with rounded, eroded tissue, blur,
noise, uneven illumination, random pose and scale; tracks from noisy
simulations with tracking jitter) so the transferability filter can be run
and tested. Every metadata file says SYNTHETIC and names the seed.
``--built-wrong`` builds the organisms with the cardiac tissue layered too
deep (the paper's anomaly, S9.1). ``--videos`` writes each run as a video
of the dish instead (S9.1: the lab films the organisms), for
``xenoloop track``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pipeline.design import load_design
from pipeline.virtual_lab.make import VirtualLabConfig, make_virtual_lab


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("virtual-lab", help="synthetic lab data (pictures, tracks) from a design",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("design", type=Path, help="*.design.json")
    p.add_argument("--out", type=Path, required=True, help="cycle folder, e.g. lab_data/cycle1")
    p.add_argument("--organisms", type=int, default=3)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--built-wrong", action="store_true", help="cardiac tissue layered too deep")
    p.add_argument("--images", type=int, default=2, help="pictures per organism")
    p.add_argument("--image-size", type=int, default=200, help="picture side (px)")
    p.add_argument("--upright-tracks", type=int, default=2)
    p.add_argument("--inverted-tracks", type=int, default=2)
    p.add_argument("--track-seconds", type=float, default=20.0, help="simulated seconds per track")
    p.add_argument("--fps", type=float, default=10.0, help="track frame rate (the lab's video: 30)")
    p.add_argument("--env", default=None, help="land | water | ENV.yaml (default water)")
    p.add_argument("--videos", action="store_true",
                   help="write each run as a video (videos/, listed under 'videos:'; true tracks in truth/) "
                        "instead of a track CSV, for `xenoloop track`")
    p.add_argument("--video-format", choices=("mp4", "avi", "mov"), default="mp4",
                   help="mp4/mov: mp4v codec; avi: MJPG")
    p.add_argument("--video-width", type=int, default=160, help="video width (px); height = 3/4")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    for k in ("organisms", "images", "image_size", "upright_tracks", "inverted_tracks"):
        if getattr(args, k) < 0:
            raise ValueError(f"--{k.replace('_', '-')}: must be >= 0")
    if args.videos and args.video_width < 32:
        raise ValueError("--video-width: must be >= 32")
    if args.track_seconds <= 0 or args.fps <= 0:
        raise ValueError("--track-seconds and --fps must be > 0")
    from pipeline.settings import environment_of

    design = load_design(args.design)
    cfg = VirtualLabConfig(organisms=args.organisms, seed=args.seed, built_wrong=args.built_wrong,
                           images=args.images, image_size=args.image_size, upright_tracks=args.upright_tracks,
                           inverted_tracks=args.inverted_tracks, track_seconds=args.track_seconds,
                           fps=args.fps, env=environment_of(args), videos=args.videos,
                           video_suffix="." + args.video_format, video_width=args.video_width)
    folders = make_virtual_lab(design, args.out, cfg)
    for f in folders:
        print(f)
    return 0
