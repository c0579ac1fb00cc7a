"""Lab constants and templates for the realizability generator (thesis 7.4
"Realizability Generator", S8, Tables S1-S3).

The numbers a lab may change live in YAML files under ``protocols/``, each
value with its unit and a citation (``source``) into the thesis:

``lab_constants.yaml``  scale, cell and donor constants, build timings
``schedule.yaml``       the day-by-day build steps (timing, temperature, medium)
``reagents.yaml``       media recipes, biological reagents, tools, imaging kit
``imaging.yaml``        what to image and track for the transferability filter

This module only loads and validates them; it knows no biology. A missing or
malformed entry raises :class:`ProtocolConfigError` naming the file and the
field, so a lab's typo never turns into a silently wrong protocol.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from pipeline.errors import InputError, reraised_as
from pipeline.io import load_yaml

#: the shipped templates (repository root / protocols)
DEFAULT_DIR = Path(__file__).resolve().parents[2] / "protocols"
FILES = {"constants": "lab_constants.yaml", "schedule": "schedule.yaml",
         "reagents": "reagents.yaml", "imaging": "imaging.yaml"}
FORMATS = {"constants": "xenoloop.lab_constants/1", "schedule": "xenoloop.schedule/1",
           "reagents": "xenoloop.reagents/1", "imaging": "xenoloop.imaging/1"}

#: lab constants that must be numbers (dotted name -> (min, max) allowed; None = open)
NUMERIC = {
    "scale.body_length_um": (1.0, None),
    "scale.min_concavity_um": (0.0, None),
    "scale.concavity_warn_factor": (1.0, None),
    "cells.cell_diameter_um": (1e-3, None),
    "cells.packing_fraction": (1e-6, 1.0),
    "cells.aggregate_cells": (1.0, None),
    "cells.final_body_cells": (1.0, None),
    "donors.animal_caps_pooled": (1.0, None),
    "donors.cells_per_animal_cap": (1.0, None),
    "donors.animal_caps_per_stacked_organism": (1.0, None),
    "donors.heart_fields_per_stacked_organism": (1.0, None),
    "donors.safety_margin": (0.0, None),
    "donors.organisms_per_design": (1.0, None),
    "build.well_diameter_um": (1.0, None),
    "build.healing_time_h": (0.0, None),
    "build.healing_temperature_C": (-5.0, 40.0),
    "build.shaping_duration_h": (0.0, None),
    "build.electrode_tip_um": (0.0, None),
    "build.upsample": (1.0, 8.0),
}
#: numbers that may be null ("not in the thesis; set by the lab")
OPTIONAL_NUMERIC = {"donors.cells_per_heart_field": (1.0, None)}
#: lab constants that are text (tool names); the settings may be null (not in the thesis)
TEXT = ("shaping.cautery_tool", "shaping.forceps_tool")
OPTIONAL_TEXT = ("shaping.cautery_setting", "shaping.forceps_setting")


class ProtocolConfigError(InputError):
    """A lab constants/template file is missing, malformed or out of range."""

    noun = "field"


@dataclass(frozen=True)
class Constant:
    """One lab value with its unit and its citation into the thesis."""

    value: Any
    unit: str = ""
    source: str = ""


@dataclass
class LabConstants:
    """All templates of one ``protocols/`` directory, validated."""

    directory: Path
    values: dict[str, Constant]
    schedule: list[dict]
    reagents: list[dict]
    imaging: dict[str, Constant]
    files: dict[str, Path] = field(default_factory=dict)
    #: donor cohorts injected at the 4-cell stage (``schedule.yaml`` injections)
    injections: list[dict] = field(default_factory=list)

    def __getitem__(self, name: str) -> Any:
        return self.values[name].value

    def cite(self, name: str) -> str:
        return self.values[name].source

    def unit(self, name: str) -> str:
        return self.values[name].unit

    def img(self, name: str) -> Any:
        return self.imaging[name].value

    def with_overrides(self, **overrides: Any) -> "LabConstants":
        """Copy with some lab values replaced (CLI/config overrides); keys are
        dotted names (``scale.body_length_um``) or with ``__`` for dots."""
        vals = dict(self.values)
        for key, v in overrides.items():
            if v is None:
                continue
            name = key.replace("__", ".")
            if name not in vals:
                raise ProtocolConfigError("<override>", name, "unknown lab constant")
            old = vals[name]
            vals[name] = Constant(v, old.unit, f"override (was {old.value!r}; {old.source})")
            if name in NUMERIC or name in OPTIONAL_NUMERIC:
                _check_number(vals[name].value, "<override>", name,
                              (NUMERIC | OPTIONAL_NUMERIC)[name], optional=name in OPTIONAL_NUMERIC)
            elif not (isinstance(v, str) and v.strip()):
                raise ProtocolConfigError("<override>", name, f"must be text, got {v!r}")
        return replace(self, values=vals)


def _read(path: Path, kind: str) -> dict:
    with reraised_as(ProtocolConfigError):   # missing, unreadable, not UTF-8, invalid YAML: named
        data = load_yaml(path)
    if not isinstance(data, dict):
        raise ProtocolConfigError(path, "<root>", "must be a mapping")
    if data.get("format") != FORMATS[kind]:
        raise ProtocolConfigError(path, "format", f"expected '{FORMATS[kind]}', got {data.get('format')!r}")
    return data


def _check_number(v: Any, src: Path | str, name: str, bounds: tuple, optional: bool = False) -> None:
    if v is None and optional:
        return
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ProtocolConfigError(src, name, f"must be a number, got {v!r}")
    lo, hi = bounds
    if lo is not None and v < lo:
        raise ProtocolConfigError(src, name, f"{v} is below the allowed minimum {lo}")
    if hi is not None and v > hi:
        raise ProtocolConfigError(src, name, f"{v} is above the allowed maximum {hi}")


def _flatten(data: dict, path: Path) -> dict[str, Constant]:
    out: dict[str, Constant] = {}
    for group, entries in data.items():
        if group == "format":
            continue
        if not isinstance(entries, dict):
            raise ProtocolConfigError(path, group, "must be a mapping of constants")
        for key, entry in entries.items():
            name = f"{group}.{key}"
            if not isinstance(entry, dict) or "value" not in entry:
                raise ProtocolConfigError(path, name, "must be {value, unit, source}")
            if not str(entry.get("source", "")).strip():
                raise ProtocolConfigError(path, name, "needs a 'source' (thesis citation or 'not in the thesis')")
            out[name] = Constant(entry["value"], str(entry.get("unit", "")), " ".join(str(entry["source"]).split()))
    return out


SCHEDULE_KEYS = ("id", "title", "duration_h", "temperature_C", "stage", "method", "medium",
                 "instructions", "source")
#: the build methods a schedule step may belong to (S8.2); ``both`` = identical in both
STEP_METHODS = ("stacked", "dissociated")


def method_steps(steps: list[dict], method: str) -> list[dict]:
    """The steps one build method follows, in template order (S8.2)."""
    return [s for s in steps if s["method"] in ("both", method)]


def step_starts(steps: list[dict]) -> dict[str, float]:
    """Start (h from injection) of each step of ONE method's step list."""
    start: dict[str, float] = {}
    for s in steps:
        start[s["id"]] = (start[s["after"]] + float(s["offset_h"])) if "after" in s else float(s["start_h"])
    return start


