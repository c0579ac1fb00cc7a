"""Which candidates the viewer can show, and what the filters said about them
(thesis Fig. 7.1 / S1: generator -> robustness filter S7.1 -> build filter
S7.2, Fig. S4 -> transferability filter S9).

:func:`build_catalog` takes results directories and/or design files and
returns a :class:`Catalog`: one :class:`Candidate` per design with its cycle,
run, robustness rank, build-filter verdicts B1-B3 with reasons, whether it
was selected for build, its trajectory files and any lab scores.

Everything is read defensively: a design file that cannot be read becomes a
candidate with ``error`` set (shown in the list) and the others are kept; a
table with missing or unexpected columns contributes what it can and its
problems are listed in :attr:`Catalog.problems`.

Results layout searched (docs/architecture.md)::

    results/cycle{N}/generator/run{seed}/champion.design.json
    results/cycle{N}/champions/designs/*.design.json
    results/cycle{N}/robustness/robustness.csv       id, run, mean, median, std, rank
    results/cycle{N}/build_filter/build_filter.csv   id, run, rank, B1, B2, B3, reason, rotation, selected
    results/cycle{N}/build_filter/selected/*.design.json   (a fallback copy records extra.build.forced)
    results/cycle{N}/protocols/{id}/protocol.pdf
    results/cycle{N}/transfer/structure.csv          design, organism, structural_error_um, ...
    results/cycle{N}/transfer/behaviour.csv          design, organism, orientation, track, ...
    *.trajectory.npz beside a design file, or in results/cycle{N}/viewer/trajectories/

A directory without ``cycle*`` sub-directories is scanned for ``*.design.json``
files (e.g. ``examples/designs``).
"""

from __future__ import annotations

import csv
import io
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

from pipeline.design import Design, DesignError, load_design
from pipeline.errors import InputError
from pipeline.filters.build_record import build_record

VERDICTS = ("B1", "B2", "B3")
_CYCLE_RE = re.compile(r"^cycle(\d+)$")
_RUN_RE = re.compile(r"run[_-]?0*(\d+)", re.I)


class CatalogError(InputError):
    """No candidates can be found: missing or empty results directory."""


