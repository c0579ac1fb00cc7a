"""Imaging and tracking plan, and the ``lab_data/`` layout the lab fills
(thesis 7.4 "Transferability Filter", S9.1, Fig. S8).

This module is the single definition of the lab-data layout that the
transferability stage reads back::

    lab_data/cycle{N}/{organism}/
        metadata.yaml                     see METADATA_KEYS below
        images/{organism}_{orientation}_{channel}.png
                                          channel: FITC (GFPIII, passive
                                          epidermis, green) | TRITC (tdTomato,
                                          cardiac, red) | composite (ImageJ
                                          overlay of both, S9.1)
        tracks/{organism}_{orientation}_run{k:02d}.csv
                                          orientation: upright | inverted
                                          (rotated 180° about the transverse
                                          plane, S9.1); columns t_s,x_um,y_um
                                          (raw, unsmoothed: the transfer stage
                                          applies the σ = 30 s Gaussian)
        videos/{name}.mp4|avi|mov         optional: the runs as videos instead of
                                          tracks; ``xenoloop track`` (the
                                          workflow's track_video rule) writes
                                          tracks/{name}.tracked.csv (+ .png overlay)

``{organism}`` is ``{design_id}-o{i:02d}`` (i = 1..organisms) with any
character outside ``[A-Za-z0-9._-]`` in the design id replaced by ``_``.

``metadata.yaml`` (format ``xenoloop.lab_data/1``; the keys the lab-data
reader ``pipeline/labdata/loader.py`` uses are marked *)::

    format: xenoloop.lab_data/1
    design_id: c1-r052          # * the design this organism embodies
    cycle: 1
    organism: c1-r052-o01
    build_method: stacked       # stacked | dissociated
    date: null                  # * YYYY-MM-DD of imaging (lab fills)
    operator: null
    temperature_C: 20
    medium: 0.75x MMR
    um_per_px: null             # * default scale for all images/tracks (µm per pixel)
    notes: ""                   # *
    images:                     # * one entry per orientation (S9.1: several orientations)
      - file: images/c1-r052-o01_dorsal_composite.png   # * ImageJ overlay (R = TRITC, G = FITC)
        orientation: dorsal     # * view of the organism
        channels: fitc+tritc    # * fitc+tritc (the two files below) | composite (file above)
        fitc: images/c1-r052-o01_dorsal_FITC.png        # * GFPIII epidermis (green)
        tritc: images/c1-r052-o01_dorsal_TRITC.png      # * tdTomato cardiac (red)
        um_per_px: null         # * scale of this image; lab fills (stage micrometer)
    tracks:                     # * one entry per 10-minute run
      - file: tracks/c1-r052-o01_upright_run01.csv      # * columns t_s,x_um,y_um
        orientation: upright    # * upright | inverted
        trial: 1                # * run number within the orientation
        fps: 30                 # *
        duration_s: 600
        units: um               # * um (x_um, y_um) | px (x_px, y_px; then um_per_px)
        body_axis_deg: null     # * direction (deg, counter-clockwise) of the design's
                                #   +x axis in the track's x-y frame; lab fills
    videos:                     # * optional, instead of (or beside) tracks: one entry per run
      - file: videos/c1-r052-o01_upright_run01.mp4      # * tracked into tracks/<stem>.tracked.csv
        orientation: upright    # * upright | inverted
        trial: 1                # * run number within the orientation
        fps: 30                 # * frame rate; wins over the file's (needed if the file has none)
        um_per_px: 2.5          # * scale of the video (else the organism's um_per_px)
        body_axis_deg: 0        # * as for tracks, in the video's frame (x right, y up)
        roi: [0, 0, 1920, 1080] # * optional: x, y, w, h (px, rows from the top) to track in

Paths are relative to the organism folder. An entry whose file does not
exist yet has not been collected; the reader reports it and uses the rest.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import yaml

from pipeline.io import write_text_atomic
from pipeline.protocol.constants import LabConstants

LAB_DATA_FORMAT = "xenoloop.lab_data/1"
LAB_DATA_ROOT = "lab_data"
ORGANISM_DIR = "cycle{cycle}/{organism}"
ORGANISM_NAME = "{design_id}-o{index:02d}"
METADATA_FILE = "metadata.yaml"
IMAGE_DIR = "images"
TRACK_DIR = "tracks"
IMAGE_NAME = "{organism}_{orientation}_{channel}.png"
TRACK_NAME = "{organism}_{orientation}_run{run:02d}.csv"
TRACK_COLUMNS = ("t_s", "x_um", "y_um")
TRACK_ORIENTATIONS = ("upright", "inverted")
COMPOSITE = "composite"
METADATA_KEYS = ("format", "design_id", "cycle", "organism", "build_method", "date", "operator",
                 "temperature_C", "medium", "um_per_px", "notes", "images", "tracks", "videos")
IMAGE_KEYS = ("file", "orientation", "channels", "fitc", "tritc", "um_per_px")
TRACK_KEYS = ("file", "orientation", "trial", "fps", "duration_s", "units", "body_axis_deg")
VIDEO_DIR = "videos"
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov")
#: what ``xenoloop track`` makes of ``videos/{stem}.{ext}``: ``tracks/{stem}`` + these
VIDEO_TRACK_SUFFIX = ".tracked.csv"
VIDEO_OVERLAY_SUFFIX = ".tracked.png"
VIDEO_KEYS = ("file", "orientation", "trial", "fps", "duration_s", "um_per_px", "body_axis_deg", "roi")
#: ``channels`` values of an image entry
IMAGE_CHANNELS = ("fitc+tritc", "composite")

#: the whole layout in one object (for readers and docs)
LAB_DATA_LAYOUT = {
    "format": LAB_DATA_FORMAT, "root": LAB_DATA_ROOT, "organism_dir": ORGANISM_DIR,
    "organism_name": ORGANISM_NAME, "metadata": METADATA_FILE, "image_dir": IMAGE_DIR,
    "image_name": IMAGE_NAME, "track_dir": TRACK_DIR, "track_name": TRACK_NAME,
    "track_columns": TRACK_COLUMNS, "track_orientations": TRACK_ORIENTATIONS,
    "metadata_keys": METADATA_KEYS, "image_keys": IMAGE_KEYS, "track_keys": TRACK_KEYS,
    "video_dir": VIDEO_DIR, "video_keys": VIDEO_KEYS,
}


def safe_name(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]", "_", str(text)) or "design"


def organism_names(design_id: str, n: int) -> list[str]:
    return [ORGANISM_NAME.format(design_id=safe_name(design_id), index=i) for i in range(1, n + 1)]


@dataclass(frozen=True)
class ImagingPlan:
    """What to capture per organism for the transferability filter (S9.1)."""

    design_id: str
    cycle: int
    organisms: list[str]
    orientations: list[str]
    channels: dict[str, dict]
    composite: bool
    runs_upright: int
    runs_inverted: int
    duration_s: float
    fps: float
    temperature_C: float
    medium: str
    build_method: str

    def organism_dir(self, organism: str) -> str:
        return f"{LAB_DATA_ROOT}/" + ORGANISM_DIR.format(cycle=self.cycle, organism=organism)

    def image_entries(self, organism: str) -> list[dict]:
        """One entry per orientation: the FITC and TRITC stills (and the
        ImageJ composite as ``file``), S9.1 / Fig. S8."""
        def name(o: str, ch: str) -> str:
            return f"{IMAGE_DIR}/" + IMAGE_NAME.format(organism=organism, orientation=o, channel=ch)
        fitc = next((k for k, v in self.channels.items() if v["tissue"] == "passive"), "FITC")
        tritc = next((k for k, v in self.channels.items() if v["tissue"] == "contractile"), "TRITC")
        return [{"file": name(o, COMPOSITE), "orientation": o, "channels": "fitc+tritc",
                 "fitc": name(o, fitc), "tritc": name(o, tritc), "um_per_px": None} for o in self.orientations]

    def track_entries(self, organism: str) -> list[dict]:
        out = []
        for o, n in (("upright", self.runs_upright), ("inverted", self.runs_inverted)):
            for k in range(1, n + 1):
                out.append({"file": f"{TRACK_DIR}/" + TRACK_NAME.format(organism=organism, orientation=o, run=k),
                            "orientation": o, "trial": k, "fps": self.fps, "duration_s": self.duration_s,
                            "units": "um", "body_axis_deg": None})
        return out

    def metadata(self, organism: str) -> dict:
        return {"format": LAB_DATA_FORMAT, "design_id": self.design_id, "cycle": self.cycle,
                "organism": organism, "build_method": self.build_method, "date": None, "operator": None,
                "temperature_C": self.temperature_C, "medium": self.medium, "um_per_px": None, "notes": "",
                "images": self.image_entries(organism), "tracks": self.track_entries(organism)}


def imaging_plan(design_id: str, cycle: int, c: LabConstants, build_method: str = "stacked") -> ImagingPlan:
    n = int(c.img("organisms"))
    return ImagingPlan(
        design_id=design_id, cycle=int(cycle), organisms=organism_names(design_id, n),
        orientations=[str(o) for o in c.img("image_orientations")], channels=dict(c.img("channels")),
        composite=bool(c.imaging["composite"].value) if "composite" in c.imaging else True,
        runs_upright=int(c.img("track_runs_upright")), runs_inverted=int(c.img("track_runs_inverted")),
        duration_s=float(c.img("track_duration_s")), fps=float(c.img("video_fps")),
        temperature_C=float(c.img("imaging_temperature_C")),
        medium=str(c.imaging["imaging_medium"].value) if "imaging_medium" in c.imaging else "0.75x MMR",
        build_method=build_method)


_HEADER = """# xenoloop lab-data metadata ({fmt}) for one organism.
# Fill in date, operator, um_per_px (here or per image) and body_axis_deg of
# every track (direction of the design's +x axis in the track frame, degrees
# counter-clockwise); save images and tracks under the listed file names
# (relative to this folder). Images: FITC and TRITC stills per orientation
# (channels: fitc+tritc), or only the ImageJ composite (channels: composite).
# Tracks: CSV with header t_s,x_um,y_um (raw positions in µm at {fps:g} fps,
# Noldus Ethovision export), or save the videos under videos/ and list them
# under videos: (file, orientation, trial, fps, um_per_px; xenoloop track
# makes the tracks). Copy this folder to
# lab_data/cycle{cycle}/{organism}/ (layout: pipeline/protocol/imaging_plan.py).
"""


def write_lab_templates(plan: ImagingPlan, out_dir: Path) -> list[Path]:
    """Write ``out_dir/cycle{N}/{organism}/metadata.yaml`` (+ empty images/ and
    tracks/ folders) for every planned organism, a track header template and
    a README. Returns the written files."""
    out_dir = Path(out_dir)
    written = []
    for org in plan.organisms:
        d = out_dir / ORGANISM_DIR.format(cycle=plan.cycle, organism=org)
        (d / IMAGE_DIR).mkdir(parents=True, exist_ok=True)
        (d / TRACK_DIR).mkdir(parents=True, exist_ok=True)
        text = _HEADER.format(fmt=LAB_DATA_FORMAT, fps=plan.fps, cycle=plan.cycle, organism=org)
        text += yaml.safe_dump(plan.metadata(org), sort_keys=False, allow_unicode=True, width=100)
        written.append(write_text_atomic(d / METADATA_FILE, text))
    written.append(write_text_atomic(out_dir / "track_template.csv", ",".join(TRACK_COLUMNS) + "\n"))
    readme = (
        f"Lab-data templates for design {plan.design_id} (cycle {plan.cycle}).\n\n"
        f"Copy each folder cycle{plan.cycle}/<organism>/ to lab_data/cycle{plan.cycle}/<organism>/ and\n"
        "fill it in. Per organism:\n"
        f"  images/  {len(plan.orientations)} orientations x ({', '.join(plan.channels)}"
        f"{', composite' if plan.composite else ''}) PNG stills\n"
        f"  tracks/  {plan.runs_upright} upright + {plan.runs_inverted} inverted runs of "
        f"{plan.duration_s / 60:g} min at {plan.fps:g} fps, CSV columns {','.join(TRACK_COLUMNS)}\n"
        "  metadata.yaml  date, operator, um_per_px, body_axis_deg per track\n"
        "Image names: " + IMAGE_NAME + "\nTrack names: " + TRACK_NAME + "\n")
    written.append(write_text_atomic(out_dir / "README.txt", readme))
    return written
