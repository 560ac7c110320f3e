"""Development in a world: obstacles the cells cannot enter, signals they sense.

An ordinary genome-wide plugin, enabled by the genome's ``development.behaviours.environment``
block (or ``morphogen run --environment FILE``, which replaces it, so that one
genome grows in several worlds)::

    plugins:
      environment:
        obstacles:
          - {kind: plane, point: [0, 0, -4], normal: [0, 0, 1]}   # a floor
          - {kind: sphere, centre: [6, 0, 0], radius: 2.5}
          - {kind: box, centre: [0, 6, 0], size: [4, 1, 8]}
          - {kind: capsule, a: [0, -5, -2], b: [0, -5, 2], radius: 1}

Every obstacle is a solid described by a signed distance d(x) (length units,
negative inside) with outward unit normal n(x) = ∇d. A cell whose centre
comes within ``margin`` of a surface is pushed out by the contact force
F = stiffness · (margin − d) · n (``cell_forces``; the potential
½ · stiffness · (margin − d)², ``potential_energy``; its Gauss-Newton
Jacobian −stiffness · n nᵀ per cell, ``force_jacobian``, so the implicit and
adaptive integrators keep working), and a centre that an integration step
still carries inside is projected back onto the surface
(``constrain_positions``): no cell centre is ever inside an obstacle at the
end of a step. A plane's solid side is the one its normal points away from.

A signal is a point source (``signals: [{name: light, at: [0, 0, 12]}]``):
every cell senses its distance to it, in the column ``env:light`` (length
units, updated every step), which a tip division's ``heading`` reads like a
gradient (``heading: {N: 1, S: -1, env:light: -2}``: also toward the light)
and a GRN segmentation gene reads as an input (``weights: {env:light: -1}``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import scipy.sparse as sp
from pydantic import Field, model_validator

from morphogen import Behaviour, Column, hookimpl
from morphogen.expect import CheckBase, ExpectationKind, Outcome
from morphogen.strict import StrictModel

#: Where the environment block is in a genome file.
WHERE = "development.behaviours.environment"


class Plane(StrictModel):
    """The half-space behind a plane: solid where (x − point)·normal < 0."""

    kind: Literal["plane"] = Field(description="A half-space (a floor, a wall).")
    point: list[float] = Field(description="A point of the plane, one number per dimension.")
    normal: list[float] = Field(description="Normal pointing from the solid into free space "
                                "(not zero).")


class Sphere(StrictModel):
    """A ball (a disc in 2D)."""

    kind: Literal["sphere"] = Field(description="A ball (a disc in 2D).")
    centre: list[float] = Field(description="Centre, one number per dimension.")
    radius: float = Field(gt=0, description="Radius, length units.")


class Box(StrictModel):
    """An axis-aligned box."""

    kind: Literal["box"] = Field(description="An axis-aligned box.")
    centre: list[float] = Field(description="Centre, one number per dimension.")
    size: list[float] = Field(description="Edge lengths along the axes, each > 0.")

    @model_validator(mode="after")
    def _positive(self) -> Box:
        if any(not s > 0 for s in self.size):
            raise ValueError(f"size: every edge length must be > 0, got {self.size}")
        return self


class Capsule(StrictModel):
    """The points within ``radius`` of the segment a-b (a rod with round ends)."""

    kind: Literal["capsule"] = Field(description="A rod with round ends.")
    a: list[float] = Field(description="One end of the axis segment.")
    b: list[float] = Field(description="The other end of the axis segment.")
    radius: float = Field(gt=0, description="Radius, length units.")


Obstacle = Annotated[Plane | Sphere | Box | Capsule, Field(discriminator="kind")]


class Signal(StrictModel):
    """A point source in the world (light, a chemical attractor or repellent): every
    cell senses its distance to it in the column ``env:<name>``."""

    name: str = Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$", description="Name of the signal; "
                      "its column is env:<name> (a division heading reads it as a key).")
    at: list[float] = Field(description="Where the source is, one number per dimension.")


class Environment(StrictModel):
    """The world a genome develops in."""

    obstacles: list[Obstacle] = Field(default_factory=list, description="Solids the cells "
                                      "cannot enter.")
    signals: list[Signal] = Field(default_factory=list, description="Point sources the "
                                  "cells sense: column env:<name> holds each cell's distance "
                                  "to it, length units (a heading weight -1 on it: toward it).")
    stiffness: float = Field(default=5.0, gt=0, description="Contact stiffness, force per "
                             "length of penetration into the margin (k · length units).")
    margin: float = Field(default=0.5, ge=0, description="Distance from a surface within "
                          "which a cell centre is pushed out: a cell's radius.")


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="environment", params=Environment, scope="genome",
                     description="Obstacles the cells cannot enter (planes, spheres, boxes, "
                     "capsules): a contact force, and centres projected out.")


def _vectors(obstacle: StrictModel) -> dict[str, list[float]]:
    return {k: v for k, v in obstacle.model_dump().items() if isinstance(v, list)}


def signal_column(name: str) -> str:
    """Column holding each cell's distance to the signal ``name``, length units."""
    return f"env:{name}"