@dataclass
class Candidate:
    """One design the viewer can show, with what the filters said about it."""

    key: str                       # unique in the catalog: "c{cycle}/{id}" or the file path
    id: str
    path: Path | None
    cycle: int | None = None
    run: int | None = None
    design: Design | None = None
    error: str | None = None       # the design could not be loaded
    robustness_rank: int | None = None
    robustness_median: float | None = None
    robustness_mean: float | None = None
    build_rank: int | None = None
    verdicts: dict[str, str | None] = field(default_factory=lambda: {b: None for b in VERDICTS})
    reasons: dict[str, str] = field(default_factory=dict)   # "B1" -> reason; "" -> unattributed
    rotation: str | None = None     # B1 build orientation as written by the build filter
    selected: bool = False          # passed on to the realizability stage (S7.2 -> S8), fallback included
    fallback: bool = False          # ... although it fails B1-B3 (build_filter ``fallback: top``)
    forced: list[str] = field(default_factory=list)   # the conditionals a fallback selection fails
    selected_path: Path | None = None
    protocol_path: Path | None = None   # results/cycle{N}/protocols/{id}/protocol.pdf, once written
    trajectories: dict[str, Path] = field(default_factory=dict)   # label -> npz
    structure: list[dict] = field(default_factory=list)           # rows of structure.csv
    behaviour: list[dict] = field(default_factory=list)           # rows of behaviour.csv
    lab_tracks: list["LabTrack"] = field(default_factory=list)
    silico_runs: list["SilicoTrace"] = field(default_factory=list)   # transfer check (S9.1)

    @property
    def ok(self) -> bool:
        return self.design is not None

    @property
    def passes_build_filter(self) -> bool | None:
        v = [self.verdicts.get(b) for b in VERDICTS]
        if any(x is None for x in v):
            return None
        return all(x == "pass" for x in v)

    @property
    def rank(self) -> int | None:
        return self.robustness_rank if self.robustness_rank is not None else self.build_rank

    def verdict_text(self) -> str:
        """"B1 pass, B2 fail, B3 -"."""
        return ", ".join(f"{b} {self.verdicts.get(b) or '-'}" for b in VERDICTS)

    def verdict_summary(self) -> str:
        """The build filter's verdict in words (S7.2): "passes B1-B3",
        "fails B2, B3", "fails B1; B3 not judged", or "" when not judged."""
        failed = [b for b in VERDICTS if self.verdicts.get(b) == "fail"]
        unjudged = [b for b in VERDICTS if self.verdicts.get(b) is None]
        if len(unjudged) == len(VERDICTS):
            return ""
        text = f"fails {', '.join(failed)}" if failed else ("passes B1-B3" if not unjudged else "passes")
        if unjudged:
            text += f"; {', '.join(unjudged)} not judged"
        return text

    def selection_text(self) -> str:
        """What became of the design after the build filter (S7.2 -> S8):
        "selected for build", "sent to the lab as fallback (fails B3)", or ""."""
        if not self.selected:
            return ""
        if self.fallback:
            why = ", ".join(self.forced or [b for b in VERDICTS if self.verdicts.get(b) == "fail"])
            return "sent to the lab as fallback" + (f" (fails {why})" if why else "")
        return "selected for build"

    def label(self) -> str:
        """One readable line for the candidate list, most telling first:
        "★ c1-r007 · passes B1-B3 · selected for build · run 7 · robustness #3 · cycle 1"."""
        head = ("★ " if self.selected else "") + self.id
        bits = [head]
        if self.error:
            bits.append("unreadable file")
        else:
            bits += [t for t in (self.verdict_summary(), self.selection_text()) if t]
        if self.run is not None:
            bits.append(f"run {self.run}")
        if self.robustness_rank is not None:
            bits.append(f"robustness #{self.robustness_rank}")
        elif self.build_rank is not None:
            bits.append(f"rank {self.build_rank}")
        if self.cycle is not None:
            bits.append(f"cycle {self.cycle}")
        return " · ".join(bits)

    def matches(self, text: str = "", show: str = "all") -> bool:
        """Filter used by the candidate list: substring + status filter
        (all | selected | passes | fails | unreadable | has trajectory | lab data)."""
        t = text.strip().lower()
        if t and t not in self.label().lower() and t not in (self.error or "").lower():
            return False
        if show == "selected":
            return self.selected
        if show == "passes B1-B3":
            return self.passes_build_filter is True
        if show == "fails B1-B3":
            return self.passes_build_filter is False
        if show == "unreadable":
            return self.error is not None
        if show == "has trajectory":
            return bool(self.trajectories)
        if show == "lab data":
            return bool(self.structure or self.behaviour or self.lab_tracks or self.silico_runs)
        return True


@dataclass
class LabTrack:
    """An organism's x-y track from the lab (S9.1), in micrometres."""

    organism: str
    orientation: str
    t: "object"          # ndarray (T,)
    xy_um: "object"      # ndarray (T, 2)
    source: str


@dataclass
class SilicoTrace:
    """One noisy run of the transfer check (S9.1): centre-of-mass x-y from the
    end of settling, in metres of the simulation."""

    run: int
    orientation: str
    xy_m: "object"      # ndarray (T, 2)
    displacement_um: float | None = None
    um_per_m: float | None = None   # the transfer stage's in-vivo scale of a simulated metre


