"""The sensors of a body in a backend's world, and the hooves its actions set.

A :class:`BodySensing` knows which of the plan's rigid bodies make each leg
and each hoof; every frame it hands the controllers a
:class:`~morphogen.physics.controller.Sensors` whose readings it takes from
the world when first asked. The world (:class:`SensedWorld`; PyBullet's is
:class:`morphogen.physics.bullet.World`) only reports: the cells' positions
and velocities, each rigid body's orientation and the ground's normal force
on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from morphogen.physics.body import HOOF, PhysicalBody
from morphogen.physics.controller import ControllerContext, Sensors
from morphogen.physics.controller_settings import ControllerSettings
from morphogen.physics.plan import Plan
from morphogen.physics.settings import PhysicsSettings


class SensedWorld(Protocol):
    """What a backend's world reports to the sensors (see :mod:`morphogen.physics.bullet`).

    Attributes:
        x: (M, 3) positions of the active cells, m.
        v: (M, 3) their velocities, m/s.
    """

    x: np.ndarray
    v: np.ndarray

    def ground_forces(self) -> np.ndarray:
        """(B,) normal force of the ground on each rigid body in the last step, N."""
        ...

    def body_rotations(self, bodies: Sequence[int]) -> np.ndarray:
        """(K, 3, 3) rotations of the rigid ``bodies`` now (each one's frame to the
        world's)."""
        ...


def hoof_bodies(plan: Plan) -> list[tuple[int, np.ndarray]]:
    """The hooves of a plan: each rigid body of several cells holding hoof cells (a
    hoof rigid with its leg, ``horseshoe`` > 1), as (body index, its hoof cells'
    active-cell indices), in body order. A hoof cell that is a sphere of its own
    (``horseshoe`` 1, or the softbody backend) is no hoof here."""
    out = []
    for b, rb in enumerate(plan.bodies):
        if len(rb.cells) > 1:
            hoof = rb.cells[plan.tissue[rb.cells] == HOOF]
            if len(hoof):
                out.append((b, hoof))
    return out


def controller_context(body: PhysicalBody, plan: Plan, settings: PhysicsSettings,
                       controller: ControllerSettings, gravity: float) -> ControllerContext:
    """The :class:`ControllerContext` of ``body`` laid out as ``plan`` in a scene of
    ``gravity`` m/s² (its weight, its hooves as body cells)."""
    weight = settings.cell_mass * len(plan.active) * gravity
    return ControllerContext(body=body, settings=settings, controller=controller,
                             dt=settings.dt, weight=weight,
                             hoof_cells=tuple(plan.active[c] for _, c in hoof_bodies(plan)))


class BodySensing:
    """The sensors of one run's body in its world.

    Args:
        context: the run's controller context (its body and legs).
        plan: the body's plan (rigid bodies, springs, the forward direction).
        world: the backend's world, reporting as :class:`SensedWorld`.
    """

    def __init__(self, context: ControllerContext, plan: Plan, world: SensedWorld) -> None:
        self.context, self.plan, self.world = context, plan, world
        found = hoof_bodies(plan)
        #: (H,) rigid body of each hoof.
        self.hooves = [b for b, _ in found]
        # every hoof's cells, hoof by hoof, and each hoof's span of them
        self._all_hoof_cells = np.concatenate([c for _, c in found] or [np.zeros(0, np.int64)])
        bounds = np.cumsum([0] + [len(c) for _, c in found]).tolist()
        self._hoof_starts = np.array(bounds[:-1], np.int64)
        self._hoof_sizes = np.diff(bounds).astype(np.float64)[:, None]
        self._hoof_ahead_columns = np.array(
            [plan.bodies[b].rotation.T @ plan.forward for b in self.hooves]).reshape(-1, 3, 1)
        self._forces: np.ndarray | None = None
        self._leg_bodies: tuple[np.ndarray, np.ndarray] | None = None
        self._angle_setup: tuple[int, list[int], np.ndarray, np.ndarray] | None = None
        self._yaw_setup: tuple[np.ndarray, list[int], np.ndarray, np.float64] | None = None

    def frame(self, time: float) -> Sensors:
        """The sensors of the frame starting at ``time`` s."""
        self._forces = None
        return Sensors(time, self.read)

    def _carried(self, bodies: list[int], local: np.ndarray) -> np.ndarray:
        """(K, 3) each direction of ``local`` ((K, 3, 1), in its rigid body's frame) as
        that body of ``bodies`` carries it now (R @ local: one batched product, the same
        bits as one body at a time)."""
        return np.matmul(self.world.body_rotations(bodies), local)[:, :, 0]

    def read(self, name: str) -> np.ndarray:
        """The reading ``name`` (see :data:`morphogen.physics.controller.SENSORS`) now."""
        if name == "leg_load":
            return self._leg_load()
        if name == "leg_contact":
            return self._leg_load() > 0.0
        if name == "hoof_load":
            return self._ground()[self.hooves]
        if name == "hoof_contact":
            return self._ground()[self.hooves] > 0.0
        if name == "hoof_forward_speed":
            return self._hoof_forward_speed()
        if name == "muscle_strain":
            return self._muscle_strain()
        if name == "joint_angle":
            return self._joint_angle()
        if name == "leg_yaw":
            return self._leg_yaw()
        raise KeyError(f"no sensor {name!r}")

    # --- readings ----------------------------------------------------------

    def _ground(self) -> np.ndarray:
        if self._forces is None:
            self._forces = self.world.ground_forces()
        return self._forces

    def _leg_of_bodies(self) -> tuple[np.ndarray, np.ndarray]:
        """(B,) leg of every rigid body (−1: none) and (B,) bool: on a leg."""
        if self._leg_bodies is None:
            cell_leg = self.context.legs.cell_leg[self.plan.active]
            body_leg = np.array([cell_leg[rb.cells].max() for rb in self.plan.bodies],
                                np.int64)
            self._leg_bodies = body_leg, body_leg >= 0
        return self._leg_bodies

    def _leg_load(self) -> np.ndarray:
        body_leg, on_leg = self._leg_of_bodies()
        return np.bincount(body_leg[on_leg], self._ground()[on_leg],
                           self.context.legs.count)

    def _hoof_forward_speed(self) -> np.ndarray:
        if not self.hooves:
            return np.zeros(0)
        # the mean of each hoof's cells as v[cells].mean(axis=0) sums (row by row) and
        # divides
        velocity = np.add.reduceat(self.world.v[self._all_hoof_cells], self._hoof_starts,
                                   axis=0) / self._hoof_sizes
        ahead = self._carried(self.hooves, self._hoof_ahead_columns)
        return velocity[:, 0] * ahead[:, 0] + velocity[:, 1] * ahead[:, 1]

    def _leg_yaw(self) -> np.ndarray:
        if self._angle_setup is None:
            self._angle_setup = self._angle_bodies()
        leg_body = self._angle_setup[1]
        if self._yaw_setup is None:
            forward = self.plan.forward
            mine = [(leg, b) for leg, b in enumerate(leg_body) if b >= 0]
            # the body's forward direction in each leg bone's own frame at birth
            ahead = np.array([self.plan.bodies[b].rotation.T @ forward for _, b in mine])
            self._yaw_setup = (np.array([leg for leg, _ in mine], np.int64),
                               [b for _, b in mine], ahead.reshape(-1, 3, 1),
                               np.arctan2(forward[1], forward[0]))
        legs, bodies, ahead_local, start = self._yaw_setup
        out = np.full(len(leg_body), np.nan)
        if bodies:
            ahead = self._carried(bodies, ahead_local)
            out[legs] = (np.arctan2(ahead[:, 1], ahead[:, 0]) - start + np.pi) % (
                2 * np.pi) - np.pi
        return out

    def _muscle_strain(self) -> np.ndarray:
        plan, x = self.plan, self.world.x
        groups = self.context.groups
        mine = plan.spring_group >= 0
        ends = plan.springs[mine]
        length = np.linalg.norm(x[ends[:, 1]] - x[ends[:, 0]], axis=1)
        group = plan.spring_group[mine]
        total = np.bincount(group, length / plan.rest[mine] - 1.0, groups)
        count = np.bincount(group, minlength=groups)
        return np.divide(total, count, out=np.full(groups, np.nan), where=count > 0)

    def _joint_angle(self) -> np.ndarray:
        legs = self.context.legs.count
        if self._angle_setup is None:
            self._angle_setup = self._angle_bodies()
        root, leg_body, axis, birth = self._angle_setup
        out = np.full(legs, np.nan)
        if root < 0:
            return out
        from scipy.spatial.transform import Rotation

        mine = [(leg, b) for leg, b in enumerate(leg_body) if b >= 0]
        turns = self.world.body_rotations([root] + [b for _, b in mine])
        for (leg, _), turn in zip(mine, turns[1:], strict=True):
            relative = turns[0].T @ turn
            out[leg] = Rotation.from_matrix(relative @ birth[leg].T).as_rotvec() @ axis
        return out

    def _angle_bodies(self) -> tuple[int, list[int], np.ndarray, np.ndarray]:
        """The rigid bodies the joint angles compare: the root's largest bone body
        (−1: none), each leg's largest bone body (−1: none), the axis (forward × up,
        so > 0 swings a foot forward) in the root body's frame, and each leg body's
        rotation relative to the root body at birth ((L, 3, 3))."""
        plan, body = self.plan, self.context.body
        cell_leg = self.context.legs.cell_leg[plan.active]
        in_root = body.module[plan.active] == 0
        rigid = [b for b, rb in enumerate(plan.bodies) if len(rb.cells) > 1]

        def largest(cells_of: np.ndarray) -> int:
            sizes = [int(cells_of[plan.bodies[b].cells].sum()) for b in rigid]
            return rigid[int(np.argmax(sizes))] if sizes and max(sizes) > 0 else -1

        root = largest(in_root)
        leg_body = [largest(cell_leg == leg) for leg in range(self.context.legs.count)]
        if root < 0:
            return root, leg_body, np.zeros(3), np.zeros((len(leg_body), 3, 3))
        root_turn = plan.bodies[root].rotation
        axis = root_turn.T @ -plan.lateral
        birth = np.array([root_turn.T @ plan.bodies[b].rotation if b >= 0 else np.eye(3)
                          for b in leg_body]).reshape(-1, 3, 3)
        return root, leg_body, axis, birth
