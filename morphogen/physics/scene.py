"""The world a creature is born into: floor, gravity, stairs, a ball, boxes.

Coordinates are metres in a frame whose origin is the creature's starting
centre of mass projected on the floor; +x is ahead, +z is up, the floor is
z = 0. Scenes are pydantic models; :func:`load_scene` reads a preset name
(``floor``, ``stairs``, ``ball``) or a YAML file (safe YAML: plain data only).

The ``stairs`` preset is three 5 cm steps, 0.3 m deep, the first one
:data:`STAIRS_GAP` (5 cm) ahead of the creature's front-most cell surface
(``relative_to: front``); a scene file's stairs without ``relative_to`` are
placed from the origin, as before that field existed.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from morphogen.errors import GenomeError


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_default=True)


Vec3 = tuple[float, float, float]


class Floor(_Strict):
    """The rigid floor plane z = 0."""

    friction: float = Field(default=1.0, ge=0,
        description="lateral friction coefficient (multiplied "
                            "with each cell's friction)")
    restitution: float = Field(default=0.0, ge=0, le=1, description="bounciness, 0 to 1")


class Stairs(_Strict):
    """A flight of ``count`` steps going up in +x, as stacked static boxes.

    Step i (0-based) spans x from ``stairs_start(...) + i * run`` to the end of
    the flight and is ``(i + 1) * rise`` high; see :func:`stairs_start`.
    """

    count: int = Field(default=3, ge=1, le=100, description="number of steps")
    rise: float = Field(default=0.05, gt=0, description="height of each step, m")
    run: float = Field(default=0.3, gt=0, description="depth of each step (along x), m")
    start: float = Field(default=0.6,
        description="where the first step's front edge is, m. With relative_to=origin: "
                    "its x, ahead of the starting centre of mass; with relative_to=front: "
                    "the gap between the creature's front-most cell surface and it (>= 0)")
    relative_to: Literal["front", "origin"] = Field(default="origin",
        description="front: start is a gap ahead of the creature's front; origin: start "
        "is an x in scene coordinates (the default, as scene files before this field)")
    width: float = Field(default=2.0, gt=0, description="extent along y, centred on y = 0, m")

    @model_validator(mode="after")
    def _gap_not_negative(self) -> Stairs:
        if self.relative_to == "front" and self.start < 0:
            raise ValueError(f"start = {self.start:g} with relative_to=front would put the "
                             "first step inside the creature: it is a gap, m, >= 0")
        return self


def stairs_start(stairs: Stairs, front_x: float) -> float:
    """The x of the first step's front edge, m (scene coordinates).

    Args:
        stairs: the flight.
        front_x: x of the creature's front-most cell surface at the start, m
            (the largest start x of a cell centre plus the cell radius).
    """
    return stairs.start + (front_x if stairs.relative_to == "front" else 0.0)


def step_edges(stairs: Stairs, front_x: float) -> list[float]:
    """(count,) x of every step's front edge, m, from the lowest step up."""
    first = stairs_start(stairs, front_x)
    return [first + i * stairs.run for i in range(stairs.count)]


class Ball(_Strict):
    """A dynamic sphere to be kicked."""

    # the default is a ball as tall as a standing quadruped's belly: a smaller one
    # rolls between its legs untouched
    radius: float = Field(default=0.2, gt=0, description="m")
    mass: float = Field(default=2.0, gt=0, description="kg")
    position: Vec3 = Field(default=(0.03, 0.0, 0.0),
        description="centre, m. With relative_to=front, "
                           "x is the gap between the creature's front-most cell surface and "
                           "the ball's surface; y is from the starting centre of mass; z is "
                           "the height of the ball's bottom above the floor (0: on the floor)")
    relative_to: Literal["front", "origin"] = Field(default="front",
        description="front: position as described there; origin: position is the "
        "ball's centre in scene coordinates")
    friction: float = Field(default=0.5, ge=0, description="lateral friction of the ball")


class Box(_Strict):
    """An obstacle box."""

    size: Vec3 = Field(description="full extents along x, y, z, m")
    position: Vec3 = Field(description="centre, m (scene coordinates)")
    mass: float = Field(default=0.0, ge=0, description="kg; 0 = static (immovable)")