def _environment(genome) -> Environment | None:
    return getattr(genome.development.behaviours, "environment", None)


def signal_columns(genome) -> set[str]:
    """The genome's environment signal columns (``env:<name>``), which division
    headings and GRN segmentation genes may read."""
    env = _environment(genome)
    return {signal_column(s.name) for s in env.signals} if env is not None else set()


class TowardCheck(CheckBase):
    """The limbs grew toward a signal: the mean angle between each connected piece of
    ``modules`` (base to tip, :func:`morphogen.expect.piece_headings`) and the
    direction from its base to the signal's source is at most ``within``."""

    kind: Literal["toward"] = Field(description="Limbs pointing at a signal's source.")
    modules: list[str] = Field(min_length=1, description="The modules whose pieces count.")
    signal: str = Field(description="Name of a signal of the genome's environment.")
    within: float = Field(gt=0, le=180, description="Largest mean angle, degrees.")
    min_cells: int = Field(default=5, ge=1, description="Pieces smaller than this are not "
                           "counted.")


def toward_outcome(embryo: Any, check: TowardCheck) -> Outcome:
    from morphogen.expect import mean_angle_to, piece_headings

    env = _environment(embryo.genome)
    source = next((s for s in (env.signals if env is not None else ())
                   if s.name == check.signal), None)
    if source is None:
        return Outcome(float("nan"), False, f"no signal {check.signal!r} in the environment")
    headings = piece_headings(embryo, check.modules, check.min_cells)
    if not headings:
        return Outcome(float("nan"), False, "no piece")
    mean = mean_angle_to(headings, source.at)
    return Outcome(mean, mean <= check.within,
                   f"mean angle to {check.signal}, degrees, of {len(headings)} pieces")


@hookimpl
def expectation_kinds() -> list[ExpectationKind]:
    return [ExpectationKind("toward", TowardCheck, toward_outcome,
                            "limbs point at a signal's source (mean angle, degrees)")]


@hookimpl
def genome_columns(genome) -> list[Column]:
    env = _environment(genome)
    return [Column(signal_column(s.name), np.float64, 0.0, "copy")
            for s in (env.signals if env is not None else ())]


@hookimpl
def compute_signals(ctx) -> None:
    for signal in ctx.params.signals:
        at = np.asarray(signal.at, float)
        ctx.column(signal_column(signal.name))[:] = np.linalg.norm(ctx.positions - at, axis=1)


@hookimpl
def check_genome(genome) -> list[str] | None:
    env = _environment(genome)
    if env is None:
        return None
    problems = []
    names = [s.name for s in env.signals]
    for i, signal in enumerate(env.signals):
        if len(signal.at) != genome.dimensions:
            problems.append(f"{WHERE}.signals.{i}.at: has {len(signal.at)} "
                            f"numbers, expected {genome.dimensions} (dimensions)")
        if names.count(signal.name) > 1:
            problems.append(f"{WHERE}.signals.{i}.name: {signal.name!r} is "
                            "named twice")
    for i, obstacle in enumerate(env.obstacles):
        for name, vector in _vectors(obstacle).items():
            if len(vector) != genome.dimensions:
                problems.append(f"development.behaviours.environment.obstacles.{i}.{name}: has "
                                f"{len(vector)} numbers, expected {genome.dimensions} "
                                "(dimensions)")
        if isinstance(obstacle, Plane) and not np.any(np.asarray(obstacle.normal)):
            problems.append(f"{WHERE}.obstacles.{i}.normal: must not be zero")
    return problems or None


def signed_distance(obstacle: StrictModel, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N,) signed distance of the (N, dim) points ``x`` to ``obstacle``'s surface
    (negative inside, length units) and (N, dim) outward unit normals ∇d."""
    if isinstance(obstacle, Plane):
        n = np.asarray(obstacle.normal, float)
        n = n / np.linalg.norm(n)
        return (x - np.asarray(obstacle.point, float)) @ n, np.broadcast_to(n, x.shape).copy()
    if isinstance(obstacle, Sphere):
        return _round(x - np.asarray(obstacle.centre, float), obstacle.radius)
    if isinstance(obstacle, Capsule):
        a, b = np.asarray(obstacle.a, float), np.asarray(obstacle.b, float)
        ab = b - a
        length2 = float(ab @ ab)
        t = np.clip((x - a) @ ab / length2, 0.0, 1.0) if length2 > 0 else np.zeros(len(x))
        return _round(x - (a + t[:, None] * ab), obstacle.radius)
    assert isinstance(obstacle, Box)
    rel = x - np.asarray(obstacle.centre, float)
    q = np.abs(rel) - 0.5 * np.asarray(obstacle.size, float)
    sign = np.where(rel >= 0, 1.0, -1.0)
    outside = np.maximum(q, 0.0)
    out_len = np.linalg.norm(outside, axis=1)
    inner = np.max(q, axis=1)
    d = np.where(out_len > 0, out_len, np.minimum(inner, 0.0))
    normal = np.zeros_like(x)
    far = out_len > 0
    normal[far] = sign[far] * outside[far] / out_len[far, None]
    axis = np.argmax(q, axis=1)
    rows = np.flatnonzero(~far)
    normal[rows, axis[rows]] = sign[rows, axis[rows]]
    return d, normal


def _round(offset: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance and normal to a sphere of ``radius`` about the (N, dim)
    ``offset`` points' origin (a point at the centre gets the first axis)."""
    r = np.linalg.norm(offset, axis=1)
    normal = np.zeros_like(offset)
    normal[:, 0] = 1.0
    ok = r > 0
    normal[ok] = offset[ok] / r[ok, None]
    return r - radius, normal


