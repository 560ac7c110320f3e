"""The physics plugins of a process: who gives a born embryo its tissues, the controllers.

See :mod:`morphogen.physics.hookspecs` for the hooks. The built-in plugins are
``morphogen.plugins.PHYSICS_PLUGINS``; installed ones come from the
entry-point group ``morphogen.physics``; more can be passed in (tests, a
script's own controller).
"""

from __future__ import annotations

import functools
import typing
from collections.abc import Sequence
from typing import Any

import pluggy

from morphogen.errors import PluginError
from morphogen.hookspecs import PROJECT
from morphogen.physics import hookspecs
from morphogen.physics.controller import ControllerKind
from morphogen.registry import load_entry_points


class PhysicsRegistry:
    """Every physics plugin available to a run, and the controllers they offer.

    Args:
        extra: plugin objects (modules, instances) added to the built-ins and
            the installed ones.

    Raises:
        PluginError: a plugin implements a hook that is not a physics hook, two
            controllers share a name, or ``controller_kinds`` returned something
            other than :class:`ControllerKind`.
    """

    def __init__(self, extra: Sequence[Any] = ()) -> None:
        from morphogen.plugins import PHYSICS_PLUGINS

        self.pm = pluggy.PluginManager(PROJECT)
        self.pm.add_hookspecs(hookspecs)
        sources: list[tuple[Any, str]] = [(p, "builtin") for p in PHYSICS_PLUGINS]
        sources += load_entry_points(hookspecs.ENTRY_POINT_GROUP)
        sources += [(p, "passed in") for p in extra]
        for plugin, origin in sources:
            if self.pm.is_registered(plugin):
                continue  # the same object twice is one plugin
            self.pm.register(plugin, name=f"{origin}:{id(plugin)}")
        try:
            self.pm.check_pending()
        except pluggy.PluginValidationError as exc:
            raise PluginError(f"physics plugin: {exc}") from exc
        self.controllers: dict[str, ControllerKind] = {}
        for found in reversed(self.pm.hook.controller_kinds()):  # registration order
            for kind in found or []:
                if not isinstance(kind, ControllerKind):
                    raise PluginError(f"controller_kinds returned {type(kind).__name__}, "
                                      "expected morphogen.physics.controller.ControllerKind")
                if kind.name in self.controllers:
                    raise PluginError(f"two physics plugins declare the controller "
                                      f"{kind.name!r}")
                _check_variant(kind)
                self.controllers[kind.name] = kind

    def genome_variants(self) -> tuple[tuple[str, Any], ...]:
        """(part, params) of every controller that is a genome variant, in registration
        order (see :class:`ControllerKind`)."""
        return tuple((k.part, k.params) for k in self.controllers.values()
                     if k.part is not None)

    def tissues(self, embryo: Any, genome: Any) -> Any:
        """The first plugin's :class:`~morphogen.physics.compile.Tissues` of ``embryo``
        under ``genome``, or None (see the ``body_tissues`` hook)."""
        return self.pm.hook.body_tissues(embryo=embryo, genome=genome)

    def controller(self, name: str) -> ControllerKind:
        """The controller ``name``.

        Raises:
            ValueError: naming it and the known ones.
        """
        try:
            return self.controllers[name]
        except KeyError:
            raise ValueError(f"controller {name!r}: not a controller (known: "
                             f"{', '.join(sorted(self.controllers))})") from None


#: The kinds of the built-in variants of the controller section, which no plugin may take.
BUILT_IN_KINDS = {"legs": ("clock", "load_feedback", "compass"),
                  "hooves": ("plain", "ratchet")}


def _check_variant(kind: ControllerKind) -> None:
    """Refuse a genome variant whose part, params or kind literal do not fit."""
    if kind.part is None and kind.params is None:
        return
    where = f"controller {kind.name!r}"
    if kind.part not in BUILT_IN_KINDS or kind.params is None:
        raise PluginError(f"{where}: a genome variant needs part 'legs' or 'hooves' and "
                          f"params (got part {kind.part!r}, params {kind.params!r})")
    field = getattr(kind.params, "model_fields", {}).get("kind")
    if field is None or typing.get_args(field.annotation) != (kind.name,):
        raise PluginError(f"{where}: its params model needs a field kind: "
                          f"Literal[{kind.name!r}]")
    if kind.name in BUILT_IN_KINDS[kind.part]:
        raise PluginError(f"{where}: {kind.name!r} is a built-in kind of "
                          f"controller.{kind.part}")


@functools.cache
def physics_registry(extra: tuple[Any, ...] = ()) -> PhysicsRegistry:
    """The physics registry of this process for these ``extra`` plugins (built once)."""
    return PhysicsRegistry(extra)
