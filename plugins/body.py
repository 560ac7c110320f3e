"""The structure plugin's part of ``compile_body``: a born embryo's tissues and muscles.

An ordinary physics plugin (the ``body_tissues`` hook of
:mod:`morphogen.physics.hookspecs`): it reads the structural fields and gaits
of the genome's ``behaviours.structure`` blocks (see
:mod:`morphogen.plugins.structure`) and answers for every genome that has one.
"""

from __future__ import annotations

from typing import Any

from morphogen.plugins.structure import born_tissues

from morphogen.hookspecs import hookimpl
from morphogen.physics.compile import Tissues


@hookimpl
def body_tissues(embryo: Any, genome: Any) -> Tissues | None:
    return born_tissues(embryo, genome)
