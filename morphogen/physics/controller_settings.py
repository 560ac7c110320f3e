"""The genome's ``controller`` section: what decides the muscles and the contacts.

Three parts, each read every frame by the controllers of
:mod:`morphogen.physics.controller` (the backend only applies what they decide):

- ``gait``: when each muscle group contracts (its period, phase, amplitude,
  duty and on/off ramp; per-group overrides by name, ``REGION.SIDE``);
- ``legs``: how a leg reads its gait, a variant told apart by ``kind``:
  ``clock`` (every group on the shared time, the open-loop gait),
  ``load_feedback`` (each leg on its own clock, slowed while it bears weight:
  Tegotae-like phase feedback) or ``compass`` (the shared clock, each leg
  weakened while the body has turned toward its side: the heading held);
- ``hooves``: the contact rule of the hooves, ``plain`` (their friction as
  the physics section sets it) or ``ratchet`` (they grip sliding backwards
  and glide ahead).
"""

from __future__ import annotations

import functools
import operator
import typing
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field, create_model

from morphogen.strict import StrictModel


class GroupSchedule(StrictModel):
    """Overrides of the gait for one muscle group."""

    period: float | None = Field(default=None, gt=0, description="Seconds per cycle.")
    phase: float | None = Field(default=None, ge=0, lt=1, description="Start of the "
                                "contraction, as a fraction of the period.")
    amplitude: float | None = Field(default=None, ge=0, le=0.9, description="Fractional "
                                    "shortening of the muscle links' rest length.")
    duty: float | None = Field(default=None, gt=0, le=1, description="Fraction of the "
                               "period contracted.")


class Gait(StrictModel):
    """When each muscle group contracts: short strong strokes by default (a 0.25 s
    cycle, 80% shortening, each group on for a fifth of it)."""

    period: float = Field(default=0.25, gt=0, description="Seconds per cycle.")
    phase: float = Field(default=0.0, ge=0, lt=1, description="Default phase (fraction of "
                         "the period).")
    amplitude: float = Field(default=0.8, ge=0, le=0.9, description="Fractional shortening "
                             "of a contracted muscle link's rest length.")
    duty: float = Field(default=0.2, gt=0, le=1, description="Fraction of the period "
                        "contracted.")
    ramp: float = Field(default=0.1, gt=0, le=0.5, description="Raised-cosine on/off ramp "
                        "of a contraction, fraction of the period.")
    groups: dict[str, GroupSchedule] = Field(default_factory=dict, description="Group name "
                                             "(REGION.SIDE, e.g. 'WSF.F') -> overrides.")

    def schedule(self, group: str) -> dict[str, float]:
        """The period (s), phase, amplitude and duty of muscle group ``group``."""
        own = self.groups.get(group, GroupSchedule())
        return {key: float(getattr(own, key) if getattr(own, key) is not None
                           else getattr(self, key))
                for key in ("period", "phase", "amplitude", "duty")}


class Clock(StrictModel):
    """Every muscle group on its schedule at the shared time t (the open-loop gait)."""

    kind: Literal["clock"] = Field(description="The open-loop gait.")


class LoadFeedbackLegs(StrictModel):
    """Each leg reads its groups' schedules on its own clock, which slows while the leg
    bears weight (:mod:`morphogen.physics.reflex`)."""

    kind: Literal["load_feedback"] = Field(description="Legs slowed by their load.")
    gain: float = Field(default=1.0, gt=0, le=10, description="Gain σ: a leg's clock "
                        "slows by σ·(its load share)·cos(phase from its power stroke).")


class CompassLegs(StrictModel):
    """Every group on the shared clock, each leg's activations scaled by
    clip(1 − gain · side · yaw, 0, 1) from its own yaw since birth
    (:mod:`morphogen.physics.compass`)."""

    kind: Literal["compass"] = Field(description="Legs that hold the heading they were "
                                     "born with.")
    gain: float = Field(default=6.0, gt=0, le=100, description="Per radian: a leg on the "
                        "side the body has turned toward by yaw rad contracts at "
                        "1 − gain·yaw of its stroke (none from 1/gain rad on).")


