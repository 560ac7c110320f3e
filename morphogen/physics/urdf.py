"""The skeleton of the laid-out body as URDF, the robot format of ROS, Gazebo and Isaac.

URDF describes one tree of rigid links joined by joints, and nothing else: it has
no springs, no tendons and no closed chains. :func:`urdf_text` therefore writes
the articulated skeleton of a :class:`~morphogen.physics.plan.Plan`:

- the rigid bodies that the plan's hinges join, starting from the largest one
  (the trunk), each a ``<link>`` whose frame is its centre of mass and principal
  axes, with its mass and principal moments (``<inertial>``) and one sphere
  ``<collision>`` and ``<visual>`` per cell (its collision radius), and the
  friction PyBullet gives it (``<contact><lateral_friction>``: the hoof
  friction for a body with hoof cells);
- each hinge a ``revolute`` ``<joint>`` from the body nearer the trunk to the
  other, at the hinge's centre, about its axis (in the child's frame), with the
  joint damping of the settings.

The free cells of the flesh and the elastic links (flesh, muscle, joint springs)
are left out, as URDF cannot hold them; the file says how many in a comment.
The MJCF (:mod:`morphogen.physics.mjcf`) carries the whole body. PyBullet loads
the file with ``loadURDF(path, basePosition=trunk.com, baseOrientation=...,
flags=URDF_USE_INERTIA_FROM_FILE)``; without that flag it would compute the
inertia from the spheres instead.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections import deque
from pathlib import Path

import numpy as np

from morphogen.atomic import atomic_write_text
from morphogen.physics.body import HOOF
from morphogen.physics.plan import Plan
from morphogen.physics.settings import PhysicsSettings


def skeleton_tree(plan: Plan) -> tuple[int, list[tuple[int, int, int]]]:
    """The trunk (the rigid body of most cells) and the hinges that reach out from it,
    breadth first, as ``(hinge, parent body, child body)``; a hinge that would close a
    loop, and bodies no hinge reaches, are not in the tree."""
    trunk = max(range(len(plan.bodies)), key=lambda b: len(plan.bodies[b].cells))
    seen, edges, queue = {trunk}, [], deque([trunk])
    while queue:
        at = queue.popleft()
        for k, hinge in enumerate(plan.hinges):
            a, b = hinge.bodies
            if at not in (a, b):
                continue
            other = b if at == a else a
            if other not in seen:
                seen.add(other)
                edges.append((k, at, other))
                queue.append(other)
    return trunk, edges


def urdf_text(plan: Plan, settings: PhysicsSettings, *, robot: str = "morphogen") -> str:
    """The URDF document of the plan's skeleton (see the module)."""
    trunk, edges = skeleton_tree(plan)
    root = ET.Element("robot", name=robot)
    left_out = len(plan.bodies) - 1 - len(edges)
    root.append(ET.Comment(f" the skeleton of {len(plan.bodies)} rigid bodies: {len(edges) + 1} "
                           f"links; {left_out} bodies (free cells, unhinged bones) and "
                           f"{len(plan.springs)} elastic links are not representable in URDF "
                           "(see the MJCF) "))
    for b in [trunk, *(child for _, _, child in edges)]:
        _link(root, plan, settings, b)
    for k, parent, child in edges:
        _joint(root, plan, settings, k, parent, child)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def write_urdf(path: str | os.PathLike[str], plan: Plan, settings: PhysicsSettings,
               robot: str = "morphogen") -> Path:
    """Write :func:`urdf_text` to ``path`` atomically; the path."""
    return atomic_write_text(path, urdf_text(plan, settings, robot=robot))


def link_name(b: int) -> str:
    return f"bone{b}"


def _link(root: ET.Element, plan: Plan, settings: PhysicsSettings, b: int) -> None:
    rb = plan.bodies[b]
    link = ET.SubElement(root, "link", name=link_name(b))
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=_num(rb.mass))
    ixx, iyy, izz = (float(v) for v in rb.inertia)
    ET.SubElement(inertial, "inertia", ixx=_num(ixx), ixy="0", ixz="0", iyy=_num(iyy),
                  iyz="0", izz=_num(izz))
    for c, local in zip(rb.cells.tolist(), rb.local, strict=True):
        for kind in ("visual", "collision"):
            el = ET.SubElement(link, kind, name=f"c{c}")
            ET.SubElement(el, "origin", xyz=_vec(local), rpy="0 0 0")
            geometry = ET.SubElement(el, "geometry")
            ET.SubElement(geometry, "sphere", radius=_num(plan.radii[c]))
    hoof = bool(np.any(plan.tissue[rb.cells] == HOOF))
    contact = ET.SubElement(link, "contact")
    ET.SubElement(contact, "lateral_friction",
                  value=_num(settings.hoof_friction if hoof else settings.cell_friction))


def _joint(root: ET.Element, plan: Plan, settings: PhysicsSettings, k: int, parent: int,
           child: int) -> None:
    """The child's frame in the parent's, the hinge axis in the child's frame."""
    pa, ch = plan.bodies[parent], plan.bodies[child]
    offset = pa.rotation.T @ (ch.com - pa.com)
    turn = pa.rotation.T @ ch.rotation
    axis = ch.rotation.T @ plan.hinges[k].axis
    joint = ET.SubElement(root, "joint", name=f"hinge{k}", type="revolute")
    ET.SubElement(joint, "parent", link=link_name(parent))
    ET.SubElement(joint, "child", link=link_name(child))
    ET.SubElement(joint, "origin", xyz=_vec(offset), rpy=_vec(rpy(turn)))
    ET.SubElement(joint, "axis", xyz=_vec(axis))
    ET.SubElement(joint, "limit", lower=_num(-np.pi), upper=_num(np.pi),
                  effort=_num(settings.hinge_max_force), velocity="100.0")
    ET.SubElement(joint, "dynamics", damping=_num(settings.joint_damping), friction="0")


def rpy(rotation: np.ndarray) -> np.ndarray:
    """URDF's (roll, pitch, yaw) of a (3, 3) rotation: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    m = np.asarray(rotation, dtype=np.float64)
    pitch = float(np.arcsin(np.clip(-m[2, 0], -1.0, 1.0)))
    if abs(m[2, 0]) < 1.0 - 1e-12:
        roll = float(np.arctan2(m[2, 1], m[2, 2]))
        yaw = float(np.arctan2(m[1, 0], m[0, 0]))
    else:  # gimbal lock: roll folded into yaw
        roll, yaw = 0.0, float(np.arctan2(-m[0, 1], m[1, 1]))
    return np.array([roll, pitch, yaw])


def _num(value: float) -> str:
    return repr(float(value))


def _vec(values: np.ndarray | list[float]) -> str:
    return " ".join(repr(float(v)) for v in values)
