#!/usr/bin/env python
"""Cold compile and warm start of the compiled simulator backend.

Runs fresh processes that import the backend and step a tiny design once
(pipeline.sim.numba_engine.warm_up), with numba's cache in an empty
temporary folder (NUMBA_CACHE_DIR): the first process compiles and writes
the cache (cold), the next ones load it (warm). Reports, for each, the
seconds warm_up() took and the whole process's wall time, median of
--repeats warm runs.

    python bench/bench_compile.py
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHILD = ("import time; t = time.perf_counter(); from pipeline.sim.numba_engine import warm_up; "
         "print(time.perf_counter() - t, warm_up())")


def one(cache: str) -> tuple[float, float, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t
    imp, warm = map(float, out.stdout.split())
    return imp, warm, wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as cache:
        cold = one(cache)
        warm = [one(cache) for _ in range(a.repeats)]
    res = {"cold_import_s": round(cold[0], 2), "cold_compile_s": round(cold[1], 2), "cold_process_s": round(cold[2], 2),
           "warm_import_s": round(statistics.median(w[0] for w in warm), 2),
           "warm_load_s": round(statistics.median(w[1] for w in warm), 2),
           "warm_process_s": round(statistics.median(w[2] for w in warm), 2)}
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
