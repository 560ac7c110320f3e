"""The controller interface of the physical phase: sensors in, activations and contact out.

Every frame (``settings.dt``) the stepping loop (:mod:`morphogen.physics.simulate`)
reads the body's :class:`Sensors` from the backend, asks its controller for
:class:`Actions` and hands them to the backend, which only applies them (muscle
rest lengths, hoof friction) and steps. Everything that decides a muscle's
activation or a contact rule from time and sensors is a controller; the
backend decides nothing.

Sensors are local: per leg (:mod:`morphogen.physics.legs`), per hoof (a rigid
body holding hoof cells: a hoof rigid with its leg, ``horseshoe`` > 1) and per
muscle group, plus the time. Actions are per muscle group (activation) and per
hoof (friction).

Controllers are registered by physics plugins (the ``controller_kinds`` hook of
:mod:`morphogen.physics.hookspecs`); the built-in ones are the open-loop gait
(``gait``, :mod:`morphogen.physics.gait`), the legs' load feedback
(``load_feedback``, :mod:`morphogen.physics.reflex`) and the ratchet hooves
(``ratchet``, :mod:`morphogen.physics.hooves`). Several run together as one
:class:`ControllerStack`, each output given by one of them.
:func:`chosen_controllers` picks the built-ins a genome's controller section
asks for.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np
from pydantic import BaseModel

from morphogen.physics.body import PhysicalBody
from morphogen.physics.controller_settings import ControllerSettings
from morphogen.physics.legs import Legs, find_legs
from morphogen.physics.settings import PhysicsSettings

#: Every sensor a controller may read, with its shape and unit.
SENSORS: Mapping[str, str] = {
    "leg_load": "(L,) normal force the ground (floor, stairs, boxes) exerts on each leg's "
                "rigid bodies, N",
    "leg_contact": "(L,) bool: the leg touches the ground",
    "hoof_load": "(H,) normal force the ground exerts on each hoof's rigid body, N",
    "hoof_contact": "(H,) bool: the hoof's body touches the ground",
    "hoof_forward_speed": "(H,) velocity of each hoof's cells along the forward direction "
                          "its leg carries now, on the floor's plane, m/s (< 0: sliding "
                          "backwards)",
    "muscle_strain": "(G,) mean relative change of each muscle group's link lengths from "
                     "their rest lengths at birth (< 0: shorter)",
    "joint_angle": "(L,) angle each leg's bone has turned, relative to the body's largest "
                   "bone and about the body's lateral axis, since birth, rad (> 0: the "
                   "foot swung forward); NaN for a leg without a rigid bone",
    "leg_yaw": "(L,) turn of each leg's bone about the vertical since birth, rad in "
               "(-pi, pi] (> 0: counter-clockwise seen from above, from the body's forward "
               "direction toward its +y side); NaN for a leg without a rigid bone",
}


class Sensors:
    """What a body senses at the start of one frame: the state the last frame's step left.

    Each reading is taken from the backend when a controller first asks for it
    (a controller that reads no load costs no contact query), then kept for the
    frame. See :data:`SENSORS` for the readings.

    Args:
        time: the frame's time, s (0 at the first frame).
        read: name -> the reading (the backend's, see
            :class:`morphogen.physics.sensing.BodySensing`).
    """

    def __init__(self, time: float, read: Callable[[str], np.ndarray]) -> None:
        self.time = time
        self._read = read
        self._kept: dict[str, np.ndarray] = {}

    @classmethod
    def given(cls, time: float, **readings: Any) -> Sensors:
        """Sensors holding these ``readings`` (name -> array), for a controller run
        without a physics world; reading one not given raises ``KeyError``."""
        unknown = sorted(set(readings) - set(SENSORS))
        if unknown:
            raise ValueError(f"Sensors.given: unknown sensors {unknown} (known: "
                             f"{', '.join(SENSORS)})")
        values = {k: np.asarray(v) for k, v in readings.items()}

        def read(name: str) -> np.ndarray:
            if name not in values:
                raise KeyError(f"sensor {name!r} was not given")
            return values[name]

        return cls(time, read)

    def reading(self, name: str) -> np.ndarray:
        """The reading ``name`` of :data:`SENSORS`."""
        if name not in self._kept:
            if name not in SENSORS:
                raise KeyError(f"no sensor {name!r} (known: {', '.join(SENSORS)})")
            self._kept[name] = self._read(name)
        return self._kept[name]

    @property
    def leg_load(self) -> np.ndarray:
        """(L,) normal force of the ground on each leg, N."""
        return self.reading("leg_load")

    @property
    def leg_contact(self) -> np.ndarray:
        """(L,) bool: each leg touches the ground."""
        return self.reading("leg_contact")

    @property
    def hoof_load(self) -> np.ndarray:
        """(H,) normal force of the ground on each hoof, N."""
        return self.reading("hoof_load")

    @property
    def hoof_contact(self) -> np.ndarray:
        """(H,) bool: each hoof touches the ground."""
        return self.reading("hoof_contact")

    @property
    def hoof_forward_speed(self) -> np.ndarray:
        """(H,) each hoof's velocity along its leg's forward direction, m/s."""
        return self.reading("hoof_forward_speed")

    @property
    def muscle_strain(self) -> np.ndarray:
        """(G,) each muscle group's mean relative length change from birth."""
        return self.reading("muscle_strain")

    @property
    def joint_angle(self) -> np.ndarray:
        """(L,) each leg's turn against the body since birth, rad."""
        return self.reading("joint_angle")


