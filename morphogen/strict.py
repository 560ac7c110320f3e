"""The base of every genome model: unknown keys and non-finite numbers are errors."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict


class FieldProblems(ValueError):
    """Problems a model validator found, each at a field path below the model.

    ``problems`` holds ``(loc, message, value)`` triples; the genome error then
    names ``<model path>.<loc>`` and its line instead of the whole block.
    """

    def __init__(self, problems: list[tuple[tuple, str, Any]]) -> None:
        self.problems = problems
        super().__init__("; ".join(f"{'.'.join(str(p) for p in loc)}: {msg}"
                                   for loc, msg, _ in problems))


class StrictModel(BaseModel):
    """Base of every genome model: unknown keys and non-finite numbers are errors."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_default=True)


class NoParams(StrictModel):
    """Parameters of a behaviour that takes none."""
