"""The design: a polycube of passive and contractile voxels (thesis S2).

A design lives on a lattice (8x8x7 by default) whose cells are empty (0),
passive epidermis (1) or contractile cardiomyocyte tissue (2). Each
contractile cell has a phase offset (radians) for its actuation. The design
is the largest face-connected component of the occupied cells (S2).

File format ``xenoloop.design/1`` (JSON, ``*.design.json``)::

    {
      "format": "xenoloop.design/1",
      "id": "c1-r052",
      "body":  [[[0, 1, 2, ...], ...], ...],      # body[x][y][z], z is up
      "phase": [[[0.0, 0.3, ...], ...], ...],     # radians, same shape
      "provenance": {"cycle": 1, "run": 52, ...},
      "fixed": [[0, 0, 0]],                       # optional: clamped cells
      ...                                         # optional extra fields
    }

Optional extra fields are kept verbatim in :attr:`Design.extra` and written
back on save. Fields used by xenoloop stages:

``genome``      the CPPN genome(s) that express this design (generator, S4.1)
``scores``      stage scores keyed by stage name (robustness, transfer, ...)
``build``       build orientation chosen by the build filter (S7.2)
``lineage``     clade / age information from AFPO (S5.1)
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from pipeline.errors import InputError, reraised_as
from pipeline.io import read_text, write_json_atomic
from pipeline.lattice import largest_component

FORMAT = "xenoloop.design/1"
EMPTY, PASSIVE, CONTRACTILE = 0, 1, 2
TISSUE_NAMES = {PASSIVE: "passive", CONTRACTILE: "contractile"}
DEFAULT_WORKSPACE = (8, 8, 7)
_KNOWN = {"format", "id", "body", "phase", "provenance", "fixed"}
#: design ids become file names: letters, digits and . _ + - only (see validate_design_id)
ID_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]{0,127}")


class DesignError(InputError):
    """A design file or design value is malformed; the message names the
    file and the field."""

    noun, default_source = "field", "<design>"


@dataclass
class Design:
    """One candidate organism (S2).

    Attributes
    ----------
    id : str
        Identifier, unique within a cycle (e.g. ``c1-r052``).
    body : ndarray of int8, shape (X, Y, Z)
        0 empty, 1 passive, 2 contractile; ``body[x, y, z]`` with z up.
    phase : ndarray of float64, shape (X, Y, Z)
        Actuation phase offset in radians (used where ``body == 2``).
    provenance : dict
        Where the design came from (cycle, run, seed, generation, fitness...).
    fixed : list of (x, y, z)
        Cells clamped in place (all six degrees of freedom); used by the
        cantilever check, empty for organisms.
    extra : dict
        Any other top-level fields of the file, preserved on save.
    source : str or None
        The file the design was read from.
    dropped_voxels : int
        Voxels removed by the loader because they were not part of the
        largest face-connected component.
    """

    id: str
    body: np.ndarray
    phase: np.ndarray
    provenance: dict = field(default_factory=dict)
    fixed: list[tuple[int, int, int]] = field(default_factory=list)
    extra: dict = field(default_factory=dict)
    source: str | None = None
    dropped_voxels: int = 0

    def __post_init__(self) -> None:
        self.body = np.asarray(self.body, dtype=np.int8)
        self.phase = np.asarray(self.phase, dtype=np.float64)
        if self.phase.shape != self.body.shape:
            raise DesignError(self.source, "phase",
                              f"shape {self.phase.shape} does not match body shape {self.body.shape}")

    # -- summary ---------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(s) for s in self.body.shape)  # type: ignore[return-value]

    @property
    def n_voxels(self) -> int:
        return int(np.count_nonzero(self.body))

    @property
    def n_passive(self) -> int:
        return int(np.count_nonzero(self.body == PASSIVE))

    @property
    def n_contractile(self) -> int:
        return int(np.count_nonzero(self.body == CONTRACTILE))

    @property
    def passive_fraction(self) -> float:
        n = self.n_voxels
        return self.n_passive / n if n else 0.0

    def voxel_indices(self) -> np.ndarray:
        """(N, 3) lattice indices of occupied cells in *body order*: C order
        over ``body[x][y][z]`` (x slowest, z fastest). Simulator outputs per
        voxel (trajectory ``pos``) use this order."""
        return np.argwhere(self.body > 0)

    # -- derived designs -------------------------------------------------
    def with_phase(self, phase: np.ndarray, id: str | None = None) -> "Design":
        """Copy with another phase field (e.g. robustness noise, S7.1)."""
        return Design(id=id or self.id, body=self.body.copy(), phase=np.asarray(phase, float).copy(),
                      provenance=dict(self.provenance), fixed=list(self.fixed),
                      extra=dict(self.extra), source=self.source)

    def with_body(self, body: np.ndarray, phase: np.ndarray | None = None,
                  id: str | None = None) -> "Design":
        return Design(id=id or self.id, body=np.asarray(body, np.int8).copy(),
                      phase=(self.phase.copy() if phase is None else np.asarray(phase, float).copy()),
                      provenance=dict(self.provenance), fixed=list(self.fixed),
                      extra=dict(self.extra), source=self.source)

    # -- (de)serialisation -----------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "format": FORMAT,
            "id": self.id,
            "body": self.body.astype(int).tolist(),
            "phase": [[[float(v) for v in row] for row in plane] for plane in self.phase],
            "provenance": self.provenance,
        }
        if self.fixed:
            d["fixed"] = [list(map(int, c)) for c in self.fixed]
        for k, v in self.extra.items():
            if k not in d:
                d[k] = v
        return d

    def save(self, path: str | os.PathLike) -> Path:
        """Write atomically (temp file + rename)."""
        return write_json_atomic(path, self.to_dict())


def _nested_shape(value: Any, src: str | None, field_name: str) -> tuple[int, int, int]:
    if not isinstance(value, list) or not value:
        raise DesignError(src, field_name, "must be a non-empty nested list body[x][y][z]")
    nx = len(value)
    ny = None
    nz = None
    for ix, plane in enumerate(value):
        if not isinstance(plane, list) or not plane:
            raise DesignError(src, field_name, f"[{ix}] must be a non-empty list")
        if ny is None:
            ny = len(plane)
        elif len(plane) != ny:
            raise DesignError(src, field_name, f"ragged: [{ix}] has {len(plane)} rows, expected {ny}")
        for iy, row in enumerate(plane):
            if not isinstance(row, list) or not row:
                raise DesignError(src, field_name, f"[{ix}][{iy}] must be a non-empty list")
            if nz is None:
                nz = len(row)
            elif len(row) != nz:
                raise DesignError(src, field_name,
                                  f"ragged: [{ix}][{iy}] has {len(row)} cells, expected {nz}")
    return nx, int(ny), int(nz)  # type: ignore[arg-type]


def _kind(v: Any) -> str:
    if isinstance(v, bool):
        return f"{str(v).lower()} (a boolean)"
    if isinstance(v, str):
        return f"{v!r} (a string)"
    if v is None:
        return "null"
    if isinstance(v, (list, dict)):
        return f"a {'list' if isinstance(v, list) else 'mapping'}"
    return repr(v)


def _cells(value: list, src: str | None, field_name: str, *, integer: bool) -> list[float]:
    """Flatten a validated x/y/z nesting, accepting only JSON numbers: for
    ``body`` the integers 0, 1, 2; for ``phase`` finite numbers. Booleans
    and strings are rejected (no coercion of ``true`` or ``"1"``); the error
    names the field and the cell's index."""
    out: list[float] = []
    for ix, plane in enumerate(value):
        for iy, row in enumerate(plane):
            for iz, v in enumerate(row):
                where = f"[{ix}][{iy}][{iz}]"
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    want = "an integer 0, 1 or 2" if integer else "a number (radians)"
                    raise DesignError(src, field_name, f"cell {where} is {_kind(v)}; must be {want}")
                if integer and (not isinstance(v, int) or v not in (EMPTY, PASSIVE, CONTRACTILE)):
                    raise DesignError(src, field_name, f"cell {where} = {v!r}; allowed values are the "
                                                       "integers 0 (empty), 1 (passive), 2 (contractile)")
                if not integer and not math.isfinite(v):
                    raise DesignError(src, field_name, f"cell {where} is not finite ({v!r})")
                out.append(v)
    return out


