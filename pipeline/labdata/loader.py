"""Strict, helpful loading of lab data (thesis S9; ``lab_data/README.md``).

Layout::

    lab_data/cycle{N}/{organism}/metadata.yaml
    lab_data/cycle{N}/{organism}/images/*.png|jpg|tif
    lab_data/cycle{N}/{organism}/tracks/*.csv
    lab_data/cycle{N}/{organism}/videos/*.mp4|avi|mov   (tracked into
        tracks/{stem}.tracked.csv by ``xenoloop track``; S9.1)

Every problem becomes a :class:`LabFileError` naming the file and the field.
A bad picture or track is dropped and listed (an entry the realizability
stage's template planned but whose file was never saved is reported as
"does not exist"); a bad ``metadata.yaml`` drops that organism; nothing stops the other organisms (docs/architecture.md: "one bad item
never stops the others").

Nothing is lost silently: a key ``metadata.yaml`` does not know (a typo
such as ``imagse:``) is an error naming the file, its line and the closest
known key (the keys are the realizability stage's template keys,
``pipeline/protocol/imaging_plan.py``, plus the few below that only the
reader uses); a file in ``images/`` or ``tracks/`` that no entry lists is a
warning naming it; a cycle folder that is missing or holds no organism
folder is an error (:func:`organism_folders`).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from pipeline.errors import InputError, reraised_as
from pipeline.io import InputFileError, closest_key, parse_yaml, read_text, yaml_key_lines
from pipeline.protocol.imaging_plan import (IMAGE_DIR, IMAGE_KEYS, METADATA_KEYS, TRACK_DIR, TRACK_KEYS, VIDEO_DIR,
                                            VIDEO_KEYS, VIDEO_OVERLAY_SUFFIX, VIDEO_SUFFIXES, VIDEO_TRACK_SUFFIX)

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".tif", ".tiff"}
#: a microscope frame is a few megapixels; beyond this it is not a picture
#: of one organism but a mistake (or a decompression bomb)
MAX_PIXELS = 40_000_000
MAX_IMAGE_BYTES = 400 * 1024 * 1024
#: brightest pixel must exceed this on the 0..255 scale (S9.1 threshold 10)
MIN_SIGNAL = 10.0
TRACK_ORIENTATIONS = ("upright", "inverted")
#: optional ``format`` key of metadata.yaml (the protocol stage's templates write it)
LAB_DATA_FORMAT = "xenoloop.lab_data/1"
#: keys of metadata.yaml: the template's (imaging_plan.py) plus the reader's own extras
TOP_KEYS = (*METADATA_KEYS, "contact_fraction")
IMAGE_ENTRY_KEYS = (*IMAGE_KEYS, "mirrored")
TRACK_ENTRY_KEYS = (*TRACK_KEYS, "um_per_px")
VIDEO_ENTRY_KEYS = VIDEO_KEYS


class LabFileError(InputError):
    """A lab file that cannot be used; the message names file and field."""

    noun = ""


@dataclass
class LabImage:
    """One fluorescence picture: RGB float32 in [0, 1] (R = TRITC cardiac,
    G = FITC epidermis, B = whatever the composite carried)."""

    name: str
    path: str
    orientation: str
    rgb: np.ndarray = field(repr=False)
    um_per_px: float | None
    mirrored: bool = False           # the microscope flipped it; ``rgb`` is flipped back


@dataclass
class Track:
    """One x-y track, positions in um, time in s (S9.1: 30 fps video)."""

    name: str
    path: str
    orientation: str                 # upright | inverted
    t: np.ndarray = field(repr=False)
    x_um: np.ndarray = field(repr=False)
    y_um: np.ndarray = field(repr=False)
    fps: float
    trial: int | None = None
    body_axis_deg: float = 0.0       # direction of the design's +x axis in track coordinates


@dataclass
class Organism:
    name: str
    path: str
    design_id: str
    date: str = ""
    notes: str = ""
    um_per_px: float | None = None
    contact_fraction: float | None = None
    images: list[LabImage] = field(default_factory=list)
    tracks: list[Track] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)   # e.g. files no entry lists


@dataclass
class LabData:
    """Everything of one cycle that could be read, and what could not."""

    root: str
    organisms: list[Organism] = field(default_factory=list)
    errors: list[LabFileError] = field(default_factory=list)


# -- pictures ------------------------------------------------------------
def _raw_pixels(path: Path) -> np.ndarray:
    """Decode a picture to an array (H, W) or (H, W, C), channels RGB."""
    from PIL import Image

    if not path.exists():
        raise LabFileError(path, "file", "does not exist")
    nbytes = path.stat().st_size
    if nbytes == 0:
        raise LabFileError(path, "file", "is empty (0 bytes)")
    if nbytes > MAX_IMAGE_BYTES:
        raise LabFileError(path, "file", f"is absurdly large ({nbytes / 2**20:.0f} MiB > "
                                         f"{MAX_IMAGE_BYTES / 2**20:.0f} MiB)")
    if path.suffix.lower() not in IMAGE_SUFFIXES:
        raise LabFileError(path, "file", f"unsupported picture type {path.suffix!r} "
                                         f"(use {', '.join(sorted(IMAGE_SUFFIXES))})")
    try:
        with Image.open(path) as im:
            w, h = im.size                       # header only, nothing decoded yet
    except Exception as exc:  # PIL raises many types for broken files
        raise LabFileError(path, "file", f"is not a readable picture (corrupt?): {exc}") from None
    if w * h > MAX_PIXELS:
        raise LabFileError(path, "size", f"{w}x{h} = {w * h / 1e6:.0f} Mpx is absurdly large "
                                         f"(limit {MAX_PIXELS / 1e6:.0f} Mpx)")
    if w < 8 or h < 8:
        raise LabFileError(path, "size", f"{w}x{h} px is too small to hold an organism")
    import cv2

    arr = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if arr is None:
        try:  # some TIFF flavours: fall back to PIL
            with Image.open(path) as im:
                arr = np.asarray(im)
        except Exception as exc:
            raise LabFileError(path, "file", f"could not be decoded (corrupt?): {exc}") from None
    else:
        if arr.ndim == 3 and arr.shape[2] >= 3:
            arr = arr[..., [2, 1, 0] + list(range(3, arr.shape[2]))]  # BGR(A) -> RGB(A)
    if arr.ndim == 3 and arr.shape[2] == 4:
        arr = arr[..., :3]
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[..., 0]
    if arr.size == 0:
        raise LabFileError(path, "file", "decoded to an empty array")
    return arr


def _to_unit(arr: np.ndarray, path: Path) -> np.ndarray:
    if arr.dtype == np.uint8:
        return arr.astype(np.float32) / 255.0
    if arr.dtype == np.uint16:
        return arr.astype(np.float32) / 65535.0
    if np.issubdtype(arr.dtype, np.integer):
        m = float(np.iinfo(arr.dtype).max)
        return arr.astype(np.float32) / m
    a = arr.astype(np.float32)
    if not np.all(np.isfinite(a)):
        raise LabFileError(path, "pixels", "contain NaN or infinite values")
    m = float(a.max())
    return a / m if m > 1.0 else a


def _is_single_channel(arr: np.ndarray) -> bool:
    if arr.ndim == 2:
        return True
    c = arr[..., :3].astype(np.float64)
    return bool(np.allclose(c[..., 0], c[..., 1]) and np.allclose(c[..., 1], c[..., 2]))


def _check_signal(unit: np.ndarray, path: Path) -> None:
    peak = float(unit.max()) * 255.0
    if peak <= MIN_SIGNAL:
        raise LabFileError(path, "pixels", f"all black: brightest value {peak:.1f}/255 is not above "
                                           f"the organism threshold {MIN_SIGNAL:.0f}/255")


def read_image(path: str | os.PathLike, channels: str = "composite", *,
               fitc: str | os.PathLike | None = None, tritc: str | os.PathLike | None = None
               ) -> np.ndarray:
    """Read a composite (``channels="composite"``: R = TRITC, G = FITC) or
    two single-channel files (``"fitc+tritc"``) into an (H, W, 3) float32
    RGB in [0, 1]. 8- or 16-bit PNG/JPEG/TIFF."""
    if channels == "composite":
        p = Path(path)
        arr = _raw_pixels(p)
        _check_signal(_to_unit(arr, p), p)   # all black first: a black frame is also "grey"
        if _is_single_channel(arr):
            raise LabFileError(p, "channels", "is a single-channel (grey) picture where a two-channel "
                                              "composite (green FITC epidermis + red TRITC cardiac) was "
                                              "expected; give channels: fitc+tritc with two files instead")
        unit = _to_unit(arr, p)[..., :3]
        _check_signal(unit, p)
        return unit
    if channels == "fitc+tritc":
        if fitc is None or tritc is None:
            raise LabFileError(path, "channels", "fitc+tritc needs both 'fitc' and 'tritc' files")
        planes = []
        for name, q in (("fitc", Path(fitc)), ("tritc", Path(tritc))):
            arr = _raw_pixels(q)
            unit = _to_unit(arr, q)
            plane = unit if unit.ndim == 2 else unit[..., :3].max(axis=2)
            _check_signal(plane, q)
            planes.append(plane)
        g, r = planes
        if g.shape != r.shape:
            raise LabFileError(tritc, "size", f"{r.shape[1]}x{r.shape[0]} px does not match the FITC "
                                              f"picture {fitc} ({g.shape[1]}x{g.shape[0]} px)")
        return np.stack([r, g, np.zeros_like(g)], -1).astype(np.float32)
    raise LabFileError(path, "channels", f"must be 'composite' or 'fitc+tritc', not {channels!r}")


# -- tracks --------------------------------------------------------------
#: cell values meaning "no position in this frame" (Ethovision writes "-")
_MISSING = {"", "-", "nan", "na", "n/a"}

def _num(v: str, path: Path, col: str, line: int) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        raise LabFileError(path, f"column {col} (line {line})", f"{v!r} is not a number") from None


def read_track(path: str | os.PathLike, *, um_per_px: float | None = None,
               units: str | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t_s, x_um, y_um) from a track CSV with columns ``t_s`` and either
    ``x_um, y_um`` or ``x_px, y_px`` (then ``um_per_px`` is required).
    Rows whose x or y is blank, ``-`` or ``nan`` (tracking lost) are dropped;
    time must be strictly increasing. Comma, semicolon or tab separated."""
    p = Path(path)
    if not p.exists():
        raise LabFileError(p, "file", "does not exist")
    if p.stat().st_size == 0:
        raise LabFileError(p, "file", "is empty (0 bytes)")
    with reraised_as(LabFileError):
        text = read_text(p)   # not UTF-8 (a spreadsheet's Latin-1 export): named, with the line
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    # comma by default; semicolon or tab exports (spreadsheets, Ethovision) too
    delim = max((",", ";", "\t"), key=lambda d: lines[0].count(d)) if lines else ","
    rows = list(csv.reader(lines, delimiter=delim))
    if not rows:
        raise LabFileError(p, "file", "has no header line")
    header = [h.strip() for h in rows[0]]
    if "t_s" not in header:
        raise LabFileError(p, "columns", f"missing column 't_s' (time in s); found {header}")
    if {"x_um", "y_um"} <= set(header) and units != "px":
        xc, yc, scale = "x_um", "y_um", 1.0
    elif {"x_px", "y_px"} <= set(header):
        if not um_per_px or um_per_px <= 0:
            raise LabFileError(p, "um_per_px", "positions are in pixels (x_px, y_px) but no positive "
                                               "um_per_px is given in metadata.yaml")
        xc, yc, scale = "x_px", "y_px", float(um_per_px)
    else:
        raise LabFileError(p, "columns", f"needs x_um,y_um or x_px,y_px; found {header}")
    it, ix, iy = header.index("t_s"), header.index(xc), header.index(yc)
    t, x, y = [], [], []
    for n, r in enumerate(rows[1:], start=2):
        if len(r) <= max(it, ix, iy):
            raise LabFileError(p, f"line {n}", f"has {len(r)} fields, expected {len(header)}")
        if r[ix].strip().lower() in _MISSING or r[iy].strip().lower() in _MISSING:
            continue  # tracking lost for this frame
        tv = _num(r[it], p, "t_s", n)
        xv, yv = _num(r[ix], p, xc, n), _num(r[iy], p, yc, n)
        if not all(math.isfinite(v) for v in (tv, xv, yv)):
            continue
        t.append(tv), x.append(xv), y.append(yv)
    if len(t) < 2:
        raise LabFileError(p, "rows", f"only {len(t)} usable rows; a track needs at least 2")
    ta = np.asarray(t)
    bad = np.nonzero(np.diff(ta) <= 0)[0]
    if len(bad):
        i = int(bad[0])
        raise LabFileError(p, "t_s", f"time is not strictly increasing: {ta[i]:g} s then {ta[i + 1]:g} s "
                                     f"(data row {i + 2})")
    return ta, np.asarray(x) * scale, np.asarray(y) * scale


