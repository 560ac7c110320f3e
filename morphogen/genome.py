"""Genome files: pydantic models, safe YAML loading, readable errors.

The genome model is assembled from the plugin registry: every behaviour's
parameter model becomes a field of ``modules.<m>.behaviours`` (module scope)
or of the top-level ``plugins`` block (genome scope), so the JSON Schema and
validation cover plugins exactly as they cover the core.
"""

from __future__ import annotations

import difflib
import functools
import os
import sys
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    Field,
    RootModel,
    ValidationError,
    create_model,
    model_validator,
)

from morphogen.errors import GenomeError
from morphogen.genome_yaml import line_of, read_yaml
from morphogen.migrate import is_v1, migrate
from morphogen.registry import PluginRegistry
from morphogen.strict import FieldProblems, NoParams, StrictModel

__all__ = ["FieldProblems", "NoParams", "StrictModel", "genome_model", "genome_schema",
           "is_block_path", "load_genome", "radius_problems"]


def radius_problems(r_c: float | None, r_e: float | None, r_0: float | None,
                    d: float | None = None, *, pair: bool = False) -> list[tuple[str, str]]:
    """The one statement of the radius order 0 < r_c < r_e < r_0 ≤ d: what breaks it.

    Args:
        r_c, r_e, r_0, d: the radii (None: not given, its comparisons skipped).
        pair: the radii of a pair of modules, where r_0 = r_e is allowed (a
            repulsive-only pair: no attraction between the two tissues).

    Returns:
        (field, problem) for each broken comparison, naming the other radius.
    """
    out: list[tuple[str, str]] = []
    if r_c is not None and r_e is not None and not r_c < r_e:
        out.append(("r_c", f"must be less than r_e = {r_e}"))
    if r_e is not None and r_0 is not None and not (r_e <= r_0 if pair else r_e < r_0):
        out.append(("r_e", f"must be {'at most' if pair else 'less than'} r_0 = {r_0}"))
    if r_0 is not None and d is not None and not r_0 <= d:
        out.append(("r_0", f"must be at most d = {d}"))
    return out


class SelfAssembly(StrictModel):
    """G_SA: the mechanical and division parameters of a module (Fig. 3a)."""

    d: float = Field(default=1.4, gt=0, description="Link cut-off: Delaunay links longer "
                     "than d are removed (length units).")
    r_c: float = Field(default=0.6, gt=0, description="Solid-core radius: no two linked "
                       "cells closer than r_c.")
    r_e: float = Field(default=1.0, gt=0, description="Equilibrium distance of the elastic "
                       "part of V.")
    r_0: float = Field(default=1.15, gt=0, description="Range of V: links longer than r_0 "
                       "carry no force.")
    p: float = Field(default=0.2, ge=0, le=1, description="Probability per step that a cell "
                     "allowed to divide does so.")
    delta: float = Field(default=0.5, gt=0, description="Initial mother-daughter distance δ "
                         "at division.")
    k: float = Field(default=1.0, gt=0, description="Spring stiffness of V (force per length).")
    gamma: float = Field(default=1.0, gt=0, description="Drag coefficient γ of the overdamped "
                         "motion γ dx/dt = F.")

    @model_validator(mode="after")
    def _ordered_radii(self) -> SelfAssembly:
        rule = "radii must satisfy 0 < r_c < r_e < r_0 <= d"
        problems = [((name,), f"{problem}; {rule}", getattr(self, name))
                    for name, problem in radius_problems(self.r_c, self.r_e, self.r_0, self.d)]
        if problems:
            raise FieldProblems(problems)
        return self


class InitialCells(StrictModel):
    """The cells development starts from."""

    positions: list[list[float]] | None = Field(
        default=None, min_length=1,
        description="Initial positions, one list of `dimensions` numbers per cell; "
        "default: one cell at the origin.")
    module: str | None = Field(default=None, description="Module of the initial cells; "
                               "default: the first module.")


class RunLimits(StrictModel):
    """When development stops."""

    max_steps: int = Field(default=4000, ge=1, description="Hard limit on the number of steps.")
    max_cells: int = Field(default=3000, ge=1, description="No division once this many cells "
                           "exist.")
    settle_speed: float | None = Field(
        default=0.005, ge=0,
        description="Stop once no cell can divide any more and the fastest cell moves slower "
        "than this (length per time unit); null: run to max_steps.")
    plugin_time_limit: float | None = Field(
        default=None, gt=0, description="Most seconds one plugin hook call may take; a plugin "
        "over it stops the run with a PluginError naming it (null: no limit).")
    expect_disconnected: bool = Field(
        default=False, description="A run that settles with no link left stops as "
        "'disconnected', which the CLI reports as a failure (exit 2) unless this is true.")


