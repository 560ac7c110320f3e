"""``morphogen.behave``: the physical phase of a grown embryo (or of a body)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from morphogen.physics.body import PhysicalBody
from morphogen.physics.compile import compile_body
from morphogen.physics.controller_settings import ControllerSettings
from morphogen.physics.scene import Scene
from morphogen.physics.settings import PhysicsSettings
from morphogen.physics.simulate import BehaviourResult
from morphogen.physics.simulate import behave as behave_body


def behave(creature: Any, scene: Scene | str, *, seconds: float, seed: int = 0,
           settings: PhysicsSettings | None = None, dissolve_flesh: bool = False,
           bone: bool = True, muscles: bool = True, progress: bool = False,
           on_frame: Callable[[float, np.ndarray], None] | None = None,
           controllers: Sequence[str] | None = None,
           plugins: Sequence[Any] = (),
           controller: ControllerSettings | None = None) -> BehaviourResult:
    """Put a born creature into a physics world and let it behave.

    Args:
        creature: a grown :class:`morphogen.embryo.Embryo` (its genome enables
            the structure plugin; compiled by :func:`compile_body`) or a
            :class:`PhysicalBody`.
        scene: ``"floor"``, ``"stairs"``, ``"ball"``, a scene file or a
            :class:`Scene`.
        seconds: simulated time, s.
        seed: seeds the run's one random generator.
        settings: default: the embryo genome's ``physics`` block (or the
            defaults for a bare body).
        dissolve_flesh: remove every link that is not bone or joint at birth
            (the naked-skeleton control).
        bone: False turns bone differentiation off (the starfish control).
        muscles: False keeps the muscles relaxed.
        progress: a progress line on stderr.
        on_frame: called with (time s, (N, 3) cell centres m) at every frame,
            e.g. a :class:`morphogen.record.physics.PoseRecorder`.
        controllers: the controllers to run by name (default: those the
            controller section asks for; see :mod:`morphogen.physics.controller`).
        plugins: physics plugins beyond the built-in and installed ones (their
            tissues and controllers; see :mod:`morphogen.physics.hookspecs`).
        controller: default: the embryo genome's ``controller`` section (or the
            defaults for a bare body).

    Returns:
        The :class:`BehaviourResult`: times (T,), com (T, 3), footprints
        (K, 3), final positions (N, 3), metrics.
    """
    if isinstance(creature, PhysicalBody):
        body = creature if bone else creature.without_bone()
    else:
        body = compile_body(creature, bone=bone, plugins=plugins)
        genome = getattr(creature, "genome", None)
        if settings is None and genome is not None:
            settings = genome.physics
        if controller is None and genome is not None:
            controller = genome.controller
    return behave_body(body, scene, seconds=seconds, seed=seed, settings=settings,
                       dissolve_flesh=dissolve_flesh, muscles=muscles, progress=progress,
                       on_frame=on_frame, controllers=controllers, plugins=plugins,
                       controller=controller)
