"""Inputs shared by the robustness and build filters (thesis S7).

Design arguments may be files or directories (every ``*.design.json`` inside,
sorted by name, so a champions directory can be passed as is). Loading never
raises: each slot is either a :class:`~pipeline.design.Design` or the error
message naming the file and field, so one bad file never stops the others.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

from pipeline.design import Design, DesignError, load_design

_RUN_IN_ID = re.compile(r"(?:^|[^a-z0-9])r(?:un)?[-_]?(\d+)$", re.IGNORECASE)


@dataclass
class DesignSlot:
    """One design argument, loaded or not."""

    path: Path
    design: Design | None
    error: str | None

    @property
    def ok(self) -> bool:
        return self.design is not None

    @property
    def id(self) -> str:
        """Design id, or the file name (without ``.design.json``) when the
        file did not load."""
        if self.design is not None:
            return self.design.id
        name = self.path.name
        return name[: -len(".design.json")] if name.endswith(".design.json") else self.path.stem


def expand_design_paths(paths: Iterable[str | os.PathLike]) -> list[Path]:
    """Files stay as given (order kept); a directory contributes its
    ``*.design.json`` files sorted by name.

    Parameters
    ----------
    paths : iterable of str or os.PathLike
        Design files and folders.

    Returns
    -------
    list of Path
    """
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            out.extend(sorted(p.glob("*.design.json")))
        else:
            out.append(p)
    return out


def load_slots(paths: Iterable[str | os.PathLike], keep_largest: bool = True) -> list[DesignSlot]:
    """Load every design; a file that fails gets ``error`` (file + field).
    ``keep_largest=False`` keeps voxels outside the largest face-connected
    component (the build filter judges the file as written).

    Parameters
    ----------
    paths : iterable of str or os.PathLike
        Design files and folders (:func:`expand_design_paths`).
    keep_largest : bool
        Reduce each design to its largest face-connected component (S2).

    Returns
    -------
    list of DesignSlot
        One per file, in order: ``path`` and either ``design`` or ``error``.
    """
    slots: list[DesignSlot] = []
    for p in expand_design_paths(paths):
        try:
            slots.append(DesignSlot(p, load_design(p, keep_largest=keep_largest), None))
        except DesignError as exc:
            slots.append(DesignSlot(p, None, str(exc)))
        except Exception as exc:  # noqa: BLE001 - a broken file must not stop the batch
            slots.append(DesignSlot(p, None, f"{p}: {type(exc).__name__}: {exc}"))
    return slots


def design_run(design: Design | None, fallback_id: str | None = None) -> str:
    """The evolutionary run a champion came from (Fig. S4 'Run' column):
    ``provenance['run']``, else ``provenance['seed']`` (runs are seeded with
    their number, S5.1), else a trailing ``r052`` / ``run52`` in the id;
    '' when unknown.

    Parameters
    ----------
    design : Design or None
    fallback_id : str, optional
        Id to search when ``design`` is None (a file that failed to load).

    Returns
    -------
    str
    """
    if design is not None:
        for key in ("run", "seed"):
            v = design.provenance.get(key)
            if isinstance(v, (int, str)) and not isinstance(v, bool) and str(v).strip():
                return str(v)
    did = design.id if design is not None else (fallback_id or "")
    m = _RUN_IN_ID.search(did)
    return str(int(m.group(1))) if m else ""


def read_robustness_order(path: str | os.PathLike) -> dict[str, dict[str, str]]:
    """Rows of a robustness CSV keyed by design id (and by resolved file
    path, for designs whose id could not be read).

    Parameters
    ----------
    path : str or os.PathLike
        A ``robustness.csv``.

    Returns
    -------
    dict of str to dict
        Keys ``id:<design id>`` and ``file:<resolved path>``; values are the
        CSV rows.

    Raises
    ------
    DesignError
        An unreadable table or one without an ``id`` column, naming the file.
    """
    from pipeline.io import InputFileError, load_csv_rows

    p = Path(path)
    try:
        rows = load_csv_rows(p)   # missing, unreadable, not UTF-8, bad CSV: named
    except InputFileError as exc:
        raise DesignError(p, exc.where, f"robustness table: {exc.problem}") from None
    if rows and "id" not in rows[0]:
        raise DesignError(p, "id", "robustness table has no 'id' column")
    out: dict[str, dict[str, str]] = {}
    for r in rows:
        if r.get("id"):
            out.setdefault(f"id:{r['id']}", r)
        if r.get("file"):
            out.setdefault(f"file:{Path(r['file']).resolve()}", r)
    return out


def order_by_robustness(slots: Sequence[DesignSlot], table: dict[str, dict[str, str]]
                        ) -> list[tuple[DesignSlot, str]]:
    """Sort slots into robustness rank order (S7.1: designs are passed to the
    build filter one by one in rank order). Returns (slot, rank) pairs; slots
    without a rank in the table keep their given order after the ranked ones
    and get rank ''.

    Parameters
    ----------
    slots : sequence of DesignSlot
    table : dict
        From :func:`read_robustness_order`.

    Returns
    -------
    list of (DesignSlot, str)
    """
    keyed: list[tuple[tuple, DesignSlot, str]] = []
    for i, s in enumerate(slots):
        row = table.get(f"id:{s.id}") if s.ok else None
        if row is None:
            row = table.get(f"file:{s.path.resolve()}")
        rank = (row or {}).get("rank", "") or ""
        try:
            key = (0, int(rank), i)
        except ValueError:
            key, rank = (1, 0, i), ""
        keyed.append((key, s, rank))
    keyed.sort(key=lambda t: t[0])
    return [(s, r) for _, s, r in keyed]
