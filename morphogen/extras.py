"""Optional extras: what a missing one costs, in one line.

Every command completes without its extras: a picture needs matplotlib
(``plot``), a recording rerun-sdk (``record``); without them the run writes
everything else and says, once, what it skipped and how to get it. TetGen
(``fast``) only speeds up the Delaunay build (Qhull is used without it).
"""

from __future__ import annotations

import importlib.util

#: The module each extra brings, by the extra's name.
MODULES = {"plot": "matplotlib", "record": "rerun", "fast": "tetgenpy"}


def has(extra: str) -> bool:
    """Whether the module of ``extra`` (a key of :data:`MODULES`) can be imported."""
    return importlib.util.find_spec(MODULES[extra]) is not None


def skipped(what: str, extra: str) -> str:
    """The line that says ``what`` was skipped for want of ``extra``."""
    return (f"{what} skipped: needs {MODULES[extra]} "
            f"(pip install 'morphogen[{extra}]')")
