"""One batch from start to finish on either backend (thesis S5.2, S6).

The driver owns the schedule that both backends share: settling, then
evaluation; floor-contact samples at ``contact_sample_rate`` over the
evaluation period; trajectory frames; observer calls; and the per-design
observables of :class:`pipeline.sim.results.SimResult`. A backend only
advances the state by a range of steps.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.design import Design
from pipeline.sim.backend import resolve
from pipeline.sim.environment import Environment
from pipeline.sim.results import SimResult, Trajectory
from pipeline.sim.topology import build_topology


def com(st) -> np.ndarray:
    """(B, 3) centre of mass (plain mean of voxel centres: equal masses).

    Parameters
    ----------
    st : BatchState or NumbaState
        A backend's state (``topo`` and voxel positions ``x`` of shape (3, N)).

    Returns
    -------
    ndarray, shape (B, 3)
        Centre of mass of each design of the batch (m).
    """
    topo = st.topo
    n = np.diff(topo.offsets).astype(float)
    return np.stack([np.bincount(topo.design_of, weights=st.x[k], minlength=topo.n_designs) / n
                     for k in range(3)], axis=1)


def make_stepper(topo, env: Environment, external_force=None, backend: str = "numpy", threads: int = 1):
    """A backend's stepper and the state observers see, for one batch.

    Parameters
    ----------
    topo : Topology
        The batch's voxels and links.
    env : Environment
        Physical constants and run length.
    external_force : ndarray, shape (3, N), optional
        Constant world-frame force per voxel (N).
    backend : {'numpy', 'numba'}
        Resolved backend name.
    threads : int
        Threads for the compiled backend.

    Returns
    -------
    stepper, state
        ``stepper.advance(k0, k1)`` runs steps k0..k1-1; ``state`` holds the
        voxel arrays (``x``, ``p``, ``q``, ``h``, ``s``, ``static``). On
        numba they are the same object.
    """
    if backend == "numba":
        from pipeline.sim.numba_engine import NumbaState
        st = NumbaState(topo, env, external_force, threads=threads)
        return st, st
    from pipeline.sim.engine import NumpyStepper
    stepper = NumpyStepper(topo, env, external_force)
    return stepper, stepper.state


def run_batch(designs: list[Design], env: Environment, record: float | None = None,
              observer=None, external_force: np.ndarray | None = None,
              backend: str | None = None, threads: int | None = None,
              topo=None) -> list[SimResult]:
    """Simulate designs together for settle + evaluation steps (S5.2).

    ``observer(k, state)`` is called before step k (and once after the last
    step with k = total) and may read or set the state (``x``, ``p``, ``q``,
    ``h``, ``s``, ``static``; tests use it to set initial velocities).
    ``external_force`` (3, N) is a constant world-frame force per voxel
    (F_ext of the voxel update; the friction checks use it). ``topo``: a
    prebuilt topology of the designs (a scene, :mod:`pipeline.sim.scene`).

    Parameters
    ----------
    designs : list of Design
        The designs, one result each, in this order.
    env : Environment
        Physics, time step, settle and evaluation times.
    record : float, optional
        Frames per simulated second of a recorded trajectory (the final state
        always included); None records none.
    observer : callable, optional
        ``observer(k, state)``, as above; with one the driver stops every step.
    external_force : ndarray, shape (3, N), optional
        Constant world-frame force per voxel.
    backend : {'auto', 'numba', 'numpy'}, optional
        Simulator backend (:func:`pipeline.sim.backend.resolve`).
    threads : int, optional
        Threads of the numba backend.
    topo : Topology, optional
        Prebuilt topology of ``designs``; built from them when None.

    Returns
    -------
    list of SimResult
        One per design: planar displacement from the end of settling, centre
        of mass, floor-contact fraction, stability and (with ``record``) the
        trajectory.
    """
    choice = resolve(backend, threads)
    topo = build_topology(designs) if topo is None else topo
    stepper, st = make_stepper(topo, env, external_force, choice.backend, choice.threads)
    dt = env.time_step
    n_settle, n_eval = env.settle_steps, env.eval_steps
    total = n_settle + n_eval
    # floor-contact samples at contact_sample_rate over the evaluation period
    n_samples = int(math.floor(env.eval_time * env.contact_sample_rate + 1e-9))
    sample_steps = {n_settle + int(round(j / env.contact_sample_rate / dt)) for j in range(n_samples)}
    sample_steps = {k for k in sample_steps if k < total}
    stepper.set_samples(sample_steps)
    n_contact_samples = len(sample_steps) if env.floor else 0
    rec_steps: list[int] = []
    if record:
        every = 1.0 / (record * dt)
        rec_steps = sorted({int(round(j * every)) for j in range(int(total / every) + 1)
                            if int(round(j * every)) <= total} | {total})  # always the final state
    rec_set = set(rec_steps)
    rec_pos: list[np.ndarray] = []
    # the driver stops the backend only where it must look at the state
    stops = sorted(rec_set | {n_settle, total}) if observer is None else list(range(total + 1))
    com_initial = com(st)
    com_start = com_initial.copy()
    k = 0
    for nxt in stops:
        stepper.advance(k, nxt)
        k = nxt
        if k in rec_set:
            rec_pos.append(st.x.T.copy())
        if observer is not None:
            observer(k, st)
        if k == n_settle:
            com_start = com(st)
    com_end = com(st)
    contact_hits = stepper.contact_hits
    results = []
    for b, d in enumerate(designs):
        ok = not stepper.unstable[b]
        dxy = (com_end[b, :2] - com_start[b, :2]) if ok else np.zeros(2)
        traj = None
        if record:
            sl = slice(topo.offsets[b], topo.offsets[b + 1])
            pos = np.stack([p[sl] for p in rec_pos]) if rec_pos else np.zeros((0, d.n_voxels, 3))
            traj = Trajectory(t=np.asarray(rec_steps[:len(rec_pos)], float) * dt,
                              com=pos.mean(axis=1), pos=pos)
        results.append(SimResult(
            id=d.id,
            displacement=float(np.hypot(dxy[0], dxy[1])),
            displacement_xy=(float(dxy[0]), float(dxy[1])),
            com_initial=tuple(float(v) for v in com_initial[b]),
            com_start=tuple(float(v) for v in com_start[b]),
            com_end=tuple(float(v) for v in com_end[b]),
            contact_fraction=(float(contact_hits[b] / n_contact_samples) if n_contact_samples else 0.0),
            steps=total, settle_steps=n_settle, dt=dt, stable=ok, n_voxels=d.n_voxels,
            error=None if ok else f"unstable: {stepper.unstable_reason(b)}",
            trajectory=traj, backend=choice.backend))
    return results