@dataclass(frozen=True)
class Actions:
    """What a controller asks of the body for the next frame; None leaves an output alone.

    Attributes:
        activation: (G,) activation of each muscle group in [0, 1]: its muscle
            links' rest length is L0 (1 − strength · amplitude · activation),
            ``amplitude`` the group's largest shortening (its schedule's).
        strength: a factor in [0, 1] on every group's contraction (a soft start).
        hoof_friction: (H,) lateral friction coefficient of each hoof.
    """

    activation: np.ndarray | None = None
    strength: float = 1.0
    hoof_friction: np.ndarray | None = None


@runtime_checkable
class Controller(Protocol):
    """One controller of a behaviour run: called once per frame, in time order."""

    def act(self, sensors: Sensors) -> Actions:
        """The actions for the frame that starts with these ``sensors``."""
        ...


@dataclass
class ControllerContext:
    """What a controller is built from (once per behaviour run).

    Attributes:
        body: the body (its muscle groups, schedules, parts).
        settings: the run's :class:`~morphogen.physics.settings.PhysicsSettings`.
        controller: the genome's controller section
            (:class:`~morphogen.physics.controller_settings.ControllerSettings`).
        dt: the frame, s: the time between two calls of ``act``.
        weight: the simulated cells' weight at full gravity, N.
        hoof_cells: the body cells of each hoof (H arrays of cell indices).
    """

    body: PhysicalBody
    settings: PhysicsSettings
    controller: ControllerSettings
    dt: float
    weight: float
    hoof_cells: tuple[np.ndarray, ...] = ()

    @cached_property
    def legs(self) -> Legs:
        """The body's legs (:func:`morphogen.physics.legs.find_legs`)."""
        return find_legs(self.body)

    @property
    def groups(self) -> int:
        """Number of muscle groups G."""
        return len(self.body.schedules)

    @property
    def hooves(self) -> int:
        """Number of hooves H."""
        return len(self.hoof_cells)