# -- metadata ------------------------------------------------------------
def _pos_float(v: Any, path: Path, fieldname: str) -> float | None:
    if v is None:
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise LabFileError(path, fieldname, f"{v!r} is not a number") from None
    if not (f > 0 and math.isfinite(f)):
        raise LabFileError(path, fieldname, f"must be a positive number, got {v!r}")
    return f


def unknown_keys(entry: dict, known: Iterable[str], path: Path, lines: dict[tuple, int],
                 where: tuple = (), consequence: str = "the organism was skipped") -> list[LabFileError]:
    """One error per key of ``entry`` that is not in ``known``, naming the
    file, the key's line and the closest known key."""
    known = tuple(known)
    errs = []
    for k in entry:
        if k in known:
            continue
        line = lines.get(where + (str(k),))
        near = closest_key(str(k), known)
        hint = f"closest known key: {near!r}" if near else f"known keys: {', '.join(known)}"
        prefix = "".join(f"[{w}]" if isinstance(w, int) else (f".{w}" if i else str(w))
                         for i, w in enumerate(where))
        errs.append(LabFileError(path, f"line {line}" if line else "key",
                                 f"unknown key {(prefix + '.' if prefix else '') + str(k)!r} ({hint}); "
                                 + consequence))
    return errs


def video_track_path(folder: str | os.PathLike, video: str | os.PathLike) -> Path:
    """Where the track of ``video`` (a ``videos:`` entry's file) is written:
    ``{organism}/tracks/{stem}.tracked.csv`` (S9.1)."""
    return Path(folder) / TRACK_DIR / (Path(str(video)).stem + VIDEO_TRACK_SUFFIX)