def _check_schedule(steps: Any, path: Path) -> list[dict]:
    if not isinstance(steps, list) or not steps:
        raise ProtocolConfigError(path, "steps", "must be a non-empty list")
    out = []
    for i, s in enumerate(steps):
        where = f"steps[{i}]"
        if not isinstance(s, dict):
            raise ProtocolConfigError(path, where, "must be a mapping")
        for k in SCHEDULE_KEYS:
            if k not in s:
                raise ProtocolConfigError(path, f"{where}.{k}", "missing")
        sid = s["id"]
        if not isinstance(sid, str) or not sid:
            raise ProtocolConfigError(path, f"{where}.id", "must be a non-empty string")
        if s["method"] not in ("both",) + STEP_METHODS:
            raise ProtocolConfigError(path, f"{where}.method", "must be both, stacked or dissociated")
        # the same id in one method's steps twice, or an `after` not yet seen there
        for m in STEP_METHODS:
            if s["method"] not in ("both", m):
                continue
            seen = {t["id"] for t in out if t["method"] in ("both", m)}
            if sid in seen:
                raise ProtocolConfigError(path, f"{where}.id", f"duplicate step id {sid!r} in the {m} method's steps")
            if "after" in s and s["after"] not in seen:
                raise ProtocolConfigError(path, f"{where}.after",
                                          f"{s['after']!r} is not an earlier step id of the {m} method")
        if "after" in s:
            _check_number(s.get("offset_h"), path, f"{where}.offset_h", (0.0, None))
        else:
            _check_number(s.get("start_h"), path, f"{where}.start_h", (0.0, None))
        _check_number(s["duration_h"], path, f"{where}.duration_h", (0.0, None), optional=True)
        # a temperature, nothing else: notes about the incubation go in `notes`
        _check_number(s["temperature_C"], path, f"{where}.temperature_C", (-5.0, 40.0), optional=True)
        notes = s.get("notes", "")
        if notes is not None and not isinstance(notes, str):
            raise ProtocolConfigError(path, f"{where}.notes", f"must be text, got {notes!r}")
        clean = {k: (" ".join(str(v).split()) if isinstance(v, str) else v) for k, v in s.items()}
        clean["notes"] = " ".join(str(notes or "").split())
        out.append(clean)
    # a step shared by both methods must be the same step in both (time included)
    starts = {m: step_starts(method_steps(out, m)) for m in STEP_METHODS}
    for i, s in enumerate(out):
        if s["method"] != "both":
            continue
        a, b = (starts[m][s["id"]] for m in STEP_METHODS)
        if a != b:
            raise ProtocolConfigError(path, f"steps[{i}] ({s['id']})",
                                      f"method 'both' but it starts at {a:g} h in the stacked and {b:g} h in "
                                      "the dissociated method: give each method its own variant of the step")
    return out


