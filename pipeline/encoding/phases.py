"""Phase offsets of volumetric actuation (thesis S6, S4.1, Figs. S2/S14).

Two modes, selected by ``generator.phase_mode``:

``random`` (pass 2, water, S6): every new random individual draws one
    offset per lattice cell from U(-pi/2, pi/2); its whole clade inherits
    them unchanged (mutation changes only which cells are empty, passive or
    contractile). The published code draws U(-1, 1) *cycles* instead; pass
    ``low=-2*pi, high=2*pi`` to reproduce that.
``cppn`` (pass 1, land): a second, independent CPPN with one output
    ``phase`` is co-evolved; its output, clipped to [-1, 1], is mapped
    linearly onto [low, high].
"""

from __future__ import annotations


import numpy as np

from pipeline.encoding.cppn import Genome, express
from pipeline.angles import PHASE_RANGE

PHASE_MODES = ("random", "cppn")
PHASE_LOW, PHASE_HIGH = PHASE_RANGE
PHASE_OUTPUTS = ("phase",)


def random_phases(shape: tuple[int, int, int], rng: np.random.Generator,
                  low: float = PHASE_LOW, high: float = PHASE_HIGH) -> np.ndarray:
    """One offset per lattice cell, U(low, high) radians (S6)."""
    return rng.uniform(low, high, size=tuple(int(s) for s in shape))


def upscale_phases(phase: np.ndarray, k: int) -> np.ndarray:
    """A k-times finer phase field: every sub-cell keeps its cell's offset."""
    out = np.asarray(phase, float)
    for ax in range(out.ndim):
        out = np.repeat(out, int(k), axis=ax)
    return out


def phases_from_cppn(genome: Genome, shape: tuple[int, int, int], upscale: int = 1,
                     low: float = PHASE_LOW, high: float = PHASE_HIGH) -> np.ndarray:
    """Express a phase CPPN on the lattice: clip(out, -1, 1) mapped onto
    [low, high] radians (pass 1, Fig. S2)."""
    out = express(genome, shape, upscale)[PHASE_OUTPUTS[0]]
    mid, half = 0.5 * (low + high), 0.5 * (high - low)
    return mid + half * np.clip(out, -1.0, 1.0)