class Numerics(StrictModel):
    """How the overdamped dynamics is integrated."""

    method: Literal["euler", "rk23", "rkc", "implicit"] = Field(
        default="euler", description="Integrator of γ dx/dt = F over each step: euler "
        "(explicit, fixed substeps), rk23 (adaptive Bogacki-Shampine), rkc (adaptive "
        "Runge-Kutta-Chebyshev, for stiff springs), implicit (linearised backward Euler, "
        "sparse CG solve). See morphogen/integrate.py and the README's numerics section.")
    dt: float = Field(default=0.1, gt=0, description="Development step (time units): cells "
                      "divide with probability p, links and signals are updated once per dt.")
    substeps: int = Field(default=1, ge=1, description="euler and implicit: equal substeps "
                          "per development step.")
    rtol: float = Field(default=1e-3, gt=0, lt=1, description="rk23 and rkc: largest local "
                        "error of a substep for any cell, as a fraction of the smallest r_e.")
    max_substeps: int = Field(default=1000, ge=1, description="rk23 and rkc: most substeps "
                              "(accepted or rejected) per development step before the run "
                              "stops with a SimulationError.")
    cg_rtol: float = Field(default=1e-2, gt=0, lt=1, description="implicit: relative "
                           "residual at which the conjugate-gradient solve stops.")
    cg_maxiter: int = Field(default=500, ge=1, description="implicit: most conjugate-gradient "
                            "iterations per solve (an unconverged solve is still a descent "
                            "step and is counted in the run summary).")
    guard: bool = Field(default=True, description="Stop with a SimulationError (naming the "
                        "step, the worst cells and a suggested dt; last good state saved) when "
                        "a mechanics step makes positions non-finite, moves a cell farther "
                        "than the smallest r_e, puts a linked pair closer than r_c/2 or, for "
                        "conservative forces, raises the energy, or when a rebuild of the links "
                        "loses more than half the links per cell (the embryo flew apart).")
    skin: float = Field(default=0.2, ge=0, description="Links are rebuilt when a cell has "
                        "moved more than this since the last rebuild, relative to the mean "
                        "displacement of all cells (drift is ignored; length units); 0 "
                        "rebuilds every step.")
    core_iterations: int = Field(default=200, ge=1, description="Most projection sweeps per "
                                 "step that push apart linked cells closer than r_c.")
    settle: Literal["dynamics", "fire"] = Field(
        default="dynamics", description="How the embryo relaxes once no cell can divide: "
        "dynamics (the overdamped motion of method, as while growing) or fire (FIRE "
        "minimisation of the same energy, one force evaluation per step, far fewer steps to "
        "settle; see morphogen/relax.py).")
    fire_dt_max: float = Field(default=3.0, gt=0, le=100, description="settle fire: largest "
                               "FIRE step as a multiple of dt.")


class ModuleBase(StrictModel):
    """A genetic module: its self-assembly parameters, division field and behaviours."""

    sa: SelfAssembly = Field(default_factory=SelfAssembly,
                             description="Self-assembly parameters G_SA plus k and γ.")
    # ``division`` (the division field: where S comes from) is a union of the kinds the
    # plugins contribute through the ``division_kinds`` hook, added in _genome_model_for


class DevelopmentBase(StrictModel):
    """The development section: how the embryo grows from its first cells."""

    start: InitialCells = Field(default_factory=InitialCells, description="Starting cells.")
    limits: RunLimits = Field(default_factory=RunLimits, description="When growth stops.")
    numerics: Numerics = Field(default_factory=Numerics, description="Integrator settings.")
    # ``modules`` and the genome-wide ``behaviours`` come from the plugins, in
    # _genome_model_for


