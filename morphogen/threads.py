"""How many threads the compiled loops of large graphs use.

The count is, in this order: what :func:`set_count` set (the CLI's ``--threads``),
the environment variable ``MORPHOGEN_THREADS``, or every core this process may run
on. The loops give the same bits on any count (:mod:`morphogen._numba_parallel`);
graphs under ``kernels.PARALLEL_MIN_CELLS`` cells, or a count of 1, run the
one-thread loops. The threads are numba's ``workqueue`` layer, which ships with
numba on every platform, unless ``NUMBA_THREADING_LAYER`` names another (``omp``,
``tbb``): the same bits on any. It allows one launching thread per process, so
threads developing embryos side by side in one process, like worker processes,
each use a count of 1 (the CLI gives the workers of sweep, evolve and
``test --workers`` that).
"""

from __future__ import annotations

import os
from typing import Any

from morphogen.errors import UsageError

#: The environment variable that sets the count (an integer >= 1).
ENV = "MORPHOGEN_THREADS"

_count: int | None = None  # set by set_count; None: the environment's or the cores


def cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS tells it)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except (AttributeError, OSError):
        return max(os.cpu_count() or 1, 1)


def parse(text: str, where: str) -> int:
    """An integer >= 1 from ``text``; a UsageError naming ``where`` otherwise."""
    try:
        value = int(text.strip())
    except ValueError:
        raise UsageError(f"{where}: expected a number of threads (an integer >= 1), got "
                         f"{text!r}") from None
    if value < 1:
        raise UsageError(f"{where}: expected a number of threads (an integer >= 1), got "
                         f"{value}")
    return value


def from_env() -> int | None:
    """``MORPHOGEN_THREADS`` as a count, None when unset or empty; a UsageError when it
    is not an integer >= 1."""
    text = os.environ.get("MORPHOGEN_THREADS", "")
    return parse(text, f"the environment variable {ENV}") if text.strip() else None


def count() -> int:
    """The threads the compiled loops use now (>= 1)."""
    if _count is not None:
        return _count
    env = from_env()
    return env if env is not None else cores()


def set_count(n: int | None) -> None:
    """Use ``n`` threads from now on in this process (None: the environment's or every
    core again)."""
    global _count
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise UsageError(f"threads: expected an integer >= 1, got {n!r}")
    _count = n


def prepare_numba() -> None:
    """Before numba is imported: let it start as many threads as asked (it fixes its
    pool size at import from ``NUMBA_NUM_THREADS``, by default the cores)."""
    wanted = count()
    if wanted > cores() and "NUMBA_NUM_THREADS" not in os.environ:
        os.environ["NUMBA_NUM_THREADS"] = str(wanted)


def configure_numba(numba: Any) -> int:
    """After numba is imported, before its first parallel loop: the ``workqueue`` layer
    unless ``NUMBA_THREADING_LAYER`` names one; returns the most threads its pool has
    (``NUMBA_NUM_THREADS``)."""
    if "NUMBA_THREADING_LAYER" not in os.environ:
        numba.config.THREADING_LAYER = "workqueue"
    return int(numba.config.NUMBA_NUM_THREADS)
