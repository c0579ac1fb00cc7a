"""Selection for build (thesis S7.2, Fig. S4B): every design judged by
B1-B3 in rank order, the first K passing designs turned into their build
orientation (or, with the ``top`` fallback, the best-ranked failing ones,
marked as forced), and the rows of the build filter's table. The rules
themselves are :mod:`pipeline.filters.build_filter`; the file layout is the
``xenoloop build-filter`` command's (``stages/build_filter.py``)."""

from __future__ import annotations

import json
import logging
import os
import re
import shutil
import tempfile
from pathlib import Path


from pipeline.design import Design
from pipeline.filters.build_filter import BuildFilterConfig, BuildVerdict, forced_copy, judge, orient_for_build, select
from pipeline.filters.inputs import DesignSlot, design_run

log = logging.getLogger("xenoloop.build_filter")

#: the columns of the build filter's table, in order
COLUMNS = ["id", "run", "rank", "B1", "B2", "B3", "failed", "reason", "b1_rotation", "build_up",
           "selected", "passive_fraction", "min_gap_voxels", "file", "error"]


def judge_slots(ordered: list[tuple[DesignSlot, str]], cfg: BuildFilterConfig
                ) -> tuple[list[BuildVerdict | None], list[dict], list[dict]]:
    """B1-B3 for every (design slot, rank), in order: the verdicts (None for a
    design that could not be read or judged), the table rows and the details
    records. One bad design never stops the others.

    Parameters
    ----------
    ordered : list of (DesignSlot, str)
        Design slots with their rank, in rank order.
    cfg : BuildFilterConfig
        The rules' thresholds.

    Returns
    -------
    verdicts : list of BuildVerdict or None
    rows : list of dict
        The table rows (:func:`table_row`).
    details : list of dict
        The details records (:func:`details_record`).
    """
    verdicts, rows, details = [], [], []
    for slot, rank in ordered:
        v, err = None, slot.error
        if slot.ok:
            try:
                v = judge(slot.design, cfg)
            except Exception as exc:  # noqa: BLE001 - one bad design never stops the others
                err = f"{slot.path}: {type(exc).__name__}: {exc}"
        verdicts.append(v)
        rows.append(table_row(slot, rank, v, err))
        details.append(details_record(slot, rank, v, err))
        log.info("judged %s: %s", slot.path, err or (", ".join(v.failed) or "passes B1-B3"))
    return verdicts, rows, details


def select_for_build(ordered: list[tuple[DesignSlot, str]], verdicts: list[BuildVerdict | None], rows: list[dict],
                     details: list[dict], n_select: int, fallback: str) -> tuple[list[int], list[Design]]:
    """The first ``n_select`` passing designs (S7.2), in build orientation;
    with ``fallback == "top"`` too few are topped up with the best-ranked
    failing ones (:func:`pipeline.filters.build_filter.forced_copy`). Marks ``selected`` in ``rows`` and
    ``details``; returns the chosen indices and the designs to write.

    Parameters
    ----------
    ordered : list of (DesignSlot, str)
        Design slots with their rank, in rank order.
    verdicts : list of BuildVerdict or None
        :func:`judge_slots`'s verdicts, in the same order.
    rows, details : list of dict
        :func:`judge_slots`'s rows and records, updated in place.
    n_select : int
        How many designs to pass on (K).
    fallback : str
        ``top`` to top up with failing designs, else none.

    Returns
    -------
    chosen : list of int
        Indices of the passing designs selected.
    designs : list of Design
        The designs to write, in build orientation (forced copies last).
    """
    chosen = select(verdicts, n_select)
    selected_designs = []
    for i in chosen:
        rows[i]["selected"] = details[i]["selected"] = "yes"
        slot = ordered[i][0]
        selected_designs.append(orient_for_build(slot.design, verdicts[i].rotation))
    if n_select > 0 and len(chosen) < n_select:
        log.warning("only %d of the %d requested designs pass B1-B3", len(chosen), n_select)
        if fallback == "top":
            spare = [i for i, v in enumerate(verdicts) if v is not None and i not in chosen]
            for i in spare[: n_select - len(chosen)]:
                rows[i]["selected"] = details[i]["selected"] = "fallback"
                slot = ordered[i][0]
                selected_designs.append(forced_copy(slot.design, verdicts[i]))
                log.warning("fallback: passing on %s although it fails %s (protocol will be stamped)",
                            slot.id, ", ".join(verdicts[i].failed))
    return chosen, selected_designs


