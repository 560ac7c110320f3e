"""Progress of a sweep or search on stderr: evaluations done / total, best fitness.

On a terminal one line is redrawn (at most 10 times a second); otherwise
(a log file, ``nohup``) a line is printed at most every ``every`` seconds
and at the end.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any, TextIO


class EvalProgress:
    """Counts finished evaluations and shows them with the best fitness so far.

    Args:
        total: evaluations of the whole run.
        done: evaluations already finished (resumed), counted as done.
        best: best fitness among them (NaN: none).
        stream: default stderr.
        every: seconds between lines when not on a terminal.
        enabled: False shows nothing.
    """

    def __init__(self, total: int, *, done: int = 0, best: float = math.nan,
                 stream: TextIO | None = None, every: float = 10.0,
                 enabled: bool = True) -> None:
        self.stream = stream or sys.stderr
        self.total, self.done, self.best = total, done, best
        self.failed = 0
        self.resumed = done
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = enabled
        self.every = every
        self.t0 = time.monotonic()
        self._last = -math.inf
        self._drawn = False

    def update(self, row: dict[str, Any]) -> None:
        """Count one finished evaluation (its result row)."""
        self.done += 1
        fit = row.get("fitness")
        if row.get("status") != "ok":
            self.failed += 1
        elif isinstance(fit, float) and not (fit <= self.best):   # NaN best: take it
            self.best = fit
        self.draw()

    def line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(30 * frac)
        new = self.done - self.resumed
        elapsed = time.monotonic() - self.t0
        rate = 60 * new / elapsed if elapsed > 0 and new else 0.0
        eta = ""
        if rate > 0 and self.done < self.total:
            eta = f"  eta {(self.total - self.done) / rate:.1f} min"
        best = "-" if math.isnan(self.best) else f"{self.best:.4g}"
        return (f"[{bar:<30}] {self.done}/{self.total} evaluations  best {best}  "
                f"failed {self.failed}  {rate:.1f}/min{eta}")

    def draw(self, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self._last < (0.1 if self.tty else self.every) \
                and self.done < self.total:
            return
        self._last = now
        if self.tty:
            self.stream.write("\r" + self.line())
            self._drawn = True
        else:
            self.stream.write(self.line() + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
