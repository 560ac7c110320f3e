"""Genome files of schema version 1, rewritten as version 2.

Version 1 had the development settings at the top level (``initial_cells``,
``run``, ``numerics``, ``modules``, ``plugins``), each module's structural
fields and gait under ``behaviours.structure``, and the controllers' settings
among the physics (``load_feedback``, ``hoof_grip``, ``hoof_glide``,
``muscle_ramp``). Version 2 has four sections: ``development`` (``start``,
``limits``, ``numerics``, ``modules``, ``behaviours``), ``body`` (each
module's fields), ``controller`` (the gait, the legs, the hooves) and
``physics``.

Version 2's defaults are the shipped model's, not version 1's, so
:func:`migrate` writes every version-1 default that version 2 changed into
the result: a migrated genome grows the same embryo and behaves the same.
A version-1 option that version 2 removed is kept only at the value that
was its default; otherwise the migration fails naming it (see
:data:`REMOVED`).

:func:`migrate` reads and writes mappings only (no genome model, no plugin);
:func:`migrated_text` validates its result (``morphogen migrate``).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from morphogen.errors import GenomeError

__all__ = ["REMOVED", "is_v1", "migrate", "migrate_path", "migrated_text"]

#: Version-1 options version 2 removed: path (``*`` a module) -> (the value that
#: means "off", why it went).
REMOVED: dict[str, tuple[Any, str]] = {
    "modules.*.behaviours.structure.reach": (
        0, "hip-spanning muscle: matched muscle at the hip replaced it (docs/studies.md: "
        "reach 2 walked 2-3 of 16 bodies, the hip's matched muscle 13 of 16)"),
    "modules.*.behaviours.grn.trigger_patch": (
        None, "legs founded on a fixed patch walked 2 of 16 bodies against 5 for the "
        "nearest-corner founding (docs/studies.md)"),
    "modules.*.behaviours.gradients.stop_hops": (
        0, "a spreading stop signal: measured less reproducible in size than a stop "
        "at the cells that reach g_max (docs/model.md)"),
    "physics.muscle_start": (
        0.0, "a gait ramped up after 1 or 2 s walked 0 and 1 of 16 bodies against 5 "
        "without (docs/studies.md)"),
}

#: Version-1 defaults that version 2 changed: (v2 section path, field, v1 default).
_OLD_DEFAULTS_LIMITS = {"max_steps": 1000, "max_cells": 1000, "settle_speed": None}
#: a v1 tip field's polarity keys -> their v2 name in ``polarity`` and v1 default
_TIP_POLARITY = {"heading": ("heading", None), "heading_frame": ("frame", "gradient"),
                 "shared_heading": ("shared", False), "leading": ("leading", False),
                 "radius": ("radius", 1), "outward": ("outward", 0.0),
                 "splay": ("splay", None), "splay_frame": ("splay_frame", "gradient")}
_OLD_DEFAULTS_GAIT = {"period": 1.0, "phase": 0.0, "amplitude": 0.3, "duty": 0.5}
_OLD_DEFAULTS_PHYSICS = {"joints": "spring", "substeps": 2, "cell_mass": 0.1,
                         "flesh_stiffness": 600.0, "muscle_stiffness": 2500.0,
                         "joint_stiffness": 20000.0, "horseshoe": 1.0}
#: Version-1 top-level keys -> their version-2 place under ``development``.
_DEVELOPMENT_KEYS = {"initial_cells": "start", "run": "limits", "numerics": "numerics",
                     "modules": "modules", "plugins": "behaviours"}


def is_v1(data: Any) -> bool:
    """Whether the mapping ``data`` is a version-1 genome: ``schema_version: 1``, or no
    ``schema_version`` and a top-level ``modules``."""
    if not isinstance(data, Mapping):
        return False
    version = data.get("schema_version")
    return version == 1 or (version is None and "modules" in data)


def _removed(where: str, pattern: str, block: dict[str, Any], key: str,
             problems: list[str]) -> None:
    if key not in block:
        return
    value = block.pop(key)
    off, why = REMOVED[pattern]
    if value != off:
        problems.append(f"{where}.{key}: {value!r}: removed in version 2 ({why}); only "
                        f"{off!r} (off) migrates")


def _module(name: str, module: Any, problems: list[str]
            ) -> tuple[dict[str, Any], dict[str, Any] | None, dict[str, Any] | None]:
    """(the v2 module, its body fields or None, its gait or None) of v1 module ``name``."""
    module = dict(module or {})
    where = f"modules.{name}"
    division = module.get("division")
    if isinstance(division, Mapping) and division.get("kind") == "tip":
        module["division"] = _tip(division)
    behaviours = dict(module.get("behaviours") or {})
    for key in ("gradients", "grn"):
        if isinstance(behaviours.get(key), Mapping):
            behaviours[key] = dict(behaviours[key])
    if isinstance(behaviours.get("gradients"), dict):
        _removed(f"{where}.behaviours.gradients", "modules.*.behaviours.gradients.stop_hops",
                 behaviours["gradients"], "stop_hops", problems)
    if isinstance(behaviours.get("grn"), dict):
        _removed(f"{where}.behaviours.grn", "modules.*.behaviours.grn.trigger_patch",
                 behaviours["grn"], "trigger_patch", problems)
    body = gait = None
    if "structure" in behaviours:
        structure = dict(behaviours.pop("structure") or {})
        gait = dict(structure.pop("gait", None) or {})
        _removed(f"{where}.behaviours.structure", "modules.*.behaviours.structure.reach",
                 structure, "reach", problems)
        cells = structure.pop("muscle_cells", 0)
        take = structure.pop("muscle_from", "muscle")
        if cells:
            structure["matched_muscle"] = {"cells": cells, "take": take}
        body = structure
    if behaviours or "behaviours" in module:
        module["behaviours"] = behaviours
    return module, body, gait


def _tip(division: Mapping[str, Any]) -> dict[str, Any]:
    """The v2 tip division field of a v1 one: its polarity keys in ``polarity`` (present
    when it has a heading), with the v1 defaults v2 changed written out."""
    tip = {k: v for k, v in division.items() if k not in _TIP_POLARITY}
    tip.setdefault("persistence", 0.0)
    if division.get("heading") is not None:
        tip["polarity"] = {new: division.get(old, default)
                           for old, (new, default) in _TIP_POLARITY.items()
                           if division.get(old, default) is not None}
    else:  # v1 allowed these without a heading only at their defaults (unused)
        tip.update({k: v for k, v in division.items()
                    if k in _TIP_POLARITY and v != _TIP_POLARITY[k][1]})
    return tip


def _expect(expect: Any) -> Any:
    """The v2 expect block: a ``module_cells`` check is a ``cells`` check of its module."""
    if not isinstance(expect, Mapping) or not isinstance(expect.get("checks"), list):
        return expect
    checks = [dict(c, kind="cells") if isinstance(c, Mapping) and c.get("kind") == "module_cells"
              else c for c in expect["checks"]]
    return {**expect, "checks": checks}


def _one_gait(gaits: dict[str, dict[str, Any]], problems: list[str]) -> dict[str, Any]:
    """The controller's gait from the v1 gaits of the modules that grow muscle (version
    2 has one gait per body: theirs must agree; a module without muscle has no group
    its gait could time)."""
    full = {name: {**_OLD_DEFAULTS_GAIT, **gait} for name, gait in gaits.items()}
    distinct = []
    for gait in full.values():
        if gait not in distinct:
            distinct.append(gait)
    if len(distinct) > 1:
        problems.append("modules.*.behaviours.structure.gait: the modules' gaits differ ("
                        + ", ".join(full) + "); version 2 has one gait per body "
                        "(controller.gait, with per-group overrides): set them alike first")
    return dict(distinct[0]) if distinct else dict(_OLD_DEFAULTS_GAIT)


def _controller(physics: dict[str, Any], gaits: dict[str, dict[str, Any]],
                problems: list[str]) -> dict[str, Any]:
    """The v2 controller section, taking the controller's fields out of ``physics``."""
    controller: dict[str, Any] = {}
    gait = _one_gait(gaits, problems)
    if "muscle_ramp" in physics:
        gait["ramp"] = physics.pop("muscle_ramp")
    controller["gait"] = gait
    gain = physics.pop("load_feedback", 0.0)
    if gain:
        controller["legs"] = {"kind": "load_feedback", "gain": gain}
    grip, glide = physics.pop("hoof_grip", 1.0), physics.pop("hoof_glide", 1.0)
    if grip != 1.0 or glide != 1.0:
        controller["hooves"] = {"kind": "ratchet", "grip": grip, "glide": glide}
    _removed("physics", "physics.muscle_start", physics, "muscle_start", problems)
    return controller


