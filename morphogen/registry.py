"""Which plugins exist: built-ins, installed entry points, and ones passed to a run."""

from __future__ import annotations

import functools
import importlib.metadata
import os
import sys
import typing
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import pluggy

from morphogen import hookspecs
from morphogen.behaviour import Behaviour
from morphogen.errors import PluginError

ENTRY_POINT_GROUP = "morphogen.plugins"
#: The entry-point group that names the tuple of built-in plugins (pyproject.toml).
BUILTIN_GROUP = "morphogen.builtins"


@dataclass(frozen=True)
class PluginEntry:
    """One available plugin: the object holding its hooks and its declaration."""

    plugin: Any
    behaviour: Behaviour
    origin: str  # "builtin", "entry point <dist>", "passed to develop"


def new_manager() -> pluggy.PluginManager:
    """A plugin manager with morphogen's hook specifications."""
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    return pm


#: The probing plugin manager of each built-in or installed plugin, by the plugin object
#: (kept alive here, so its id is not reused): registered and checked once per process,
#: its ``declare_behaviour`` called each time (a declaration may read what is installed).
_PROBES: dict[int, tuple[Any, pluggy.PluginManager]] = {}


def _probe(plugin: Any, fallback_name: str) -> pluggy.PluginManager:
    """A plugin manager holding ``plugin`` alone, its hooks checked against the specs."""
    pm = new_manager()
    try:
        pm.register(plugin, name=f"probe:{fallback_name}")
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        raise PluginError(f"plugin {fallback_name!r}: {exc}") from exc
    return pm


def _declared(pm: pluggy.PluginManager, fallback_name: str) -> Behaviour:
    results = pm.hook.declare_behaviour()
    if not results:
        return Behaviour(name=fallback_name, scope="genome")
    behaviour = results[0]
    if not isinstance(behaviour, Behaviour):
        raise PluginError(
            f"plugin {fallback_name!r}: declare_behaviour returned {type(behaviour).__name__}, "
            "expected morphogen.Behaviour")
    return behaviour


def declared_behaviour(plugin: Any, fallback_name: str) -> Behaviour:
    """Call a plugin's ``declare_behaviour`` alone and check what it returned."""
    return _declared(_probe(plugin, fallback_name), fallback_name)


def installed_behaviour(plugin: Any, fallback_name: str) -> Behaviour:
    """:func:`declared_behaviour` of a built-in or installed plugin, its hooks checked once
    per process."""
    found = _PROBES.get(id(plugin))
    if found is None or found[0] is not plugin:
        found = _PROBES[id(plugin)] = (plugin, _probe(plugin, fallback_name))
    return _declared(found[1], fallback_name)


def plugin_name(plugin: Any) -> str:
    return str(getattr(plugin, "__name__", None) or type(plugin).__name__)


def _path_key() -> tuple[tuple[str, int], ...]:
    """``sys.path`` with each folder's modification time: what an entry-point scan reads
    (installing a distribution into a folder changes the folder's time)."""
    key = []
    for folder in sys.path:
        try:
            key.append((folder, os.stat(folder or ".").st_mtime_ns))
        except OSError:
            key.append((folder, -1))
    return tuple(key)


@functools.lru_cache(maxsize=32)
def _scan(group: str, path_key: tuple[tuple[str, int], ...]) -> tuple[Any, ...]:
    """The installed entry points of ``group`` as the folders of ``path_key`` hold them."""
    return tuple(sorted(importlib.metadata.entry_points(group=group), key=lambda e: e.name))


def load_entry_points(group: str) -> list[tuple[Any, str]]:
    """Load every installed entry point of ``group`` (behaviours, search tasks, ...).

    The one loader of installed plugins: :class:`PluginRegistry` reads
    ``morphogen.plugins``, :class:`morphogen.search.tasks.SearchRegistry`
    ``morphogen.search``.

    Returns:
        ``(object, origin)`` pairs sorted by entry-point name; ``origin`` is
        ``"entry point NAME (DIST)"``.

    Raises:
        PluginError: an entry point that fails to import, naming it and its target.
    """
    found = []
    for ep in _scan(group, _path_key()):
        try:
            obj = ep.load()
        except Exception as exc:  # a broken installed plugin must name itself
            raise PluginError(f"entry point {ep.name!r} ({ep.value}) failed to load: {exc}") \
                from exc
        dist = ep.dist.name if ep.dist is not None else "?"
        found.append((obj, f"entry point {ep.name} ({dist})"))
    return found


