"""The genome's ``physics`` section: materials and numerics of the physical phase.

The physical phase (``morphogen/physics``) contributes its settings to the genome
schema the way behaviours contribute their parameters, so the core's schema
(``morphogen/genome.py``) knows nothing of it. The section has no hooks: it is
read by ``morphogen.behave`` and ``morphogen run --physics``, not by development.
It also gives the ``expect:`` block the checks of the physical phase: ``stands``
and ``walks`` (see :mod:`morphogen.expect`).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from morphogen import Behaviour, hookimpl
from morphogen.expect import CheckBase, ExpectationKind, Outcome
from morphogen.physics.settings import PhysicsSettings


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="physics", params=PhysicsSettings, scope="section", default=True,
                     description="Materials and numerics of the physical phase (morphogen run "
                     "--physics, morphogen.behave).")


class StandsCheck(CheckBase):
    """The creature stands: after ``seconds`` on the floor with relaxed muscles its
    centre of mass keeps at least ``height`` of its start height (and, with
    ``resting_on``, the body was set down on three cells of that tissue)."""

    kind: Literal["stands"] = Field(description="Stands on the floor, muscles relaxed.")
    seconds: float = Field(default=2.0, gt=0, le=60, description="Simulated time, s.")
    height: float = Field(default=0.8, gt=0, le=1, description="Fraction of the start COM "
                          "height kept at the end.")
    resting_on: Literal["flesh", "bone", "muscle", "joint", "hoof"] | None = Field(
        default=None, description="The tissue of the three cells the body must rest on "
        "(e.g. hoof); default: any.")
    behave_seed: int = Field(default=0, ge=0, description="Seed of the physics run.")


class WalksCheck(CheckBase):
    """The creature walks: in ``seconds`` of its gait in ``scene`` its centre of mass
    covers at least ``body_lengths`` body lengths and never falls below ``height``
    of its start height."""

    kind: Literal["walks"] = Field(description="Walks in a scene on its gait.")
    scene: str = Field(default="floor", description="Scene preset (floor, stairs, ball).")
    seconds: float = Field(default=10.0, gt=0, le=120, description="Simulated time, s.")
    body_lengths: float = Field(default=1.0, ge=0, description="Net COM displacement "
                                "needed, in body lengths.")
    height: float = Field(default=0.7, gt=0, le=1, description="Lowest COM height allowed, "
                          "fraction of the start height.")
    behave_seed: int = Field(default=0, ge=0, description="Seed of the physics run.")


def stand_verdict(metrics: dict[str, Any], check: StandsCheck) -> Outcome:
    """Whether a run with relaxed muscles (``behave(..., muscles=False)``'s metrics)
    stood by ``check``: the share of its COM height kept, and the verdict."""
    kept = metrics["com_final_height"] / metrics["com_start"][2]
    rests = list(metrics["placement"].get("face_tissues", []))
    ok = kept >= check.height and (check.resting_on is None
                                   or rests == [check.resting_on] * 3)
    return Outcome(kept, ok, f"of the COM height kept, resting on {', '.join(rests) or '?'}")


def walk_verdict(metrics: dict[str, Any], check: WalksCheck) -> Outcome:
    """Whether a run of the gait (``behave``'s metrics) walked by ``check``: the body
    lengths covered, and the verdict (it also needs the COM kept up, no blow-up)."""
    m = metrics
    lengths = m["distance"] / m["body_length"] if m["body_length"] > 0 else 0.0
    low = m["com_min_height"] / m["com_start"][2]
    ok = lengths >= check.body_lengths and low >= check.height and not m["nan_or_explosion"]
    return Outcome(lengths, ok, f"body lengths (lowest COM {low:.0%} of its start)")


def _stands(embryo: Any, check: StandsCheck) -> Outcome:
    from morphogen.physics import behave

    return stand_verdict(behave(embryo, "floor", seconds=check.seconds,
                                seed=check.behave_seed, muscles=False).metrics, check)


def _walks(embryo: Any, check: WalksCheck) -> Outcome:
    from morphogen.physics import behave

    return walk_verdict(behave(embryo, check.scene, seconds=check.seconds,
                               seed=check.behave_seed).metrics, check)


@hookimpl
def expectation_kinds() -> list[ExpectationKind]:
    return [ExpectationKind("stands", StandsCheck, _stands,
                            "stands on the floor with relaxed muscles"),
            ExpectationKind("walks", WalksCheck, _walks,
                            "walks at least some body lengths on its gait")]