class PlainHooves(StrictModel):
    """Hooves with the friction of the physics section (``hoof_friction``)."""

    kind: Literal["plain"] = Field(description="Constant hoof friction.")


class RatchetHooves(StrictModel):
    """Hooves like a ski's skin or an earthworm's setae (:mod:`morphogen.physics.hooves`):
    they need a hoof rigid with its leg (``physics.horseshoe`` > 1, a constraints body)."""

    kind: Literal["ratchet"] = Field(description="Grip backwards, glide ahead.")
    grip: float = Field(default=1.0, ge=0, le=10, description="Factor on hoof_friction "
                        "while the hoof slides backwards, against the forward direction "
                        "its own leg carries it.")
    glide: float = Field(default=1.0, ge=0, le=10, description="Factor on hoof_friction "
                         "while the hoof moves ahead at glide_above or faster.")
    glide_above: float = Field(default=0.0, ge=0, le=1, description="Forward speed, m/s, "
                               "from which a hoof glides; slower, it grips (0: a hoof "
                               "at rest glides).")


Legs = Annotated[Clock | LoadFeedbackLegs | CompassLegs, Field(discriminator="kind")]
Hooves = Annotated[PlainHooves | RatchetHooves, Field(discriminator="kind")]


class ControllerSettings(StrictModel):
    """The controller section of a genome (see the module docstring)."""

    gait: Gait = Field(default_factory=Gait, description="When each muscle group "
                       "contracts.")
    legs: Legs = Field(default_factory=lambda: Clock(kind="clock"),
                       description="How each leg reads its gait (kind: clock, "
                       "load_feedback, compass).")
    hooves: Hooves = Field(default_factory=lambda: PlainHooves(kind="plain"),
                           description="The hooves' contact rule (kind: plain, ratchet).")

    @property
    def ratchet(self) -> RatchetHooves | None:
        """The ratchet hooves' parameters, None for plain hooves."""
        return self.hooves if isinstance(self.hooves, RatchetHooves) else None


#: The built-in variants of each part of the section (the first its default), and what
#: each part is.
BUILT_IN_VARIANTS: dict[str, tuple[tuple[type[StrictModel], ...], str]] = {
    "legs": ((Clock, LoadFeedbackLegs, CompassLegs), "How each leg reads its gait"),
    "hooves": ((PlainHooves, RatchetHooves), "The hooves' contact rule")}


def _default(model: type[StrictModel]) -> Any:
    return lambda: model.model_validate({"kind": variant_kind(model)})


def variant_kind(model: type[BaseModel]) -> str:
    """The ``kind`` literal of a variant's model (``Clock`` -> ``"clock"``)."""
    return str(typing.get_args(model.model_fields["kind"].annotation)[0])


@functools.cache
def controller_settings_model(variants: tuple[tuple[str, type[BaseModel]], ...] = ()
                              ) -> type[ControllerSettings]:
    """The controller section whose ``legs`` and ``hooves`` also take the plugins'
    variants: ``variants`` are (part, params) pairs, part ``"legs"`` or ``"hooves"``
    and params a model with a ``kind`` literal (``ControllerKind.params``). Without
    any, :class:`ControllerSettings` itself."""
    if not variants:
        return ControllerSettings
    fields: dict[str, Any] = {}
    for part, (models, what) in BUILT_IN_VARIANTS.items():
        extra = tuple(params for where, params in variants if where == part)
        if not extra:
            continue
        every: tuple[type[BaseModel], ...] = (*models, *extra)
        union: Any = functools.reduce(operator.or_, every)
        kinds = ", ".join(variant_kind(m) for m in every)
        fields[part] = (Annotated[union, Field(discriminator="kind")],
                        Field(default_factory=_default(models[0]),
                              description=f"{what} (kind: {kinds})."))
    return create_model("ControllerSettings", __base__=ControllerSettings, **fields)
