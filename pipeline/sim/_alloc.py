"""Keep NumPy's step temporaries out of mmap (performance only).

A batched step allocates hundreds of short-lived arrays of 50-500 KB. glibc
serves allocations above its mmap threshold (128 KB at start) with a fresh
mmap and returns freed heap tops to the OS, so every step pays page faults
for memory it just gave back. Raising the two thresholds once keeps those
temporaries in the heap; measured +35 % voxel-steps/s on a 51-design batch
(bench/bench_sim.py). Results are unaffected. No-op where glibc is absent.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_done = False


def tune_allocator() -> bool:
    global _done
    if _done or not sys.platform.startswith("linux"):
        return _done
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        ok = bool(libc.mallopt(_M_MMAP_THRESHOLD, 32 * 1024 * 1024))
        ok &= bool(libc.mallopt(_M_TRIM_THRESHOLD, 128 * 1024 * 1024))
        _done = ok
    except (OSError, AttributeError):
        _done = False
    return _done