def migrate(data: Mapping[str, Any], *, where: str = "<genome>") -> dict[str, Any]:
    """The version-2 genome of the version-1 mapping ``data`` (not changed).

    Every v1 default that v2 changed is written out, so the result grows the same
    embryo and behaves the same; keys migration does not know are carried to
    where they were (validation names them).

    Raises:
        GenomeError: ``data`` sets an option version 2 removed (naming it, why it
            went, and the value that migrates), or its modules' gaits differ.
    """
    v1 = copy.deepcopy(dict(data))
    v1.pop("schema_version", None)
    problems: list[str] = []
    out: dict[str, Any] = {"schema_version": 2}
    for key in ("name", "description", "dimensions"):
        if key in v1:
            out[key] = v1.pop(key)
    development: dict[str, Any] = {}
    for old, new in _DEVELOPMENT_KEYS.items():
        if old in v1:
            development[new] = v1.pop(old)
    development["limits"] = {**_OLD_DEFAULTS_LIMITS, **(development.get("limits") or {})}
    body: dict[str, Any] = {}
    gaits: dict[str, dict[str, Any]] = {}
    modules = development.get("modules")
    if isinstance(modules, Mapping):
        development["modules"] = {}
        for name, module in modules.items():
            new_module, fields, gait = _module(name, module, problems)
            development["modules"][name] = new_module
            if fields is not None:
                body[name] = fields
                if fields.get("muscle") or fields.get("matched_muscle"):  # it has groups
                    gaits[name] = gait or {}
    out["development"] = development
    if "expect" in v1:
        out["expect"] = _expect(v1.pop("expect"))
    physics = dict(v1.pop("physics", None) or {})
    if body:
        out["body"] = body
    controller = _controller(physics, gaits, problems)
    if body or len(controller) > 1:
        out["controller"] = controller
    out["physics"] = {**_OLD_DEFAULTS_PHYSICS, **physics}
    out.update(v1)  # unknown keys: validation names them
    if problems:
        head = f"{where}: {len(problems)} problem{'s' if len(problems) > 1 else ''} " \
               "migrating a version-1 genome"
        raise GenomeError(head + "\n  " + "\n  ".join(problems), source=where,
                          problems=problems)
    return out


