"""Is the design buildable by layering? (thesis S7.2 B1-B3, Fig. S4).

The build filter stage decides buildability; this module (a) reads its
verdict for one design from ``build_filter.csv`` and (b) repeats, for a
design handed in directly, the conditionals the layering plan depends on, so
it is not turned into a protocol the lab cannot follow. The rules
themselves live in one place, :mod:`pipeline.build_rules` (the build
filter, the generator's build constraints and this module all call
:func:`pipeline.build_rules.check_conditional`):

B1  contiguous tissue regions: each tissue type is one face-connected region
    and the ventral-most and dorsal-most layers each hold one tissue type,
    under some axis-aligned rotation (which then is the build orientation).
B3  mostly passive: strictly more than ``BuildFilterConfig.passive_threshold``
    (50 %) passive voxels.

(B2, the 100 µm concavity rule, is the build filter's verdict when its CSV
is given, and is reported per cut by the shaping plan.)
"""

from __future__ import annotations

import csv
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.build_rules import BuildFilterConfig, build_rotation, check_conditionals, single_tissue_caps
from pipeline.design import Design
from pipeline.filters.build_record import build_record
from pipeline.lattice import rotate_grid

#: the conditionals this module checks itself (B2: see the module docstring)
OWN_CONDITIONALS = ("B1", "B3")


@dataclass
class Verdict:
    """Buildability of one design; ``failed`` lists e.g. ["B1", "B3"]."""

    failed: list[str] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def buildable(self) -> bool:
        return not self.failed

    def add(self, cond: str, reason: str) -> None:
        if cond not in self.failed:
            self.failed.append(cond)
            self.failed.sort()
        self.reasons.append(f"{cond}: {reason}")

    def stamp(self) -> str:
        return "not buildable: " + ", ".join(self.failed) + " failed" if self.failed else ""


def orient_for_layering(design: Design) -> tuple[Design, np.ndarray | None, str]:
    """Return the design in an orientation that satisfies B1's layer rule:
    unchanged if it already does (or if the build filter oriented it),
    otherwise the build filter's build orientation
    (:func:`pipeline.build_rules.build_rotation`). The rotation
    matrix is None when nothing was rotated."""
    record = build_record(design)
    if record is not None:
        how = "build orientation from the build filter (extra.build)"
        bits = [f"up {record.up}"] if record.up is not None else []
        bits += [f"rotation {record.matrix.tolist()}"] if record.rotation is not None else []
        how += (": " + ", ".join(bits)) if bits else ""
        return design, None, how
    if single_tissue_caps(design.body):
        return design, None, "design used as given (z = 0 ventral)"
    R = build_rotation(design.body)
    if R is not None:
        d = design.with_body(rotate_grid(design.body, R), rotate_grid(design.phase, R))
        return d, R, f"rotated by {R.tolist()} so that the ventral and dorsal layers are single-tissue (B1)"
    return design, None, "no rotation gives single-tissue ventral and dorsal layers"


def check_design(design: Design, rotations_tried: bool = False,
                 cfg: BuildFilterConfig = BuildFilterConfig()) -> Verdict:
    """B1 and B3 of the design as it will be layered, by the build filter's
    own rules (S7.2): B1 also fails when the rule holds only after a
    rotation that was not applied (the layering plan stacks the design's own
    z layers). ``rotations_tried``: say so when no rotation was found."""
    v = Verdict()
    for c in check_conditionals(design.body, OWN_CONDITIONALS, cfg):
        if not c.passed:
            v.add(c.name, ("no axis-aligned rotation helps: " if rotations_tried and c.name == "B1" else "")
                  + c.reason)
        elif c.name == "B1" and not single_tissue_caps(design.body):
            v.add("B1", f"the ventral-most or dorsal-most layer mixes passive and contractile tissue as "
                        f"given; build with {c.details.get('up')} up (the build filter's orientation)")
    return v


_FAIL = {"fail", "failed", "false", "no", "0", "x", "error"}


def read_build_filter(path: str | os.PathLike, design_id: str) -> Verdict | None:
    """The build filter's verdict for ``design_id`` (None if it has no row).

    Accepts the columns of the build filter's CSV (``id``, ``B1``/``B2``/``B3`` as
    pass/fail, ``reason``) and also a Fig. S4-style ``failed`` column
    ("B1, B3" / "None"). Raises ValueError naming the file when unreadable."""
    p = Path(path)
    try:
        with open(p, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except FileNotFoundError:
        raise ValueError(f"{p}: field '<file>': no such file") from None
    except (OSError, csv.Error, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: field '<file>': cannot read CSV: {exc}") from None
    if rows and not any(k and k.strip().lower() in ("id", "design_id") for k in rows[0]):
        raise ValueError(f"{p}: field 'id': no id column (columns: {list(rows[0])})")
    for row in rows:
        norm = {(k or "").strip().lower(): (v or "").strip() for k, v in row.items()}
        if norm.get("id", norm.get("design_id")) != design_id:
            continue
        v = Verdict()
        reason = norm.get("reason", "")
        # "B1: ...; B2: ..." -> the part of the reason that belongs to each conditional
        parts = {m.group(1): m.group(2).strip() for m in
                 re.finditer(r"\b(B[123]): (.*?)(?=; B[123]: |$)", reason)}
        failed_col = norm.get("failed", norm.get("failed_conditional", "")).upper()
        for cond in ("B1", "B2", "B3"):
            if norm.get(cond.lower(), "").lower() in _FAIL or cond in failed_col:
                v.add(cond, parts.get(cond) or reason or "failed in the build filter")
        v.notes.append(f"build filter verdict read from {p}")
        return v
    return None
