"""Tracks from the lab's videos (thesis S9.1, in place of the commercial
tracker): codecs this OpenCV writes and reads, named errors for bad
videos (the others still tracked), identity kept against debris and a
second organism, and end to end on virtual-lab videos with known tracks:
median position error <= 1/20 body length, no identity swaps, and the
S9.1 statistics of the tracked videos equal to those of the true tracks."""

from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from stages.cli import main
from pipeline.labdata.loader import LabFileError, load_cycle
from pipeline.tracking.output import read_error
from pipeline.tracking.tracker import track_video
from pipeline.tracking.video import VideoError, write_video

ROOT = Path(__file__).resolve().parents[1]
BLOB = ROOT / "examples/designs/blob-example.design.json"
W, H = 160, 120


def _disc(img: np.ndarray, x: float, y: float, r: float, amp: float) -> None:
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    img += amp * np.exp(-((xx - x) ** 2 + (yy - y) ** 2) / (2 * r * r))


def _frames(n: int, scene, seed: int = 0) -> list[np.ndarray]:
    """``scene(i, img)`` adds the objects of frame i to a float grey image."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        img = np.full((H, W), 12.0)
        scene(i, img)
        img += rng.normal(0, 2.0, img.shape)
        g = np.clip(img, 0, 255).astype(np.uint8)
        out.append(cv2.cvtColor(g, cv2.COLOR_GRAY2BGR))
    return out


def _moving_blob(i: int, img: np.ndarray) -> None:
    _disc(img, 40 + i, 60, 6, 150)


def _read(path: Path) -> dict[str, np.ndarray]:
    rows = list(csv.DictReader(line for line in open(path) if not line.startswith("#")))
    return {k: np.array([float(r[k]) if r[k] else np.nan for r in rows]) for k in rows[0]}


# -- codecs ---------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".mp4", ".avi", ".mov"])
def test_codecs_this_opencv_writes_and_reads(tmp_path, suffix):
    """mp4v in .mp4/.mov and MJPG in .avi round-trip here (frames, fps, position)."""
    p = write_video(tmp_path / f"v{suffix}", _frames(20, _moving_blob), 30.0, (W, H))
    res = track_video(p, progress=False)
    assert res.n_frames == 20 and res.fps == 30.0 and res.fps_source == "file"
    truth_x, truth_y = 40 + np.arange(20), (H - 1) - 60.0
    assert np.nanmax(np.abs(res.x_px - truth_x)) < 0.5
    assert np.nanmax(np.abs(res.y_px - truth_y)) < 0.5


# -- bad videos -----------------------------------------------------------
def _bad_videos(tmp: Path) -> dict[str, Path]:
    good = write_video(tmp / "good.avi", _frames(30, _moving_blob), 10.0, (W, H))
    mp4 = write_video(tmp / "whole.mp4", _frames(30, _moving_blob), 10.0, (W, H))
    out = {"good": good}
    (tmp / "junk.mp4").write_bytes(np.random.default_rng(0).bytes(4000))
    out["junk"] = tmp / "junk.mp4"
    (tmp / "empty.mov").write_bytes(b"")
    out["empty"] = tmp / "empty.mov"
    b = mp4.read_bytes()
    (tmp / "cut.mp4").write_bytes(b[: len(b) // 2])     # index (moov) lost: unreadable
    out["cut_mp4"] = tmp / "cut.mp4"
    b = good.read_bytes()
    (tmp / "cut.avi").write_bytes(b[: len(b) // 2])     # frames lost: truncated
    out["cut_avi"] = tmp / "cut.avi"
    w = cv2.VideoWriter(str(tmp / "zero.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (W, H))
    w.release()
    out["zero"] = tmp / "zero.avi"
    mp4.unlink()
    return out


@pytest.mark.parametrize("name,field,words", [
    ("junk", "file", "not a readable video"), ("empty", "file", "empty"),
    ("cut_mp4", "file", "not a readable video"), ("cut_avi", "frames", "truncated"),
    ("zero", "frames", "no frames")])
def test_bad_video_is_a_named_error(tmp_path, name, field, words):
    v = _bad_videos(tmp_path)[name]
    with pytest.raises(VideoError) as ei:
        track_video(v, progress=False)
    assert ei.value.path == str(v) and ei.value.field == field and words in ei.value.problem


def test_frame_rate_missing_from_file_and_metadata(tmp_path, monkeypatch):
    import pipeline.tracking.video as video

    p = write_video(tmp_path / "v.avi", _frames(10, _moving_blob), 10.0, (W, H))
    monkeypatch.setattr(video, "_file_fps", lambda cap: None)   # a container without a rate
    with pytest.raises(VideoError) as ei:
        track_video(p, progress=False)
    assert ei.value.field == "fps" and "missing from both the file and metadata.yaml" in ei.value.problem
    assert track_video(p, fps=30.0, progress=False).fps_source == "given"


def test_cli_tracks_the_others_and_names_each_bad_video(tmp_path, capsys):
    vids = _bad_videos(tmp_path)
    out = tmp_path / "tracks"
    rc = main(["track", *map(str, vids.values()), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 1
    assert (out / "good.tracked.csv").exists() and (out / "good.tracked.png").exists()
    for k, v in vids.items():
        if k != "good":
            assert str(v) in err and not (out / f"{v.stem}.tracked.csv").exists()
    # the workflow's mode: each failure recorded in its track file, exit 0
    rc = main(["track", *map(str, vids.values()), "--out", str(out), "--no-progress", "--record-errors"])
    assert rc == 0
    assert read_error(out / "cut.tracked.csv") is not None and read_error(out / "good.tracked.csv") is None
    assert (out / "cut.tracked.png").exists()


def test_body_axis_angle_of_an_elongated_organism(tmp_path):
    """Major axis counter-clockwise with y up: 30 deg on screen is 30 deg."""
    a = math.radians(30.0)

    def scene(i, img):
        yy, xx = np.mgrid[0:H, 0:W]
        dx, dy = xx - (60 + i), -(yy - 60)            # y up
        u, v = dx * math.cos(a) + dy * math.sin(a), -dx * math.sin(a) + dy * math.cos(a)
        img += 160 * np.exp(-(u / 12) ** 2 / 2 - (v / 4) ** 2 / 2)

    res = track_video(write_video(tmp_path / "e.avi", _frames(10, scene), 10.0, (W, H)), progress=False)
    assert np.allclose(res.angle_deg, 30.0, atol=2.0)
    assert np.allclose(res.x_px, 60 + np.arange(10), atol=0.3) and np.allclose(res.y_px, (H - 1) - 60, atol=0.3)


def test_bad_roi_is_named(tmp_path):
    p = write_video(tmp_path / "v.avi", _frames(5, _moving_blob), 10.0, (W, H))
    with pytest.raises(VideoError) as ei:
        track_video(p, roi="0,0,500,10", progress=False)
    assert ei.value.field == "roi"
    res = track_video(p, roi="20,30,100,60", progress=False)
    assert np.isfinite(res.x_px).all()


# -- identity ---------------------------------------------------------------
def test_identity_kept_with_debris_and_a_second_organism(tmp_path):
    """The organism (largest blob) moves right; a smaller second organism
    moves left past it 2 body lengths away; debris drifts right across its
    path and a speck sits on it; it vanishes for 5 frames (lost, then found
    again, not swapped for the other organism)."""
    n = 80

    def scene(i, img):
        if not 40 <= i < 45:
            _disc(img, 30 + i, 50, 3, 150)           # the organism (~13 px long)
        _disc(img, 130 - i, 50 + 28, 2.6, 140)        # second organism
        _disc(img, 20 + 1.5 * i, 52, 1.0, 200)        # drifting debris crossing the organism
        _disc(img, 70, 50, 1.2, 180)                  # stuck speck on its path
        _disc(img, 150, 10, 1.0, 220)

    p = write_video(tmp_path / "two.avi", _frames(n, scene), 10.0, (W, H))
    res = track_video(p, progress=False)
    i = np.arange(n)
    seen = ~res.lost
    assert res.lost[40:45].all() and seen[:40].all() and seen[46:].all()
    err = np.hypot(res.x_px - (30 + i), res.y_px - ((H - 1) - 50))[seen]
    assert err.max() < res.body_length_px / 2, "followed something else than the organism"
    assert np.median(err) < 0.5   # debris on the organism pulls its centroid only while they touch


def test_progress_bar_on_long_videos(tmp_path, capsys):
    from pipeline.tracking.tracker import TrackerConfig

    p = write_video(tmp_path / "v.avi", _frames(12, _moving_blob), 10.0, (W, H))
    track_video(p, cfg=TrackerConfig(progress_min_frames=10))
    assert "v.avi" in capsys.readouterr().err
    track_video(p, cfg=TrackerConfig(progress_min_frames=100))
    assert capsys.readouterr().err == ""


# -- end to end on the virtual lab ------------------------------------------
@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """Virtual-lab videos (4 organisms x 2 upright + 2 inverted runs, 10 s at
    10 fps, 160x120 px) tracked by `xenoloop track`."""
    root = tmp_path_factory.mktemp("vlab") / "cycle1"
    assert main(["virtual-lab", str(BLOB), "--out", str(root), "--organisms", "4", "--seed", "5", "--images", "0",
                 "--upright-tracks", "2", "--inverted-tracks", "2", "--track-seconds", "10", "--fps", "10",
                 "--videos"]) == 0
    for org in sorted(root.iterdir()):
        vids = sorted((org / "videos").glob("*.mp4"))
        assert len(vids) == 4
        assert main(["track", *map(str, vids), "--out", str(org / "tracks"), "--no-progress"]) == 0
    return root


def test_virtual_lab_videos_are_deterministic(lab, tmp_path):
    out = tmp_path / "again"
    assert main(["virtual-lab", str(BLOB), "--out", str(out), "--organisms", "1", "--seed", "5", "--images", "0",
                 "--upright-tracks", "1", "--inverted-tracks", "0", "--track-seconds", "10", "--fps", "10",
                 "--videos"]) == 0
    a = (out / "org01/videos/org01_upright_1.mp4").read_bytes()
    assert a == (lab / "org01/videos/org01_upright_1.mp4").read_bytes()


def test_tracked_positions_match_the_truth(lab):
    for org in sorted(lab.iterdir()):
        for truth_csv in sorted((org / "truth").glob("*.csv")):
            truth = _read(truth_csv)
            got = _read(org / "tracks" / f"{truth_csv.stem}.tracked.csv")
            head = open(org / "tracks" / f"{truth_csv.stem}.tracked.csv").read().split("\n")[1]
            body_px = float(head.split("body length ~")[1].split(" px")[0])
            err = np.hypot(got["x_px"] - truth["x_px"], got["y_px"] - truth["y_px"])
            seen = np.isfinite(err)
            assert seen.mean() > 0.95, f"{truth_csv.stem}: {int((~seen).sum())} frames lost"
            assert np.median(err[seen]) <= body_px / 20, f"{truth_csv.stem}: median error {np.median(err[seen]):.2f} px"
            # no identity swap: never further than half a body length from the organism
            assert err[seen].max() < body_px / 2, f"{truth_csv.stem}: jumped {err[seen].max():.1f} px"


def test_loader_reads_video_tracks_and_warns_about_nothing(lab):
    data = load_cycle(lab)
    assert not data.errors
    assert [len(o.tracks) for o in data.organisms] == [4, 4, 4, 4]
    assert all(not o.warnings for o in data.organisms)
    t = data.organisms[0].tracks[0]
    assert t.name.endswith(".mp4") and t.path.endswith(".tracked.csv") and t.fps == 10.0


def _truth_lab(lab: Path, dest: Path) -> Path:
    """The same lab with the true tracks listed under tracks: instead of the videos."""
    shutil.copytree(lab, dest)
    for org in sorted(dest.iterdir()):
        meta = yaml.safe_load((org / "metadata.yaml").read_text())
        meta["tracks"] = [{"file": f"truth/{Path(v['file']).stem}.csv", "orientation": v["orientation"],
                           "trial": v["trial"], "fps": v["fps"], "units": "um",
                           "body_axis_deg": v["body_axis_deg"]} for v in meta.pop("videos")]
        (org / "metadata.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
    return dest


@pytest.mark.parametrize("sigma_s", [30.0, 1.0])
def test_s9_statistics_from_videos_equal_those_from_true_tracks(lab, tmp_path, sigma_s):
    """S9.1: per-track headings and directions, per-organism directions and
    the upright-vs-inverted displacement test agree (p within 10 %)."""
    from pipeline.behaviour.tracks import direction4, mean_heading, summarise, wrap_deg
    from pipeline.transfer import TransferConfig, behaviour_stats

    tc = TransferConfig(smooth_sigma_s=sigma_s)
    vid = load_cycle(lab)
    true = load_cycle(_truth_lab(lab, tmp_path / "truth"))
    assert not vid.errors and not true.errors
    s_true = [summarise(t, sigma_s) for o in true.organisms for t in o.tracks]
    s_vid = [summarise(t, sigma_s) for o in vid.organisms for t in o.tracks]
    predicted = mean_heading(np.array([[s.displacement_um * math.cos(math.radians(s.heading_deg)),
                                        s.displacement_um * math.sin(math.radians(s.heading_deg))]
                                       for s in s_true if s.orientation == "upright"]))
    for a, b in zip(s_true, s_vid):
        assert (a.orientation, a.trial) == (b.orientation, b.trial)
        # two position errors of at most 1/20 body length (850 um: 8 voxels of 106 um)
        assert abs(b.displacement_um - a.displacement_um) <= 2 * 850.0 / 20
        if a.orientation == "upright":   # S9.1 judges the direction of upright runs
            assert direction4(a.heading_deg, predicted) == direction4(b.heading_deg, predicted)
            assert abs(b.heading_deg - a.heading_deg) < 5.0
    for o_true, o_vid in zip(true.organisms, vid.organisms):   # per organism: the S9.1 direction
        def heading(org):
            ups = [summarise(t, sigma_s) for t in org.tracks if t.orientation == "upright"]
            return mean_heading(np.array([[s.displacement_um * math.cos(math.radians(s.heading_deg)),
                                           s.displacement_um * math.sin(math.radians(s.heading_deg))] for s in ups]))
        h_true, h_vid = heading(o_true), heading(o_vid)
        assert abs(wrap_deg(h_vid - h_true)) < 3.0
        if min(abs(wrap_deg(h_true - predicted - b)) for b in (45, 135, -45, -135)) > 3.0:
            assert direction4(h_true, predicted) == direction4(h_vid, predicted)
    st_true, _ = behaviour_stats("blob-example", true.organisms, None, tc)
    st_vid, _ = behaviour_stats("blob-example", vid.organisms, None, tc)
    p_true, p_vid = st_true["tests"][1]["p"], st_vid["tests"][1]["p"]
    assert p_true is not None and abs(p_vid - p_true) <= 0.1 * p_true


def test_loader_names_a_video_that_is_missing_untracked_or_failed(lab, tmp_path):
    dest = tmp_path / "c"
    shutil.copytree(lab / "org01", dest / "org01")
    org = dest / "org01"
    vids = sorted((org / "videos").glob("*.mp4"))
    (org / "tracks" / f"{vids[0].stem}.tracked.csv").unlink()          # not tracked yet
    vids[1].unlink()                                                     # listed, never saved
    main(["track", str(vids[2]), "--out", str(org / "tracks"), "--fps", "-1", "--record-errors", "--no-progress"])
    data = load_cycle(dest)
    msgs = {e.path: e for e in data.errors}
    assert msgs[str(vids[0])].field == "track" and "not tracked yet" in msgs[str(vids[0])].problem
    assert msgs[str(vids[1])].field == "file" and "does not exist" in msgs[str(vids[1])].problem
    assert msgs[str(vids[2])].field == "fps"
    assert len(data.organisms[0].tracks) == 1            # the fourth is still scored


def test_unknown_video_key_names_the_closest(lab, tmp_path):
    dest = tmp_path / "c"
    shutil.copytree(lab / "org01", dest / "org01")
    meta = yaml.safe_load((dest / "org01/metadata.yaml").read_text())
    meta["videos"][0]["frame_rate"] = 30
    (dest / "org01/metadata.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
    data = load_cycle(dest)
    assert len(data.errors) == 1 and "frame_rate" in str(data.errors[0])
    assert len(data.organisms[0].tracks) == 3
    with pytest.raises(LabFileError):
        raise data.errors[0]
