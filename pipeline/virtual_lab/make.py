"""Write a virtual lab cycle folder from a design (thesis S9; layout in
``lab_data/README.md``): per organism a ``metadata.yaml``, fluorescence
pictures and x-y tracks.

Tracks come from noisy simulations (each run a fresh N(0, (0.4 pi)^2) phase
perturbation, like a new realisation of the cardiac timing), turned into
micrometres, rotated into a random dish frame (``body_axis_deg`` says how),
shifted, sampled at the camera frame rate and given tracking jitter (and a
few lost frames). ``built_wrong`` builds every organism with its cardiac
tissue layered too deep (the paper's anomaly, S9.1): pictures and tracks
then come from that body, not the design.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from pipeline.behaviour.silico import noisy_copies
from pipeline.design import Design
from pipeline.io import atomic_path, write_csv_atomic, write_text_atomic
from pipeline.lattice import VOXEL_UM
from pipeline.virtual_lab.images import fluorescence_picture, layer_cardiac_deeper
from pipeline.virtual_lab.videos import VideoLook, render_video
from pipeline.angles import PHASE_NOISE_SIGMA


@dataclass(frozen=True)
class VirtualLabConfig:
    organisms: int = 3
    seed: int = 1
    built_wrong: bool = False
    images: int = 2                 # pictures per organism
    image_size: int = 200
    upright_tracks: int = 2
    inverted_tracks: int = 2
    track_seconds: float = 20.0
    fps: float = 10.0
    jitter_um: float = 3.0
    sigma: float = PHASE_NOISE_SIGMA
    env: str = "water"
    voxel_um: float = VOXEL_UM
    date: str = "synthetic"
    videos: bool = False            # videos of each run (+ true tracks in truth/) instead of track CSVs
    video_suffix: str = ".mp4"      # .mp4 (mp4v) | .avi (MJPG) | .mov (mp4v)
    video_width: int = 160          # px; height = 3/4 of it


def _orientation_name(elevation: float) -> str:
    if elevation > 35:
        return "dorsal (oblique)"
    if elevation < -20:
        return "ventral (oblique)"
    return "lateral"


def make_virtual_lab(design: Design, out_dir: str | Path, cfg: VirtualLabConfig = VirtualLabConfig()
                     ) -> list[Path]:
    """Write ``out_dir/{organism}/...`` for ``cfg.organisms`` organisms;
    returns the organism folders. Deterministic for a given seed."""
    from pipeline.behaviour.silico import INVERT_AXES
    from pipeline.lattice import rotate_grid
    from pipeline.sim import load_environment, simulate

    out = Path(out_dir)
    built = design.with_body(layer_cardiac_deeper(design.body)) if cfg.built_wrong else design
    env = load_environment(cfg.env)
    # all tracks of all organisms in one simulator batch
    jobs, sims = [], []
    for k in range(cfg.organisms):
        n = cfg.upright_tracks + cfg.inverted_tracks
        copies = noisy_copies(built, n, cfg.sigma, seed=cfg.seed * 1000 + k)
        for j, c in enumerate(copies):
            orient = "upright" if j < cfg.upright_tracks else "inverted"
            if orient == "inverted":
                R = INVERT_AXES["x"]
                c = c.with_body(rotate_grid(c.body, R), phase=rotate_grid(c.phase, R))
            jobs.append((k, j, orient))
            sims.append(c)
    results = simulate(sims, env, seconds=cfg.track_seconds, record=max(cfg.fps, 2.0)) if sims else []
    um_per_m = cfg.voxel_um / env.voxel_size
    folders = []
    for k in range(cfg.organisms):
        name = f"org{k + 1:02d}"
        folder = out / name
        rng = np.random.default_rng([cfg.seed, k])
        images_meta, notes = [], []
        for i in range(cfg.images):
            img, truth = fluorescence_picture(built.body, rng, size=cfg.image_size)
            um_px = cfg.voxel_um / truth.px_per_voxel
            entry = {"orientation": _orientation_name(truth.elevation), "um_per_px": round(um_px, 4)}
            if k == 0 and i == cfg.images - 1 and cfg.images > 1:
                # one picture as two single-channel files, as a microscope exports them
                f_name, t_name = f"images/{name}_{i + 1}_fitc.png", f"images/{name}_{i + 1}_tritc.png"
                for fn, ch in ((f_name, 1), (t_name, 0)):
                    with atomic_path(folder / fn, suffix=".png") as tmp:
                        cv2.imwrite(str(tmp), img[..., ch])
                entry.update({"channels": "fitc+tritc", "fitc": f_name, "tritc": t_name})
            else:
                fn = f"images/{name}_{i + 1}.png"
                with atomic_path(folder / fn, suffix=".png") as tmp:
                    cv2.imwrite(str(tmp), img[..., ::-1])
                entry.update({"file": fn, "channels": "composite"})
            images_meta.append(entry)
            notes.append(f"picture {i + 1}: elevation {truth.elevation:.1f}, azimuth {truth.azimuth:.1f}, "
                         f"rotation {truth.rotation:.1f} deg")
        tracks_meta, videos_meta = [], []
        for (kk, j, orient), r, sim in zip(jobs, results, sims):
            if kk != k:
                continue
            traj = r.trajectory
            t = np.asarray(traj.t)
            i0 = int(np.searchsorted(t, r.settle_steps * r.dt - 1e-9))
            com = np.asarray(traj.com)[i0:, :2] * um_per_m
            ts = t[i0:] - t[i0]
            axis = float(rng.uniform(-180, 180))
            c, s = math.cos(math.radians(axis)), math.sin(math.radians(axis))
            xy = (com - com[0]) @ np.array([[c, s], [-s, c]]) + rng.uniform(500, 3000, 2)
            tf = np.arange(0.0, ts[-1] + 1e-9, 1.0 / cfg.fps)
            x = np.interp(tf, ts, xy[:, 0]) + rng.normal(0, cfg.jitter_um, len(tf))
            y = np.interp(tf, ts, xy[:, 1]) + rng.normal(0, cfg.jitter_um, len(tf))
            lost = rng.random(len(tf)) < 0.01
            lost[0] = lost[-1] = False
            trial = j + 1 if orient == "upright" else j - cfg.upright_tracks + 1
            if cfg.videos:
                videos_meta.append(_video(folder, f"{name}_{orient}_{trial}", r, sim, i0, ts, tf, c, s,
                                          axis, um_per_m, orient, trial, cfg, rng))
                continue
            fn = f"tracks/{name}_{orient}_{trial}.csv"
            in_px = (k % 2 == 1)
            if in_px:
                px = 2.5
                rows = [(f"{a:.4f}", "" if l else f"{b / px:.3f}", "" if l else f"{d / px:.3f}")
                        for a, b, d, l in zip(tf, x, y, lost)]
                write_csv_atomic(folder / fn, ["t_s", "x_px", "y_px"], rows)
                tracks_meta.append({"file": fn, "orientation": orient, "fps": cfg.fps, "units": "px",
                                    "um_per_px": px, "trial": trial, "body_axis_deg": round(axis, 3)})
            else:
                rows = [(f"{a:.4f}", "" if l else f"{b:.3f}", "" if l else f"{d:.3f}")
                        for a, b, d, l in zip(tf, x, y, lost)]
                write_csv_atomic(folder / fn, ["t_s", "x_um", "y_um"], rows)
                tracks_meta.append({"file": fn, "orientation": orient, "fps": cfg.fps, "units": "um",
                                    "trial": trial, "body_axis_deg": round(axis, 3)})
        meta = {"design_id": design.id, "date": cfg.date,
                "notes": (f"SYNTHETIC (xenoloop virtual lab, seed {cfg.seed}, organism {k + 1}"
                          f"{', built wrong: cardiac layered too deep' if cfg.built_wrong else ''}). "
                          + "; ".join(notes)),
                "um_per_px": images_meta[0]["um_per_px"] if images_meta else None,
                "images": images_meta, "tracks": tracks_meta}
        if cfg.videos:
            meta["notes"] = meta["notes"].rstrip(". ") + ". True tracks of the videos in truth/ (never read by the filter)"
            meta["videos"] = videos_meta
        write_text_atomic(folder / "metadata.yaml", yaml.safe_dump(meta, sort_keys=False))
        folders.append(folder)
    return folders


def _video(folder: Path, stem: str, r, sim: Design, i0: int, ts: np.ndarray, tf: np.ndarray, c: float, s: float,
           axis: float, um_per_m: float, orient: str, trial: int, cfg: VirtualLabConfig,
           rng: np.random.Generator) -> dict:
    """One run as a video (S9.1) of the body's pose along its track, plus
    its true track in ``truth/{stem}.csv``; returns the ``videos`` entry."""
    from pipeline.design import EMPTY

    pos = np.asarray(r.trajectory.pos)[i0:, :, :2] * um_per_m          # (T, N, 2) design frame
    rel = pos - pos[0].mean(0)
    xy = rel @ np.array([[c, s], [-s, c]])                               # into the dish frame (y up)
    # voxel positions at the camera's frame times
    k = np.clip(np.searchsorted(ts, tf, side="right") - 1, 0, len(ts) - 2)
    w = np.clip((tf - ts[k]) / np.maximum(ts[k + 1] - ts[k], 1e-12), 0, 1)[:, None, None]
    xy_f = xy[k] * (1 - w) + xy[k + 1] * w
    tissue = np.asarray(sim.body)[np.asarray(sim.body) != EMPTY]
    look = VideoLook(width=cfg.video_width, height=int(round(cfg.video_width * 3 / 4)), suffix=cfg.video_suffix)
    fn = f"videos/{stem}{cfg.video_suffix}"
    truth = render_video(folder / fn, xy_f, tissue, cfg.fps, cfg.voxel_um, rng, look)
    rows = [(i, f"{t:.4f}", f"{x:.3f}", f"{y:.3f}", f"{x * truth.um_per_px:.3f}", f"{y * truth.um_per_px:.3f}",
             f"{a:.2f}") for i, (t, x, y, a) in enumerate(zip(tf, truth.x_px, truth.y_px, truth.angle_deg))]
    write_csv_atomic(folder / f"truth/{stem}.csv", ["frame", "t_s", "x_px", "y_px", "x_um", "y_um", "angle_deg"], rows)
    return {"file": fn, "orientation": orient, "trial": trial, "fps": cfg.fps,
            "um_per_px": round(truth.um_per_px, 6), "body_axis_deg": round(axis, 3)}
