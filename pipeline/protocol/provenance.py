"""A design's provenance as lines a person reads on the protocol's front
page (thesis S5.1 runs and seeds, S5.2 performance, 7.4 the two passes).

The generator records ``cycle, run, seed, generation, generations,
fitness, environment, stage, config, constraints`` (see
``pipeline/evolve/run.py``); ``fitness`` is the net planar displacement of
the centre of mass in metres (S5.2). Other keys are printed generically.
Numbers carry 3 significant digits; nested settings become ``key value``
phrases, never a Python dict.
"""

from __future__ import annotations

import math
from typing import Any

#: keys folded into the first line, in this order
_ORIGIN = ("cycle", "run", "seed", "generation", "generations")
_OWN = set(_ORIGIN) | {"fitness", "environment", "stage", "config", "constraints"}


def sig3(v: float) -> str:
    """A number with 3 significant digits, without an exponent for
    0.001 <= |v| < 1e6 (1.23456 -> 1.23, 1234.5 -> 1230, 0.012345 -> 0.0123)."""
    if v == 0 or not math.isfinite(v):
        return f"{v:g}"
    r = float(f"{v:.3g}")
    if 1e-3 <= abs(r) < 1e6:
        return f"{r:.{max(0, 2 - int(math.floor(math.log10(abs(r)))))}f}"
    return f"{v:.3g}"


def value_text(v: Any) -> str:
    """Any provenance value as words: numbers to 3 significant digits, lists
    of numbers joined by ×, mappings as ``key value`` phrases."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return sig3(v)
    if v is None:
        return "none"
    if isinstance(v, dict):
        if set(v) == {"name", "sense"}:
            return f"{v['name']} {v['sense']}"
        return ", ".join(f"{str(k).replace('_', ' ')} {value_text(x)}" for k, x in v.items())
    if isinstance(v, (list, tuple)):
        if v and all(isinstance(x, int) and not isinstance(x, bool) for x in v):
            return "×".join(str(x) for x in v)
        if v and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            return " to ".join(sig3(float(x)) for x in v)
        return "; ".join(value_text(x) for x in v)
    return str(v)


def _constraint(c: Any) -> str:
    if not isinstance(c, dict):
        return value_text(c)
    state = "applied" if c.get("applied") else "not applied"
    return f"{c.get('id', '?')} ({c.get('key', '?')} = {value_text(c.get('value'))}, {state})"


def provenance_lines(prov: dict) -> list[tuple[str, str]]:
    """(label, text) lines for the front page."""
    out: list[tuple[str, str]] = []
    origin = []
    if "cycle" in prov:
        origin.append(f"cycle {value_text(prov['cycle'])}")
    if "run" in prov:
        origin.append(f"run {value_text(prov['run'])}")
    if "seed" in prov:
        origin.append(f"seed {value_text(prov['seed'])}")
    if "generation" in prov:
        gen = f"champion from generation {value_text(prov['generation'])}"
        if "generations" in prov:
            gen += f" of {value_text(prov['generations'])}"
        origin.append(gen)
    if "stage" in prov:
        origin.append(f"written by the {value_text(prov['stage'])}")
    if origin:
        out.append(("origin", ", ".join(origin)))
    if "fitness" in prov:
        f = prov["fitness"]
        if isinstance(f, (int, float)) and not isinstance(f, bool):
            text = f"{sig3(float(f))} m" + (f" ({sig3(float(f) * 1e3)} mm)" if 0 < abs(f) < 0.1 else "")
        else:
            text = value_text(f)
        cfg = prov.get("config") if isinstance(prov.get("config"), dict) else {}
        secs = cfg.get("seconds")
        text += " net planar displacement of the centre of mass in simulation"
        if isinstance(secs, (int, float)):
            text += f" over {sig3(float(secs))} s"
        text += " (S5.2)"
        if "environment" in prov:
            text += f", environment {value_text(prov['environment'])}"
        out.append(("fitness", text))
    elif "environment" in prov:
        out.append(("environment", value_text(prov["environment"])))
    if "config" in prov:
        out.append(("generator settings", value_text(prov["config"])))
    if "constraints" in prov and prov["constraints"]:
        cons = prov["constraints"]
        out.append(("constraints", "; ".join(_constraint(c) for c in cons) if isinstance(cons, list)
                    else value_text(cons)))
    for k in sorted(set(prov) - _OWN):
        out.append((str(k).replace("_", " "), value_text(prov[k])))
    return out
