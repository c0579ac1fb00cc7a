"""What the build filter hands the protocol stage about one selected design
(thesis S7.2 -> S8): its build orientation and why it was passed on.

The record travels inside the design file, under the key ``build`` (the
file contract between the stages, unchanged)::

    "build": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "source_id": "c1-r052",
              "source_file": ".../c1-r052.design.json", "up": "+z",
              "dorsal": "passive", "ventral": "passive", "note": "...",
              "forced": ["B3"], "forced_reason": "B3: ..."}

Every key is optional (older files hold only some; a hand-written one may
say ``"forced": true``); keys this module does not know are kept verbatim.
In memory it is a :class:`BuildRecord`: :func:`build_record` reads it from a
:class:`~pipeline.design.Design`, :func:`set_build_record` writes it back.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from pipeline.design import Design, DesignError

#: the ``extra`` key of the design file that holds the record
KEY = "build"
#: how the rotation was applied (written with every record the build filter makes)
NOTE = ("cells moved by x' = R x (then shifted to start at 0); "
        "dorsal = top z layer, ventral = bottom z layer (S7.2, S8)")
_FIELDS = ("rotation", "source_id", "source_file", "up", "dorsal", "ventral", "note", "forced", "forced_reason")


@dataclass(frozen=True)
class BuildRecord:
    """The build filter's record of one selected design (S7.2).

    ``rotation``: the 3x3 axis-aligned build rotation R applied to the
    evolved design (``x' = R x``; None when not recorded); ``up``: which
    original axis points up (``"+x"``...); ``dorsal``/``ventral``: the
    tissue of the top and bottom z layers; ``forced``: the conditionals a
    design passed on by ``--fallback top`` fails (empty for a buildable
    design); ``fallback``: passed on by the fallback (also true for a
    legacy ``"forced": true``)."""

    rotation: tuple[tuple[int, int, int], ...] | None = None
    source_id: str | None = None
    source_file: str | None = None
    up: str | None = None
    dorsal: str | None = None
    ventral: str | None = None
    note: str | None = None
    forced: tuple[str, ...] = ()
    forced_reason: str | None = None
    fallback: bool = False
    other: dict = field(default_factory=dict)   # unknown keys, kept verbatim

    def __post_init__(self) -> None:
        if self.forced and not self.fallback:
            object.__setattr__(self, "fallback", True)

    @property
    def matrix(self) -> np.ndarray | None:
        """The rotation as an integer 3x3 array (None when not recorded)."""
        return None if self.rotation is None else np.asarray(self.rotation, int)

    def with_forced(self, failed: list[str] | tuple[str, ...], reason: str) -> "BuildRecord":
        """This record marked as passed on by the fallback, failing ``failed``."""
        return replace(self, forced=tuple(failed), forced_reason=reason, fallback=True)

    def to_dict(self) -> dict[str, Any]:
        """The JSON shape of the design file's ``build`` key (keys that are
        not set are left out, as the build filter always wrote them)."""
        out: dict[str, Any] = {}
        if self.rotation is not None:
            out["rotation"] = [list(r) for r in self.rotation]
        for k in ("source_id", "source_file", "up", "dorsal", "ventral", "note"):
            v = getattr(self, k)
            if v is not None or (k in ("source_file", "dorsal", "ventral") and self.note is not None):
                out[k] = v
        if self.forced:
            out["forced"] = list(self.forced)
        elif self.fallback:
            out["forced"] = True
        if self.forced_reason is not None:
            out["forced_reason"] = self.forced_reason
        out.update(self.other)
        return out

    @classmethod
    def from_dict(cls, data: Any, source: str | None = None) -> "BuildRecord":
        """Read the ``build`` key of a design file; a malformed value is a
        :class:`~pipeline.design.DesignError` naming the file and the key."""
        if not isinstance(data, dict):
            raise DesignError(source, KEY, f"must be a mapping, got {type(data).__name__}")
        rot = data.get("rotation")
        if rot is not None:
            try:
                m = np.asarray(rot, float)
                ok = m.shape == (3, 3) and np.all(m == np.round(m))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise DesignError(source, f"{KEY}.rotation", f"must be a 3x3 integer matrix, got {rot!r}")
            rot = tuple(tuple(int(v) for v in row) for row in m)
        text = {}
        for k in ("source_id", "source_file", "up", "dorsal", "ventral", "note", "forced_reason"):
            v = data.get(k)
            if v is not None and not isinstance(v, str):
                raise DesignError(source, f"{KEY}.{k}", f"must be text or null, got {v!r}")
            text[k] = v
        forced = data.get("forced")
        if forced is None or forced is False:
            names, fallback = (), False
        elif forced is True:
            names, fallback = (), True
        elif isinstance(forced, list) and all(isinstance(v, str) for v in forced):
            names, fallback = tuple(forced), bool(forced)
        else:
            raise DesignError(source, f"{KEY}.forced", f"must be a list of conditionals or true, got {forced!r}")
        other = {k: v for k, v in data.items() if k not in _FIELDS}
        return cls(rotation=rot, forced=names, fallback=fallback, other=other, **text)


def build_record(design: Design) -> BuildRecord | None:
    """The build filter's record carried by ``design`` (None when the design
    did not come through the build filter, or the record is empty).

    Parameters
    ----------
    design : Design

    Returns
    -------
    BuildRecord or None
        The record; a malformed one is a :class:`DesignError` naming the file.
    """
    data = (design.extra or {}).get(KEY)
    if data is None or data == {}:
        return None
    return BuildRecord.from_dict(data, design.source or design.id)


def set_build_record(design: Design, record: BuildRecord) -> Design:
    """``design`` carrying ``record`` (written as the file's ``build`` key);
    the design's other extra keys are kept. Changes ``design`` in place and
    returns it.

    Parameters
    ----------
    design : Design
    record : BuildRecord

    Returns
    -------
    Design
        ``design`` itself.
    """
    design.extra = dict(design.extra or {})
    design.extra[KEY] = record.to_dict()
    return design
