"""The build filter (thesis S7.2, Fig. S4B): can the current build method
make this design, and will it scale to later tasks?

Three conditionals, each its own function, each evaluated for every design
(Fig. S4 lists every conditional a design fails):

B1 contiguous tissue regions -- :func:`b1_contiguous_tissue`
    The build method stacks tissue layers, each filling the x-y plane
    (Fig. S6). So (a) every tissue type present forms ONE face-connected
    region, and (b) the dorsal-most and ventral-most occupied layers (top and
    bottom z) each hold a single tissue type (the two may differ). The
    design may be rotated: (b) is tried under all 24 axis-aligned proper
    rotations (:func:`pipeline.lattice.rotation_matrices`) and one that
    works becomes the *build orientation* (:func:`build_rotation`: the
    identity if it works, else one with epidermis on both caps). (Rotations
    about z keep the top and bottom layers, so in effect the three axes are
    tried as "up", each both ways; the published code tried only 3
    rotations.)

B2 stable geometry -- :func:`b2_stable_geometry`
    Concavities narrower than ~100 um close as the tissue heals (Fig. S7).
    Minimal stable width in voxels (:func:`min_gap_width_voxels`): with
    ``L`` the design's longest bounding-box axis in voxels, one voxel is
    ``body_length_um / L`` (850 um / 8 = 106 um), so the minimal stable
    concavity is ``c = min_gap_um * L / body_length_um`` voxels (0.94 for
    L = 8). The thesis rounds this to whole voxels ("a minimal concavity
    width of a single voxel") and then requires gaps *wider* than it ("the
    design cannot contain gaps less than two voxels wide"); so the minimal
    width is ``w = max(1, round_half_up(c)) + 1``: 2 voxels for L <= 12,
    3 for L = 13..21 (a 2x upscaled design, S11, keeps its verdict). A fixed
    ``min_gap_voxels`` overrides the computation.

    The rule (``gap_rule="box"``, default): every empty cell of the lattice
    must lie inside some all-empty ``w x w x w`` box of cells (space outside
    the lattice counts as empty). An empty cell that fits in no such box is
    part of a *narrow gap* -- this is the morphological closing of the body
    with a w-cube: exactly the empty cells tissue would fill in. It contains
    the axis rule of the issue (an empty cell, or a run of fewer than w empty
    cells, with body on both sides along x, y or z: slots, notches and
    tunnels one voxel wide) and also catches *diagonal* crevices between
    parts that touch only along edges, whose width across the diagonal is
    below w although every axis-aligned run is long enough. Wide
    concavities (a w-wide notch, a cup, an L-corner) pass.
    ``gap_rule="axis"`` applies the axis rule alone.

    Enclosed cavities (empty cells not face-connected to the outside of the
    lattice) fail B2 whatever their size (``enclosed_cavities=True``): a
    sealed void can be neither cut by subtractive shaping (S8) nor kept open
    by tissue that adheres on contact.

B3 mostly passive -- :func:`b3_mostly_passive`
    Strictly more than ``passive_threshold`` (50 %) of the voxels are
    passive (room for payloads, S10.2; muscle is metabolically expensive).
    Exactly 50 % fails. Compared exactly (rational arithmetic).

Coordinates in reasons are lattice cells ``(x, y, z)`` of the design as
given (before any build rotation).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Sequence

import numpy as np

from pipeline.design import CONTRACTILE, EMPTY, PASSIVE, TISSUE_NAMES, Design
from pipeline.lattice import label_components, rotate_grid, rotation_matrices

AXES = "xyz"
GAP_RULES = ("box", "axis")
MAX_REASONS = 5  # gap regions spelled out in a B2 reason; all of them are in the details


@dataclass(frozen=True)
class BuildFilterConfig:
    """Thresholds of the build filter (S7.2), paper values by default."""

    min_gap_um: float = 100.0          # smallest stable concavity (Fig. S7)
    body_length_um: float = 850.0      # body diameter after 4 days of healing
    min_gap_voxels: int | None = None  # fixed minimal width; None = from um
    gap_rule: str = "box"              # box | axis (module docstring)
    enclosed_cavities: bool = True     # enclosed cavities fail B2
    passive_threshold: float = 0.5     # B3: passive fraction must exceed this

    def __post_init__(self) -> None:
        if not (self.min_gap_um > 0 and math.isfinite(self.min_gap_um)):
            raise ValueError(f"min_gap_um must be > 0, got {self.min_gap_um}")
        if not (self.body_length_um > 0 and math.isfinite(self.body_length_um)):
            raise ValueError(f"body_length_um must be > 0, got {self.body_length_um}")
        if self.min_gap_voxels is not None and int(self.min_gap_voxels) < 1:
            raise ValueError(f"min_gap_voxels must be >= 1, got {self.min_gap_voxels}")
        if self.gap_rule not in GAP_RULES:
            raise ValueError(f"gap_rule must be one of {GAP_RULES}, got {self.gap_rule!r}")
        if not 0 <= self.passive_threshold < 1:
            raise ValueError(f"passive_threshold must be in [0, 1), got {self.passive_threshold}")


@dataclass
class Conditional:
    """Verdict of one build conditional."""

    name: str
    passed: bool
    reason: str = ""                       # human readable; '' when passed
    details: dict = field(default_factory=dict)


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------

def _cell(c) -> str:
    return "(" + ",".join(str(int(v)) for v in c) + ")"


def _cells_text(cells: np.ndarray, limit: int = 6) -> str:
    """'(3,0,0), (3,1,0)' or a bounding-box summary for many cells."""
    cells = np.asarray(cells)
    if len(cells) <= limit:
        return ", ".join(_cell(c) for c in cells)
    lo, hi = cells.min(0), cells.max(0)
    box = ", ".join(f"{a}={l}" if l == h else f"{a}={l}..{h}" for a, l, h in zip(AXES, lo, hi))
    return f"{len(cells)} cells in {box}: " + ", ".join(_cell(c) for c in cells[:3]) + ", ..."


def _tissues(layer: np.ndarray) -> dict[int, int]:
    vals, counts = np.unique(layer[layer > EMPTY], return_counts=True)
    return {int(v): int(c) for v, c in zip(vals, counts)}


def _axis_label(rot: np.ndarray) -> str:
    """Which original axis points up (+z) in the build orientation."""
    row = np.asarray(rot)[2]
    a = int(np.flatnonzero(row)[0])
    return ("+" if row[a] > 0 else "-") + AXES[a]


def _extreme_layers(body: np.ndarray, axis: int) -> tuple[int, int]:
    occ = np.moveaxis(body > EMPTY, axis, 0).any(axis=(1, 2))
    idx = np.flatnonzero(occ)
    return int(idx[0]), int(idx[-1])


# --------------------------------------------------------------------------
# B1 contiguous tissue regions
# --------------------------------------------------------------------------

def cap_tissues(body: np.ndarray) -> tuple[dict[int, int], dict[int, int]]:
    """Tissue counts {type: voxels} of the dorsal-most (top z) and the
    ventral-most (bottom z) occupied layers.

    Parameters
    ----------
    body : ndarray of int, shape (X, Y, Z)
        Cell values 0 empty, 1 passive, 2 contractile; z is up.

    Returns
    -------
    top, bottom : dict of int to int
        Voxels per tissue value in the two layers; both empty for an empty
        body.
    """
    occ_z = np.flatnonzero((body > EMPTY).any(axis=(0, 1)))
    if occ_z.size == 0:
        return {}, {}
    return _tissues(body[:, :, occ_z[-1]]), _tissues(body[:, :, occ_z[0]])


def single_tissue_caps(body: np.ndarray) -> bool:
    """True when the top and the bottom occupied z layers each hold one
    tissue type (the layering of S8 in the given orientation).

    Parameters
    ----------
    body : ndarray of int, shape (X, Y, Z)
        Cell values 0 empty, 1 passive, 2 contractile; z is up.

    Returns
    -------
    bool
    """
    top, bottom = cap_tissues(body)
    return len(top) == 1 and len(bottom) == 1


def build_rotation(body: np.ndarray) -> np.ndarray | None:
    """The build orientation: one of the 24 axis-aligned rotations under
    which the dorsal- and ventral-most layers are single-tissue, or None.

    Preference: the identity (build the design as evolved); else a rotation
    whose two caps are both passive (the S8 sandwich: ventral epidermis,
    cardiac tissue, dorsal epidermis); else the first in
    :func:`pipeline.lattice.rotation_matrices` order.

    A rotation's caps are the two extreme occupied layers along the original
    axis it turns up (row 2 of the matrix), so the six extreme layers are
    read once and the 24 rotations only look them up (the generator calls
    this for every candidate when B1 is a build constraint).

    Parameters
    ----------
    body : ndarray of int, shape (X, Y, Z)
        Cell values 0 empty, 1 passive, 2 contractile; z is up.

    Returns
    -------
    ndarray of int, shape (3, 3), or None
        Cells move by x' = R x (:func:`pipeline.lattice.rotate_grid`).
    """
    body = np.asarray(body)
    if not (body > EMPTY).any():
        return None
    ends: dict[tuple[int, int], dict[int, int]] = {}
    for a in range(3):
        lo, hi = _extreme_layers(body, a)
        ends[(a, -1)] = _tissues(np.take(body, lo, axis=a))
        ends[(a, 1)] = _tissues(np.take(body, hi, axis=a))
    best, best_key = None, None
    for i, rot in enumerate(rotation_matrices()):
        row = rot[2]
        a = int(np.flatnonzero(row)[0])
        s = int(row[a])
        top, bottom = ends[(a, s)], ends[(a, -s)]
        if len(top) != 1 or len(bottom) != 1:
            continue
        key = (i != 0, not (PASSIVE in top and PASSIVE in bottom), i)
        if best_key is None or key < best_key:
            best, best_key = rot, key
    return best


def b1_contiguous_tissue(body: np.ndarray) -> Conditional:
    """B1 (S7.2): each tissue type is one face-connected region, and some
    axis-aligned rotation gives single-tissue dorsal and ventral layers.

    Parameters
    ----------
    body : ndarray of int, shape (X, Y, Z)
        Cell values 0 empty, 1 passive, 2 contractile; z is up.

    Returns
    -------
    Conditional
        ``name``, ``passed``, a human-readable ``reason`` ('' when passed)
        and ``details``.
    """
    body = np.asarray(body)
    problems: list[str] = []
    regions: dict[str, int] = {}
    labels, pieces = label_components(body > EMPTY)
    if pieces > 1:
        sizes = np.bincount(labels.ravel())[1:]
        problems.append(f"the body is {pieces} separate face-connected pieces "
                        f"({', '.join(map(str, sizes))} voxels), not one organism")
    for t in (PASSIVE, CONTRACTILE):
        labels, n = label_components(body == t)
        regions[TISSUE_NAMES[t]] = n
        if n > 1:
            sizes = np.bincount(labels.ravel())[1:]
            firsts = [_cell(np.argwhere(labels == k + 1)[0]) for k in range(n)]
            parts = ", ".join(f"{s} voxels from {f}" for s, f in zip(sizes, firsts))
            problems.append(f"{TISSUE_NAMES[t]} tissue forms {n} separate face-connected regions ({parts})")
    rot = build_rotation(body)
    details: dict = {"pieces": pieces, "regions": regions, "rotation": None if rot is None else rot.tolist(),
                     "up": None if rot is None else _axis_label(rot)}
    if rot is not None:
        top, bottom = cap_tissues(rotate_grid(body, rot))
        details["dorsal"] = TISSUE_NAMES[next(iter(top))]
        details["ventral"] = TISSUE_NAMES[next(iter(bottom))]
    if rot is None:
        mixes = []
        for a in range(3):
            lo, hi = _extreme_layers(body, a)
            for end, i in (("low", lo), ("high", hi)):
                t = _tissues(np.take(body, i, axis=a))
                if len(t) > 1:
                    mix = " + ".join(f"{c} {TISSUE_NAMES[k]}" for k, c in sorted(t.items()))
                    mixes.append(f"{AXES[a]}={i} ({end} end) mixes {mix}")
        problems.append("no axis-aligned rotation gives single-tissue dorsal and ventral layers: "
                        + "; ".join(mixes))
    return Conditional("B1", not problems, "; ".join(problems), details)


# --------------------------------------------------------------------------
# B2 stable geometry
# --------------------------------------------------------------------------

def min_gap_width_voxels(body: np.ndarray, cfg: BuildFilterConfig) -> tuple[int, dict]:
    """Minimal stable gap width in voxels for this body (module docstring,
    B2) and how it was derived.

    Parameters
    ----------
    body : ndarray of int, shape (X, Y, Z)
        Cell values 0 empty, 1 passive, 2 contractile; z is up.
    cfg : BuildFilterConfig
        Thresholds of B2 and B3 (``min_gap_um``, ``body_length_um``,
        ``min_gap_voxels``, ``gap_rule``, ``enclosed_cavities``,
        ``passive_threshold``).

    Returns
    -------
    width : int
        Gaps narrower than this many voxels fail B2.
    details : dict
        ``min_width``, ``body_length_voxels``, ``voxel_um`` and
        ``min_concavity_voxels``.
    """
    occ = np.argwhere(np.asarray(body) > EMPTY)
    length = int((occ.max(0) - occ.min(0) + 1).max()) if len(occ) else 0
    voxel_um = cfg.body_length_um / length if length else float("nan")
    c = cfg.min_gap_um / voxel_um if length else float("nan")
    if cfg.min_gap_voxels is not None:
        w = int(cfg.min_gap_voxels)
    else:
        w = max(1, math.floor(c + 0.5)) + 1
    return w, {"min_width": w, "body_length_voxels": length, "voxel_um": voxel_um,
               "min_concavity_voxels": c}


def box_narrow_cells(occupied: np.ndarray, w: int) -> np.ndarray:
    """Empty cells that fit in no all-empty w x w x w box (outside the
    lattice is empty): the cells a w-cube closing of the body fills in.

    Parameters
    ----------
    occupied : ndarray of bool, shape (X, Y, Z)
        Occupied cells.
    w : int
        Minimal stable width (voxels); w <= 1 finds nothing.

    Returns
    -------
    ndarray of bool, shape (X, Y, Z)
    """
    occ = np.asarray(occupied, bool)
    if w <= 1:
        return np.zeros(occ.shape, bool)
    free = np.pad(~occ, w, constant_values=True)
    n = tuple(s - w + 1 for s in free.shape)
    offsets = list(itertools.product(range(w), repeat=3))
    box = np.ones(n, bool)
    for dx, dy, dz in offsets:
        box &= free[dx:dx + n[0], dy:dy + n[1], dz:dz + n[2]]
    covered = np.zeros(free.shape, bool)
    for dx, dy, dz in offsets:
        covered[dx:dx + n[0], dy:dy + n[1], dz:dz + n[2]] |= box
    narrow = free & ~covered
    return narrow[w:-w, w:-w, w:-w]


def axis_gaps(occupied: np.ndarray, w: int) -> list[tuple[int, int, np.ndarray]]:
    """Runs of fewer than ``w`` empty cells with body on both sides along an
    axis: (axis, width, cells (k, 3)) per run.

    Parameters
    ----------
    occupied : ndarray of bool, shape (X, Y, Z)
        Occupied cells.
    w : int
        Minimal stable width (voxels).

    Returns
    -------
    list of (int, int, ndarray)
        Axis (0, 1, 2), gap width and the gap's cells, shape (k, 3).
    """
    occ = np.asarray(occupied, bool)
    out = []
    for a in range(3):
        moved = np.moveaxis(occ, a, -1)
        for i, j in itertools.product(range(moved.shape[0]), range(moved.shape[1])):
            idx = np.flatnonzero(moved[i, j])
            for lo, hi in zip(idx[:-1], idx[1:]):
                g = int(hi - lo - 1)
                if 0 < g < w:
                    cells = []
                    for k in range(lo + 1, hi):
                        c = [i, j]
                        c.insert(a, int(k))
                        cells.append(c)
                    out.append((a, g, np.array(cells)))
    return out


def enclosed_cavity_cells(occupied: np.ndarray) -> np.ndarray:
    """Empty cells not face-connected to the space outside the lattice.

    Parameters
    ----------
    occupied : ndarray of bool, shape (X, Y, Z)
        Occupied cells.

    Returns
    -------
    ndarray of bool, shape (X, Y, Z)
    """
    free = np.pad(~np.asarray(occupied, bool), 1, constant_values=True)
    labels, _ = label_components(free)
    inside = (labels > 0) & (labels != labels[0, 0, 0])
    return inside[1:-1, 1:-1, 1:-1]


def b2_stable_geometry(body: np.ndarray, cfg: BuildFilterConfig = BuildFilterConfig()) -> Conditional:
    """B2 (S7.2): no gap or concavity narrower than the minimal stable width
    (and, by default, no enclosed cavity). See the module docstring.

    Parameters
    ----------
    body : ndarray of int, shape (X, Y, Z)
        Cell values 0 empty, 1 passive, 2 contractile; z is up.
    cfg : BuildFilterConfig
        Thresholds of B2 and B3 (``min_gap_um``, ``body_length_um``,
        ``min_gap_voxels``, ``gap_rule``, ``enclosed_cavities``,
        ``passive_threshold``).

    Returns
    -------
    Conditional
        ``name``, ``passed``, a human-readable ``reason`` ('' when passed)
        and ``details``.
    """
    body = np.asarray(body)
    occ = body > EMPTY
    w, details = min_gap_width_voxels(body, cfg)
    runs = axis_gaps(occ, w)
    axis_mask = np.zeros((3,) + occ.shape, bool)
    axis_width = np.zeros((3,) + occ.shape, int)
    for a, g, cells in runs:
        axis_mask[(a,) + tuple(cells.T)] = True
        axis_width[(a,) + tuple(cells.T)] = g
    narrow = box_narrow_cells(occ, w) if cfg.gap_rule == "box" else axis_mask.any(0)
    enclosed = enclosed_cavity_cells(occ) if cfg.enclosed_cavities else np.zeros(occ.shape, bool)

    problems: list[str] = []
    gaps: list[dict] = []
    labels, n = label_components(enclosed)
    for k in range(1, n + 1):
        cells = np.argwhere(labels == k)
        gaps.append({"kind": "enclosed cavity", "cells": cells.tolist()})
        problems.append(f"enclosed cavity of {len(cells)} empty cell(s) at {_cells_text(cells)}")
    labels, n = label_components(narrow & ~enclosed)
    for k in range(1, n + 1):
        region = labels == k
        cells = np.argwhere(region)
        axes = {}
        for a in range(3):
            sel = axis_mask[a] & region
            if sel.any():
                axes[AXES[a]] = sorted({int(v) for v in axis_width[a][sel]})
        if axes:
            how = ", ".join(f"{'/'.join(map(str, ws))} voxel{'s' if max(ws) > 1 else ''} wide along {ax}"
                            for ax, ws in axes.items())
            kind = "narrow gap"
        else:
            how = f"diagonal crevice: no empty {w}x{w}x{w} box fits"
            kind = "diagonal crevice"
        gaps.append({"kind": kind, "axes": axes, "cells": cells.tolist()})
        problems.append(f"{kind} ({how}) at {_cells_text(cells)}")
    details["gaps"] = gaps
    reason = ""
    if problems:
        shown = problems[:MAX_REASONS] + ([f"and {len(problems) - MAX_REASONS} more (see details)"]
                                          if len(problems) > MAX_REASONS else [])
        reason = ("; ".join(shown) + f" [minimal stable width {w} voxels: {cfg.min_gap_um:g} um "
                  f"vs {cfg.body_length_um:g} um / {details['body_length_voxels']} voxels]")
    return Conditional("B2", not problems, reason, details)


# --------------------------------------------------------------------------
# B3 mostly passive
# --------------------------------------------------------------------------

def b3_mostly_passive(body: np.ndarray, threshold: float = 0.5) -> Conditional:
    """B3 (S7.2): strictly more than ``threshold`` of the voxels passive.

    Parameters
    ----------
    body : ndarray of int, shape (X, Y, Z)
        Cell values 0 empty, 1 passive, 2 contractile; z is up.
    threshold : float
        Passive share the body must exceed (compared exactly, as a fraction).

    Returns
    -------
    Conditional
        ``name``, ``passed``, a human-readable ``reason`` ('' when passed)
        and ``details``.
    """
    body = np.asarray(body)
    n = int(np.count_nonzero(body > EMPTY))
    p = int(np.count_nonzero(body == PASSIVE))
    frac = p / n if n else 0.0
    t = Fraction(str(threshold))
    ok = n > 0 and Fraction(p, n) > t
    details = {"passive": p, "voxels": n, "passive_fraction": frac}
    reason = "" if ok else (f"passive fraction {100 * frac:.1f}% ({p} of {n} voxels) is not more "
                            f"than {100 * float(t):g}%")
    return Conditional("B3", ok, reason, details)


# --------------------------------------------------------------------------
# all three, and the build orientation
# --------------------------------------------------------------------------

@dataclass
class BuildVerdict:
    """The three conditionals for one design (one row of Fig. S4B)."""

    id: str
    b1: Conditional
    b2: Conditional
    b3: Conditional

    @property
    def conditionals(self) -> tuple[Conditional, Conditional, Conditional]:
        return (self.b1, self.b2, self.b3)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.conditionals)

    @property
    def failed(self) -> list[str]:
        return [c.name for c in self.conditionals if not c.passed]

    @property
    def reason(self) -> str:
        return "; ".join(f"{c.name}: {c.reason}" for c in self.conditionals if not c.passed)

    @property
    def rotation(self) -> np.ndarray | None:
        r = self.b1.details.get("rotation")
        return None if r is None or not self.b1.passed else np.asarray(r, int)


def judge(design: Design, cfg: BuildFilterConfig = BuildFilterConfig()) -> BuildVerdict:
    """Evaluate B1, B2 and B3 for one design (S7.2).

    Parameters
    ----------
    design : Design
        The design as given (no rotation applied).
    cfg : BuildFilterConfig
        Thresholds of B2 and B3 (``min_gap_um``, ``body_length_um``,
        ``min_gap_voxels``, ``gap_rule``, ``enclosed_cavities``,
        ``passive_threshold``).

    Returns
    -------
    BuildVerdict
        ``b1``, ``b2``, ``b3`` and whether all passed.

    Raises
    ------
    ValueError
        A design without voxels.
    """
    if design.n_voxels == 0:
        raise ValueError(f"{design.source or design.id}: field 'body': design has no voxels")
    b1, b2, b3 = check_conditionals(design.body, CONDITIONALS, cfg)
    return BuildVerdict(design.id, b1, b2, b3)


#: the build filter's conditionals, in Fig. S4's order
CONDITIONALS: tuple[str, ...] = ("B1", "B2", "B3")
#: cheapest first: the order :func:`first_failed` tries them in
_COST_ORDER: tuple[str, ...] = ("B3", "B1", "B2")


def _known(names: Sequence[str]) -> set[str]:
    unknown = [n for n in names if n not in CONDITIONALS]
    if unknown:
        raise ValueError(f"unknown build conditional {unknown[0]!r}; known: {list(CONDITIONALS)}")
    return set(names)


def check_conditional(name: str, body: np.ndarray, cfg: BuildFilterConfig = BuildFilterConfig()) -> Conditional:
    """One conditional of S7.2 by name (``"B1"``, ``"B2"`` or ``"B3"``): the
    single entry the build filter, the generator's build constraints
    (``pipeline.evolve``) and the protocol stage's own check
    (``pipeline.protocol.buildability``) all go through.

    Parameters
    ----------
    name : {'B1', 'B2', 'B3'}
    body : ndarray of int, shape (X, Y, Z)
        Cell values 0 empty, 1 passive, 2 contractile; z is up.
    cfg : BuildFilterConfig
        Thresholds of B2 and B3 (``min_gap_um``, ``body_length_um``,
        ``min_gap_voxels``, ``gap_rule``, ``enclosed_cavities``,
        ``passive_threshold``).

    Returns
    -------
    Conditional
        ``name``, ``passed``, a human-readable ``reason`` ('' when passed)
        and ``details``.

    Raises
    ------
    ValueError
        An unknown name.
    """
    if name == "B1":
        return b1_contiguous_tissue(body)
    if name == "B2":
        return b2_stable_geometry(body, cfg)
    if name == "B3":
        return b3_mostly_passive(body, cfg.passive_threshold)
    raise ValueError(f"unknown build conditional {name!r}; known: {list(CONDITIONALS)}")


def check_conditionals(body: np.ndarray, names: Sequence[str] = CONDITIONALS,
                       cfg: BuildFilterConfig = BuildFilterConfig()) -> list[Conditional]:
    """The named conditionals (S7.2) of one body, in Fig. S4's order.

    Parameters
    ----------
    body : ndarray of int, shape (X, Y, Z)
        Cell values 0 empty, 1 passive, 2 contractile; z is up.
    names : sequence of {'B1', 'B2', 'B3'}
        The conditionals to check.
    cfg : BuildFilterConfig
        Thresholds of B2 and B3 (``min_gap_um``, ``body_length_um``,
        ``min_gap_voxels``, ``gap_rule``, ``enclosed_cavities``,
        ``passive_threshold``).

    Returns
    -------
    list of Conditional
    """
    wanted = _known(names)
    return [check_conditional(n, body, cfg) for n in CONDITIONALS if n in wanted]


def first_failed(body: np.ndarray, names: Sequence[str] = CONDITIONALS,
                 cfg: BuildFilterConfig = BuildFilterConfig()) -> Conditional | None:
    """The first of the named conditionals this body fails (cheapest tried
    first, B3 then B1 then B2), or None when it passes them all. The
    generator's validity test for build constraints (S7.2 during S5.1).

    Parameters
    ----------
    body : ndarray of int, shape (X, Y, Z)
        Cell values 0 empty, 1 passive, 2 contractile; z is up.
    names : sequence of {'B1', 'B2', 'B3'}
        The conditionals to check.
    cfg : BuildFilterConfig
        Thresholds of B2 and B3 (``min_gap_um``, ``body_length_um``,
        ``min_gap_voxels``, ``gap_rule``, ``enclosed_cavities``,
        ``passive_threshold``).

    Returns
    -------
    Conditional or None
    """
    wanted = _known(names)
    for n in _COST_ORDER:
        if n in wanted:
            c = check_conditional(n, body, cfg)
            if not c.passed:
                return c
    return None


def select(verdicts: Sequence[BuildVerdict | None], k: int = 1) -> list[int]:
    """Indices of the first ``k`` designs, in the given (robustness) order,
    that pass all three conditionals (S7.2; run 52 in Fig. S4).

    Parameters
    ----------
    verdicts : sequence of BuildVerdict or None
        In robustness order; None for a design that could not be judged.
    k : int
        How many to select.

    Returns
    -------
    list of int
    """
    out = [i for i, v in enumerate(verdicts) if v is not None and v.passed]
    return out[:max(0, int(k))]


def orient_for_build(design: Design, rotation: np.ndarray) -> Design:
    """The design turned into its build orientation: body, phase and fixed
    cells rotated together (:func:`pipeline.lattice.rotate_grid`); the
    rotation is recorded in ``extra['build']`` so later stages can undo it
    (the inverse is the transpose).

    Parameters
    ----------
    design : Design
    rotation : ndarray of int, shape (3, 3)
        From :func:`build_rotation`.

    Returns
    -------
    Design
        A new design; ``design`` is unchanged.
    """
    rot = np.asarray(rotation, int)
    body = rotate_grid(design.body, rot)
    phase = rotate_grid(design.phase, rot)
    corners = np.array(list(itertools.product(*[(0, s - 1) for s in design.body.shape])))
    shift = (corners @ rot.T).min(0)
    out = design.with_body(body, phase)
    out.fixed = [tuple(int(v) for v in (np.asarray(c) @ rot.T - shift)) for c in design.fixed]
    out.extra = dict(design.extra)
    top, bottom = cap_tissues(out.body)
    out.extra["build"] = {"rotation": rot.tolist(), "source_id": design.id,
                          "source_file": design.source, "up": _axis_label(rot),
                          "dorsal": TISSUE_NAMES.get(next(iter(top), None)),
                          "ventral": TISSUE_NAMES.get(next(iter(bottom), None)),
                          "note": "cells moved by x' = R x (then shifted to start at 0); "
                                  "dorsal = top z layer, ventral = bottom z layer (S7.2, S8)"}
    if not single_tissue_caps(out.body):  # guard the rotate_grid convention
        raise AssertionError(f"{design.id}: build rotation does not give single-tissue layers")
    return out