class GenomeBase(StrictModel):
    """A genome (schema version 2): what a run needs, shared by every cell.

    Four sections: ``development`` (the core's: modules, self-assembly,
    division, patterning), and the sections the physical phase's plugins
    contribute (``body``: tissues and muscles; ``controller``: what decides the
    muscles and contacts; ``physics``: world, materials, solver).
    """

    schema_version: Literal[2] = Field(default=2, description="Version of the genome "
                                       "format (files without it and with a top-level "
                                       "`modules` are version 1: `morphogen migrate`).")
    name: str = Field(default="", description="Short name of the genome.")
    description: str = Field(default="", description="What this genome grows.")
    dimensions: Literal[2, 3] = Field(description="2 or 3 spatial dimensions.")
    # ``development``, ``expect`` and the sections of plugins of scope "section" are
    # added in _genome_model_for

    @model_validator(mode="after")
    def _consistent(self) -> GenomeBase:
        development = self.development  # type: ignore[attr-defined]
        modules = development.modules
        problems: list[tuple[tuple, str, Any]] = []
        if not modules:
            problems.append((("development", "modules"), "at least one module is needed",
                             modules))
        dim = self.dimensions
        for i, pos in enumerate(development.start.positions or []):
            if len(pos) != dim:
                problems.append((("development", "start", "positions", i),
                                 f"has {len(pos)} numbers, expected {dim} (dimensions)", pos))
        start = development.start.module
        if start is not None and modules and start not in modules:
            problems.append((("development", "start", "module"),
                             f"is not a module (modules: {', '.join(modules)})", start))
        if problems:
            raise FieldProblems(problems)
        return self

    @property
    def modules(self) -> dict[str, Any]:
        """The genetic modules by name (``development.modules``)."""
        return self.development.modules  # type: ignore[attr-defined,no-any-return]

    @property
    def module_names(self) -> tuple[str, ...]:
        return tuple(self.modules)

    @property
    def start_module(self) -> str:
        return self.development.start.module or self.module_names[0]  # type: ignore[attr-defined]


class BehaviourBlock(StrictModel):
    """A block of behaviours by name; ``name:`` with no value enables defaults."""

    @model_validator(mode="before")
    @classmethod
    def _null_means_defaults(cls, data: Any) -> Any:
        if isinstance(data, Mapping):
            return {k: ({} if v is None else v) for k, v in data.items()}
        return data


def _behaviour_block(name: str, behaviours: list, doc: str) -> type[BaseModel]:
    fields: dict[str, Any] = {}
    for b in behaviours:
        params = b.params or NoParams
        description = b.description or f"Parameters of the {b.name} behaviour."
        if b.default:
            fields[b.name] = (params | None, Field(default_factory=params,
                                                   description=description + " (always on)"))
        else:
            fields[b.name] = (params | None, Field(default=None, description=description +
                                                   " Absent: disabled."))
    return create_model(name, __base__=BehaviourBlock, __doc__=doc, **fields)


def _division_field(kinds: list[type[BaseModel]]) -> dict[str, Any]:
    """The module's ``division`` field: a union of the plugins' division kinds, told
    apart by ``kind`` (the first kind, built from its name alone, when absent)."""
    if not kinds:
        return {}
    first = kinds[0]
    name = typing.get_args(first.model_fields["kind"].annotation)[0]
    tp: Any = kinds[0] if len(kinds) == 1 else Annotated[
        typing.Union[tuple(kinds)], Field(discriminator="kind")]  # noqa: UP007
    return {"division": (tp, Field(default_factory=lambda: first(kind=name),
                                   description="Division field: where S comes from."))}


@functools.lru_cache(maxsize=32)
def _genome_model_for(key: tuple) -> type[BaseModel]:
    from morphogen.expect import expect_model

    registry = _REGISTRIES[key]
    module_block = _behaviour_block("ModuleBehaviours", registry.behaviours("module"),
                                    "Behaviours this module enables, with their parameters.")
    genome_block = _behaviour_block("GenomePlugins", registry.behaviours("genome"),
                                    "Genome-wide behaviours, with their parameters.")
    module_model = create_model(
        "Module", __base__=ModuleBase,
        **_division_field(registry.division_kinds()),
        behaviours=(module_block, Field(default_factory=module_block,
                                        description="Behaviours (plugins) this module enables "
                                        "and their parameters.")))
    development = create_model(  # type: ignore[call-overload]
        "Development", __base__=DevelopmentBase,
        modules=(dict[str, module_model], Field(  # type: ignore[valid-type]
            min_length=1, description="Genetic modules by name; the first is the root.")),
        behaviours=(genome_block, Field(default_factory=genome_block,
                                        description="Genome-wide behaviours (plugins) and "
                                        "their parameters.")))
    return create_model(  # type: ignore[call-overload]
        "Genome", __base__=GenomeBase,
        development=(development, Field(description="How the embryo grows: its modules, "
                                        "their self-assembly, division and patterning.")),
        expect=(expect_model(registry.expectation_kinds()) | None, Field(
            default=None, description="What the genome is for: checks on what it grows "
            "over seeds, run by `morphogen test` and `pytest` (see morphogen.expect).")),
        **{b.name: (b.params, Field(default_factory=b.params, description=b.description))
           for b in registry.behaviours("section") if b.params is not None},
    )


