"""``xenoloop track``: x-y tracks from the lab's videos (thesis S9.1; the
paper used a commercial tracker, Noldus EthoVision 14).

For each VIDEO writes ``DIR/{stem}.tracked.csv`` (the lab-data track
format, ``lab_data/README.md``: one row per frame, empty x and y where the
organism was lost) and ``DIR/{stem}.tracked.png`` (the track on the first
frame). A video that cannot be tracked (unreadable, truncated, no frames,
no frame rate in the file and none given) is an error naming it; the
other videos are still tracked. With ``--record-errors`` its track file
records the error instead (the transfer stage then reports it) and the
exit status stays 0.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

log = logging.getLogger("xenoloop.track")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("track", help="x-y tracks (CSV + overlay PNG) from videos of the dish (S9.1)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("videos", nargs="+", type=Path, metavar="VIDEO", help="*.mp4 | *.avi | *.mov")
    p.add_argument("--out", type=Path, required=True, help="folder for the tracks, e.g. lab_data/cycle1/org01/tracks")
    p.add_argument("--um-per-px", type=float, default=None,
                   help="video scale; adds x_um, y_um columns (without it: x_px, y_px only)")
    p.add_argument("--fps", type=float, default=None, help="frame rate; wins over the file's")
    p.add_argument("--roi", default=None, help="x,y,w,h: track only inside this box (px, rows from the top)")
    p.add_argument("--record-errors", action="store_true",
                   help="write a video's error into its track file and exit 0 (the workflow's mode)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from pipeline.io import output_path
    from pipeline.tracking.output import (overlay_name, track_name, write_error_csv, write_error_overlay,
                                         write_overlay, write_track_csv)
    from pipeline.tracking.tracker import track_video
    from pipeline.tracking.video import VideoError

    if args.um_per_px is not None and not args.um_per_px > 0:
        raise ValueError(f"--um-per-px: must be > 0, got {args.um_per_px}")
    failed = 0
    for video in args.videos:
        csv_path = output_path(args.out, track_name(video))
        try:
            res = track_video(video, fps=args.fps, roi=args.roi, progress=not args.no_progress)
        except VideoError as exc:
            failed += 1
            print(f"xenoloop track: error: {exc}", file=sys.stderr)
            if args.record_errors:
                write_error_csv(csv_path, video, exc.field, exc.problem)
                # the overlay is a declared output too: a placeholder says why there is no track
                write_error_overlay(output_path(args.out, overlay_name(video)), str(exc))
            continue
        for w in res.warnings:
            log.warning(w)
        write_track_csv(csv_path, res, args.um_per_px)
        write_overlay(output_path(args.out, overlay_name(video)), res)
        log.info("track: %s -> %s (%d frames, %d lost, %g fps (%s))", video, csv_path, res.n_frames,
                 int(res.lost.sum()), res.fps, res.fps_source)
    if failed:
        log.error("track: %d of %d videos could not be tracked", failed, len(args.videos))
    return 0 if (failed == 0 or args.record_errors) else 1