def validate_design_id(value: Any, source: str | os.PathLike | None = None) -> str:
    """A design id is used in file names (trajectories, protocols, exports),
    so it must be 1-128 characters from ``A-Z a-z 0-9 . _ + -`` starting
    with a letter or digit: never a path (``/``, ``..``) or blank."""
    src = str(source) if source is not None else None
    if not isinstance(value, str):
        raise DesignError(src, "id", f"must be a string, got {_kind(value)}")
    if not ID_PATTERN.fullmatch(value):
        raise DesignError(src, "id", f"{value!r} is not a safe id: use 1-128 characters from "
                                     "A-Z a-z 0-9 . _ + -, starting with a letter or digit")
    return value


def design_from_dict(data: Any, source: str | os.PathLike | None = None,
                     keep_largest: bool = True) -> Design:
    """Validate a parsed design document and build a :class:`Design`.

    Raises :class:`DesignError` naming the source and the offending field.
    If ``keep_largest`` the design is reduced to its largest face-connected
    component (S2); the number of dropped voxels is recorded in
    ``Design.dropped_voxels`` and in ``provenance['dropped_voxels']``.
    """
    src = str(source) if source is not None else None
    if not isinstance(data, dict):
        raise DesignError(src, "<root>", "must be a JSON object")
    fmt = data.get("format")
    if fmt is None:
        raise DesignError(src, "format", f"missing (expected '{FORMAT}')")
    if fmt != FORMAT:
        raise DesignError(src, "format", f"unsupported format {fmt!r} (expected '{FORMAT}')")
    for key in ("id", "body", "phase"):
        if key not in data:
            raise DesignError(src, key, "missing")
    did = validate_design_id(data["id"], src)
    bshape = _nested_shape(data["body"], src, "body")
    pshape = _nested_shape(data["phase"], src, "phase")
    if bshape != pshape:
        raise DesignError(src, "phase", f"shape {pshape} does not match body shape {bshape}")
    body = np.array(_cells(data["body"], src, "body", integer=True), dtype=np.int8).reshape(bshape)
    phase = np.array(_cells(data["phase"], src, "phase", integer=False), dtype=float).reshape(pshape)
    prov = data.get("provenance", {})
    if prov is None:
        prov = {}
    if not isinstance(prov, dict):
        raise DesignError(src, "provenance", "must be an object")
    fixed: list[tuple[int, int, int]] = []
    if "fixed" in data and data["fixed"] is not None:
        if not isinstance(data["fixed"], list):
            raise DesignError(src, "fixed", "must be a list of [x, y, z] cells")
        for k, c in enumerate(data["fixed"]):
            if (not isinstance(c, (list, tuple)) or len(c) != 3
                    or not all(isinstance(v, int) and not isinstance(v, bool) for v in c)):
                raise DesignError(src, f"fixed[{k}]", f"must be [x, y, z] integers, got {c!r}")
            if not all(0 <= v < s for v, s in zip(c, bshape)):
                raise DesignError(src, f"fixed[{k}]", f"{c} is outside the lattice {list(bshape)}")
            if body[tuple(c)] == EMPTY:
                raise DesignError(src, f"fixed[{k}]", f"{c} is an empty cell")
            fixed.append(tuple(c))  # type: ignore[arg-type]
    if not (body > 0).any():
        raise DesignError(src, "body", "design has no voxels")
    dropped = 0
    if keep_largest:
        keep = largest_component(body > 0)
        dropped = int(np.count_nonzero(body) - np.count_nonzero(keep))
        if dropped:
            body = np.where(keep, body, EMPTY).astype(np.int8)
            prov = dict(prov)
            prov["dropped_voxels"] = dropped
            fixed = [c for c in fixed if body[c] != EMPTY]
    extra = {k: v for k, v in data.items() if k not in _KNOWN}
    return Design(id=did, body=body, phase=phase, provenance=prov, fixed=fixed,
                  extra=extra, source=src, dropped_voxels=dropped)


