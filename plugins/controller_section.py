"""The genome's ``controller`` section (see :mod:`morphogen.physics.controller_settings`).

Like ``physics``, a section of the genome with no hooks of development: it is
read by the controllers of the physical phase. Its ``legs`` and ``hooves`` take
the built-in kinds and those the installed physics plugins register
(``ControllerKind.part``, the ``controller_kinds`` hook). Its one check ties it to the
other sections: ratchet hooves need a hoof rigid with its leg.
"""

from __future__ import annotations

from typing import Any

from morphogen import Behaviour, hookimpl
from morphogen.physics.controller_settings import controller_settings_model


@hookimpl
def declare_behaviour() -> Behaviour:
    from morphogen.physics.registry import physics_registry

    params = controller_settings_model(physics_registry().genome_variants())
    return Behaviour(name="controller", params=params, scope="section",
                     default=True, description="What decides the muscles and contacts from "
                     "time and sensors, every frame: the gait, how the legs read it, the "
                     "hooves' contact rule.")


@hookimpl
def check_genome(genome: Any) -> list[str] | None:
    physics = getattr(genome, "physics", None)
    if genome.controller.ratchet is None or physics is None:
        return None
    if physics.horseshoe == 1.0 or physics.backend == "softbody":
        return ["controller.hooves: ratchet hooves need a hoof rigid with its leg "
                "(physics.horseshoe > 1 and a backend other than softbody): its direction "
                "ahead is read from the leg's orientation"]
    return None