#: The registry each key of ``_genome_model_for`` was built from: read only while its
#: model is built, so bounded like that cache (the oldest dropped first); a key seen
#: again brings its registry back before its model is looked up.
_REGISTRIES: dict[tuple, PluginRegistry] = {}
_REGISTRY_BOUND = 32


def genome_model(registry: PluginRegistry | None = None) -> type[BaseModel]:
    """The pydantic model of a genome for the plugins in ``registry``."""
    registry = registry or PluginRegistry()
    key = (tuple((b.name, b.scope, b.default, b.params) for b in registry.behaviours()),
           tuple(registry.division_kinds()))
    _REGISTRIES.pop(key, None)
    _REGISTRIES[key] = registry
    while len(_REGISTRIES) > _REGISTRY_BOUND:
        del _REGISTRIES[next(iter(_REGISTRIES))]
    return _genome_model_for(key)


def genome_schema(registry: PluginRegistry | None = None) -> dict[str, Any]:
    """JSON Schema of genome files, plugins' parameters included."""
    schema = genome_model(registry).model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "morphogen genome"
    return schema


def _data_loc(data: Any, loc: tuple) -> tuple:
    """``loc`` without the tags pydantic inserts for discriminated unions.

    pydantic reports ``modules.body.division.fixed.vector``; the file has
    ``modules.body.division.vector`` (``fixed`` is the value of ``kind``).
    """
    out = []
    for key in loc:
        if (isinstance(data, Mapping) and key not in data
                and isinstance(key, str) and data.get("kind") == key):
            continue
        out.append(key)
        if isinstance(data, Mapping):
            data = data.get(key)
        elif isinstance(data, list) and isinstance(key, int) and 0 <= key < len(data):
            data = data[key]
        else:
            data = None
    return tuple(out)


def _strip(tp: Any) -> Any:
    """``tp`` without ``Annotated`` and ``| None``."""
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) != 1:
                return tp
            tp = args[0]
        else:
            return tp


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _model_at(model: Any, loc: tuple) -> type[BaseModel] | None:
    """The model class of the block at pydantic location ``loc``, if it can be told."""
    tp = model
    for key in loc:
        tp = _strip(tp)
        origin = typing.get_origin(tp)
        if origin in (typing.Union, types.UnionType):  # discriminated: ``key`` is the tag
            tagged = [a for a in typing.get_args(tp) if _is_model(a) and "kind" in a.model_fields
                      and key in typing.get_args(a.model_fields["kind"].annotation)]
            if not tagged:
                return None
            tp = tagged[0]
        elif origin in (dict, list):
            tp = typing.get_args(tp)[-1]
        elif _is_model(tp) and isinstance(key, str) and key in tp.model_fields:
            tp = tp.model_fields[key].annotation
        else:
            return None
    tp = _strip(tp)
    return tp if _is_model(tp) else None


def is_block_path(keys: Sequence[str | int], registry: PluginRegistry | None = None) -> bool:
    """Whether ``keys`` (a dotted path split) names a block of the genome model, one
    whose fields all have defaults in the file's absence: e.g. ``("physics",)`` or
    ``("controller", "gait")``, not a module name (a key of a mapping) nor a value.

    A path setter creates such a block when a file leaves it out.
    """
    tp: Any = genome_model(registry)
    for depth, key in enumerate(keys):
        tp = _strip(tp)
        if typing.get_origin(tp) is dict and depth < len(keys) - 1:
            tp = typing.get_args(tp)[1]  # a mapping's key (a module name): its value's type
            continue
        if not (_is_model(tp) and isinstance(key, str) and key in tp.model_fields):
            return False
        tp = tp.model_fields[key].annotation
    tp = _strip(tp)
    return _is_model(tp) and not issubclass(tp, RootModel) and all(
        not f.is_required() for f in tp.model_fields.values())


def _unknown_key(model: Any, loc: tuple) -> str:
    block = _model_at(model, loc[:-1])
    if block is None:
        return "unknown key (not a field of this block, nor a known plugin)"
    known = list(block.model_fields)
    close = difflib.get_close_matches(str(loc[-1]), known, n=1)
    hint = f", did you mean {close[0]!r}?" if close else ""
    if issubclass(block, BehaviourBlock):
        return (f"not a known plugin{hint} (plugins here: {', '.join(known) or 'none'}; "
                "`morphogen plugins` lists them)")
    return f"unknown key{hint} (fields here: {', '.join(known)})"


