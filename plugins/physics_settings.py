"""The genome's ``physics`` section: materials and numerics of the physical phase.

The physical phase (``morphogen/physics``) contributes its settings to the genome
schema the way behaviours contribute their parameters, so the core's schema
(``morphogen/genome.py``) knows nothing of it. The section has no hooks: it is
read by ``morphogen.behave`` and ``morphogen run --physics``, not by development.
"""

from __future__ import annotations

from morphogen import Behaviour, hookimpl
from morphogen.physics.settings import PhysicsSettings


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="physics", params=PhysicsSettings, scope="section", default=True,
                     description="Materials and numerics of the physical phase (morphogen run "
                     "--physics, morphogen.behave).")
