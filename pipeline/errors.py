"""One error type for bad input: ``"FILE: KEY: PROBLEM"``.

Every file, setting or value the program is handed and cannot use raises
:class:`InputError` (or one of its kinds, e.g.
:class:`pipeline.design.DesignError`, which exist so a caller can catch one
kind and which add no formatting of their own). The message always names
where the input came from (a file, ``<command line>``, ``<override>``),
then the key or field inside it (optional), then the problem, so a typo in
a lab's file never ends as a traceback or a silently wrong result.

A kind says only how its keys are named in the message (``noun``: ``key
'x'``, ``field 'x'``, or the key itself) and what the source is called when
none is given (``default_source``).
"""

from __future__ import annotations

import contextlib
import os
from typing import ClassVar, Iterator


def where_text(where: str, noun: str = "key") -> str:
    """``key 'x'`` for a key; positions (``line L column C``) and
    placeholders (``<file>``) stand as they are; ``noun=""`` leaves every
    key bare."""
    if not noun or where.startswith(("<", "line ")):
        return where
    return f"{noun} '{where}'"


class InputError(ValueError):
    """Bad input, as ``"SOURCE: KEY: PROBLEM"`` (``SOURCE: PROBLEM`` without
    a key, ``PROBLEM`` without either).

    Attributes ``source``, ``key`` and ``problem`` hold the three parts;
    ``path`` (= source), ``field`` and ``where`` (= key) are the names the
    older per-module error classes used."""

    #: how a key is named in the message: "key" -> key 'x'; "" -> x
    noun: ClassVar[str] = "key"
    #: the source named when the caller gives none
    default_source: ClassVar[str | None] = None

    def __init__(self, source: str | os.PathLike | None = None, key: str | None = None,
                 problem: str = ""):
        src = source if source is not None else self.default_source
        self.source: str | None = None if src is None else str(src)
        self.key = key
        self.problem = problem
        parts = [p for p in (self.source, None if key is None else where_text(str(key), self.noun)) if p]
        super().__init__(": ".join(parts + [problem]))

    @property
    def path(self) -> str | None:
        return self.source

    @property
    def field(self) -> str | None:
        return self.key

    @property
    def where(self) -> str | None:
        return self.key

    def to_dict(self) -> dict:
        """``{file, field, problem}``, as the lab-data error tables write it."""
        return {"file": self.source, "field": self.key, "problem": self.problem}


@contextlib.contextmanager
def reraised_as(kind: type[InputError]) -> Iterator[None]:
    """Turn any :class:`InputError` raised in the block into ``kind`` (same
    source, key and problem), so a module that reads its files through
    :mod:`pipeline.io` still raises its own kind of error."""
    try:
        yield
    except InputError as exc:
        if isinstance(exc, kind):
            raise
        raise kind(exc.source, exc.key, exc.problem) from None
