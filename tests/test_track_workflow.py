"""The workflow tracks the videos listed in metadata.yaml (thesis S9.1):
one track_video job per video, its track an input of that organism's
scoring, and a new video re-tracks and rescores only its organism."""

from __future__ import annotations

import subprocess
from pathlib import Path

import cv2
import numpy as np
import yaml

from pipeline.tracking.video import write_video

ROOT = Path(__file__).resolve().parents[1]


def _video(path: Path, n: int = 20) -> None:
    frames = []
    for i in range(n):
        g = np.full((90, 120), 10, np.uint8)
        cv2.circle(g, (30 + i, 45), 6, 160, -1)
        frames.append(cv2.cvtColor(g, cv2.COLOR_GRAY2BGR))
    write_video(path, frames, 10.0, (120, 90))


def _organism(lab: Path, name: str, videos: list[str]) -> None:
    d = lab / "cycle1" / name
    (d / "videos").mkdir(parents=True, exist_ok=True)
    for v in videos:
        if not (d / "videos" / v).exists():
            _video(d / "videos" / v)
    meta = {"design_id": "blob-example", "um_per_px": 10.0,
            "videos": [{"file": f"videos/{v}", "orientation": "upright", "trial": i + 1, "fps": 10}
                       for i, v in enumerate(videos)]}
    (d / "metadata.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))


TRACK_CONFIG = f"transfer={{from_build_filter: false, designs: [{ROOT / 'examples/designs'}]}}"
STRUCTURE_TARGETS = [f"results/cycle1/transfer/organisms/{o}/structure.json" for o in ("org01", "org02")]


def _jobs(dry: subprocess.CompletedProcess) -> list[tuple[str, str]]:
    """(rule, wildcards line) of each job a dry run plans."""
    out, rule = [], None
    for line in dry.stdout.splitlines():
        if line.startswith("rule "):
            rule = line[5:].rstrip(":")
        elif line.strip().startswith("wildcards:") and rule:
            out.append((rule, line.strip()))
    return out


def test_new_video_retracks_and_rescores_only_its_organism(tmp_path, snakemake):
    """Also: an unreadable video is recorded in its track file, not fatal."""
    lab = tmp_path / "lab_data"
    _organism(lab, "org01", ["up_1.avi", "bad.mp4"])
    (lab / "cycle1/org01/videos/bad.mp4").write_bytes(b"not a video at all" * 100)
    _organism(lab, "org02", ["up_1.mp4"])
    p = snakemake("--config", TRACK_CONFIG, targets=STRUCTURE_TARGETS)
    assert p.returncode == 0, p.stderr[-3000:]
    for o, v in (("org01", "up_1"), ("org02", "up_1")):
        track = lab / "cycle1" / o / "tracks" / f"{v}.tracked.csv"
        assert track.exists() and (track.parent / f"{v}.tracked.png").exists()
        assert sum(1 for line in track.read_text().splitlines() if line[:1].isdigit()) == 20
    text = (lab / "cycle1/org01/tracks/bad.tracked.csv").read_text()
    assert "ERROR" in text and "not a readable video" in text
    assert _jobs(snakemake("-n", "--config", TRACK_CONFIG, targets=STRUCTURE_TARGETS)) == []
    # the lab adds a second video to org02
    _organism(lab, "org02", ["up_1.mp4", "up_2.mp4"])
    jobs = _jobs(snakemake("-n", "--config", TRACK_CONFIG, targets=STRUCTURE_TARGETS))
    rules = sorted(r for r, _ in jobs)
    assert rules == ["track_video", "transfer_structure"], jobs
    assert all("organism=org02" in w for _, w in jobs)
    assert any("video=up_2" in w for r, w in jobs if r == "track_video")
