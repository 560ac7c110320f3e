"""``import pybullet`` without its ``pybullet build time: ...`` banner.

The banner is printed by pybullet's C module on import, straight to a file
descriptor of the process (standard error here), once per process: once per
run and once per Dask worker. Both standard streams go to ``/dev/null`` for
the import alone; an import that fails still raises its ``ImportError``.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from types import ModuleType


@contextlib.contextmanager
def output_silenced() -> Iterator[None]:
    """File descriptors 1 and 2 point to ``/dev/null`` inside the block."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        for fd, copy in zip((1, 2), saved, strict=True):
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


def import_pybullet() -> ModuleType:
    """The ``pybullet`` module, imported without its banner."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    with output_silenced():
        import pybullet
    return pybullet
