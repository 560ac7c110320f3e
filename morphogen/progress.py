"""A one-line progress bar on stderr for long runs (only on a terminal)."""

from __future__ import annotations

import sys
import time
from typing import Any


class StepProgress:
    """Called after every step; redraws at most ten times a second.

    Shows steps done against the step limit and the number of cells.
    """

    def __init__(self, sim: Any, steps: int | None = None, stream: Any = None) -> None:
        self.stream = stream or sys.stderr
        self.total = int(steps or sim.genome.development.limits.max_steps)
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last = 0.0
        self._drawn = False

    def __call__(self, sim: Any) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last < 0.1:
            return
        self._last = now
        frac = min(sim.step / self.total, 1.0)
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r[{bar:<30}] step {sim.step}/{self.total}  cells {sim.state.n}")
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
