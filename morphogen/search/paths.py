"""Dotted paths into genome data, and the ``--vary`` syntax of sweeps.

A path names one field of a genome file: mapping keys and list indices
joined by dots, ``development.modules.body.behaviours.gradients.g_max`` or
``development.modules.body.behaviours.grn.segmentation.0.threshold`` (``[0]`` is accepted
for an index too). Overrides are applied to plain genome *data* (the YAML
file's mapping), which is then validated by :func:`morphogen.load_genome` like
any file: the genome model itself is built dynamically and cannot be pickled,
plain data can be sent to Dask workers.

A sweep axis (``--vary``) is ``PATH[+PATH...]=VALUES``: VALUES are
comma-separated YAML scalars (``4,6,8``, ``0.5,1e-1``, ``true``). Paths joined
by ``+`` are *tied*: they move together, one value each from ``a/b`` (one
value per path, in order) or the same value for all from a plain ``v``::

    development.modules.body.behaviours.gradients.g_max=4,5,6,7,8
    development.modules.short_limb.behaviours.gradients.g_max+development.modules.long_limb.behaviours.gradients.g_max=8/12,10/14,12/16
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from morphogen.errors import GenomeError, UsageError
from morphogen.genome import is_block_path
from morphogen.migrate import is_v1, migrate, migrate_path

_PART = re.compile(r"\[([^\[\]]+)\]|([^.\[\]]+)")


def split_path(path: str) -> tuple[str | int, ...]:
    """``'a.b[0].c'`` or ``'a.b.0.c'`` -> ``('a', 'b', 0, 'c')``.

    A key holding a dot is written in brackets: ``gait.groups[WSF.F].phase``.

    Raises:
        GenomeError: for an empty path or an empty component.
    """
    text = path.strip()
    parts: list[str | int] = []
    pos = 0
    ok = bool(text)
    while ok and pos < len(text):
        if parts and text[pos] == ".":
            pos += 1
        m = _PART.match(text, pos)
        if m is None:
            ok = False
            break
        word = m.group(1) if m.group(1) is not None else m.group(2)
        parts.append(int(word) if word.isdigit() else word)
        pos = m.end()
    if not ok or not parts:
        raise GenomeError(f"{path!r}: not a dotted genome path (e.g. "
                          "development.modules.body.behaviours.gradients.g_max)")
    return tuple(parts)


def join_path(keys: Sequence[str | int]) -> str:
    """The inverse of :func:`split_path`: keys holding a dot go in brackets."""
    out = ""
    for key in keys:
        text = str(key)
        out += f"[{text}]" if "." in text else (f".{text}" if out else text)
    return out


def plain(data: Any) -> Any:
    """A deep copy of YAML data with no shared sub-objects (YAML anchors unshared).

    ``yaml.safe_load`` gives an aliased block (``*limb_structure``) as the same
    object in both places; setting a path in one must not change the other.
    """
    return json.loads(json.dumps(data))


def get_path(data: Any, path: str) -> Any:
    """The value at ``path`` in ``data``.

    Raises:
        GenomeError: naming the first component that does not exist.
    """
    node = data
    done: list[str] = []
    for key in split_path(path):
        node = _child(node, key, path, done)
        done.append(str(key))
    return node


def _child(node: Any, key: str | int, path: str, done: list[str]) -> Any:
    where = ".".join(done) or "(top level)"
    if isinstance(node, Mapping):
        if str(key) in node:
            return node[str(key)]
        known = ", ".join(map(str, node)) or "none"
        v2 = migrate_path(path)
        hint = f"; version 2 writes it {v2}" if v2 is not None else ""
        raise GenomeError(f"{path}: {where} has no key {key!r} (keys there: {known}){hint}")
    if isinstance(node, list):
        if isinstance(key, int) and 0 <= key < len(node):
            return node[key]
        raise GenomeError(f"{path}: {where} is a list of {len(node)} items; {key!r} is not "
                          f"an index 0-{len(node) - 1}")
    raise GenomeError(f"{path}: {where} is a value ({node!r}), not a mapping or list")


def set_path(data: Any, path: str, value: Any) -> None:
    """Set ``path`` in ``data`` to ``value`` in place.

    Every component but the last must exist, or be a block of the genome the
    file leaves at its defaults (``physics``, ``controller.gait``: created
    empty); the last may be a new mapping key (a field left at its default in
    the file, e.g. ``g_max``), which the genome's validation then checks like
    any other.

    Raises:
        GenomeError: naming the first missing component.
    """
    keys = split_path(path)
    node = data
    done: list[str] = []
    for depth, key in enumerate(keys[:-1]):
        if isinstance(node, dict) and str(key) not in node and is_block_path(keys[:depth + 1]):
            node[str(key)] = {}
        node = _child(node, key, path, done)
        done.append(str(key))
    last = keys[-1]
    if isinstance(node, Mapping):
        node[str(last)] = value  # type: ignore[index]
    elif isinstance(node, list) and isinstance(last, int) and 0 <= last < len(node):
        node[last] = value
    else:
        _child(node, last, path, done)  # raises the right message
        raise AssertionError("unreachable")


def apply_overrides(data: Any, overrides: Sequence[tuple[str, Any]]) -> Any:
    """A plain copy of ``data`` with each ``(path, value)`` set, in order."""
    out = plain(data)
    for path, value in overrides:
        set_path(out, path, value)
    return out


def parse_assignment(text: str, flag: str = "--set") -> tuple[str, Any]:
    """``KEY=VALUE`` (a dotted path, a YAML value) as ``(KEY, value)``.

    Raises:
        UsageError: no ``=``, no key, or a value that is not YAML, naming ``flag``.
    """
    from morphogen.errors import UsageError

    key, sep, value = text.partition("=")
    if not sep or not key:
        raise UsageError(f"{flag} {text!r}: expected KEY=VALUE, e.g. {flag} "
                          "development.limits.max_cells=300")
    try:
        return key, yaml.safe_load(value)
    except yaml.YAMLError as exc:
        raise UsageError(f"{flag} {text!r}: the value is not YAML ({exc})") from None


def parse_scalar(text: str) -> Any:
    """A value as written: ``'8'`` -> 8, ``'0.5'`` and ``'1e-2'`` -> float, ``'true'`` -> True,
    ``'null'`` -> None; anything else is the text itself (YAML's own rules otherwise)."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    if text.strip() in ("null", "~"):
        return None
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if value is None or isinstance(value, (Mapping, list)):
        return text
    return value


@dataclass(frozen=True)
class Vary:
    """One sweep axis: tied paths and their values.

    Attributes:
        paths: the genome paths set together (one or more).
        values: one tuple per point of the axis, one value per path.
        texts: the points as written (``'10/14'``), for labels.
    """

    paths: tuple[str, ...]
    values: tuple[tuple[Any, ...], ...]
    texts: tuple[str, ...]

    @property
    def label(self) -> str:
        """Short name of the axis: ``body.g_max`` for ``development.modules.body....g_max``."""
        return "+".join(short_label(p) for p in self.paths)

    def overrides(self, point: int) -> list[tuple[str, Any]]:
        return list(zip(self.paths, self.values[point], strict=True))

    def to_json(self) -> dict[str, Any]:
        return {"paths": list(self.paths), "values": [list(v) for v in self.values],
                "texts": list(self.texts)}


def short_label(path: str) -> str:
    """``development.modules.body.behaviours.gradients.g_max`` -> ``body.g_max``; else
    the path."""
    keys = split_path(path)
    if len(keys) >= 4 and keys[:2] == ("development", "modules"):
        return f"{keys[2]}.{keys[-1]}"
    return path


def parse_vary(text: str) -> Vary:
    """Parse ``PATH[+PATH...]=V1,V2,...`` (``a/b`` values for tied paths).

    Raises:
        UsageError: naming the option and what is wrong with it.
    """
    head, sep, tail = text.partition("=")
    if not sep or not head.strip() or not tail.strip():
        raise UsageError(f"--vary {text!r}: expected PATH=V1,V2,... (e.g. "
                          "development.modules.body.behaviours.gradients.g_max=4,6,8)")
    paths = tuple(p.strip() for p in head.split("+"))
    for p in paths:
        try:
            split_path(p)
        except GenomeError as exc:
            raise UsageError(f"--vary {exc}") from None
    if len(set(paths)) != len(paths):
        raise UsageError(f"--vary {text!r}: a path is named twice")
    texts = tuple(t.strip() for t in tail.split(","))
    if any(not t for t in texts):
        raise UsageError(f"--vary {text!r}: an empty value (values are comma-separated)")
    if len(set(texts)) != len(texts):
        raise UsageError(f"--vary {text!r}: a value is given twice")
    values = []
    for t in texts:
        parts = t.split("/") if len(paths) > 1 and "/" in t else [t]
        if len(parts) == 1:
            parts = parts * len(paths)
        if len(parts) != len(paths):
            raise UsageError(f"--vary {text!r}: value {t!r} has {len(parts)} parts for "
                              f"{len(paths)} tied paths (give one value, or one per path "
                              "joined by '/')")
        values.append(tuple(parse_scalar(p) for p in parts))
    return Vary(paths=paths, values=tuple(values), texts=texts)


def read_genome_data(path: str | Path) -> tuple[dict[str, Any], str]:
    """The genome file's data (validated first, with line-numbered errors) and its text.

    A version-1 file's data is its migration to version 2 (:mod:`morphogen.migrate`),
    whose paths the search then names.

    Raises:
        GenomeError: as :func:`morphogen.load_genome` for the file.
    """
    from morphogen.genome import load_genome

    path = Path(path)
    load_genome(path)  # a bad file fails here, naming its lines
    text = path.read_text(encoding="utf-8")
    data = yaml.safe_load(text)
    return (migrate(data, where=str(path)) if is_v1(data) else data), text


def check_varied_paths(data: Any, varies: Sequence[Vary], where: str) -> None:
    """Refuse a path that is not a genome field (a typo), before any evaluation.

    Each path's first value is set on the file's data and validated; an
    unknown key at the path, or a missing parent, is bad input. Values that
    are merely invalid (a g_max the schema refuses) are not refused here:
    they become failed evaluations with the validation error.

    Raises:
        UsageError: naming ``--vary`` and the path.
    """
    from morphogen.genome import load_genome

    for vary in varies:
        for path, value in zip(vary.paths, vary.values[0], strict=True):
            try:
                trial = apply_overrides(data, [(path, value)])
            except GenomeError as exc:
                raise UsageError(f"{where}: --vary {exc}") from None
            try:
                load_genome(trial)
            except GenomeError as exc:
                mine = [p for p in getattr(exc, "problems", []) if f" {path}:" in p
                        and ("unknown key" in p or "not a known plugin" in p)]
                if mine:
                    raise UsageError(f"{where}: --vary {path}: not a field of the genome: "
                                      + mine[0].split(": ", 2)[-1]) from None
