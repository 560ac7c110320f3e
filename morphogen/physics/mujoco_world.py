"""The MuJoCo world of one run (``physics.backend: mujoco``; the only module that imports
mujoco, from the extra ``morphogen[mujoco]``).

The world is the body's MJCF (:mod:`morphogen.physics.mjcf`) with the scene,
compiled once: the same rigid bodies, cells, hinges and masses as PyBullet's
``constraints`` world, stepped by MuJoCo's own integrator (semi-implicit Euler,
its soft contacts). :class:`MujocoWorld` answers what the stepping loop of
:mod:`morphogen.physics.simulate` asks of a world, as the PyBullet
:class:`~morphogen.physics.bullet.World` does: the cells' positions ``x`` and
velocities ``v`` ((M, 3), m and m/s, the cell sites and the rigid motion of their
bodies at the state now), each rigid body's rotation, the ground's normal force on
each, the floor contacts, the ball; and it applies what the controllers decide:
gravity (the settling ramp), the hooves' friction, the springs' rest lengths for one
step.

Every step is MuJoCo's in two halves: ``mj_step1`` (positions, contacts,
velocities), then the elastic links' forces at that state, computed here as in the
PyBullet world (:func:`morphogen.physics.springs.spring_forces`: the tendon springs
of the exported MJCF, the same force along each link) and given to each body as a
force and a torque about its centre of mass, then ``mj_step2`` (the solver and the
integration). MuJoCo would otherwise build 1,700 tendon Jacobians a step; the cells
touch the world through explicit contact pairs (``mjcf_text(contact_pairs=True)``),
not the broad phase over every body. PyBullet's linear and angular damping is set
per degree of freedom: a body's translation is damped by its mass times the rate,
its rotation by its principal moments times it. The same plan and seed give the
same run, bit for bit (MuJoCo is deterministic on one thread).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from morphogen.physics.body import HOOF
from morphogen.physics.mjcf import body_name, cell_friction, mjcf_text
from morphogen.physics.plan import Plan
from morphogen.physics.rigid_state import apply_forces, read_cells
from morphogen.physics.scene import Scene
from morphogen.physics.settings import PhysicsSettings
from morphogen.physics.springs import spring_forces


class MujocoWorld:
    """A compiled MuJoCo model and its state holding the scene and the creature."""

    def __init__(self, plan: Plan, scene: Scene, settings: PhysicsSettings) -> None:
        self.plan, self.scene, self.settings = plan, scene, settings
        self.h = settings.dt / settings.substeps
        self.model = mujoco.MjModel.from_xml_string(
            mjcf_text(plan, settings, scene=scene, springs=False, contact_pairs=True))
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
        self._hoof_geoms: dict[int, np.ndarray] = {}
        self._stepping()
        mujoco.mj_forward(m, self.data)
        self._read_state()

    def _stepping(self) -> None:
        """Index arrays of the per-step work (see :meth:`advance`)."""
        m, plan = self.model, self.plan
        self._dof = m.body_dofadr[self._body_id].astype(np.int64)
        self._owner = plan.cell_body.astype(np.int64)
        self._cells = np.arange(len(self._owner), dtype=np.int64)
        self._force = np.zeros_like(plan.x0)
        self._x = np.zeros_like(plan.x0)
        self._v = np.zeros_like(plan.x0)
        self._com = np.zeros((len(plan.bodies), 3))
        self._turn = np.zeros((len(plan.bodies), 9))
        self._fresh = False
        #: The contact pairs of each cell geom (one per world geom it can touch).
        self._pairs_of_geom: dict[int, list[int]] = {}
        for i, g in enumerate(m.pair_geom2.tolist()):
            self._pairs_of_geom.setdefault(int(g), []).append(i)

    def _read_state(self) -> None:
        """The cells' positions and velocities at MuJoCo's kinematics now (new arrays:
        those handed out before keep their values)."""
        d = self.data
        self._x, self._v = np.empty_like(self._x), np.empty_like(self._v)
        read_cells(d.site_xpos, d.xpos, d.xmat, d.qvel, self._site, self._body_id,
                   self._owner, self._dof, self._x, self._v, self._com, self._turn)
        self._fresh = True

    @property
    def x(self) -> np.ndarray:
        """(M, 3) the cells' positions now, m."""
        if not self._fresh:
            mujoco.mj_kinematics(self.model, self.data)
            self._read_state()
        return self._x

    @property
    def v(self) -> np.ndarray:
        """(M, 3) the cells' velocities now, m/s (the rigid motion of their bodies)."""
        self.x  # noqa: B018 - the state of now
        return self._v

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
        ``friction`` coefficient (one each, times the floor's) from the next step on
        (every cell of the body with ``mujoco.friction: per_body``)."""
        m = self.model
        for b, mu in zip(bodies, np.asarray(friction, float).tolist(), strict=True):
            geoms = self._hoof_geoms_of(b)
            m.geom_friction[geoms, 0] = mu * self.scene.floor.friction
            pairs = [i for g in geoms.tolist() for i in self._pairs_of_geom.get(g, [])]
            m.pair_friction[pairs, :2] = mu * self.scene.floor.friction

    def _hoof_geoms_of(self, b: int) -> np.ndarray:
        """The geoms whose friction is the hoof's, of rigid body ``b`` (found once)."""
        found = self._hoof_geoms.get(b)
        if found is None:
            rb = self.plan.bodies[b]
            cells = rb.cells[cell_friction(self.plan, self.settings, b)
                             == self.settings.hoof_friction] \
                if self.settings.mujoco.friction == "per_body" \
                else rb.cells[self.plan.tissue[rb.cells] == HOOF]
            found = np.array([mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, f"c{c}")
                              for c in cells.tolist()], np.int64)
            self._hoof_geoms[b] = found
        return found

    def body_rotations(self, bodies: Sequence[int]) -> np.ndarray:
        """(K, 3, 3) rotations of the rigid ``bodies`` (plan indices) now, each one's
        frame to the world's."""
        return self.data.xmat[[self._body_id[b] for b in bodies]].reshape(-1, 3, 3)

    def advance(self, rest: np.ndarray) -> None:
        """One step of ``h`` s with the springs' ``rest`` lengths (S,), m; then ``x`` and
        ``v`` hold the new state (MuJoCo's kinematics of it is computed when they are
        read: the next step's first half computes it anyway)."""
        m, d, plan = self.model, self.data, self.plan
        mujoco.mj_step1(m, d)
        self._read_state()
        force = spring_forces(self._x, self._v, plan.springs, rest, plan.stiffness,
                              plan.damping, self._force)
        apply_forces(self._x, force, self._cells, self._owner, self._com, self._turn, self._dof,
                     d.qfrc_applied)
        mujoco.mj_step2(m, d)
        self._fresh = False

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