def video_entries(folder: str | os.PathLike) -> list[dict]:
    """The well-formed ``videos:`` entries of an organism's metadata.yaml as
    ``{"video": path, "track": path, "fps": float | None, "roi": "x,y,w,h" | None}``
    (sorted by file), for the workflow's tracking jobs. Anything malformed
    is left out here; :func:`load_organism` reports it by name."""
    folder = Path(folder)
    try:
        meta = parse_yaml(read_text(folder / "metadata.yaml"), folder / "metadata.yaml")
    except (InputFileError, OSError):
        return []
    out = []
    entries = meta.get("videos") if isinstance(meta, dict) else None
    for e in entries if isinstance(entries, list) else []:
        if not isinstance(e, dict) or not e.get("file") or Path(str(e["file"])).suffix.lower() not in VIDEO_SUFFIXES:
            continue
        fps = e.get("fps")
        roi = e.get("roi")
        out.append({"video": str(folder / str(e["file"])), "track": str(video_track_path(folder, e["file"])),
                    "fps": float(fps) if isinstance(fps, (int, float)) and fps > 0 else None,
                    "roi": ",".join(str(v) for v in roi) if isinstance(roi, list) and len(roi) == 4 else None})
    return sorted(out, key=lambda d: d["video"])


def _listed_files(folder: Path, meta: dict) -> set[Path]:
    out = set()
    for key, names in (("images", ("file", "fitc", "tritc")), ("tracks", ("file",)), ("videos", ("file",))):
        for entry in meta.get(key) or []:
            if isinstance(entry, dict):
                out |= {(folder / str(entry[n])).resolve() for n in names if entry.get(n)}
    for entry in meta.get("videos") or []:   # what the tracker made of a listed video
        if isinstance(entry, dict) and entry.get("file"):
            track = video_track_path(folder, entry["file"])
            out |= {track.resolve(), track.with_name(track.name[: -len(VIDEO_TRACK_SUFFIX)]
                                                     + VIDEO_OVERLAY_SUFFIX).resolve()}
    return out


