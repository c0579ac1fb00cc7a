"""Run many designs through the simulator and measure what the stages need
(thesis S5.2 performance, S6 floor contact; docs/physics.md).

Observables per design:

``com_initial``      centre of mass before step 0
``com_start``        centre of mass at the end of settling (before the first
                     evaluation step); the reference point of S5.2
``com_end``          centre of mass after the last step
``displacement``     planar distance |com_end - com_start|_xy (m), S5.2
``contact_fraction`` share of samples (``contact_sample_rate`` Hz, 100 by
                     default, over the evaluation period) at which any voxel
                     touches the floor, S6
``stable``           False when the run diverged (NaN, runaway energy, voxel
                     through the floor, strain > 100); such a design scores
                     displacement 0 and never poisons the rest of the batch

Trajectories (``record=RATE``) are sampled at RATE Hz from t = 0 (settling
included), plus the final state as the last frame: ``t`` (T,), ``com`` (T, 3), ``pos`` (T, N, 3) for
the design's voxels in body order (C order over ``body[x][y][z]``).
"""

from __future__ import annotations

from typing import Sequence

from pipeline.design import Design
from pipeline.sim.backend import resolve
from pipeline.sim.environment import Environment, load_environment
from pipeline.sim.results import SimResult, Trajectory  # noqa: F401  (re-exported)

#: the NumPy backend simulates designs in chunks of about this many voxels:
#: a step costs ~1 ms of NumPy call overhead whatever its size, so chunks
#: must be large; beyond this the step streams from memory either way and
#: nothing is gained (measured with bench/bench_sim.py, see bench/RESULTS.md).
#: The compiled backend steps each design on its own and takes the whole
#: list as one batch, so that its threads share the work evenly.
DEFAULT_CHUNK_VOXELS = 16384


def _chunks(designs: Sequence[Design], chunk_voxels: int) -> list[list[int]]:
    out: list[list[int]] = []
    cur: list[int] = []
    n = 0
    for i, d in enumerate(designs):
        v = d.n_voxels
        if cur and n + v > chunk_voxels:
            out.append(cur)
            cur, n = [], 0
        cur.append(i)
        n += v
    if cur:
        out.append(cur)
    return out


def simulate(designs: Sequence[Design] | Design, env: Environment | str | None = None, *,
             seconds: float | None = None, settle: float | None = None,
             record: float | None = None, chunk_voxels: int | None = None,
             backend: str | None = None, threads: int | None = None,
             progress: bool = False) -> list[SimResult]:
    """Simulate designs as one batch (thesis S3, S5.2; docs/physics.md).

    Parameters
    ----------
    designs : sequence of Design (or one Design)
    env : Environment, preset name or environment file (default ``water``)
    seconds : evaluation time override (s)
    settle : settle time override (s)
    record : trajectory sample rate in Hz, or None for no trajectory
    chunk_voxels : voxels per simulated chunk (performance only; results do
        not depend on it: a design gives the same numbers alone or in a
        batch). Default: DEFAULT_CHUNK_VOXELS on numpy, one batch on numba
    backend : ``auto`` (numba when it imports, else numpy), ``numba`` or
        ``numpy``; None: the process-wide choice (``--backend``, default auto)
    threads : threads for the numba backend (default: the CPUs this
        process may use); results do not depend on it

    Returns
    -------
    list of SimResult, in input order.
    """
    from pipeline.sim.run import run_batch

    choice = resolve(backend, threads)
    if chunk_voxels is None:
        chunk_voxels = DEFAULT_CHUNK_VOXELS if choice.backend == "numpy" else 1 << 62
    if isinstance(designs, Design):
        designs = [designs]
    env = load_environment(env)
    if seconds is not None:
        env = env.with_(eval_time=float(seconds))
    if settle is not None:
        env = env.with_(settle_time=float(settle))
    results: list[SimResult | None] = [None] * len(designs)
    for idx in _chunks(designs, chunk_voxels):
        for i, r in zip(idx, run_batch([designs[i] for i in idx], env, record=record,
                                           backend=choice.backend, threads=choice.threads)):
            results[i] = r
    return results  # type: ignore[return-value]
