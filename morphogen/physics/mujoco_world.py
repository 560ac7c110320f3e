"""The MuJoCo world of one run (``physics.backend: mujoco``; the only module that imports
mujoco, from the extra ``morphogen[mujoco]``).

The world is the body's MJCF (:mod:`morphogen.physics.mjcf`) with the scene,
compiled once: the same rigid bodies, cells, hinges and masses as PyBullet's
``constraints`` world, every elastic link a tendon spring whose rest length is
set each frame (a muscle's contraction), stepped by MuJoCo's own integrator
(semi-implicit Euler, its soft contacts). :class:`MujocoWorld` answers what the
stepping loop of :mod:`morphogen.physics.simulate` asks of a world, as the
PyBullet :class:`~morphogen.physics.bullet.World` does: the cells' positions
``x`` and velocities ``v`` ((M, 3), m and m/s, read from the cell sites; the
velocities as finite differences of the positions over the step), each rigid
body's rotation, the ground's normal force on each, the floor contacts, the
ball; and it applies what the controllers decide: gravity (the settling ramp),
the hooves' friction, the springs' rest lengths for one step. PyBullet's linear
and angular damping is set per degree of freedom: a body's translation is
damped by its mass times the rate, its rotation by its principal moments times
it. The same plan and seed give the same run, bit for bit (MuJoCo is
deterministic on one thread).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from morphogen.physics.body import HOOF
from morphogen.physics.mjcf import body_name, mjcf_text
from morphogen.physics.plan import Plan
from morphogen.physics.scene import Scene
from morphogen.physics.settings import PhysicsSettings


class MujocoWorld:
    """A compiled MuJoCo model and its state holding the scene and the creature."""

    def __init__(self, plan: Plan, scene: Scene, settings: PhysicsSettings) -> None:
        self.plan, self.scene, self.settings = plan, scene, settings
        self.h = settings.dt / settings.substeps
        self.model = mujoco.MjModel.from_xml_string(mjcf_text(plan, settings, scene=scene))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._damping(plan, settings)
        site = mujoco.mjtObj.mjOBJ_SITE
        self._site = np.array([mujoco.mj_name2id(m, site, f"s{c}")
                               for c in range(len(plan.x0))], np.int64)
        body = mujoco.mjtObj.mjOBJ_BODY
        self._body_id = np.array([mujoco.mj_name2id(m, body, body_name(plan, b))
                                  for b in range(len(plan.bodies))], np.int64)
        self._rigid_of_body = np.full(m.nbody, -1, np.int64)
        self._rigid_of_body[self._body_id] = np.arange(len(plan.bodies))
        self._ball = mujoco.mj_name2id(m, body, "ball") if scene.ball is not None else -1
        #: The ball's body (not None when the scene has a ball), as the PyBullet world's.
        self.ball = self._ball if self._ball >= 0 else None
        self._floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self._world_geoms = np.flatnonzero(m.geom_bodyid == 0)
        self._gravity = scene.gravity
        self._force6 = np.zeros(6)
        mujoco.mj_forward(m, self.data)
        self.x = self.data.site_xpos[self._site].copy()
        self.v = np.zeros_like(self.x)

    def _damping(self, plan: Plan, settings: PhysicsSettings) -> None:
        """PyBullet's damping, v *= (1 - d)^h per step, as MuJoCo's per-dof damping."""
        m = self.model
        rate_lin = -math.log(1.0 - settings.linear_damping) if settings.linear_damping else 0.0
        rate_ang = (-math.log(1.0 - settings.angular_damping)
                    if settings.angular_damping else 0.0)
        for b, rb in enumerate(plan.bodies):
            bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body_name(plan, b))
            dof = m.body_dofadr[bid]
            m.dof_damping[dof:dof + 3] = rb.mass * rate_lin
            m.dof_damping[dof + 3:dof + 6] = rb.inertia * rate_ang

    def set_gravity(self, fraction: float) -> None:
        """Gravity at ``fraction`` of the scene's (the settling ramp)."""
        self.model.opt.gravity[:] = (0.0, 0.0, -self._gravity * fraction)

    def set_friction(self, bodies: list[int], friction: np.ndarray) -> None:
        """Give the hoof cells of each of the rigid ``bodies`` (plan indices) the lateral
        ``friction`` coefficient (one each, times the floor's) from the next step on."""
        m = self.model
        for b, mu in zip(bodies, np.asarray(friction, float).tolist(), strict=True):
            m.geom_friction[self._hoof_geoms_of(b), 0] = mu * self.scene.floor.friction

    def _hoof_geoms_of(self, b: int) -> np.ndarray:
        rb = self.plan.bodies[b]
        hoof = rb.cells[self.plan.tissue[rb.cells] == HOOF]
        return np.array([mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, f"c{c}")
                         for c in hoof.tolist()], np.int64)

    def body_rotation(self, body: int) -> np.ndarray:
        """(3, 3) rotation of rigid body ``body`` (a plan index) now, its frame to the
        world's."""
        return self.data.xmat[self._body_id[body]].reshape(3, 3).copy()

    def advance(self, rest: np.ndarray) -> None:
        """One step of ``h`` s with the springs' ``rest`` lengths (S,), m."""
        m, d = self.model, self.data
        if len(rest):
            m.tendon_lengthspring[:, 0] = rest
            m.tendon_lengthspring[:, 1] = rest
        mujoco.mj_step(m, d)
        new = d.site_xpos[self._site].copy()
        self.v = (new - self.x) / self.h
        self.x = new

    def ball_position(self) -> np.ndarray | None:
        return None if self._ball < 0 else self.data.xpos[self._ball].copy()

    def _ground_contacts(self) -> list[tuple[int, int]]:
        """(contact index, rigid body) of every contact between a cell and the ground."""
        m, d = self.model, self.data
        ground = set(self._world_geoms.tolist())
        out = []
        for i in range(d.ncon):
            g1, g2 = int(d.contact.geom1[i]), int(d.contact.geom2[i])
            if g1 in ground:
                cell = g2
            elif g2 in ground:
                cell = g1
            else:
                continue
            rigid = self._rigid_of_body[m.geom_bodyid[cell]]
            if rigid >= 0:
                out.append((i, int(rigid)))
        return out

    def ground_forces(self) -> np.ndarray:
        """(B,) normal force the ground exerts on each of the plan's rigid bodies, N."""
        out = np.zeros(len(self.plan.bodies))
        for i, rigid in self._ground_contacts():
            mujoco.mj_contactForce(self.model, self.data, i, self._force6)
            out[rigid] += self._force6[0]
        return out

    def floor_contacts(self) -> np.ndarray:
        """(K, 3) points where cells touch the floor plane now, m."""
        d, cells = self.data, self._rigid_of_body[self.model.geom_bodyid] >= 0
        pts = [d.contact.pos[i].copy() for i in range(d.ncon)
               if self._floor in (g := (int(d.contact.geom1[i]), int(d.contact.geom2[i])))
               and cells[g[0] if g[1] == self._floor else g[1]]]
        return np.array(pts, float).reshape(-1, 3)

    def close(self) -> None:
        """Nothing to release (kept for the world protocol)."""

    def __enter__(self) -> MujocoWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
