"""The laid-out body as MJCF, MuJoCo's model format (no mujoco import here).

:func:`mjcf_text` writes a :class:`~morphogen.physics.plan.Plan` (the body as
the backends see it) as one MJCF document that ``mujoco.MjModel.from_xml_string``
loads, element for element:

- every rigid body (a compound of bone, joint and shod hoof cells, or one free
  cell) is a ``<body>`` with a free joint, at its centre of mass and principal
  axes, its ``<inertial>`` the plan's mass and principal moments; each of its
  cells is a sphere ``<geom>`` (its collision radius, the friction of its
  tissue) and a ``<site>`` where links attach;
- every elastic link (flesh, muscle, hoof, joint spring) is a spatial
  ``<tendon>`` between the two cells' sites, with the link's stiffness,
  damping and rest length;
- every hinge (``physics.joints: spring_hinge`` or ``hinge``) is two
  ``<connect>`` equalities at its two pivots, the two ball joints of the
  PyBullet world;
- every muscle link is a ``<general>`` actuator on its tendon: with control
  a in [0, 1] it pulls with k·L0·amplitude·a, which is the tendon's spring with
  its rest length shortened to L0·(1 − amplitude·a), as a contracting muscle;
  the ``<custom>`` block names each actuator's group and gives the group's
  schedule (period, phase, amplitude, duty);
- cells collide with the world, not with each other (``contype``/``conaffinity``
  as PyBullet's collision groups), and the floor is a plane at z = 0; with a
  :class:`~morphogen.physics.scene.Scene`, its stairs and boxes are boxes and its
  ball a free sphere (``ball``), placed as the PyBullet world places them;
- PyBullet multiplies the friction of two bodies in contact, MuJoCo takes the
  larger: each cell geom has priority 1 and the product of its tissue's
  friction and the floor's, so that a cell on the ground has PyBullet's
  friction.
- each cell geom carries its contact's softness (``solref``, ``solimp``), its
  rolling friction (bone: six-dimensional contacts) and which cells collide,
  and the hinges' equalities their ``solref``, as ``settings.mujoco`` sets them
  (:class:`~morphogen.physics.settings.MujocoSettings`), with the no-slip
  iterations in ``<option>``;
- ``springs=False`` leaves the tendons out and ``contact_pairs=True`` replaces
  the cells' dynamic contacts by explicit pairs: the model the MuJoCo world
  steps, which applies the springs itself.

Units are SI (m, kg, s), as in the plan. PyBullet's per-body linear and angular
damping has no MJCF attribute (a free joint's damping is one number for its six
degrees of freedom); :mod:`morphogen.physics.mujoco_world` sets it per degree of
freedom on the compiled model.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from morphogen.atomic import atomic_write_text
from morphogen.physics.body import BONE, HOOF, JOINT, MuscleSchedule
from morphogen.physics.compound import collision_cells
from morphogen.physics.plan import Plan
from morphogen.physics.scene import Scene, stairs_start
from morphogen.physics.settings import PhysicsSettings

#: Collision bits: cells touch the world (bit 1) and never each other.
WORLD_BITS, CELL_BITS = 1, 2


def body_name(plan: Plan, b: int) -> str:
    """``bone{b}`` for a rigid compound or a skeletal cell, ``cell{c}`` for a free cell."""
    rb = plan.bodies[b]
    if len(rb.cells) == 1 and plan.tissue[rb.cells[0]] not in (BONE, JOINT):
        return f"cell{int(rb.cells[0])}"
    return f"bone{b}"


def mjcf_text(plan: Plan, settings: PhysicsSettings, *,
              schedules: Sequence[MuscleSchedule] = (), group_names: Sequence[str] = (),
              model: str = "morphogen", scene: Scene | None = None, springs: bool = True,
              contact_pairs: bool = False) -> str:
    """The MJCF document of ``plan`` (see the module).

    Args:
        plan: the laid-out body (:func:`morphogen.physics.plan.make_plan`).
        settings: its physics settings (time step, friction).
        schedules: one schedule per muscle group (``plan.spring_group`` indexes them).
        group_names: the muscle groups' names, as many as ``schedules``.
        model: the model's name.
        scene: the world around the body (default: a floor, gravity 9.81 m/s²).
        springs: write the elastic links as tendons (False: left to the caller, as the
            MuJoCo world applies them itself).
        contact_pairs: every colliding cell touches each world geom through an
            explicit ``<pair>`` (with the cell's contact parameters, those MuJoCo's
            mixing by priority gives it) instead of MuJoCo's broad phase; the cells then
            collide with nothing else, as before.
    """
    scene = scene if scene is not None else Scene(name="floor")
    root = ET.Element("mujoco", model=model)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true",
                  inertiafromgeom="false", boundmass="0", boundinertia="0")
    ET.SubElement(root, "option", timestep=_num(settings.dt / settings.substeps),
                  gravity=_vec((0.0, 0.0, -scene.gravity)),
                  noslip_iterations=str(settings.mujoco.noslip_iterations))
    world = ET.SubElement(root, "worldbody")
    _scene(world, scene, plan)
    for b in range(len(plan.bodies)):
        _body(world, plan, settings, b, scene.floor.friction)
    if contact_pairs:
        _pairs(root, world)
    if springs:
        _tendons(root, plan)
    _hinges(root, plan, settings.mujoco.hinge_timeconst)
    _muscles(root, plan, schedules, group_names)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def write_mjcf(path: str | os.PathLike[str], plan: Plan, settings: PhysicsSettings,
               **kwargs: object) -> Path:
    """Write :func:`mjcf_text` to ``path`` atomically; the path."""
    return atomic_write_text(path, mjcf_text(plan, settings, **kwargs))  # type: ignore[arg-type]


def _scene(world: ET.Element, scene: Scene, plan: Plan) -> None:
    """The floor plane, the stairs' and the boxes' boxes, the ball (see the PyBullet
    world for where each goes)."""
    bits = {"contype": str(WORLD_BITS), "conaffinity": str(WORLD_BITS | CELL_BITS)}
    mu = _vec((scene.floor.friction, 0.005, 0.0001))
    ET.SubElement(world, "geom", bits, name="floor", type="plane", size="0 0 0.05", friction=mu)
    front = float(plan.x0[:, 0].max()) + plan.radius
    if scene.stairs is not None:
        st = scene.stairs
        first = stairs_start(st, front)
        for i in range(st.count):
            half: tuple[float, ...] = ((st.count - i) * st.run / 2, st.width / 2,
                                       st.rise / 2)
            centre = (first + (i + st.count) * st.run / 2, 0.0, (i + 0.5) * st.rise)
            ET.SubElement(world, "geom", bits, name=f"step{i}", type="box", size=_vec(half),
                          pos=_vec(centre), friction=mu)
    for k, box in enumerate(scene.boxes):
        half = tuple(v / 2 for v in box.size)
        if box.mass > 0:
            el = ET.SubElement(world, "body", name=f"box{k}", pos=_vec(box.position))
            ET.SubElement(el, "freejoint", name=f"box{k}_free")
            a, b, c = (2 * h for h in half)
            ET.SubElement(el, "inertial", pos="0 0 0", mass=_num(box.mass), diaginertia=_vec(
                [box.mass / 12 * (b * b + c * c), box.mass / 12 * (a * a + c * c),
                 box.mass / 12 * (a * a + b * b)]))
            ET.SubElement(el, "geom", bits, name=f"box{k}_geom", type="box", size=_vec(half),
                          friction=mu)
        else:
            ET.SubElement(world, "geom", bits, name=f"box{k}", type="box", size=_vec(half),
                          pos=_vec(box.position), friction=mu)
    if scene.ball is not None:
        ball = scene.ball
        centre = ((front + ball.position[0] + ball.radius, ball.position[1],
                   ball.position[2] + ball.radius)
                  if ball.relative_to == "front" else ball.position)
        el = ET.SubElement(world, "body", name="ball", pos=_vec(centre))
        ET.SubElement(el, "freejoint", name="ball_free")
        ET.SubElement(el, "inertial", pos="0 0 0", mass=_num(ball.mass),
                      diaginertia=_vec([0.4 * ball.mass * ball.radius**2] * 3))
        ET.SubElement(el, "geom", bits, name="ball_geom", type="sphere",
                      size=_num(ball.radius), friction=_vec((ball.friction, 1e-4, 1e-4)))


def _body(world: ET.Element, plan: Plan, settings: PhysicsSettings, b: int,
          floor_friction: float) -> None:
    rb = plan.bodies[b]
    el = ET.SubElement(world, "body", name=body_name(plan, b), pos=_vec(rb.com),
                       quat=_vec(quaternion(rb.rotation)))
    ET.SubElement(el, "freejoint", name=f"{body_name(plan, b)}_free")
    ET.SubElement(el, "inertial", pos="0 0 0", mass=_num(rb.mass),
                  diaginertia=_vec(rb.inertia))
    skeletal = len(rb.cells) > 1 or plan.tissue[rb.cells[0]] in (BONE, JOINT)
    for c, local, mu, collides in zip(rb.cells.tolist(), rb.local, cell_friction(plan, settings, b),
                                      colliding_cells(plan, settings, b), strict=True):
        ET.SubElement(el, "geom", _contact(settings, mu * floor_friction, skeletal,
                                           floor_friction, collides),
                      name=f"c{c}", type="sphere", size=_num(plan.radii[c]), pos=_vec(local))
        ET.SubElement(el, "site", name=f"s{c}", pos=_vec(local))


def cell_friction(plan: Plan, settings: PhysicsSettings, b: int) -> np.ndarray:
    """(n,) lateral friction of each cell of rigid body ``b`` (its tissue's, or with
    ``mujoco.friction: per_body`` the body's: hoof_friction where it holds a hoof)."""
    hoof = plan.tissue[plan.bodies[b].cells] == HOOF
    if settings.mujoco.friction == "per_body":
        hoof[:] = hoof.any()
    return np.where(hoof, settings.hoof_friction, settings.cell_friction)


def colliding_cells(plan: Plan, settings: PhysicsSettings, b: int) -> np.ndarray:
    """(n,) bool: which cells of rigid body ``b`` collide (all, or with
    ``mujoco.collision_spheres: pybullet`` those PyBullet keeps of a compound)."""
    rb = plan.bodies[b]
    out = np.ones(len(rb.cells), bool)
    if settings.mujoco.collision_spheres == "pybullet" and len(rb.cells) > 1:
        out[:] = False
        out[collision_cells(rb.local)] = True
    return out


def _contact(settings: PhysicsSettings, mu: float, skeletal: bool, floor_friction: float,
             collides: bool) -> dict[str, str]:
    """The contact attributes of a cell geom: friction, softness, collision bits."""
    ms = settings.mujoco
    roll = settings.bone_rolling_friction * floor_friction if skeletal else 0.0001
    out = {"friction": _vec((mu, roll, roll)), "priority": "1",
           "solref": _vec((ms.contact_timeconst, ms.contact_dampratio)),
           "solimp": _vec(ms.contact_impedance),
           "contype": str(CELL_BITS if collides else 0),
           "conaffinity": str(WORLD_BITS if collides else 0)}
    if ms.rolling_friction and skeletal:
        out["condim"] = "6"
    return out


def _pairs(root: ET.Element, world: ET.Element) -> None:
    """Replace the cells' dynamic contacts by explicit pairs with each world geom."""
    ground = [g.get("name") for g in world.iter("geom")
              if g.get("contype") == str(WORLD_BITS)]
    contact = ET.SubElement(root, "contact")
    for g in world.iter("geom"):
        if g.get("contype") != str(CELL_BITS):
            continue
        mu, spin, roll = g.get("friction", "").split()
        attrs = {"condim": g.get("condim", "3"), "friction": f"{mu} {mu} {spin} {roll} {roll}",
                 "solref": g.get("solref", ""), "solimp": g.get("solimp", "")}
        g.set("contype", "0")
        g.set("conaffinity", "0")
        for other in ground:
            ET.SubElement(contact, "pair", attrs, geom1=str(other), geom2=str(g.get("name")))


def _tendons(root: ET.Element, plan: Plan) -> None:
    if not len(plan.springs):
        return
    tendon = ET.SubElement(root, "tendon")
    for i, (a, b) in enumerate(plan.springs.tolist()):
        el = ET.SubElement(tendon, "spatial", name=f"link{i}",
                           stiffness=_num(plan.stiffness[i]), damping=_num(plan.damping[i]),
                           springlength=_num(plan.rest[i]))
        ET.SubElement(el, "site", site=f"s{a}")
        ET.SubElement(el, "site", site=f"s{b}")


def _hinges(root: ET.Element, plan: Plan, timeconst: float) -> None:
    if not plan.hinges:
        return
    equality = ET.SubElement(root, "equality")
    for k, hinge in enumerate(plan.hinges):
        a, b = hinge.bodies
        for j, pivot in enumerate(hinge.pivots_a):
            ET.SubElement(equality, "connect", name=f"hinge{k}_{j}",
                          body1=body_name(plan, a), body2=body_name(plan, b),
                          anchor=_vec(pivot), solref=_vec((timeconst, 1.0)))


def _muscles(root: ET.Element, plan: Plan, schedules: Sequence[MuscleSchedule],
             group_names: Sequence[str]) -> None:
    links = np.flatnonzero(plan.spring_group >= 0)
    if not len(links) or not schedules:
        return
    actuator = ET.SubElement(root, "actuator")
    custom = ET.SubElement(root, "custom")
    for g, schedule in enumerate(schedules):
        name = group_names[g] if g < len(group_names) else str(g)
        ET.SubElement(custom, "numeric", name=f"schedule:{name}", data=_vec(
            (schedule.period, schedule.phase, schedule.amplitude, schedule.duty)))
    for i in links.tolist():
        g = int(plan.spring_group[i])
        pull = plan.stiffness[i] * plan.rest[i] * schedules[g].amplitude
        name = group_names[g] if g < len(group_names) else str(g)
        ET.SubElement(actuator, "general", name=f"muscle:{name}:{i}", tendon=f"link{i}",
                      ctrlrange="0 1", gainprm=_num(-pull), biastype="none")


def quaternion(rotation: np.ndarray) -> np.ndarray:
    """(w, x, y, z) unit quaternion of a (3, 3) proper rotation matrix, w >= 0."""
    m = np.asarray(rotation, dtype=np.float64)
    trace = np.trace(m)
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s,
                      (m[1, 0] - m[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = np.empty(4)
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def _num(value: float) -> str:
    return repr(float(value))


def _vec(values: Sequence[float] | np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in values)
