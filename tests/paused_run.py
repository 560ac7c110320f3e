"""``morphogen`` in a process that stops at a point it reports, to be killed there.

    python tests/paused_run.py MARKER WHEN ARGS...

runs ``morphogen ARGS...``; WHEN is ``step:N`` (after development step N,
before the checkpoint of that step, if one is due) or ``frame:N`` (after
frame N of the physical phase). There the process writes MARKER (atomically:
``step N`` or ``frame N``, and its pid) and waits for a signal, forever. A
test starts it with :func:`start`, which returns once MARKER is there (a
bounded poll), and kills it: the kill lands at that point whatever the
machine's speed. A run that never gets there runs to its end, without MARKER.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

#: The longest wait for a run to reach its point, s (a bound, not a timing).
PATIENCE = 600


def start(marker: Path, when: str, args: list[str]) -> subprocess.Popen:
    """``morphogen ARGS`` in a new process, returned once it waits at ``when``.

    Raises:
        AssertionError: it ended, or took over :data:`PATIENCE` s, before (then killed).
    """
    proc = subprocess.Popen([sys.executable, __file__, str(marker), when, *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + PATIENCE
    try:
        while not marker.exists():
            assert proc.poll() is None, f"the run ended (exit {proc.returncode}) before {when}"
            assert time.monotonic() < deadline, f"the run did not reach {when} in {PATIENCE} s"
            time.sleep(0.02)
    except BaseException:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        raise
    assert marker.read_text().split()[:2] == when.split(":"), "stopped elsewhere"
    return proc


def _stop_here(marker: Path, where: str) -> None:
    partial = marker.with_name(marker.name + ".part")
    partial.write_text(f"{where}\n{os.getpid()}\n")
    partial.replace(marker)
    while True:
        signal.pause()


def _pause_at_step(marker: Path, step: int) -> None:
    from morphogen import engine

    advance = engine.step

    def stepping(model: Any, data: Any) -> Any:
        reason = advance(model, data)
        if data.step == step:
            _stop_here(marker, f"step {step}")
        return reason

    engine.step = stepping


def _pause_at_frame(marker: Path, frame: int) -> None:
    from morphogen.physics import embryo_run, simulate

    behave = simulate.behave

    def behaving(*args: Any, on_frame: Any = None, **kwargs: Any) -> Any:
        frames = 0

        def seen(t: float, positions: Any) -> None:
            nonlocal frames
            if on_frame is not None:
                on_frame(t, positions)
            frames += 1
            if frames == frame:
                _stop_here(marker, f"frame {frame}")

        return behave(*args, on_frame=seen, **kwargs)

    simulate.behave = embryo_run.behave = behaving  # the pipeline's and the public one


def main(argv: list[str]) -> int:
    marker, when, *args = argv
    kind, _, number = when.partition(":")
    {"step": _pause_at_step, "frame": _pause_at_frame}[kind](Path(marker), int(number))
    from morphogen.cli import main as morphogen

    return morphogen(args)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
