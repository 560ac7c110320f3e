"""Built-in behaviours: ordinary plugins that use only public hooks."""

from morphogen.plugins import (
    adhesion,
    body,
    controller_section,
    controllers,
    division,
    environment,
    gradients,
    grn,
    links,
    meristem,
    physics_settings,
    recorder,
    structure,
)

#: Every built-in plugin, in registration order.
BUILTIN_PLUGINS = (links, adhesion, division, meristem, gradients, grn, structure, recorder,
                   environment, physics_settings, controller_section)

#: The built-in physics plugins (hooks of morphogen.physics.hookspecs), in registration
#: order.
PHYSICS_PLUGINS = (body, controllers)
