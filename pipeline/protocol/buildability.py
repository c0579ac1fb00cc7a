"""Is the design buildable by layering? (thesis S7.2 B1-B3, Fig. S4).

The build filter stage decides buildability; this module (a) reads its
verdict for one design from ``build_filter.csv`` and (b) repeats the checks
the layering plan itself depends on, so a design handed in directly is not
turned into a protocol the lab cannot follow:

B1  contiguous tissue regions: each tissue type is one face-connected region
    and the ventral-most and dorsal-most layers each hold one tissue type,
    under some axis-aligned rotation (which then is the build orientation).
B3  mostly passive: strictly more than 50 % passive voxels.

(B2, the 100 µm concavity rule, is reported per cut by the shaping plan.)
"""

from __future__ import annotations

import csv
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.design import CONTRACTILE, PASSIVE, Design
from pipeline.lattice import label_components, rotate_grid, rotation_matrices

#: S7.2: "the design must be mostly (more than 50%) passive"
PASSIVE_THRESHOLD = 0.5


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


def layers_single_tissue(body: np.ndarray) -> tuple[bool, str]:
    """B1's layer rule in the given orientation: bottom and top occupied
    z-slices each hold only one tissue type."""
    occ = np.argwhere(body > 0)
    z0, z1 = int(occ[:, 2].min()), int(occ[:, 2].max())
    bad = []
    for name, z in (("ventral-most", z0), ("dorsal-most", z1)):
        s = body[:, :, z]
        if (s == PASSIVE).any() and (s == CONTRACTILE).any():
            bad.append(f"{name} layer z={z} mixes passive and contractile tissue")
    return (not bad), "; ".join(bad)


def tissues_contiguous(body: np.ndarray) -> tuple[bool, str]:
    bad = []
    for t, name in ((PASSIVE, "passive"), (CONTRACTILE, "contractile")):
        n = label_components(body == t)[1]
        if n > 1:
            bad.append(f"{name} tissue forms {n} separate regions")
    return (not bad), "; ".join(bad)


def orient_for_layering(design: Design) -> tuple[Design, np.ndarray | None, str]:
    """Return the design in an orientation that satisfies B1's layer rule:
    unchanged if it already does (or if the build filter oriented it),
    otherwise the first of the 24 rotations that does. The rotation matrix is
    None when nothing was rotated."""
    build = design.extra.get("build")
    if build:
        how = "build orientation from the build filter (extra.build)"
        if isinstance(build, dict):
            bits = [f"{k} {build[k]}" for k in ("up", "rotation") if build.get(k) is not None]
            how += (": " + ", ".join(bits)) if bits else ""
        return design, None, how
    ok, _ = layers_single_tissue(design.body)
    if ok:
        return design, None, "design used as given (z = 0 ventral)"
    for R in rotation_matrices()[1:]:
        b = rotate_grid(design.body, R)
        if layers_single_tissue(b)[0]:
            d = design.with_body(b, rotate_grid(design.phase, R))
            return d, R, f"rotated by {R.tolist()} so that the ventral and dorsal layers are single-tissue (B1)"
    return design, None, "no rotation gives single-tissue ventral and dorsal layers"


def check_design(design: Design, rotations_tried: bool = False) -> Verdict:
    """B1 and B3 computed on the design as it will be layered."""
    v = Verdict()
    ok, why = tissues_contiguous(design.body)
    if not ok:
        v.add("B1", why)
    ok, why = layers_single_tissue(design.body)
    if not ok:
        v.add("B1", ("no axis-aligned rotation gives single-tissue ventral and dorsal layers (as given: "
                     + why + ")") if rotations_tried else why)
    frac = design.passive_fraction
    if not frac > PASSIVE_THRESHOLD:
        v.add("B3", f"passive fraction {frac:.1%} is not more than {PASSIVE_THRESHOLD:.0%}")
    return v


_FAIL = {"fail", "failed", "false", "no", "0", "x", "error"}


def read_build_filter(path: str | os.PathLike, design_id: str) -> Verdict | None:
    """The build filter's verdict for ``design_id`` (None if it has no row).

    Accepts the columns of issue 4's CSV (``id``, ``B1``/``B2``/``B3`` as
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