class Scene(_Strict):
    """Everything in the world besides the creature."""

    name: str = Field(default="custom", description="shown in metrics")
    floor: Floor = Field(default_factory=Floor, description="the floor plane")
    gravity: float = Field(default=9.81, ge=0, description="m/s², pointing down (-z)")
    stairs: Stairs | None = Field(default=None, description="optional flight of stairs ahead")
    ball: Ball | None = Field(default=None, description="optional ball")
    boxes: list[Box] = Field(default_factory=list, description="obstacle boxes")


#: Gap between the creature's front-most cell surface and the first step of the
#: ``stairs`` preset, m: a walker reaches the stairs in its first strides, so the
#: run measures the climb rather than the approach.
STAIRS_GAP = 0.05

PRESETS: dict[str, dict[str, Any]] = {
    "floor": {"name": "floor"},
    "stairs": {"name": "stairs", "stairs": {"relative_to": "front", "start": STAIRS_GAP}},
    "ball": {"name": "ball", "ball": {}},
}


def _describe(exc: ValidationError, where: str, root: Any) -> GenomeError:
    from morphogen.genome_yaml import line_of

    problems = []
    for err in exc.errors(include_url=False):
        loc = tuple(err["loc"])
        path = ".".join(str(p) for p in loc) or "(top level)"
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        line = line_of(root, loc) if root is not None else None
        at = f"{where}:{line}" if line else where
        got = ""
        if err["type"] != "missing" and "input" in err:
            text = repr(err["input"])
            got = f" (got {text if len(text) <= 60 else text[:57] + '...'})"
        problems.append(f"{at}: {path}: {msg}{got}")
    head = f"{where}: {len(problems)} problem{'s' if len(problems) > 1 else ''} in scene"
    return GenomeError(head + "\n  " + "\n  ".join(problems), source=where, problems=problems)


def load_scene(source: str | os.PathLike | Mapping[str, Any] | Scene) -> Scene:
    """A scene from a preset name, a YAML file, a mapping, or a Scene.

    Raises:
        GenomeError (a ValueError): naming the file, line and field of every
        problem, or the unknown preset.
    """
    import yaml

    from morphogen.genome_yaml import StrictSafeLoader

    if isinstance(source, Scene):
        return source
    root = None
    if isinstance(source, Mapping):
        data, where = dict(source), "<scene mapping>"
    elif isinstance(source, str) and source in PRESETS:
        data, where = PRESETS[source], f"<scene {source}>"
    elif isinstance(source, (str, os.PathLike)):
        path = Path(source)
        where = str(path)
        if not path.exists():
            raise GenomeError(f"{where}: no such scene file (presets: {', '.join(PRESETS)})",
                              source=where)
        try:
            text = path.read_text(encoding="utf-8")
            data = yaml.load(text, Loader=StrictSafeLoader)
            root = yaml.compose(text, Loader=yaml.SafeLoader)
        except (OSError, UnicodeDecodeError) as exc:
            raise GenomeError(f"{where}: cannot be read as UTF-8 text: {exc}",
                              source=where) from None
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            line = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
            raise GenomeError(f"{where}: {line}not valid scene YAML: {exc.problem or exc}",
                              source=where) from None
        except yaml.YAMLError as exc:
            raise GenomeError(f"{where}: not valid YAML: {exc}", source=where) from None
        if data is None:
            data = {}
        data = dict(data) if isinstance(data, Mapping) else data
        if isinstance(data, dict):
            data.setdefault("name", path.stem)
    else:
        raise GenomeError(f"a scene must be a preset name ({', '.join(PRESETS)}), a YAML "
                          f"file path or a mapping, got {type(source).__name__}")
    if not isinstance(data, Mapping):
        raise GenomeError(f"{where}: a scene must be a mapping of keys to values, "
                          f"got {type(data).__name__}", source=where)
    try:
        return Scene.model_validate(data)
    except ValidationError as exc:
        raise _describe(exc, where, root) from None