#: v1 path prefixes -> v2 (the first that matches is used).
_PATH_RULES: tuple[tuple[tuple[str, ...], tuple[str, ...]], ...] = (
    (("modules", "*", "behaviours", "structure", "gait"), ("controller", "gait")),
    (("modules", "*", "behaviours", "structure", "muscle_cells"),
     ("body", "*", "matched_muscle", "cells")),
    (("modules", "*", "behaviours", "structure", "muscle_from"),
     ("body", "*", "matched_muscle", "take")),
    (("modules", "*", "behaviours", "structure"), ("body", "*")),
    (("physics", "muscle_ramp"), ("controller", "gait", "ramp")),
    (("physics", "load_feedback"), ("controller", "legs", "gain")),
    (("physics", "hoof_grip"), ("controller", "hooves", "grip")),
    (("physics", "hoof_glide"), ("controller", "hooves", "glide")),
    (("initial_cells",), ("development", "start")),
    (("run",), ("development", "limits")),
    (("numerics",), ("development", "numerics")),
    (("modules",), ("development", "modules")),
    (("plugins",), ("development", "behaviours")),
)


def migrate_path(path: str) -> str | None:
    """The version-2 path of the version-1 genome path ``path`` (dotted, e.g.
    ``modules.body.sa.p`` -> ``development.modules.body.sa.p``); None when ``path``
    is no version-1 path (a version-2 one, or one of a section both share) or names
    an option version 2 removed (:data:`REMOVED`)."""
    parts = path.split(".")
    for removed in REMOVED:
        pattern = removed.split(".")
        if len(parts) >= len(pattern) and all(
                p == "*" or p == q for p, q in zip(pattern, parts, strict=False)):
            return None
    if (len(parts) >= 4 and parts[0] == "modules" and parts[2] == "division"
            and parts[3] in _TIP_POLARITY):   # a tip field's polarity key
        return ".".join(["development", *parts[:3], "polarity", _TIP_POLARITY[parts[3]][0],
                         *parts[4:]])
    for old, new in _PATH_RULES:
        if len(parts) < len(old):
            continue
        head = parts[:len(old)]
        if all(o == "*" or o == p for o, p in zip(old, head, strict=True)):
            module = head[old.index("*")] if "*" in old else None
            return ".".join([module if (n == "*" and module is not None) else n for n in new]
                            + parts[len(old):])
    return None


def migrated_text(path: str | os.PathLike[str]) -> str | None:
    """The version-2 YAML text of the version-1 genome file ``path`` (validated: it
    loads as a genome), or None when the file is version 2 already.

    The text starts with a comment naming the version-1 file; comments of the
    file are not carried (the file itself keeps them).

    Raises:
        GenomeError: the file is not a genome, sets a removed option, or its
            migration does not validate (naming the file).
    """
    import yaml

    from morphogen.genome import load_genome
    from morphogen.genome_yaml import read_yaml

    where = os.fspath(path)
    data, _ = read_yaml(Path(where))
    if not is_v1(data):
        return None
    v2 = migrate(data, where=where)
    load_genome(v2, name=f"{where} (migrated)")
    body = yaml.safe_dump(v2, sort_keys=False, default_flow_style=None, width=92,
                          allow_unicode=True)
    return (f"# yaml-language-server: $schema=genome.schema.json\n"
            f"# version 2 of {Path(where).name} (morphogen migrate)\n{body}")