def read_silico(path: Path, problems: list[str]) -> list[SilicoTrace]:
    """Noisy runs from the transfer stage's ``silico/{design}.json``
    (``um_per_m`` and ``runs[].xy_um``); [] with a problem noted if unusable."""
    import numpy as np

    from pipeline.io import load_json

    try:
        d = load_json(path)
        scale = float(d.get("um_per_m") or 0)
        if scale <= 0:
            raise ValueError("field 'um_per_m' missing or not positive")
        out = []
        for i, r in enumerate(d.get("runs") or []):
            xy = np.asarray(r["xy_um"], float).reshape(-1, 2) / scale
            out.append(SilicoTrace(run=int(r.get("run", i)), orientation=str(r.get("orientation", "upright")),
                                   xy_m=xy, displacement_um=_float(str(r.get("displacement_um"))),
                                   um_per_m=scale))
        return out
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        problems.append(f"{path}: cannot read transfer-check runs: {exc}")
        return []


@dataclass
class Catalog:
    candidates: list[Candidate]
    problems: list[str] = field(default_factory=list)
    roots: list[Path] = field(default_factory=list)

    def by_key(self, key: str) -> Candidate:
        for c in self.candidates:
            if c.key == key:
                return c
        raise KeyError(key)

    def filtered(self, text: str = "", show: str = "all") -> list[Candidate]:
        return [c for c in self.candidates if c.matches(text, show)]


