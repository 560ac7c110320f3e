"""The recorder's parameters, shared by ``Recorder(...)`` and the genome block.

A genome switches recording on with::

    plugins:
      recorder: {path: out/blob.rrd, links_every: 10}
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator


class RecorderParams(BaseModel):
    """What a Rerun recording of a run contains and where it goes."""

    model_config = ConfigDict(extra="forbid")

    path: str = Field(default="recording.rrd",
                      description="Output .rrd file, relative to the working directory; "
                      "parent folders are created.")
    links_every: int = Field(default=10, ge=0,
                             description="Log /links every N steps (0: only the first and "
                             "the last state); links dominate the file size.")
    cells_every: int = Field(default=1, ge=1,
                             description="Log /cells positions every N steps (and whenever "
                             "cells were born, and at the last step).")
    energy_every: int = Field(default=20, ge=0,
                              description="Log /metrics/energy every N steps (0: only the "
                              "final energy); each costs about one force evaluation.")
    timings: bool = Field(default=True,
                          description="Log milliseconds per stage (/metrics/stage_ms/*). "
                          "They are measurements, so they differ from run to run; turn "
                          "off to make two recordings of one seed identical in content.")
    flush_every: int = Field(default=100, ge=1,
                             description="Scalars and text logs are buffered and sent as "
                             "columns every N steps (much cheaper than one call each).")
    recording_id: str | None = Field(default=None,
                                     description="Rerun recording id; by default derived "
                                     "from the genome, the seed and these parameters, so "
                                     "the same run gets the same id.")

    @field_validator("path")
    @classmethod
    def _rrd_suffix(cls, value: str) -> str:
        if not value.endswith(".rrd"):
            raise ValueError(f"expected a file name ending in .rrd, got {value!r}")
        return value