@functools.cache
def builtin_plugins() -> tuple[Any, ...]:
    """The built-in plugins, in registration order: the one tuple
    ``morphogen.plugins.BUILTIN_PLUGINS``, which the package names in its metadata
    (entry-point group :data:`BUILTIN_GROUP`), so the core never imports the plugins.

    Raises:
        PluginError: morphogen is not installed, so its metadata names none.
    """
    found = [obj for obj, _ in load_entry_points(BUILTIN_GROUP)]
    if not found:
        raise PluginError("no built-in plugins: morphogen is not installed (pip install -e "
                          f". in a source tree); they are found through its {BUILTIN_GROUP!r} "
                          "entry point")
    return tuple(plugin for group in found for plugin in group)


class PluginRegistry:
    """All plugins available to a run, by behaviour name."""

    def __init__(self, extra: Sequence[Any] = ()) -> None:
        self.entries: dict[str, PluginEntry] = {}
        sources: list[tuple[Any, str]] = [(p, "builtin") for p in builtin_plugins()]
        sources += load_entry_points(ENTRY_POINT_GROUP)
        sources += [(p, "passed to develop") for p in extra]
        self.extra_names: list[str] = []
        for plugin, origin in sources:
            if any(e.plugin is plugin for e in self.entries.values()):
                continue  # the same object twice (a built-in passed again) is one plugin
            probe = declared_behaviour if origin == "passed to develop" else installed_behaviour
            behaviour = probe(plugin, plugin_name(plugin))
            if behaviour.name in self.entries:
                other = self.entries[behaviour.name]
                raise PluginError(
                    f"two plugins declare the behaviour {behaviour.name!r}: "
                    f"{other.origin} and {origin}")
            self.entries[behaviour.name] = PluginEntry(plugin, behaviour, origin)
            if origin == "passed to develop":
                self.extra_names.append(behaviour.name)
        self.pm = new_manager()
        for name, entry in self.entries.items():
            self.pm.register(entry.plugin, name=name)
        columns: dict[str, str] = {}
        for entry in self.entries.values():
            for col in entry.behaviour.columns:
                if col.name in columns:
                    raise PluginError(
                        f"column {col.name!r} declared by both {columns[col.name]!r} "
                        f"and {entry.behaviour.name!r}")
                columns[col.name] = entry.behaviour.name

    def behaviours(self, scope: str | None = None) -> list[Behaviour]:
        """Declarations, optionally only those of one scope, in registration order."""
        return [e.behaviour for e in self.entries.values()
                if scope is None or e.behaviour.scope == scope]

    def expectation_kinds(self) -> list[Any]:
        """The built-in expectation kinds and those the plugins add (see the
        ``expectation_kinds`` hook), checked to be :class:`ExpectationKind`."""
        from morphogen.expect import EMBRYO_KINDS, ExpectationKind

        kinds = list(EMBRYO_KINDS)
        for found in self.pm.hook.expectation_kinds():
            for kind in found or ():
                if not isinstance(kind, ExpectationKind):
                    raise PluginError(f"expectation_kinds returned {type(kind).__name__}, "
                                      "expected morphogen.expect.ExpectationKind")
                kinds.append(kind)
        return kinds

    def division_kinds(self) -> list[Any]:
        """The division field kinds the plugins contribute (``division_kinds`` hook), in
        registration order: pydantic models with a ``kind: Literal[name]`` field, each
        name given once."""
        from pydantic import BaseModel

        kinds: dict[str, Any] = {}
        for found in reversed(self.pm.hook.division_kinds()):
            for kind in found or ():
                field = getattr(kind, "model_fields", {}).get("kind") \
                    if isinstance(kind, type) and issubclass(kind, BaseModel) else None
                names = typing.get_args(field.annotation) if field is not None else ()
                if len(names) != 1 or not isinstance(names[0], str):
                    raise PluginError(f"division_kinds returned {kind!r}, expected a "
                                      "pydantic model with a field kind: Literal[name]")
                if names[0] in kinds:
                    raise PluginError(f"two division kinds are named {names[0]!r}: "
                                      f"{kinds[names[0]].__qualname__} and {kind.__qualname__}")
                kinds[names[0]] = kind
        return list(kinds.values())

    def __getitem__(self, name: str) -> PluginEntry:
        return self.entries[name]

    def __iter__(self) -> Iterator[PluginEntry]:
        return iter(self.entries.values())
