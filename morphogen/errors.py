"""Exceptions raised by morphogen, each naming what went wrong and where."""

from __future__ import annotations

import contextlib
import os
import signal
import threading


class MorphogenError(Exception):
    """Base class of every error morphogen raises on purpose."""


class GenomeError(MorphogenError, ValueError):
    """A genome file or mapping is malformed.

    The message names the file (when there is one), the field path of every
    problem (``modules.body.sa.r_c``) and what was expected.
    """

    def __init__(self, message: str, *, source: str | None = None,
                 problems: list[str] | None = None) -> None:
        super().__init__(message)
        self.source = source
        self.problems = list(problems or [message])


class UsageError(MorphogenError, ValueError):
    """A command-line argument (or the keyword argument it stands for) is wrong.

    Raised for what the user typed, not for what a file holds: a malformed
    ``--vary``, ``--param`` or ``--budget``, an unknown ``--task`` or
    ``--fitness``, an ``--out`` folder holding another run. The message starts
    with, or names, the argument (``--repeats must be >= 1, got 0``); the
    ``morphogen`` command prints it and exits 2. Problems of a genome file stay
    :class:`GenomeError`.
    """


class OutputError(MorphogenError, OSError):
    """An output file could not be written: a full disk, no permission, a missing folder.

    ``str()`` is ``cannot write FILE: CAUSE`` (``cannot write out/q/embryo.npz: No
    space left on device``); ``filename`` is the file meant (its final name, not
    a temporary one), ``errno`` and ``strerror`` the cause. The ``morphogen``
    command prints it as one line and exits 1. Nothing is left under the final
    name by the write that failed.
    """

    def __init__(self, errno: int | None, strerror: str, filename: str, *rest: object) -> None:
        super().__init__(errno, strerror, filename, *rest)

    @classmethod
    def of(cls, path: str | os.PathLike[str], cause: OSError) -> OutputError:
        """The error of writing ``path`` that failed with ``cause``."""
        return cls(cause.errno, cause.strerror or str(cause), os.fspath(path))

    def __str__(self) -> str:
        return f"cannot write {self.filename}: {self.strerror}"


class PluginError(MorphogenError):
    """A plugin is malformed (unknown hook name), returned a bad value, raised or overran.

    Attributes (when raised during a run):
        step: the step at which it happened, or None.
        plugin: the plugin's name, hook: the hook it was in, or None.
        last_good: the state at the start of the hook, as a dict of arrays, or None.
    """

    def __init__(self, message: str, *, step: int | None = None, plugin: str | None = None,
                 hook: str | None = None, last_good: dict | None = None) -> None:
        super().__init__(message)
        self.step = step
        self.plugin = plugin
        self.hook = hook
        self.last_good = last_good


@contextlib.contextmanager
def plugin_deadline(seconds: float | None, plugin: str, hook: str, step: int):
    """Interrupt the block with a PluginError after ``seconds`` (main thread only).

    SIGALRM stops Python code that hangs; elsewhere (worker threads, no
    SIGALRM) the caller's check after the hook returns still applies.
    """
    usable = (seconds is not None and hasattr(signal, "setitimer")
              and threading.current_thread() is threading.main_thread())
    if not usable:
        yield
        return

    def overrun(signum, frame):
        raise PluginError(f"plugin {plugin!r} still ran in {hook} at step {step} after "
                          f"development.limits.plugin_time_limit = {seconds:g} s", step=step,
                          plugin=plugin, hook=hook)

    previous = signal.signal(signal.SIGALRM, overrun)
    assert seconds is not None
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


class SimulationError(MorphogenError):
    """The simulation became numerically unstable.

    Attributes:
        step: the step at which the problem was detected.
        cells: indices of the worst cells (at most ten).
        suggested_dt: a time step likely to be stable, when one can be estimated.
        last_good: the last state known to be good, as a dict of arrays, or None.
    """

    def __init__(self, message: str, *, step: int, cells: list[int],
                 suggested_dt: float | None = None,
                 last_good: dict | None = None) -> None:
        super().__init__(message)
        self.step = step
        self.cells = cells
        self.suggested_dt = suggested_dt
        self.last_good = last_good