@dataclass(frozen=True)
class ControllerKind:
    """A controller a plugin offers.

    Attributes:
        name: how ``behave(..., controllers=[...])`` names it.
        build: ``build(context) -> Controller``, once per behaviour run.
        description: one line.
        part: ``"legs"`` or ``"hooves"``: the controller is a variant of that part of
            the genome's controller section, chosen by ``kind: <name>`` there, its
            parameters ``params``; None: it runs only when named.
        params: the variant's parameters, a pydantic model with a field
            ``kind: Literal["<name>"]`` (the genome's values reach ``build`` as
            ``context.controller.legs`` or ``.hooves``); with ``part`` only.
    """

    name: str
    build: Callable[[ControllerContext], Controller]
    description: str = ""
    part: Literal["legs", "hooves"] | None = None
    params: type[BaseModel] | None = None


class ControllerStack:
    """Several controllers run as one: each output is given by at most one of them.

    Args:
        controllers: (name, controller) pairs, called in this order every frame.
        groups: the body's muscle groups G (an activation must have this shape).
    """

    def __init__(self, controllers: Sequence[tuple[str, Controller]], groups: int) -> None:
        self.controllers = list(controllers)
        self.groups = groups

    def act(self, sensors: Sensors) -> Actions:
        """The merged actions of every controller for this frame.

        Raises:
            ValueError: two controllers give one output, or an activation is not
                (G,) in [0, 1].
        """
        activation: np.ndarray | None = None
        strength = 1.0
        friction: np.ndarray | None = None
        given: dict[str, str] = {}
        for name, controller in self.controllers:
            actions = controller.act(sensors)
            if actions.activation is not None:
                self._claim(given, "activation", name)
                activation = np.asarray(actions.activation, dtype=np.float64)
                strength = actions.strength
                if activation.shape != (self.groups,) or not all(
                        0.0 <= a <= 1.0 for a in activation.tolist()):
                    raise ValueError(f"controller {name!r}: the activation must be "
                                     f"({self.groups},) in [0, 1], got {activation!r}")
            if actions.hoof_friction is not None:
                self._claim(given, "hoof_friction", name)
                friction = np.asarray(actions.hoof_friction, dtype=np.float64)
        return Actions(activation=activation, strength=strength, hoof_friction=friction)

    @staticmethod
    def _claim(given: dict[str, str], output: str, name: str) -> None:
        if output in given:
            raise ValueError(f"controllers {given[output]!r} and {name!r} both give the "
                             f"{output}")
        given[output] = name


def chosen_controllers(controller: ControllerSettings, muscles: bool = True
                       ) -> tuple[str, ...]:
    """The built-in controllers a genome's controller section asks for.

    ``gait`` (legs of kind clock: the open-loop gait), ``load_feedback``
    (each leg's clock slowed by its load) or the controller a plugin registers
    under the legs' kind; then the hooves' kind's (``ratchet``, or a plugin's)
    unless they are plain. ``muscles`` False leaves the legs' controller out
    (relaxed muscles).
    """
    names = []
    if muscles:
        names.append({"clock": "gait"}.get(controller.legs.kind, controller.legs.kind))
    if controller.hooves.kind != "plain":
        names.append(controller.hooves.kind)
    return tuple(names)


def build_controllers(names: Sequence[str], context: ControllerContext,
                      plugins: Sequence[Any] = ()) -> ControllerStack:
    """The :class:`ControllerStack` of the controllers ``names`` (registered by the
    physics plugins and ``plugins``) for one run.

    Raises:
        ValueError: a name no plugin registers, or one named twice.
    """
    from morphogen.physics.registry import physics_registry

    registry = physics_registry(tuple(plugins))
    if len(set(names)) != len(names):
        raise ValueError(f"controllers {list(names)}: a controller is named twice")
    kinds = [registry.controller(name) for name in names]
    built = []
    for kind in kinds:
        controller = kind.build(context)
        if not isinstance(controller, Controller):
            raise ValueError(f"controller {kind.name!r}: build returned "
                             f"{type(controller).__name__}, which has no act(sensors)")
        built.append((kind.name, controller))
    return ControllerStack(built, context.groups)