def load_design(path: str | os.PathLike, keep_largest: bool = True) -> Design:
    """Read and validate a ``*.design.json`` file (see module docstring).

    Errors (unreadable file, bad JSON, bad field) raise :class:`DesignError`
    whose message names the file and the field. When voxels outside the
    largest face-connected component are dropped a warning is logged.
    """
    p = Path(path)
    with reraised_as(DesignError):
        text = read_text(p)
    if not text.strip():
        raise DesignError(p, "<file>", "file is empty")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DesignError(p, "<json>", f"invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    d = design_from_dict(data, source=p, keep_largest=keep_largest)
    if d.dropped_voxels:
        import logging
        logging.getLogger("xenoloop.design").warning(
            "%s: dropped %d voxel(s) outside the largest face-connected component (S2)",
            p, d.dropped_voxels)
    return d


def make_design(body: Iterable, phase: Iterable | None = None, id: str = "design",
                provenance: dict | None = None, keep_largest: bool = True) -> Design:
    """Build a design from arrays (tests, generators). Phase defaults to 0."""
    b = np.asarray(body, dtype=np.int8)
    ph = np.zeros(b.shape) if phase is None else np.asarray(phase, dtype=float)
    doc = {"format": FORMAT, "id": id, "body": b.tolist(), "phase": ph.tolist(),
           "provenance": provenance or {}}
    return design_from_dict(doc, keep_largest=keep_largest)


def phase_to_cycles(phase_rad: np.ndarray) -> np.ndarray:
    """Phase offsets in cycles, as the engine uses them (docs/physics.md)."""
    return np.asarray(phase_rad, float) / (2.0 * math.pi)
