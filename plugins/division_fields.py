"""The division fields a module may use: where a dividing cell's vector S comes from.

Contributed to the genome schema by the ``division`` plugin through the
``division_kinds`` hook (the core knows no kind): ``modules.<m>.division`` is
the union of every contributed kind, told apart by its ``kind`` value, and
``{kind: random}`` when absent.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from morphogen.strict import StrictModel


class RandomDivision(StrictModel):
    """Division vector S drawn uniformly on the unit sphere (circle in 2D)."""

    kind: Literal["random"] = Field(description="Random division vectors.")


class FixedDivision(StrictModel):
    """Division vector S fixed in space."""

    kind: Literal["fixed"] = Field(description="One division vector for every cell.")
    vector: list[float] = Field(description="The vector S, one component per dimension.")
    jitter: float = Field(default=0.0, ge=0, description="Standard deviation of a random "
                          "perturbation added to the unit vector.")


class GradientDivision(StrictModel):
    """Division vector S along the local gradient of a per-cell column."""

    kind: Literal["gradient"] = Field(description="Divide along the local gradient of a column.")
    column: str = Field(description="Per-cell column whose gradient (least squares over the "
                        "cell's links) gives S, e.g. a hop counter 'g_S'.")
    jitter: float = Field(default=0.0, ge=0, description="Standard deviation of a random "
                          "perturbation added to the unit vector.")


class Polarity(StrictModel):
    """The polarity a cell starts with when it joins a tip-growing module, and what a
    polarised tip does with it (a limb grows where its polarity points)."""

    heading: dict[str, float] = Field(
        min_length=1, description="Root-module gradient letter (or an environment signal, "
        "env:<name>, read the same way) -> weight: when a cell joins this module its "
        "polarity starts as the direction in which the weighted sum of the root module's "
        "counters grows (e.g. {N: 1, S: -1}: away from the root's N pole, toward its S "
        "side).")
    frame: Literal["axes", "gradient"] = Field(default="axes", description=
        "How heading is read: axes: the weighted sum of the unit vectors from each "
        "letter's root source to the root module's centre (the way its counter grows "
        "across the body), the same for every cell, so limbs do not inherit the tilt of "
        "the hop counts at their corner; gradient: the local gradient of the weighted "
        "counters over the cell's links (needed for an env: signal, which has no source).")
    shared: bool = Field(default=True, description="The cells that join this module "
        "together, in one connected piece, start with one polarity: the mean of their own "
        "headings, so a limb grows straight from its whole founding patch.")
    leading: bool = Field(default=True, description="The tip is on the leading face along "
                          "the cells' polarity: of the region's cells with no linked region "
                          "cell ahead of them (within 60 degrees of their polarity), those with "
                          "the piece's largest `column` counter, widened by `radius` hops over "
                          "the face; a limb then grows where its polarity points, whichever "
                          "end of its patch its base source sits at.")
    radius: int = Field(default=1, ge=0, description="With `leading`: hops over the leading "
                        "face (links inside the region) by which the top cells are widened "
                        "into the tip.")
    outward: float = Field(default=0.0, ge=0, description="Weight of the direction away "
                           "from the cell's linked root-module cells, added to the heading "
                           "(limbs splay out from the body instead of hanging close enough "
                           "to fuse).")
    splay: dict[str, float] | None = Field(
        default=None, description="Root-module axis 'A-B' -> weight: added to the heading, "
        "weight x the direction away from the plane midway between the A and B poles, "
        "toward whichever pole the cell is nearer, so limbs founded on either side of the "
        "body splay symmetrically (e.g. {W-E: 0.5, F-B: 0.5}).")
    splay_frame: Literal["axes", "gradient"] = Field(default="axes", description=
        "How splay finds the direction away from the mid-plane: axes: the straight line "
        "from the root's B source to its A source, signed toward the pole the cell is "
        "nearer (g_A < g_B: toward A), the same for every cell on one side; gradient: the "
        "local gradient of |g_A - g_B| over the cell's links (hop counts, coarse near a "
        "corner).")

    @model_validator(mode="after")
    def _readable(self) -> Polarity:
        if self.frame == "axes" and any(a.startswith("env:") for a in self.heading):
            raise ValueError("frame axes reads the root's sources, which an environment "
                             "signal (env:...) has none of: use frame: gradient")
        for pair, weight in (self.splay or {}).items():
            a, sep, b = pair.partition("-")
            if not sep or not a or not b or a == b:
                raise ValueError(f"splay: {pair!r} is not an axis 'A-B' of two gradient "
                                 "letters (e.g. W-E)")
            if weight < 0:
                raise ValueError(f"splay.{pair}: the weight must be >= 0, got {weight}")
        return self


class TipDivision(StrictModel):
    """Apical meristem: only the cells with the highest values of a counter divide."""

    kind: Literal["tip"] = Field(description="Only the tip of the region divides, along the "
                                 "local axis.")
    column: str = Field(description="Per-cell counter (e.g. a limb's 'limb.S'): the cells "
                        "with its largest values in each connected piece of the module divide, "
                        "along its gradient.")
    width: int = Field(default=0, ge=0, description="How far below its piece's largest "
                       "counter a cell may be and still divide.")
    persistence: float = Field(default=1.0, ge=0, le=1, description="Cell polarity memory: "
                               "a tip cell divides along persistence x its polarity (the "
                               "direction its mother divided along) + (1 - persistence) x the "
                               "local axis, so a limb keeps its heading instead of following "
                               "every kink of the counter (1: it never turns).")
    polarity: Polarity | None = Field(default=None, description="The polarity joining "
                                      "cells start with (needs persistence > 0); absent: "
                                      "the direction their mother divided along.")
    jitter: float = Field(default=0.0, ge=0, description="Standard deviation of a random "
                          "perturbation added to the unit vector.")

    @model_validator(mode="after")
    def _polarity_persists(self) -> TipDivision:
        if self.polarity is not None and self.persistence == 0:
            raise ValueError("polarity sets the initial polarity, which only persistence "
                             "> 0 uses: give persistence too")
        return self


#: The kinds, in the order the schema lists them (the first is the default).
DIVISION_KINDS = (RandomDivision, FixedDivision, GradientDivision, TipDivision)
