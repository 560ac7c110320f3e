"""Built-in behaviours: ordinary plugins that use only public hooks."""

from morphogen.plugins import adhesion, division, links

#: Every built-in plugin, in registration order.
BUILTIN_PLUGINS = (links, adhesion, division)
