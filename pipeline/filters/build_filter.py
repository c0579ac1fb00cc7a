"""The build filter (thesis S7.2, Fig. S4B): can the current build method
make this design, and will it scale to later tasks?

Every design is judged by the three conditionals B1 (contiguous tissue
regions), B2 (stable geometry) and B3 (mostly passive), each written once
in :mod:`pipeline.build_rules` (which also explains them); Fig. S4 lists
every conditional a design fails. This module turns their verdicts into the
filter: :func:`judge` one design, :func:`select` the first buildable ones in
robustness order, and :func:`orient_for_build` turn a selected design into
its build orientation, recording it as a :class:`BuildRecord`
(:mod:`pipeline.filters.build_record`) for the protocol stage.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Sequence

import numpy as np

# the rules and their thresholds, re-exported for the build filter's callers
from pipeline.build_rules import (CONDITIONALS, GAP_RULES, BuildFilterConfig, Conditional,  # noqa: F401
                                  axis_gaps, axis_label, b1_contiguous_tissue, b2_stable_geometry,
                                  b3_mostly_passive, box_narrow_cells, build_rotation, cap_tissues,
                                  check_conditional, check_conditionals, enclosed_cavity_cells,
                                  first_failed, min_gap_width_voxels, single_tissue_caps)
from pipeline.design import TISSUE_NAMES, Design, DesignError
from pipeline.filters.build_record import NOTE, BuildRecord, build_record, set_build_record
from pipeline.lattice import rotate_grid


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
        raise DesignError(design.source or design.id, "body", "design has no voxels")
    b1, b2, b3 = check_conditionals(design.body, CONDITIONALS, cfg)
    return BuildVerdict(design.id, b1, b2, b3)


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
    rotation is recorded as its :class:`BuildRecord` (the file's ``build``
    key) so later stages can undo it (the inverse is the transpose).

    Parameters
    ----------
    design : Design
    rotation : ndarray of int, shape (3, 3)
        The B1 build rotation.

    Returns
    -------
    Design
        A new design in build orientation carrying its :class:`BuildRecord`.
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
    set_build_record(out, BuildRecord(
        rotation=tuple(tuple(int(v) for v in row) for row in rot), source_id=design.id,
        source_file=design.source, up=axis_label(rot), dorsal=TISSUE_NAMES.get(next(iter(top), None)),
        ventral=TISSUE_NAMES.get(next(iter(bottom), None)), note=NOTE))
    if not single_tissue_caps(out.body):  # guard the rotate_grid convention
        raise AssertionError(f"{design.id}: build rotation does not give single-tissue layers")
    return out


def forced_copy(design: Design, verdict: BuildVerdict) -> Design:
    """A failing design passed on by ``--fallback top`` (S7.2: the lab gets
    the best-ranked design when none passes): in its B1 rotation when it has
    one, else as evolved; its :class:`BuildRecord` lists the failed
    conditionals (``forced``) and why.

    Parameters
    ----------
    design : Design
        The failing design.
    verdict : BuildVerdict
        Its B1-B3 verdict.

    Returns
    -------
    Design
        A copy whose build record is marked forced.
    """
    rot = verdict.rotation if verdict.rotation is not None else np.eye(3, dtype=int)
    try:
        out = orient_for_build(design, rot)
    except AssertionError:
        out = design.with_body(design.body, design.phase)
        out.extra = dict(design.extra)
        set_build_record(out, BuildRecord(rotation=((1, 0, 0), (0, 1, 0), (0, 0, 1)), source_id=design.id,
                                          source_file=design.source, up="+z"))
    record = build_record(out)
    assert record is not None
    return set_build_record(out, record.with_forced(verdict.failed, verdict.reason))
