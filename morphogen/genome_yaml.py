"""Genome files as YAML: safe loading, duplicate keys and alias bombs refused, line numbers.

A genome is data from anyone: :func:`read_yaml` uses a safe loader (no tags, so no
code), refuses duplicate keys and files that expand past :data:`MAX_YAML_VALUES`
values through aliases, and keeps the composed node tree so that an error can
name the line of a field (:func:`line_of`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from morphogen.errors import GenomeError


class StrictSafeLoader(yaml.SafeLoader):
    """Safe YAML (no Python tags) that also refuses duplicate keys."""


_MERGE_TAG = "tag:yaml.org,2002:merge"


def _no_duplicates(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        if key_node.tag == _MERGE_TAG:  # `<<: *anchor`; construct_mapping merges it below
            continue
        if not isinstance(key_node, yaml.ScalarNode):
            raise yaml.constructor.ConstructorError(
                "while reading a mapping", node.start_mark,
                "a key must be a plain name, not a list or mapping", key_node.start_mark)
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                "while reading a mapping", node.start_mark,
                f"duplicate key {key!r} (first on line {seen[key] + 1})", key_node.start_mark)
        seen[key] = key_node.start_mark.line
    return loader.construct_mapping(node, deep=deep)


class _LibyamlStrictLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # type: ignore[misc]
    """:class:`StrictSafeLoader` on libyaml's parser (in PyYAML's wheels): the same nodes,
    marks and data, four times faster; its error messages are worded differently."""


for _loader in (StrictSafeLoader, _LibyamlStrictLoader):
    _loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _no_duplicates)


def _parsed(text: str, loader_class: type) -> tuple[Any, yaml.Node | None]:
    """(data, node tree) of one YAML document, composed once."""
    loader = loader_class(text)
    try:
        root = loader.get_single_node()
        return (loader.construct_document(root) if root is not None else None), root
    finally:
        loader.dispose()


def line_of(root: yaml.Node | None, path: tuple) -> int | None:
    """1-based line of the YAML node at ``path`` (or of its deepest existing parent)."""
    node, line = root, None
    for key in path:
        if node is None:
            break
        line = node.start_mark.line + 1
        nxt = None
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                if k.value == str(key):
                    nxt = v
                    line = k.start_mark.line + 1
                    break
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int):
            if 0 <= key < len(node.value):
                nxt = node.value[key]
        node = nxt
    if node is not None:
        line = node.start_mark.line + 1
    return line


def read_yaml(path: Path) -> tuple[Any, yaml.Node | None]:
    """The file's data and its composed node tree (for line numbers).

    Raises:
        GenomeError: unreadable, not YAML, a refused tag, a duplicate key, empty, or
            an alias bomb; the message names the file (and the line).
    """
    where = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        hint = (" (nor the name of a shipped genome: morphogen genomes lists them)"
                if len(path.parts) == 1 else "")
        raise GenomeError(f"{where}: no such file{hint}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise GenomeError(f"{where}: cannot be read as UTF-8 text: {exc}") from None
    try:
        try:
            data, root = _parsed(text, _LibyamlStrictLoader)
        except yaml.YAMLError:  # said again by the Python parser, whose words name the fault
            data, root = _parsed(text, StrictSafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = exc.problem or str(exc)
        if exc.context and problem.startswith("but "):  # "expected X, but found Y"
            problem = f"{exc.context}, {problem}"
        if "constructor" in problem and "tag" in problem:
            problem += " (genome files are plain data: YAML tags such as !!python/... are refused)"
        elif "'\\t'" in problem:
            problem += " (indent with spaces, not tabs)"
        raise GenomeError(f"{where}: {line}not valid genome YAML: {problem}") from None
    except yaml.YAMLError as exc:
        raise GenomeError(f"{where}: not valid YAML: {exc}") from None
    if data is None:
        raise GenomeError(f"{where}: the file is empty; a genome needs at least "
                          "`dimensions` and `modules`")
    size = expanded_size(root)
    if size > MAX_YAML_VALUES:
        raise GenomeError(f"{where}: expands to more than {MAX_YAML_VALUES:,} values through "
                          "YAML aliases (*name) of anchors (&name); refused (an alias bomb?)")
    return data, root


#: Most values (scalars, lists, mappings) a genome file may expand to through its aliases.
MAX_YAML_VALUES = 1_000_000


def expanded_size(root: yaml.Node | None) -> int:
    """Number of values the YAML tree stands for once every alias is expanded.

    Aliases compose to the same node object, so sizes are memoised per node: the
    count costs one visit per distinct node however large the expansion.
    """
    sizes: dict[int, int] = {}

    def size(node: yaml.Node) -> int:
        known = sizes.get(id(node))
        if known is not None:
            return known
        sizes[id(node)] = MAX_YAML_VALUES + 1  # a cycle counts as too large
        if isinstance(node, yaml.MappingNode):
            total = 1 + sum(size(k) + size(v) for k, v in node.value)
        elif isinstance(node, yaml.SequenceNode):
            total = 1 + sum(size(v) for v in node.value)
        else:
            total = 1
        sizes[id(node)] = total = min(total, MAX_YAML_VALUES + 1)
        return total

    return 0 if root is None else size(root)
