"""Which simulator backend runs, and on how many threads (docs/simulator.md).

``numpy`` is the reference implementation (:mod:`pipeline.sim.engine`),
``numba`` the compiled one (:mod:`pipeline.sim.numba_engine`); both give the
same physics (tests/test_sim_backends.py). ``auto`` picks numba when it
imports and otherwise numpy, saying so once on stderr. Every stage that
simulates takes the same choice: ``--backend`` and ``--threads`` on the
command line, ``simulator: {backend, threads}`` in the workflow config, or
``simulate(..., backend=, threads=)``.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

from pipeline.errors import InputError

BACKENDS = ("auto", "numba", "numpy")
_warned = False
#: the process-wide choice a command sets once from its flags (configure);
#: simulate() calls without an explicit backend/threads use it
_default: dict[str, object] = {"backend": "auto", "threads": None}


class BackendError(InputError):
    """A bad backend or thread-count setting."""


def numba_available() -> bool:
    """Whether the compiled backend can be used (numba imports).

    Returns
    -------
    bool
        True when ``import numba`` succeeds.
    """
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def available_cpus() -> int:
    """CPUs this process may run on (its affinity mask, not the machine's count).

    Returns
    -------
    int
        ``len(os.sched_getaffinity(0))`` where available, else the machine's
        CPU count (at least 1).
    """
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class SimulatorChoice:
    backend: str     # numba | numpy (resolved)
    threads: int


def configure(backend: str | None = None, threads: int | None = None) -> SimulatorChoice:
    """Set the process-wide default (a command does this once, from
    ``--backend``/``--threads``); returns it resolved. None keeps ``auto`` /
    all available CPUs.

    Parameters
    ----------
    backend : {'auto', 'numba', 'numpy'} or None
        The default backend for later :func:`pipeline.sim.simulate` calls;
        None means ``auto``.
    threads : int or None
        Default thread count (>= 1); None means all available CPUs.

    Returns
    -------
    SimulatorChoice
        The choice resolved as :func:`resolve` does.

    Raises
    ------
    BackendError
        An unknown backend, a bad thread count, or ``numba`` requested but
        not installed.
    """
    choice = resolve(backend, threads)
    _default["backend"] = "auto" if backend is None else backend
    _default["threads"] = threads
    return choice


def resolve(backend: str | None = None, threads: int | None = None) -> SimulatorChoice:
    """Resolve ``auto`` and a default thread count; reject bad values.
    None takes the process-wide default (see :func:`configure`).

    Parameters
    ----------
    backend : {'auto', 'numba', 'numpy'} or None
        Requested backend (case-insensitive); None takes the process-wide
        default. ``auto`` is numba when it imports, else numpy with one
        warning on stderr.
    threads : int or None
        Requested threads (>= 1); None takes the process-wide default, then
        :func:`available_cpus`. Always 1 for numpy.

    Returns
    -------
    SimulatorChoice
        ``backend`` ('numba' or 'numpy') and ``threads``.

    Raises
    ------
    BackendError
        As for :func:`configure`.
    """
    global _warned
    if backend is None:
        backend = _default["backend"]  # type: ignore[assignment]
    if threads is None:
        threads = _default["threads"]  # type: ignore[assignment]
    name = str(backend).strip().lower()
    if name not in BACKENDS:
        raise BackendError(problem=f"simulator backend '{backend}': expected one of {', '.join(BACKENDS)}")
    if threads is not None:
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise BackendError(problem=f"simulator threads '{threads}': expected a whole number >= 1 (or null)")
    if name == "auto":
        if numba_available():
            name = "numba"
        else:
            name = "numpy"
            if not _warned:
                print("xenoloop: numba is not installed; simulating with the NumPy backend (slower)",
                      file=sys.stderr)
                _warned = True
    elif name == "numba" and not numba_available():
        raise BackendError(problem="simulator backend 'numba': numba is not installed "
                           "(pip install numba, or choose --backend numpy)")
    n = threads if threads is not None else available_cpus()
    if name == "numpy":
        n = 1                  # the NumPy step is one stream of array passes
    return SimulatorChoice(name, n)


def add_arguments(parser) -> None:
    """``--backend`` and ``--threads`` for a command that simulates.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser; gets a "simulator" argument group.
    """
    g = parser.add_argument_group("simulator")
    g.add_argument("--backend", choices=BACKENDS, default=None,
                   help="simulator backend: auto (numba when installed, else numpy; the default), "
                        "numba (compiled) or numpy (reference)")
    g.add_argument("--threads", type=int, default=None,
                   help="simulator threads (numba; default: the CPUs this process may use); "
                        "results do not depend on it")