def _safe_name(design_id: str) -> str:
    """A design id as a file name (no path separators or odd characters)."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", design_id).strip("._") or "design"


def write_selected(directory: Path, designs: list[Design]) -> list[Path]:
    """Write the selected designs into ``directory`` so that it ends up
    holding exactly them: built in a temp directory, then swapped in. If the
    directory holds anything but ``*.design.json`` files it is not swapped;
    the files are moved in one by one and nothing else is touched.

    Parameters
    ----------
    directory : Path
        The ``selected/`` folder.
    designs : list of Design
        The designs to write (file names from their ids, made unique).

    Returns
    -------
    list of Path
        The files written, in the order of ``designs``.
    """
    directory = Path(directory)
    directory.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", dir=directory.parent))
    names = []
    try:
        for d in designs:
            name, k = f"{_safe_name(d.id)}.design.json", 1
            while name in names:  # two selected files with one id: keep both
                k += 1
                name = f"{_safe_name(d.id)}-{k}.design.json"
            d.save(tmp / name)
            names.append(name)
        if not directory.exists():
            os.replace(tmp, directory)
        elif all(p.is_file() and p.name.endswith(".design.json") for p in directory.iterdir()):
            old = Path(tempfile.mkdtemp(prefix=f".{directory.name}.old.", dir=directory.parent))
            os.replace(directory, old / "d")
            os.replace(tmp, directory)
            shutil.rmtree(old)
        else:
            log.warning("%s holds other files; writing the selected designs beside them", directory)
            for name in names:
                os.replace(tmp / name, directory / name)
            shutil.rmtree(tmp)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return [directory / n for n in names]


def table_row(slot: DesignSlot, rank: str, v: BuildVerdict | None, err: str | None) -> dict:
    """One design's row of the build filter table (:data:`COLUMNS`).

    Parameters
    ----------
    slot : DesignSlot
    rank : str
        The design's robustness rank (empty when unknown).
    v : BuildVerdict or None
        The verdict; None for a design that could not be read or judged.
    err : str or None
        Why not, written in ``reason`` and ``error``.

    Returns
    -------
    dict
        The row; ``selected`` is ``no`` until :func:`select_for_build`.
    """
    run = design_run(slot.design, slot.id)
    base = {"id": slot.id, "run": run, "rank": rank, "file": str(slot.path), "selected": "no"}
    if v is None:
        return {**base, "B1": "error", "B2": "error", "B3": "error", "failed": "", "reason": err,
                "error": err}
    rot = v.rotation
    return {**base,
            "B1": "pass" if v.b1.passed else "fail",
            "B2": "pass" if v.b2.passed else "fail",
            "B3": "pass" if v.b3.passed else "fail",
            "failed": ", ".join(v.failed), "reason": v.reason,
            "b1_rotation": json.dumps(rot.tolist(), separators=(",", ":")) if rot is not None else "",
            "build_up": (v.b1.details.get("up") or "") if v.b1.passed else "",
            "passive_fraction": repr(v.b3.details["passive_fraction"]),
            "min_gap_voxels": v.b2.details["min_width"], "error": ""}


def details_record(slot: DesignSlot, rank: str, v: BuildVerdict | None, err: str | None) -> dict:
    """One design's record in the details JSON: every conditional with its
    reason and cells.

    Parameters
    ----------
    slot : DesignSlot
    rank : str
    v : BuildVerdict or None
    err : str or None

    Returns
    -------
    dict
        Id, file, rank, selected, error and one entry per conditional
        (``passed``, ``reason`` and its details).
    """
    out = {"id": slot.id, "file": str(slot.path), "rank": rank, "selected": "no", "error": err}
    if v is not None:
        for c in v.conditionals:
            out[c.name] = {"passed": c.passed, "reason": c.reason, **c.details}
    return out