def _format(exc: ValidationError, where: str, root: yaml.Node | None,
            data: Any = None, model: Any = None) -> GenomeError:
    entries: list[tuple[tuple, str, bool, Any]] = []
    for err in exc.errors(include_url=False):
        loc = tuple(err["loc"])
        cause = err.get("ctx", {}).get("error")
        if isinstance(cause, FieldProblems):
            for sub, msg, value in cause.problems:
                entries.append((_data_loc(data, loc) + tuple(sub), msg, True, value))
            continue
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = _unknown_key(model, loc) if model is not None else \
                "unknown key (not a field of this block, nor a known plugin)"
        has_input = err["type"] not in ("missing",) and "input" in err
        entries.append((_data_loc(data, loc), msg, has_input, err.get("input")))
    problems = []
    for loc, msg, has_input, value in entries:
        path = ".".join(str(p) for p in loc) or "(top level)"
        line = line_of(root, loc) if root is not None else None
        at = f"{where}:{line}" if line else where
        got = ""
        if has_input:
            text = repr(value)
            got = f" (got {text if len(text) <= 60 else text[:57] + '...'})"
        problems.append(f"{at}: {path}: {msg}{got}")
    head = f"{where}: {len(problems)} problem{'s' if len(problems) > 1 else ''} in genome"
    return GenomeError(head + "\n  " + "\n  ".join(problems), source=where, problems=problems)


_NOTICED: set[str] = set()


def _notice_v1(where: str) -> None:
    """One line on stderr, once per source and process: a v1 genome was migrated."""
    if where in _NOTICED or where.startswith("<"):
        return
    _NOTICED.add(where)
    print(f"{where}: a version-1 genome, read as version 2 (`morphogen migrate {where}` "
          "rewrites it)", file=sys.stderr)


def load_genome(source: str | os.PathLike | Mapping[str, Any] | BaseModel,
                *, registry: PluginRegistry | None = None,
                plugins: tuple = (), name: str | None = None,
                allow_outside_paths: bool = False) -> Any:
    """Read and validate a genome.

    Args:
        source: a YAML file path, a mapping with the same content, or a genome
            already loaded (it is validated again against ``registry``).
        registry: the plugins whose parameters may appear; default: built-ins,
            installed entry points and ``plugins``.
        plugins: extra plugin objects (as for ``develop(plugins=...)``).
        name: what error messages call a mapping or model source (default
            ``<genome mapping>``), e.g. the file it was read from.
        allow_outside_paths: let the genome name output paths outside the run's
            folder (absolute, or with ``..``); a genome is data, so refused by default.

    Returns:
        The validated genome model instance.

    Raises:
        GenomeError: naming the file, each field path and what was expected.
    """
    registry = registry or PluginRegistry(plugins)
    model = genome_model(registry)
    root = None
    if isinstance(source, BaseModel):
        data, where = source.model_dump(exclude_unset=True), name or "<genome>"
    elif isinstance(source, Mapping):
        data, where = dict(source), name or "<genome mapping>"
    elif isinstance(source, (str, os.PathLike)):
        path = Path(source)
        where = str(path)
        data, root = read_yaml(path)
    else:  # e.g. yaml.safe_load() of a file holding a list: refused as not a mapping below
        data, where = source, "<genome mapping>"
    if not isinstance(data, Mapping):
        raise GenomeError(f"{where}: a genome must be a mapping of keys to values, "
                          f"got {type(data).__name__}")
    if is_v1(data):
        data, root = migrate(data, where=where), None  # the file's lines are v1's
        _notice_v1(where)
    try:
        genome = model.model_validate(data)
    except ValidationError as exc:
        raise _format(exc, where, root, data, model) from None
    problems = [p for found in registry.pm.hook.check_genome(
        genome=genome, allow_outside_paths=allow_outside_paths) if found
                for p in found]
    if problems:
        lines = []
        for problem in problems:
            path = problem.split(":", 1)[0]
            loc = tuple(int(k) if k.isdigit() else k for k in path.split("."))
            line = line_of(root, loc) if root is not None else None
            lines.append(f"{where}:{line}: {problem}" if line else f"{where}: {problem}")
        head = f"{where}: {len(lines)} problem{'s' if len(lines) > 1 else ''} in genome"
        raise GenomeError(head + "\n  " + "\n  ".join(lines), source=where, problems=lines)
    return genome
