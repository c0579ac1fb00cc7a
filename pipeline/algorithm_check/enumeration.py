"""Enumeration of a tiny workspace (thesis S5.4): every body of 3^n, reduced
to its design (largest face-connected component, S2), simulated once per
fixed random actuation pattern, so the optimum is known. Scores can be
cached on disk, fingerprinted by everything they depend on."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from pipeline.build_rules import actuator_problem
from pipeline.design import EMPTY, Design
from pipeline.io import atomic_path
from pipeline.lattice import largest_component
from pipeline.sim import simulate
from pipeline.angles import PHASE_RANGE

log = logging.getLogger("xenoloop.algorithm_check")


def pattern_phases(shape: tuple[int, int, int], pattern: int) -> np.ndarray:
    """The fixed random actuation pattern: U(-pi/2, pi/2) per cell, seed = pattern."""
    return np.random.default_rng(int(pattern)).uniform(*PHASE_RANGE, size=shape)


def enumerate_designs(shape: tuple[int, int, int], min_contractile: int = 1) -> np.ndarray:
    """All distinct designs of the workspace: every body of 3^n reduced to
    its largest face-connected component, with >= ``min_contractile``
    contractile voxels, in order of first appearance. (D, X, Y, Z) int8."""
    n = int(np.prod(shape))
    if n > 14:
        raise ValueError(f"workspace {shape} has 3^{n} bodies: too many to enumerate")
    codes = np.arange(3 ** n)
    cells = ((codes[:, None] // 3 ** np.arange(n)) % 3).astype(np.int8).reshape(-1, *shape)
    seen: dict[bytes, np.ndarray] = {}
    for b in cells:
        m = b > 0
        if not m.any():
            continue
        d = np.where(largest_component(m), b, EMPTY).astype(np.int8)
        if actuator_problem(d, min_contractile) is None:
            seen.setdefault(d.tobytes(), d)
    return np.stack(list(seen.values()))


#: designs per simulate() call while enumerating (memory bound; results do
#: not depend on it: a design scores the same alone or in a batch)
SCORE_CHUNK = 20000


def score_designs(bodies: np.ndarray, phase: np.ndarray, env, seconds, settle, simulate_fn=simulate) -> np.ndarray:
    """Every design's S5.2 performance; an unstable run scores 0."""
    out = []
    for a in range(0, len(bodies), SCORE_CHUNK):
        designs = [Design(id=f"e{i}", body=b, phase=phase) for i, b in enumerate(bodies[a:a + SCORE_CHUNK], a)]
        res = simulate_fn(designs, env, seconds=seconds, settle=settle)
        out += [float(r.displacement) if (r.stable and np.isfinite(r.displacement)) else 0.0 for r in res]
    return np.array(out)



def ws_name(shape: tuple[int, ...]) -> str:
    """A workspace as a name: (2, 2, 2) -> ``2x2x2``."""
    return "x".join(str(int(s)) for s in shape)


def cached_scores(cache: Path | None, shape: tuple[int, int, int], pattern: int, bodies: np.ndarray, env,
                  seconds, settle, simulate_fn=simulate) -> np.ndarray:
    """Enumerated scores of one pattern, read from / written to ``cache``
    (a directory; None: no cache). The file name fingerprints everything the
    scores depend on: workspace, pattern, environment, evaluation and settle
    times and the designs themselves."""
    if cache is None:
        return score_designs(bodies, pattern_phases(shape, pattern), env, seconds, settle, simulate_fn)
    import hashlib
    import json

    h = hashlib.sha256(json.dumps([env.to_dict(), seconds, settle], default=str, sort_keys=True).encode())
    h.update(bodies.tobytes())
    path = Path(cache) / f"scores_{ws_name(shape)}_p{int(pattern)}_{h.hexdigest()[:16]}.npy"
    if path.exists():
        log.info("%s pattern %d: scores read from %s", ws_name(shape), pattern, path)
        return np.load(path)
    scores = score_designs(bodies, pattern_phases(shape, pattern), env, seconds, settle, simulate_fn)
    Path(cache).mkdir(parents=True, exist_ok=True)
    with atomic_path(path, suffix=".npy") as tmp:
        np.save(tmp, scores)
    return scores

