"""The compiled backend gives the same doubles from a fresh compile and from
Numba's cache (docs/simulator.md, "Per-voxel and per-link work"): the vector
link loop once did not, when FMA contraction let LLVM round its lanes and its
scalar remainder differently from one compile to the next."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("numba")

ROOT = Path(__file__).resolve().parents[1]

# a batch in water and one on land with self-collision, 400 steps each from
# the actuation's start; the hash of the final voxel and link state
SCRIPT = """
import hashlib
import numpy as np
from pipeline.design import make_design
from pipeline.sim import load_environment
from pipeline.sim.numba_engine import NumbaState
from pipeline.sim.topology import build_topology
rng = np.random.default_rng(4)
designs = []
for i in range(3):
    body = (rng.random((5, 5, 4)) < 0.75).astype(int) * rng.integers(1, 3, (5, 5, 4))
    body[2, 2, :] = 1
    designs.append(make_design(body, id=f"d{i}"))
topo = build_topology(designs)
h = hashlib.sha1()
for name, kw in (("water", {}), ("land", {"collisions": True})):
    env = load_environment(name).with_(settle_time=0.0, eval_time=400 * 0.0032,
                                       actuation_from_t0=True, **kw)
    st = NumbaState(topo, env)
    st.advance(0, 400)
    for a in (st.x, st.q, st.p, st.Zp, st.loads):
        h.update(a.tobytes())
print(h.hexdigest())
"""


@pytest.mark.slow
def test_fresh_compile_and_cache_load_give_the_same_doubles(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    run = lambda: subprocess.run([sys.executable, "-c", SCRIPT], env=env, cwd=ROOT, check=True,
                                 capture_output=True, text=True, timeout=600).stdout.strip()
    fresh = run()                  # compiles into the empty cache
    assert any((tmp_path / "cache").rglob("*.nbc"))
    assert run() == fresh          # loads from it
