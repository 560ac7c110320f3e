"""Exceptions raised by morphogen, each naming what went wrong and where."""

from __future__ import annotations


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


class PluginError(MorphogenError):
    """A plugin is malformed (unknown hook name) or returned a bad value."""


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