def unlisted_files(folder: Path, meta: dict) -> list[str]:
    """Files in the organism's ``images/``, ``tracks/`` and ``videos/`` that no entry of
    its ``metadata.yaml`` lists (they are not scored), as paths relative to
    the folder, sorted."""
    listed = _listed_files(folder, meta)
    out = []
    for sub in (IMAGE_DIR, TRACK_DIR, VIDEO_DIR):
        d = folder / sub
        if not d.is_dir():
            continue
        for f in sorted(d.rglob("*")):
            if f.is_file() and not f.name.startswith(".") and f.resolve() not in listed:
                out.append(str(f.relative_to(folder)))
    return out


def load_organism(folder: str | os.PathLike, known_designs: Iterable[str] | None = None
                  ) -> tuple[Organism | None, list[LabFileError]]:
    """Read one organism folder; returns (organism or None, errors)."""
    folder = Path(folder)
    meta_path = folder / "metadata.yaml"
    errors: list[LabFileError] = []
    if not meta_path.exists():
        return None, [LabFileError(meta_path, "file", "does not exist (every organism folder needs one)")]
    try:
        text = read_text(meta_path)
        meta = parse_yaml(text, meta_path)
    except InputFileError as exc:
        return None, [LabFileError(meta_path, exc.where, exc.problem)]
    if not isinstance(meta, dict):
        return None, [LabFileError(meta_path, "yaml", "must be a mapping of keys to values")]
    lines = yaml_key_lines(text)
    unknown = unknown_keys(meta, TOP_KEYS, meta_path, lines)
    if unknown:   # a misspelt top-level key would silently lose its pictures or tracks
        return None, unknown
    try:
        fmt = meta.get("format")
        if fmt is not None and fmt != LAB_DATA_FORMAT:
            raise LabFileError(meta_path, "format", f"{fmt!r} is not {LAB_DATA_FORMAT!r}")
        design_id = meta.get("design_id")
        if not design_id or not isinstance(design_id, (str, int)):
            raise LabFileError(meta_path, "design_id", "missing: name the design this organism embodies")
        design_id = str(design_id)
        known = set(known_designs) if known_designs is not None else None
        if known is not None and design_id not in known:
            raise LabFileError(meta_path, "design_id", f"unknown design {design_id!r}; known designs: "
                                                       f"{', '.join(sorted(known)) or '(none)'}")
        default_scale = _pos_float(meta.get("um_per_px"), meta_path, "um_per_px")
        cf = meta.get("contact_fraction")
        if cf is not None:
            cf = float(cf)
            if not 0.0 <= cf <= 1.0:
                raise LabFileError(meta_path, "contact_fraction", f"must be within 0..1, got {cf}")
        for key in ("images", "tracks", "videos"):
            if meta.get(key) is not None and not isinstance(meta[key], list):
                raise LabFileError(meta_path, key, "must be a list of entries")
    except LabFileError as exc:
        return None, [exc]
    org = Organism(name=folder.name, path=str(folder), design_id=design_id,
                   date=str(meta.get("date", "") or ""), notes=str(meta.get("notes", "") or ""),
                   um_per_px=default_scale, contact_fraction=cf)
    for i, entry in enumerate(meta.get("images") or []):
        where = f"images[{i}]"
        try:
            if not isinstance(entry, dict):
                raise LabFileError(meta_path, where, "must be a mapping with at least 'file' or 'fitc'/'tritc'")
            bad = unknown_keys(entry, IMAGE_ENTRY_KEYS, meta_path, lines, ("images", i),
                               "this picture was not read")
            if bad:
                errors.extend(bad)
                continue
            channels = str(entry.get("channels", "composite"))
            scale = _pos_float(entry.get("um_per_px"), meta_path, f"{where}.um_per_px") or default_scale
            if channels == "fitc+tritc" and entry.get("file") and not all(
                    entry.get(k) and (folder / str(entry[k])).exists() for k in ("fitc", "tritc")) \
                    and (folder / str(entry["file"])).exists():
                channels = "composite"   # only the ImageJ composite was saved: use it
            if channels == "fitc+tritc":
                if not entry.get("fitc") or not entry.get("tritc"):
                    raise LabFileError(meta_path, where, "channels fitc+tritc needs 'fitc' and 'tritc' files")
                fitc, tritc = folder / str(entry["fitc"]), folder / str(entry["tritc"])
                name = str(entry.get("file") or Path(str(entry["fitc"])).name)
                rgb = read_image(fitc, "fitc+tritc", fitc=fitc, tritc=tritc)
                path = str(fitc)
            else:
                if not entry.get("file"):
                    raise LabFileError(meta_path, f"{where}.file", "missing")
                p = folder / str(entry["file"])
                rgb = read_image(p, channels)
                name, path = Path(str(entry["file"])).name, str(p)
            mirrored = entry.get("mirrored", False)
            if not isinstance(mirrored, bool):
                raise LabFileError(meta_path, f"{where}.mirrored", f"must be true or false, got {mirrored!r}")
            if mirrored:   # undo the microscope's flip: exactly the unflipped picture (S9.1 scoring)
                rgb = np.ascontiguousarray(rgb[:, ::-1])
            org.images.append(LabImage(name=name, path=path, orientation=str(entry.get("orientation", "")),
                                       rgb=rgb, um_per_px=scale, mirrored=mirrored))
        except LabFileError as exc:
            errors.append(exc)
    for i, entry in enumerate(meta.get("tracks") or []):
        where = f"tracks[{i}]"
        try:
            if isinstance(entry, dict):
                bad = unknown_keys(entry, TRACK_ENTRY_KEYS, meta_path, lines, ("tracks", i),
                                   "this track was not read")
                if bad:
                    errors.extend(bad)
                    continue
            if not isinstance(entry, dict) or not entry.get("file"):
                raise LabFileError(meta_path, f"{where}.file", "missing")
            orient = str(entry.get("orientation", ""))
            if orient not in TRACK_ORIENTATIONS:
                raise LabFileError(meta_path, f"{where}.orientation",
                                   f"must be upright or inverted, got {orient!r}")
            fps = _pos_float(entry.get("fps"), meta_path, f"{where}.fps")
            units = entry.get("units")
            if units not in (None, "um", "px"):
                raise LabFileError(meta_path, f"{where}.units", f"must be um or px, got {units!r}")
            scale = _pos_float(entry.get("um_per_px"), meta_path, f"{where}.um_per_px") or default_scale
            p = folder / str(entry["file"])
            t, x, y = read_track(p, um_per_px=scale, units=units)
            if fps is None:
                fps = float(1.0 / np.median(np.diff(t)))
            trial = entry.get("trial")
            org.tracks.append(Track(name=Path(str(entry["file"])).name, path=str(p), orientation=orient,
                                    t=t, x_um=x, y_um=y, fps=float(fps),
                                    trial=int(trial) if trial is not None else None,
                                    body_axis_deg=float(entry.get("body_axis_deg", 0.0) or 0.0)))
        except LabFileError as exc:
            errors.append(exc)
        except (TypeError, ValueError) as exc:
            errors.append(LabFileError(meta_path, where, str(exc)))
    _load_videos(folder, meta, meta_path, lines, default_scale, org, errors)
    for name in unlisted_files(folder, meta):
        msg = f"{folder / name}: not listed in {meta_path.name} (not scored); add an entry for it or remove it"
        org.warnings.append(msg)
    return org, errors


