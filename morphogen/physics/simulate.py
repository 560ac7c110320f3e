"""``behave``: put a body into a scene, run the physics, measure what it did."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from morphogen.physics import springs
from morphogen.physics.body import PhysicalBody
from morphogen.physics.controller import build_controllers, chosen_controllers
from morphogen.physics.controller_settings import ControllerSettings
from morphogen.physics.metrics import summarize
from morphogen.physics.muscles import Muscles
from morphogen.physics.plan import make_plan
from morphogen.physics.scene import Scene, load_scene
from morphogen.physics.sensing import BodySensing, controller_context
from morphogen.physics.settings import MAX_SUBSTEPS, PhysicsSettings


@dataclass
class BehaviourResult:
    """What a body did in a scene.

    Attributes:
        times: (T,) sample times, s (every ``settings.sample_dt``, from 0).
        com: (T, 3) centre of mass of the simulated cells, m (all cells weigh
            the same).
        footprints: (K, 3) points where cells touched the floor plane, m,
            collected every ``settings.footprint_dt`` (stairs, boxes and the
            ball are not floor).
        final_positions: (N, 3) cell centres at the end, m; NaN for cells not
            simulated (the flesh removed by ``dissolve_flesh``).
        ball_track: (T, 3) ball centre, m, or None without a ball.
        kinetic_energy: (T,) translational kinetic energy of the cells, J.
        metrics: the summary (see :func:`behave`).
        start_positions: (N, 3) cell centres at the start, m (NaN as above).
        tissue: (N,) tissue codes, for pictures.
    """

    times: np.ndarray
    com: np.ndarray
    footprints: np.ndarray
    final_positions: np.ndarray
    ball_track: np.ndarray | None
    kinetic_energy: np.ndarray
    metrics: dict[str, Any]
    start_positions: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))
    tissue: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0, np.int8))


#: A cell this far below the floor (m) has left the world (fallen through it).
WORLD_DEPTH = 1.0


def behave(body: PhysicalBody, scene: Scene | str, *, seconds: float, seed: int = 0,
           settings: PhysicsSettings | None = None, dissolve_flesh: bool = False,
           muscles: bool = True, progress: bool = False,
           on_frame: Callable[[float, np.ndarray], None] | None = None,
           controllers: Sequence[str] | None = None,
           plugins: Sequence[object] = (),
           controller: ControllerSettings | None = None) -> BehaviourResult:
    """Simulate ``body`` in ``scene`` for ``seconds`` of simulated time.

    The body is placed with its lowest cell touching the floor and its centre
    of mass above the origin, at rest; all links start at their rest length.
    Every frame the controllers read the body's sensors and set its muscles'
    activations and its hooves' friction (:mod:`morphogen.physics.controller`);
    the backend applies them and steps.

    Args:
        body: cells, links, tissues and muscle schedules (development units;
            ``settings.cell_size`` metres per unit).
        scene: a :class:`Scene`, a preset name or a scene file.
        seconds: simulated time, s.
        seed: seeds the one random generator (the start jitter,
            ``settings.jitter``); same inputs give a bit-identical run.
        settings: numerics and materials; default :class:`PhysicsSettings()`.
        dissolve_flesh: remove every link that is not bone or joint, and the
            cells left without a link (the naked skeleton).
        muscles: False keeps every muscle at its rest length (no controller's
            activation is applied; the default controllers leave the gait out).
        progress: a progress line on stderr.
        on_frame: called at every frame (``settings.dt``, from t = 0) with the
            time (s) and the (N, 3) cell centres (m, NaN for cells not
            simulated), e.g. a :class:`morphogen.record.physics.PoseRecorder`.
        controllers: the names of the controllers to run (registered by the
            physics plugins, see :mod:`morphogen.physics.hookspecs`); default:
            those ``controller`` asks for
            (:func:`morphogen.physics.controller.chosen_controllers`).
        plugins: physics plugins beyond the built-in and installed ones (their
            controllers may be named in ``controllers``).
        controller: the controller section (gait ramp, legs, hooves); default
            :class:`ControllerSettings()`.

    Returns:
        A :class:`BehaviourResult`; ``metrics`` holds scene, backend,
        sim_seconds, wall_seconds, steps, cells, body_length (largest
        horizontal distance between two cell centres at the start, m),
        com_start, com_end, distance (net horizontal COM displacement, m),
        path_length, straightness, com_min_height, com_final_height,
        footprint_area (m², convex hull of the footprints),
        bone_max_strain (largest relative change of a bone link's length over
        the samples), ball_displacement (m, or None), nan_or_explosion
        (the run was ended early by a non-finite position, a cell faster than
        ``settings.explosion_speed``, or a cell below the floor by more than
        :data:`WORLD_DEPTH`: it left the world), exploded_cells (the ten fastest cells
        then, body indices; empty otherwise), placement (how the body was
        set down: :class:`Plan`'s ``placement``), substeps (those of the run
        returned) and refined (one {substeps, stopped_at, exploded_cells} per
        attempt that blew up and was run again with twice the substeps,
        ``settings.refine``; wall_seconds counts every attempt). ``on_frame``
        sees every attempt: after one that blew up, the frames start again
        from t = 0 (a recording shows the latest frame logged at a time).
    """
    settings = settings or PhysicsSettings()
    controller = controller or ControllerSettings()
    names = tuple(chosen_controllers(controller, muscles) if controllers is None
                  else controllers)
    from morphogen.physics.registry import physics_registry

    for name in names:  # an unknown name fails now, not after the settling
        physics_registry(tuple(plugins)).controller(name)
    refused: list[dict[str, Any]] = []
    wall = 0.0
    body_substeps = settings.substeps  # a retry integrates this body more finely
    while True:
        result = _attempt(body, scene, seconds=seconds, seed=seed, settings=settings,
                          body_substeps=body_substeps,
                          dissolve_flesh=dissolve_flesh, muscles=muscles, progress=progress,
                          on_frame=on_frame, controllers=names, plugins=plugins,
                          controller=controller)
        m = result.metrics
        wall += m["wall_seconds"]
        if (not m["nan_or_explosion"] or len(refused) >= settings.refine
                or settings.substeps * 2 > MAX_SUBSTEPS):
            break
        refused.append({"substeps": settings.substeps, "stopped_at": m["sim_seconds"],
                        "exploded_cells": m["exploded_cells"]})
        settings = settings.model_copy(update={"substeps": settings.substeps * 2})
    m["substeps"] = settings.substeps
    m["refined"] = refused
    m["wall_seconds"] = wall
    return result


def world_class(settings: PhysicsSettings) -> Any:
    """The world of ``settings.backend``: PyBullet's, or MuJoCo's for ``mujoco``.

    Raises:
        MorphogenError: the backend is mujoco and mujoco is not installed.
    """
    if settings.backend != "mujoco":
        from morphogen.physics.bullet import World

        return World
    try:
        from morphogen.physics.mujoco_world import MujocoWorld
    except ImportError:
        from morphogen.errors import MorphogenError

        raise MorphogenError("physics.backend: mujoco needs mujoco: pip install "
                             "'morphogen[mujoco]'") from None
    return MujocoWorld


def _attempt(body: PhysicalBody, scene: Scene | str, *, seconds: float, seed: int,
             settings: PhysicsSettings, body_substeps: int, dissolve_flesh: bool,
             muscles: bool, progress: bool,
             on_frame: Callable[[float, np.ndarray], None] | None,
             controllers: Sequence[str], plugins: Sequence[object],
             controller: ControllerSettings) -> BehaviourResult:
    """One run of :func:`behave` at ``settings.substeps``, blow-up or not, of the body
    made stable for ``body_substeps``."""
    World = world_class(settings)

    progress = progress and sys.stderr.isatty()  # a redrawn line is for terminals, not logs
    scene = load_scene(scene)
    if not seconds > 0:
        raise ValueError(f"behave: seconds must be > 0, got {seconds!r}")
    rng = np.random.default_rng(seed)
    plan = make_plan(body, settings, dissolve_flesh=dissolve_flesh, rng=rng,
                     body_substeps=body_substeps)
    frames = round(seconds / settings.dt)
    every = max(1, round(settings.sample_dt / settings.dt))
    fp_every = max(1, round(settings.footprint_dt / settings.dt))
    sub = settings.substeps
    bone = plan.bone_pairs
    bone_l0 = np.linalg.norm(plan.x0[bone[:, 1]] - plan.x0[bone[:, 0]], axis=1)
    mass = settings.cell_mass

    context = controller_context(body, plan, settings, controller, scene.gravity)
    control = build_controllers(controllers, context, plugins)
    muscle = Muscles(body, plan)
    times, com, ke, ball, prints = [], [], [], [], []
    strain, bad, exploded = 0.0, False, []
    springs.load()  # numba's compilation (or cache load) is setup, not stepping
    t0 = time.perf_counter()
    shown = 0.0
    with World(plan, scene, settings) as world:
        sensing = BodySensing(context, plan, world)
        x_prev = plan.x0.copy()
        x, v = world.x, world.v
        rest = plan.rest.copy()
        for frame in range(frames + 1):
            t = frame * settings.dt
            if frame % every == 0 or frame == frames:
                speed2 = np.einsum("ij,ij->i", v, v)
                below = x[:, 2] < -WORLD_DEPTH
                if not np.all(np.isfinite(x)) or np.max(speed2) > settings.explosion_speed**2 \
                        or below.any():
                    bad = True
                    worst = np.where(np.isfinite(x).all(axis=1) & np.isfinite(speed2)
                                     & ~below, speed2, np.inf)
                    exploded = plan.active[np.argsort(-worst, kind="stable")[:10]].tolist()
                    break
                times.append(t)
                com.append(x.mean(axis=0))
                ke.append(0.5 * mass * float(np.einsum("ij,ij->", v, v)))
                if world.ball is not None:
                    ball.append(world.ball_position())
                if len(bone):
                    strain = max(strain, springs.bone_strain(x, bone, bone_l0))
            if on_frame is not None:
                pose = np.full((body.n, 3), np.nan)
                pose[plan.active] = x
                on_frame(t, pose)
            if frame % fp_every == 0:
                prints.append(world.floor_contacts())
            if frame == frames:
                break
            if t < settings.gravity_ramp + settings.dt:
                u = min(t / settings.gravity_ramp, 1.0) if settings.gravity_ramp > 0 else 1.0
                world.set_gravity(0.5 - 0.5 * np.cos(np.pi * u))
            actions = control.act(sensing.frame(t))
            if muscles:
                muscle.contract(actions, rest)
            if actions.hoof_friction is not None:
                world.set_friction(sensing.hooves, actions.hoof_friction)
            for _ in range(sub):
                world.advance(rest)
            x_prev, x, v = x, world.x, world.v
            if progress and time.perf_counter() - shown > 0.2:
                shown = time.perf_counter()
                sys.stderr.write(f"\rphysics {t:7.2f}/{seconds:g} s")
                sys.stderr.flush()
    wall = time.perf_counter() - t0
    if progress:
        sys.stderr.write("\n")
    if not times:
        times, com, ke = [0.0], [plan.x0.mean(axis=0)], [0.0]
    com_a = np.array(com)
    ball_a = np.array(ball) if ball else None
    fp = np.concatenate(prints) if prints else np.zeros((0, 3))
    metrics: dict[str, Any] = {"scene": scene.name, "backend": settings.backend,
                               "sim_seconds": float(times[-1]), "wall_seconds": wall,
                               "steps": round(times[-1] / settings.dt),
                               "cells": len(plan.active)}
    metrics.update(summarize(com=com_a, footprints=fp, x_start=plan.x0, ball=ball_a,
                             stairs=scene.stairs, radius=plan.radius,
                             times=np.array(times), gravity_ramp=settings.gravity_ramp))
    metrics["bone_max_strain"] = strain
    metrics["nan_or_explosion"] = bad
    metrics["exploded_cells"] = exploded
    metrics["placement"] = dict(plan.placement)
    final = np.full((body.n, 3), np.nan)
    final[plan.active] = x if np.all(np.isfinite(x)) else x_prev
    start = np.full((body.n, 3), np.nan)
    start[plan.active] = plan.x0
    return BehaviourResult(times=np.array(times), com=com_a, footprints=fp,
                           final_positions=final, ball_track=ball_a,
                           kinetic_energy=np.array(ke), metrics=metrics,
                           start_positions=start, tissue=body.tissue.copy())