def _check_injections(cohorts: Any, path: Path) -> list[dict]:
    """Donor cohorts: {cohort, tissue, donor_tissue, mrnas: [{name, dose_pg, purpose, source}], source}."""
    if not isinstance(cohorts, list) or not cohorts:
        raise ProtocolConfigError(path, "injections", "must be a non-empty list of donor cohorts")
    out = []
    for i, co in enumerate(cohorts):
        where = f"injections[{i}]"
        if not isinstance(co, dict):
            raise ProtocolConfigError(path, where, "must be a mapping")
        for k in ("cohort", "tissue", "donor_tissue", "mrnas", "source"):
            if k not in co:
                raise ProtocolConfigError(path, f"{where}.{k}", "missing")
        if co["tissue"] not in ("passive", "contractile"):
            raise ProtocolConfigError(path, f"{where}.tissue", "must be passive or contractile")
        if not isinstance(co["mrnas"], list) or not co["mrnas"]:
            raise ProtocolConfigError(path, f"{where}.mrnas", "must be a non-empty list")
        mrnas = []
        for j, mr in enumerate(co["mrnas"]):
            w = f"{where}.mrnas[{j}]"
            if not isinstance(mr, dict) or not str(mr.get("name", "")).strip():
                raise ProtocolConfigError(path, f"{w}.name", "missing")
            if not str(mr.get("source", "")).strip():
                raise ProtocolConfigError(path, f"{w}.source", "missing (thesis citation or 'not in the thesis')")
            _check_number(mr.get("dose_pg"), path, f"{w}.dose_pg", (0.0, None), optional=True)
            mrnas.append({"name": str(mr["name"]).strip(), "dose_pg": mr.get("dose_pg"),
                          "purpose": " ".join(str(mr.get("purpose", "")).split()),
                          "source": " ".join(str(mr["source"]).split())})
        out.append({"cohort": str(co["cohort"]), "tissue": co["tissue"], "donor_tissue": str(co["donor_tissue"]),
                    "mrnas": mrnas, "source": " ".join(str(co["source"]).split())})
    return out


def check_channels_injected(channels: dict, cohorts: list[dict], imaging_path: Path | str,
                            schedule_path: Path | str) -> None:
    """Every fluorescence channel the imaging plan asks for (S9.1: FITC for
    GFPIII epidermis, TRITC for tdTomato cardiac tissue) needs its reporter
    injected into a donor cohort of the channel's tissue."""
    for name, spec in channels.items():
        reporter = str(spec.get("reporter", "")).strip()
        tissue = spec["tissue"]
        if not reporter:
            raise ProtocolConfigError(imaging_path, f"channels.{name}.reporter", "missing")
        ok = any(co["tissue"] == tissue and any(m["name"] == reporter for m in co["mrnas"]) for co in cohorts)
        if not ok:
            have = "; ".join(f"{co['cohort']} ({co['tissue']}): " + ", ".join(m["name"] for m in co["mrnas"])
                             for co in cohorts)
            raise ProtocolConfigError(
                imaging_path, f"channels.{name}.reporter",
                f"{reporter!r} ({tissue} tissue) is injected into no {tissue}-tissue donor cohort of "
                f"{schedule_path} injections ({have}): the {name} images would be dark")