def _load_videos(folder: Path, meta: dict, meta_path: Path, lines: dict, default_scale: float | None,
                 org: Organism, errors: list[LabFileError]) -> None:
    """The tracks made from the organism's videos (S9.1; ``xenoloop track``):
    one :class:`Track` per ``videos:`` entry, read from
    ``tracks/{stem}.tracked.csv``. A video that is missing, was not tracked
    yet, or could not be tracked is an error naming it."""
    from pipeline.tracking.output import read_error

    listed_tracks = {(folder / str(e["file"])).resolve() for e in meta.get("tracks") or []
                     if isinstance(e, dict) and e.get("file")}
    stems: dict[str, str] = {}
    for i, entry in enumerate(meta.get("videos") or []):
        where = f"videos[{i}]"
        try:
            if not isinstance(entry, dict):
                raise LabFileError(meta_path, where, "must be a mapping with at least 'file' and 'orientation'")
            bad = unknown_keys(entry, VIDEO_ENTRY_KEYS, meta_path, lines, ("videos", i), "this video was not read")
            if bad:
                errors.extend(bad)
                continue
            if not entry.get("file"):
                raise LabFileError(meta_path, f"{where}.file", "missing")
            video = folder / str(entry["file"])
            if video.suffix.lower() not in VIDEO_SUFFIXES:
                raise LabFileError(meta_path, f"{where}.file", f"{video.name}: unsupported video type "
                                                               f"(use {', '.join(VIDEO_SUFFIXES)})")
            orient = str(entry.get("orientation", ""))
            if orient not in TRACK_ORIENTATIONS:
                raise LabFileError(meta_path, f"{where}.orientation", f"must be upright or inverted, got {orient!r}")
            if video.stem in stems:
                raise LabFileError(meta_path, f"{where}.file", f"{video.name} and {stems[video.stem]} would both be "
                                                               f"tracked into {video.stem}{VIDEO_TRACK_SUFFIX}; rename one")
            stems[video.stem] = video.name
            fps = _pos_float(entry.get("fps"), meta_path, f"{where}.fps")
            scale = _pos_float(entry.get("um_per_px"), meta_path, f"{where}.um_per_px") or default_scale
            roi = entry.get("roi")
            if roi is not None and not (isinstance(roi, list) and len(roi) == 4
                                        and all(isinstance(v, (int, float)) for v in roi)):
                raise LabFileError(meta_path, f"{where}.roi", f"must be [x, y, w, h] in pixels, got {roi!r}")
            if not video.exists():
                raise LabFileError(video, "file", "does not exist")
            track = video_track_path(folder, entry["file"])
            if track.resolve() in listed_tracks:
                raise LabFileError(meta_path, f"{where}.file", f"its track {track.name} is also listed under "
                                                               "tracks: (it would count twice)")
            if not track.exists():
                raise LabFileError(video, "track", f"not tracked yet: run `xenoloop track {video} --out "
                                                   f"{track.parent}` (the workflow's track_video rule does it)")
            recorded = read_error(track)
            if recorded is not None:
                raise LabFileError(video, recorded[0], recorded[1])
            t, x, y = read_track(track, um_per_px=scale, units="px" if scale else None)
            if fps is None:
                fps = float(1.0 / np.median(np.diff(t)))
            trial = entry.get("trial")
            org.tracks.append(Track(name=video.name, path=str(track), orientation=orient, t=t, x_um=x, y_um=y,
                                    fps=float(fps), trial=int(trial) if trial is not None else None,
                                    body_axis_deg=float(entry.get("body_axis_deg", 0.0) or 0.0)))
        except LabFileError as exc:
            errors.append(exc)
        except (TypeError, ValueError) as exc:
            errors.append(LabFileError(meta_path, where, str(exc)))