def _contacts(ctx):
    """For every obstacle: (cells within the margin, their penetration margin − d,
    their normals)."""
    env = ctx.params
    x = ctx.positions
    for obstacle in env.obstacles:
        d, n = signed_distance(obstacle, x)
        near = np.flatnonzero(d < env.margin)
        if len(near):
            yield near, env.margin - d[near], n[near]


@hookimpl
def cell_forces(ctx) -> np.ndarray | None:
    if not ctx.params.obstacles:
        return None
    f = np.zeros_like(ctx.positions)
    for cells, depth, normal in _contacts(ctx):
        np.add.at(f, cells, ctx.params.stiffness * depth[:, None] * normal)
    return f


@hookimpl
def force_jacobian(ctx):
    if not ctx.params.obstacles:
        return None
    n, dim = ctx.positions.shape
    blocks = np.zeros((n, dim, dim))
    for cells, _, normal in _contacts(ctx):
        np.add.at(blocks, cells, -ctx.params.stiffness
                  * np.einsum("ci,cj->cij", normal, normal))
    if not n:
        return None
    return sp.bsr_matrix((blocks, np.arange(n), np.arange(n + 1)), shape=(n * dim, n * dim))


@hookimpl
def potential_energy(ctx) -> float | None:
    if not ctx.params.obstacles:
        return None
    return float(sum(0.5 * ctx.params.stiffness * np.sum(depth**2)
                     for _, depth, _ in _contacts(ctx)))


#: Rounds of projection: overlapping obstacles may push a centre into one another.
PROJECTION_ROUNDS = 4
#: A projected centre lands this far outside the surface (length units), so that
#: rounding leaves it outside.
CLEARANCE = 1e-9


@hookimpl
def constrain_positions(ctx) -> np.ndarray | None:
    if not ctx.params.obstacles:
        return None
    x = ctx.positions.copy()
    moved = False
    for _ in range(PROJECTION_ROUNDS):
        inside_any = False
        for obstacle in ctx.params.obstacles:
            d, n = signed_distance(obstacle, x)
            inside = d < 0
            if inside.any():
                x[inside] -= (d[inside, None] - CLEARANCE) * n[inside]
                inside_any = moved = True
        if not inside_any:
            break
    return x if moved else None


def with_environment(genome_path: str | Path, environment_path: str | Path, *,
                     allow_outside_paths: bool = False) -> dict:
    """The genome file's content with ``development.behaviours.environment`` replaced by the
    environment file's (``morphogen run --environment``), validated.

    Raises:
        GenomeError: either file unreadable or invalid, naming the file and the
            field (an environment file holds what ``development.behaviours.environment``
            holds).
    """
    from pydantic import ValidationError

    from morphogen.errors import GenomeError
    from morphogen.genome import load_genome
    from morphogen.genome_yaml import read_yaml

    load_genome(genome_path, allow_outside_paths=allow_outside_paths)  # named in its file
    from morphogen.migrate import is_v1, migrate

    data, _ = read_yaml(Path(genome_path))
    data = migrate(data, where=str(genome_path)) if is_v1(data) else data
    env, _ = read_yaml(Path(environment_path))
    try:
        Environment.model_validate(env)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(map(str, e['loc'])) or '(top)'}: {e['msg']}"
                             for e in exc.errors())
        raise GenomeError(f"{environment_path}: not a valid environment: {problems}") from None
    development = data.setdefault("development", {})
    development["behaviours"] = dict(development.get("behaviours") or {}, environment=env)
    try:
        return load_genome(data, allow_outside_paths=allow_outside_paths).model_dump(
            exclude_unset=True)
    except GenomeError as exc:
        raise GenomeError(f"{genome_path} in the environment {environment_path}: "
                          f"{str(exc).split(': ', 1)[-1]}") from None