REAGENT_KEYS = ("category", "item", "supplier", "catalog", "composition", "amount", "source")


def _check_reagents(items: Any, path: Path) -> list[dict]:
    if not isinstance(items, list) or not items:
        raise ProtocolConfigError(path, "items", "must be a non-empty list")
    out = []
    for i, it in enumerate(items):
        if not isinstance(it, dict):
            raise ProtocolConfigError(path, f"items[{i}]", "must be a mapping")
        for k in REAGENT_KEYS:
            if k not in it:
                raise ProtocolConfigError(path, f"items[{i}].{k}", "missing")
        out.append({k: " ".join(str(it[k] if it[k] is not None else "").split()) for k in REAGENT_KEYS})
    return out


IMAGING_NUMERIC = {"organisms": (1, None), "track_runs_upright": (0, None), "track_runs_inverted": (0, None),
                   "track_duration_s": (1, None), "video_fps": (1, None), "imaging_temperature_C": (-5, 40)}


def _check_imaging(data: dict, path: Path) -> dict[str, Constant]:
    out = {}
    for key, entry in data.items():
        if key == "format":
            continue
        if not isinstance(entry, dict) or "value" not in entry or not str(entry.get("source", "")).strip():
            raise ProtocolConfigError(path, key, "must be {value, source}")
        out[key] = Constant(entry["value"], str(entry.get("unit", "")), " ".join(str(entry["source"]).split()))
    for key, b in IMAGING_NUMERIC.items():
        if key not in out:
            raise ProtocolConfigError(path, key, "missing")
        _check_number(out[key].value, path, key, b)
    for key in ("image_orientations", "channels"):
        if key not in out:
            raise ProtocolConfigError(path, key, "missing")
    if not isinstance(out["image_orientations"].value, list) or not out["image_orientations"].value:
        raise ProtocolConfigError(path, "image_orientations", "must be a non-empty list")
    ch = out["channels"].value
    if not isinstance(ch, dict) or not ch:
        raise ProtocolConfigError(path, "channels", "must map channel name -> {tissue, reporter, colour}")
    for name, spec in ch.items():
        if not isinstance(spec, dict) or spec.get("tissue") not in ("passive", "contractile"):
            raise ProtocolConfigError(path, f"channels.{name}.tissue", "must be passive or contractile")
    return out


def load_constants(path: str | os.PathLike | None = None) -> LabConstants:
    """Load the templates from a ``protocols/`` directory (default: the shipped
    one) or from a lab constants file whose siblings hold the other three."""
    p = Path(path) if path is not None else DEFAULT_DIR
    if p.is_dir():
        directory, files = p, {k: p / v for k, v in FILES.items()}
    else:
        directory = p.parent
        files = {k: directory / v for k, v in FILES.items()}
        files["constants"] = p
    raw = {k: _read(f, k) for k, f in files.items()}
    values = _flatten(raw["constants"], files["constants"])
    for name, bounds in NUMERIC.items():
        if name not in values:
            raise ProtocolConfigError(files["constants"], name, "missing")
        _check_number(values[name].value, files["constants"], name, bounds)
    for name, bounds in OPTIONAL_NUMERIC.items():
        if name not in values:
            raise ProtocolConfigError(files["constants"], name, "missing (use value: null if unknown)")
        _check_number(values[name].value, files["constants"], name, bounds, optional=True)
    for name in TEXT + OPTIONAL_TEXT:
        if name not in values:
            raise ProtocolConfigError(files["constants"], name, "missing" + (
                " (use value: null if unknown)" if name in OPTIONAL_TEXT else ""))
        v = values[name].value
        if not (isinstance(v, str) and v.strip()) and not (v is None and name in OPTIONAL_TEXT):
            raise ProtocolConfigError(files["constants"], name, f"must be text, got {v!r}")
    up = values["build.upsample"].value
    if int(up) != up:
        raise ProtocolConfigError(files["constants"], "build.upsample", f"must be an integer, got {up!r}")
    schedule = _check_schedule(raw["schedule"].get("steps"), files["schedule"])
    injections = _check_injections(raw["schedule"].get("injections"), files["schedule"])
    reagents = _check_reagents(raw["reagents"].get("items"), files["reagents"])
    imaging = _check_imaging(raw["imaging"], files["imaging"])
    check_channels_injected(imaging["channels"].value, injections, files["imaging"], files["schedule"])
    return LabConstants(directory, values, schedule, reagents, imaging, files, injections)