def organism_folders(root: str | os.PathLike) -> list[Path]:
    """The organism folders of a cycle folder (sorted; names starting with
    ``.`` or ``_`` are skipped). A folder that does not exist, or holds no
    organism folder, is a :class:`LabFileError`: scoring nothing would
    write an empty ``constraints.yaml`` as if the lab had found nothing."""
    root = Path(root)
    if not root.exists():
        raise LabFileError(root, "folder", "does not exist (lab data for this cycle goes here; "
                                           "layout: lab_data/README.md)")
    if not root.is_dir():
        raise LabFileError(root, "folder", "is a file, not a lab cycle folder")
    found = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith((".", "_")))
    if not found:
        raise LabFileError(root, "folder", "holds no organism folder ({organism}/metadata.yaml; "
                                           "layout: lab_data/README.md)")
    return found


def load_cycle(root: str | os.PathLike, known_designs: Iterable[str] | None = None) -> LabData:
    """Read every organism folder under ``lab_data/cycle{N}`` (sorted by
    name, so reports are deterministic)."""
    root = Path(root)
    data = LabData(root=str(root))
    try:
        folders = organism_folders(root)
    except LabFileError as exc:
        data.errors.append(exc)
        return data
    known = list(known_designs) if known_designs is not None else None
    for folder in folders:
        org, errs = load_organism(folder, known)
        data.errors.extend(errs)
        if org is not None:
            data.organisms.append(org)
    return data
