"""Angles written the way the thesis writes them: ``0.4pi``, ``-pi/2``.

The phase-offset range U(-pi/2, pi/2) (thesis S4.1, S6) and the phase
noise N(0, (0.4 pi)^2) of the robustness filter and the transfer check
(S7.1, S9.1) are given in config files and on command lines as a number of
radians or as an expression in pi. This is the one reader of them
(:func:`parse_angle`); it matches the pattern the workflow's config schema
allows for an angle and evaluates nothing: the text either has the shape
``[+-][COEF][*]pi[/DEN]`` (``pi`` or ``π``) or is a plain number.
"""

from __future__ import annotations

import math
import os
import re

from pipeline.errors import InputError

_NUM = r"(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_PI_EXPR = re.compile(
    rf"^\s*(?P<sign>[+-])?\s*(?P<coef>{_NUM})?\s*\*?\s*(?:pi|π)\s*(?:/\s*(?P<den>{_NUM}))?\s*$",
    re.IGNORECASE)
#: what the error message suggests (also read by callers parsing plain numbers with it)
HINT = "radians may also be written in pi, e.g. 0.4pi, -pi/2"

#: the range of a cell's phase offset, U(-pi/2, pi/2) (thesis S4.1, S6): the
#: one home of these numbers for the generator, the robustness filter and the viewer
PHASE_RANGE: tuple[float, float] = (-math.pi / 2, math.pi / 2)
#: the s.d. of the phase noise of the robustness filter and the transfer
#: check's noisy runs, N(0, (0.4 pi)^2) (thesis S7.1, S9.1)
PHASE_NOISE_SIGMA: float = 0.4 * math.pi


def parse_angle(value: str | float | int, source: str | os.PathLike | None = None,
                key: str | None = None) -> float:
    """Radians from a number (``1.2566``, ``0``, ``1e-3``) or an expression in
    pi: ``0.4pi``, ``0.4*pi``, ``0.4π``, ``pi/4``, ``-pi/2``, ``2pi/3``, ``pi``.

    Anything else (``pi*2``, ``two``, ``nan``, ``__import__('os')``, a bool)
    is an :class:`~pipeline.errors.InputError` naming ``source`` and ``key``
    (the file or ``<command line>``, and the setting) when given.

    Parameters
    ----------
    value : str, float or int
        The angle as written: a number of radians or an expression in pi.
    source : str or path-like, optional
        Where the value was read (a file, ``<command line>``), for the error.
    key : str, optional
        The setting the value belongs to, for the error.

    Returns
    -------
    float
        Radians (finite).

    Raises
    ------
    pipeline.errors.InputError
        Not a number or an expression of the shape above (booleans, ``nan``
        and division by zero included).

    Examples
    --------
    >>> from pipeline.angles import parse_angle
    >>> round(parse_angle("0.4pi"), 6)
    1.256637
    >>> parse_angle("-pi/2") == -parse_angle("pi/2")
    True
    >>> parse_angle("pi*2", "config/config.yaml", "robustness.sigma")
    Traceback (most recent call last):
    ...
    pipeline.errors.InputError: config/config.yaml: key 'robustness.sigma': 'pi*2' is not a number (...)
    """
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise InputError(source, key, f"{value!r} is not a number ({HINT})")
    if isinstance(value, (int, float)):
        v = float(value)
    else:
        m = _PI_EXPR.match(value)
        if m:
            coef = float(m.group("coef")) if m.group("coef") else 1.0
            den = float(m.group("den")) if m.group("den") else 1.0
            if den == 0:
                raise InputError(source, key, f"{value!r} divides by zero")
            v = (-coef if m.group("sign") == "-" else coef) * math.pi / den
        elif re.fullmatch(rf"\s*[+-]?{_NUM}\s*", value):
            v = float(value)
        else:
            raise InputError(source, key, f"{value!r} is not a number ({HINT})")
    if not math.isfinite(v):
        raise InputError(source, key, f"{value!r} is not a finite number")
    return v