# --------------------------------------------------------------------------
# tables
# --------------------------------------------------------------------------
def read_table(path: Path, problems: list[str]) -> list[dict[str, str]]:
    """Rows of a CSV with lower-cased, stripped headers; [] (and a problem
    noted) when unreadable. Never raises."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        problems.append(f"{path}: cannot read: {exc}")
        return []
    if not text.strip():
        problems.append(f"{path}: file is empty")
        return []
    try:
        reader = csv.DictReader(io.StringIO(text))
        if not reader.fieldnames:
            problems.append(f"{path}: no header row")
            return []
        rows = []
        for row in reader:
            rows.append({(k or "").strip().lower(): (v or "").strip() if isinstance(v, str) else ""
                         for k, v in row.items() if k is not None})
        return rows
    except csv.Error as exc:
        problems.append(f"{path}: not a valid CSV: {exc}")
        return []


def _first(row: dict[str, str], *names: str) -> str | None:
    for n in names:
        v = row.get(n)
        if v not in (None, ""):
            return v
    return None


def _int(v: str | None) -> int | None:
    if v is None:
        return None
    try:
        f = float(v)
    except ValueError:
        m = _RUN_RE.search(v) or re.search(r"-?\d+", v)
        return int(m.group(1) if m and m.groups() else m.group(0)) if m else None
    return int(f) if f == int(f) else None


def _float(v: str | None) -> float | None:
    try:
        return None if v is None else float(v)
    except ValueError:
        return None


def _verdict(v: str | None) -> str | None:
    """Normalise a B-column cell: pass / fail / None."""
    if v is None:
        return None
    s = v.strip().lower()
    if s in ("pass", "passed", "ok", "true", "1", "yes", "y", "p", "✓"):
        return "pass"
    if s in ("fail", "failed", "false", "0", "no", "n", "f", "x", "✗"):
        return "fail"
    if s.startswith("fail"):
        return "fail"
    if s.startswith("pass"):
        return "pass"
    return None


def _truthy(v: str | None) -> bool:
    return (v or "").strip().lower() in ("1", "true", "yes", "y", "selected", "x", "✓")


def _selection(v: str) -> str | None:
    """A ``selected`` cell of build_filter.csv: "yes" (passes B1-B3 and was
    chosen), "fallback" (passed on by ``fallback: top`` although it fails,
    S7.2) or None (not passed on)."""
    s = v.strip().lower()
    if s.startswith("fallback") or s in ("forced", "top"):
        return "fallback"
    return "yes" if _truthy(s) else None


def _forced_by(design: Design | None) -> list[str]:
    """The conditionals a fallback selection fails, as the build filter
    records them in the selected copy (``extra.build.forced``)."""
    try:
        record = build_record(design) if design is not None else None
    except DesignError:
        return []
    return list(record.forced) if record is not None else []


def _row_id(row: dict[str, str]) -> str | None:
    return _first(row, "id", "design_id", "design", "name")


# --------------------------------------------------------------------------
# discovery
# --------------------------------------------------------------------------
def _cycle_of(path: Path) -> int | None:
    for part in reversed(path.parts):
        m = _CYCLE_RE.match(part)
        if m:
            return int(m.group(1))
    return None


def _design_files(cycle_dir: Path) -> list[tuple[int, Path]]:
    """(preference, path) of design files in one cycle directory. Lower
    preference wins when the same id appears twice: champions as evolved
    come before the re-oriented selected copies."""
    out: list[tuple[int, Path]] = []
    pats = [(0, "champions/designs/*.design.json"), (1, "generator/run*/champion.design.json"),
            (2, "build_filter/selected/*.design.json")]
    seen: set[Path] = set()
    for pref, pat in pats:
        for p in sorted(cycle_dir.glob(pat)):
            out.append((pref, p))
            seen.add(p.resolve())
    if not out:  # an ad-hoc cycle dir: any design file
        for p in sorted(cycle_dir.rglob("*.design.json")):
            if p.resolve() not in seen:
                out.append((3, p))
    return out


def _load_candidate(path: Path, cycle: int | None, key_prefix: str | None) -> Candidate:
    run = None
    m = _RUN_RE.search(path.parent.name) or _RUN_RE.search(path.name)
    if m:
        run = int(m.group(1))
    try:
        d = load_design(path)
    except DesignError as exc:
        stem = path.name.replace(".design.json", "")
        key = f"{key_prefix}/{stem}" if key_prefix else str(path)
        return Candidate(key=key, id=stem, path=path, cycle=cycle, run=run, error=str(exc))
    except Exception as exc:  # never let one file stop the catalogue
        stem = path.name.replace(".design.json", "")
        key = f"{key_prefix}/{stem}" if key_prefix else str(path)
        return Candidate(key=key, id=stem, path=path, cycle=cycle, run=run,
                         error=f"{path}: cannot load: {type(exc).__name__}: {exc}")
    prov = d.provenance or {}
    if prov.get("run") is not None:
        run = _int(str(prov.get("run")))
    if cycle is None and prov.get("cycle") is not None:
        cycle = _int(str(prov.get("cycle")))
    key = f"{key_prefix}/{d.id}" if key_prefix else str(path)
    return Candidate(key=key, id=d.id, path=path, cycle=cycle, run=run, design=d)


def _attach_trajectories(c: Candidate, dirs: Iterable[Path]) -> None:
    from pipeline.viewer.scene import trajectory_label

    for d in dirs:
        if not d.is_dir():
            continue
        for p in sorted(d.glob(f"{glob_escape(c.id)}*.npz")):
            name = p.name
            rest = name[len(c.id):]
            if rest and rest[0] not in "._-":
                continue  # another id that merely starts with this one
            label = trajectory_label(p, c.id)
            c.trajectories.setdefault(label, p)


#: the S10.4 collective replay of a cycle (``xenoloop task``, aggregation)
COLLECTIVE_NPZ = "collective.npz"


def _attach_collective(cands: list[Candidate], path: Path, problems: list[str]) -> None:
    """The collective replay (S10.4: five champions amid the debris) as the
    ``collective`` trajectory of the champion that is its first body (the
    fastest; a scene trajectory is drawn from its first component, the
    other bodies and the debris ride along). Its ids are the designs', with
    ``.1``, ``.2``, ... when one design comes in copies."""
    import numpy as np

    if not path.is_file():
        return
    try:
        with np.load(path, allow_pickle=False) as z:
            first = str(z["ids"][0])
    except Exception as exc:  # zip/OS errors, no ids: the replay is reported, the catalog still built
        problems.append(f"{path}: cannot read the collective replay's ids: {exc}")
        return
    for c in cands:
        if first == c.id or (first.startswith(c.id + ".") and first[len(c.id) + 1:].isdigit()):
            c.trajectories.setdefault("collective", path)
            return
    problems.append(f"{path}: its first body {first!r} is none of this cycle's designs")


def glob_escape(s: str) -> str:
    return re.sub(r"([*?\[])", r"[\1]", s)


def _apply_robustness(cands: list[Candidate], rows: list[dict[str, str]]) -> None:
    by_id = {c.id: c for c in cands}
    for i, row in enumerate(rows):
        c = by_id.get(_row_id(row) or "")
        if c is None:
            continue
        c.robustness_rank = _int(_first(row, "rank", "robustness_rank"))
        if c.robustness_rank is None:
            c.robustness_rank = i + 1  # the table is written in rank order (S7.1)
        c.robustness_median = _float(_first(row, "median", "median_displacement"))
        c.robustness_mean = _float(_first(row, "mean", "mean_displacement"))
        if c.run is None:
            c.run = _int(_first(row, "run"))


def _apply_build_filter(cands: list[Candidate], rows: list[dict[str, str]]) -> None:
    by_id = {c.id: c for c in cands}
    for row in rows:
        c = by_id.get(_row_id(row) or "")
        if c is None:
            continue
        c.build_rank = _int(_first(row, "rank"))
        if c.run is None:
            c.run = _int(_first(row, "run"))
        for b in VERDICTS:
            c.verdicts[b] = _verdict(_first(row, b.lower(), f"{b.lower()}_verdict", f"{b.lower()}_pass"))
            r = _first(row, f"{b.lower()}_reason", f"reason_{b.lower()}")
            if r:
                c.reasons[b] = r
        reason = _first(row, "reason", "reasons", "failures")
        if reason:
            # "B1: ...; B3: ..." is split per conditional; anything else is kept whole
            parts = re.split(r"\s*;\s*(?=B[123]\b)", reason)
            for part in parts:
                m = re.match(r"\s*(B[123])\s*[:\-]\s*(.*)", part, re.S)
                if m and m.group(1) not in c.reasons:
                    c.reasons[m.group(1)] = m.group(2).strip()
                elif not m:
                    c.reasons[""] = (c.reasons.get("", "") + " " + part).strip()
        err = _first(row, "error")
        if err:  # the build filter could not judge this design
            c.reasons[""] = (c.reasons.get("", "") + " " + err).strip()
        c.rotation = _first(row, "rotation", "b1_rotation", "build_rotation", "orientation")
        sel = _first(row, "selected")
        if sel is not None:
            how = _selection(sel)
            c.selected, c.fallback = how is not None, how == "fallback"
            if not c.fallback:
                c.forced = []


def _apply_lab(cands: list[Candidate], structure: list[dict[str, str]], behaviour: list[dict[str, str]],
               transfer_dir: Path, problems: list[str]) -> None:
    by_id = {c.id: c for c in cands}
    for row in structure:
        c = by_id.get(_first(row, "design", "design_id", "id") or "")
        if c is not None:
            c.structure.append(row)
    for row in behaviour:
        c = by_id.get(_first(row, "design", "design_id", "id") or "")
        if c is None:
            continue
        c.behaviour.append(row)
        tp = _first(row, "track", "track_file", "track_path", "tracks", "file")
        if tp:
            path = Path(tp)
            cands_paths = [path] if path.is_absolute() else [transfer_dir / path, Path(tp),
                                                              transfer_dir.parents[2] / path]
            for pp in cands_paths:
                if pp.is_file():
                    tr = read_track(pp, problems, organism=_first(row, "organism") or pp.parent.name,
                                    orientation=_first(row, "orientation") or "upright",
                                    um_per_px=_float(_first(row, "um_per_px", "scale_um_per_px")))
                    if tr is not None:
                        c.lab_tracks.append(tr)
                    break


def read_track(path: Path, problems: list[str], organism: str = "", orientation: str = "upright",
               um_per_px: float | None = None) -> LabTrack | None:
    """A lab track CSV (t, x, y; columns x_um/y_um or x/y with px + scale),
    converted to micrometres. None (and a problem noted) when unusable."""
    import numpy as np

    rows = read_table(path, problems)
    if not rows:
        return None
    cols = rows[0].keys()
    tcol = next((c for c in ("t", "t_s", "time", "time_s", "seconds") if c in cols), None)
    xcol = next((c for c in ("x_um", "x", "x_px") if c in cols), None)
    ycol = next((c for c in ("y_um", "y", "y_px") if c in cols), None)
    if not (tcol and xcol and ycol):
        problems.append(f"{path}: track needs columns t, x, y (has {sorted(cols)})")
        return None
    try:
        t = np.array([float(r[tcol]) for r in rows])
        xy = np.array([[float(r[xcol]), float(r[ycol])] for r in rows])
    except (ValueError, KeyError) as exc:
        problems.append(f"{path}: non-numeric track value: {exc}")
        return None
    unit = (rows[0].get("unit") or rows[0].get("units") or "").lower()
    if xcol.endswith("_px") or unit in ("px", "pixel", "pixels"):
        if not um_per_px:
            problems.append(f"{path}: track in pixels without a um_per_px scale; drawn unscaled")
        else:
            xy = xy * um_per_px
    return LabTrack(organism=organism, orientation=orientation, t=t, xy_um=xy, source=str(path))


def build_catalog(inputs: Iterable[str | os.PathLike],
                  lab_data: str | os.PathLike | None = None) -> Catalog:
    """Discover candidates from results directories and/or design files.

    ``lab_data`` is the lab-data root (``lab_data/cycle{N}/{organism}/``,
    lab_data/README.md); by default ``lab_data`` beside the results
    directory. Its tracks are attached once the cycle has been scored
    (``transfer/structure.csv`` or ``behaviour.csv`` exists).

    Raises :class:`CatalogError` for a path that does not exist or a
    directory in which no design file can be found; a single unreadable
    design never raises (it becomes a candidate with ``error``).
    """
    problems: list[str] = []
    cands: list[Candidate] = []
    roots: list[Path] = []
    keys: set[str] = set()

    def add(c: Candidate) -> None:
        k, n = c.key, 2
        while c.key in keys:
            c.key = f"{k}#{n}"
            n += 1
        keys.add(c.key)
        cands.append(c)

    for raw in inputs:
        p = Path(raw)
        if not p.exists():
            raise CatalogError(p, None, "no such file or directory")
        if p.is_file():
            c = _load_candidate(p, _cycle_of(p), None)
            _attach_trajectories(c, [p.parent, p.parent / "trajectories"])
            add(c)
            continue
        roots.append(p)
        cycle_dirs = sorted((d for d in p.iterdir() if d.is_dir() and _CYCLE_RE.match(d.name)),
                            key=lambda d: int(_CYCLE_RE.match(d.name).group(1)))
        if not cycle_dirs and _CYCLE_RE.match(p.name):
            cycle_dirs = [p]
        found = 0
        if cycle_dirs:
            for cd in cycle_dirs:
                found += _scan_cycle(cd, add, problems, p, lab_data)
        else:
            for f in sorted(p.rglob("*.design.json")):
                c = _load_candidate(f, _cycle_of(f), None)
                _attach_trajectories(c, [f.parent, f.parent / "trajectories"])
                add(c)
                found += 1
        if not found:
            raise CatalogError(p, None, "no design files found (looked for cycle*/champions/designs/*.design.json, "
                               f"cycle*/generator/run*/champion.design.json, "
                               f"cycle*/build_filter/selected/*.design.json and *.design.json)")
    if not cands:
        raise CatalogError(problem="no designs given")
    return Catalog(candidates=cands, problems=problems, roots=roots)


def _lab_roots(root: Path, lab_data: str | os.PathLike | None) -> list[Path]:
    if lab_data is not None:
        return [Path(lab_data)]
    base = root.parent if _CYCLE_RE.match(root.name) is None else root.parent.parent
    return [base / "lab_data", root / "lab_data"]


def _attach_lab_data(cands: list[Candidate], cycle: int, roots: list[Path], problems: list[str]) -> None:
    """Tracks of the organisms built from these designs (S9.1), read with the
    transfer stage's strict loader; each track is turned into the design's
    frame (``body_axis_deg`` is the design's +x direction in the video)."""
    import math

    import numpy as np

    try:
        from pipeline.labdata.loader import load_cycle
    except ImportError:  # transfer stage not installed: behaviour.csv track column only
        return
    by_id = {c.id: c for c in cands}
    for root in roots:
        folder = root / f"cycle{cycle}"
        if not folder.is_dir():
            continue
        try:
            data = load_cycle(folder)
        except Exception as exc:  # never let lab data stop the viewer
            problems.append(f"{folder}: cannot read lab data: {exc}")
            return
        problems.extend(str(e) for e in data.errors)
        for org in data.organisms:
            c = by_id.get(org.design_id)
            if c is None:
                continue
            have = {t.source for t in c.lab_tracks}
            for tr in org.tracks:
                if tr.path in have:
                    continue
                a = -math.radians(tr.body_axis_deg)
                rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
                xy = np.column_stack([tr.x_um, tr.y_um]) @ rot.T
                c.lab_tracks.append(LabTrack(organism=org.name, orientation=tr.orientation, t=tr.t,
                                             xy_um=xy, source=tr.path))
        return


def _scan_cycle(cd: Path, add, problems: list[str], root: Path,
                lab_data: str | os.PathLike | None = None) -> int:
    cycle = int(_CYCLE_RE.match(cd.name).group(1))
    by_id: dict[str, Candidate] = {}
    ordered: list[Candidate] = []
    for pref, f in _design_files(cd):
        c = _load_candidate(f, cycle, f"c{cycle}")
        c.cycle = cycle
        if c.id in by_id:
            prev = by_id[c.id]
            if pref == 2:
                prev.selected_path = f
                prev.selected = True
                prev.forced = _forced_by(c.design)
                prev.fallback = bool(prev.forced)
            continue
        if pref == 2:
            c.selected, c.selected_path = True, f
            c.forced = _forced_by(c.design)
            c.fallback = bool(c.forced)
        by_id[c.id] = c
        ordered.append(c)
    rob = cd / "robustness" / "robustness.csv"
    if rob.is_file():
        _apply_robustness(ordered, read_table(rob, problems))
    bf = cd / "build_filter" / "build_filter.csv"
    if bf.is_file():
        _apply_build_filter(ordered, read_table(bf, problems))
    for c in ordered:
        pdf = cd / "protocols" / c.id / "protocol.pdf"
        if pdf.is_file():
            c.protocol_path = pdf
    tdir = cd / "transfer"
    st, be = tdir / "structure.csv", tdir / "behaviour.csv"
    if st.is_file() or be.is_file():
        _apply_lab(ordered, read_table(st, problems) if st.is_file() else [],
                   read_table(be, problems) if be.is_file() else [], tdir, problems)
        _attach_lab_data(ordered, cycle, _lab_roots(root, lab_data), problems)
    for c in ordered:
        sj = tdir / "silico" / f"{c.id}.json"
        if sj.is_file():
            c.silico_runs = read_silico(sj, problems)
    for c in ordered:
        dirs = [cd / "viewer" / "trajectories", cd / "viewer" / "trajectories" / c.id,
                tdir / "trajectories", tdir / "trajectories" / c.id,
                cd / "task" / "trajectories"]       # S10 task replays (xenoloop task): design + object
        if c.path is not None:
            dirs = [c.path.parent, c.path.parent / "trajectories"] + dirs
        _attach_trajectories(c, dirs)
    _attach_collective(ordered, cd / "task" / "trajectories" / COLLECTIVE_NPZ, problems)
    # robustness order first (S7.1: designs go to the build filter in rank order)
    ordered.sort(key=lambda c: (c.rank is None, c.rank if c.rank is not None else 0,
                                c.run if c.run is not None else 1 << 30, c.id))
    for c in ordered:
        add(c)
    return len(ordered)
