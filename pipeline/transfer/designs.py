"""The candidate designs the lab's organisms may embody, found by id in
files and folders (thesis S9: every picture is scored against the design it
was built from and, optionally, every other known design)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from pipeline.design import Design, DesignError, load_design
from pipeline.labdata.loader import LabFileError

log = logging.getLogger("xenoloop.transfer")


def find_designs(paths: list[Path]) -> tuple[dict[str, Design], list[LabFileError]]:
    """Designs by id from files and folders (searched recursively)."""
    found: dict[str, Design] = {}
    errors: list[LabFileError] = []
    files: list[Path] = []
    for p in paths:
        if p.is_dir():
            files += sorted(p.rglob("*.design.json"))
        elif p.exists():
            files.append(p)
        else:
            errors.append(LabFileError(p, "designs", "does not exist"))
    for f in files:
        try:
            d = load_design(f)
        except DesignError as exc:
            errors.append(LabFileError(f, exc.field, exc.problem))
            continue
        if d.id in found and not np.array_equal(found[d.id].body, d.body):
            log.warning("design id %s appears twice with different bodies; keeping %s", d.id, found[d.id].source)
            continue
        found.setdefault(d.id, d)
    return found, errors

