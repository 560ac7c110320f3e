"""The PyBullet world of one run (the only module that imports pybullet).

Both backends share this code: a :class:`~morphogen.physics.plan.Plan` says
which cells form which rigid body (compound bone bodies for ``constraints``,
one sphere per cell for ``softbody``). Every body is created with maximal
coordinates (a plain rigid body, the fast path of PyBullet); cells collide
with the world (floor, stairs, ball, boxes) but not with each other.

Elastic links are springs evaluated with numpy every PyBullet step from the
cell positions (velocities are finite differences of the positions, which is
exact for PyBullet's symplectic Euler step) and applied with
``applyExternalForce`` at the cell centres. Joints (the articulations
between the skeletons of two parts) are stiff springs too, spread over the
contact patch, so they resist bending yet muscles can bend them; bone links
of the ``softbody`` backend are FIXED constraints.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from morphogen.physics.body import BONE, HOOF, JOINT
from morphogen.physics.plan import Plan
from morphogen.physics.scene import Scene
from morphogen.physics.settings import PhysicsSettings

WORLD_GROUP, CELL_GROUP = 1, 2

#: PyBullet (3.2.x) keeps at most this many children of a compound collision shape made
#: by ``createCollisionShapeArray`` and silently drops the rest (a leg of 26 bone cells
#: kept only 16 spheres and its foot sank through the floor).
MAX_COMPOUND_CHILDREN = 16


def collision_cells(local: np.ndarray, limit: int = MAX_COMPOUND_CHILDREN) -> np.ndarray:
    """Indices of at most ``limit`` of the (n, 3) cell centres ``local`` that carry the
    collision spheres of a compound body: all of them when they fit, else a farthest-
    point sample (deterministic, from the first cell farthest from the centre), so the
    ends of a rod and the rim of a plate always collide. All cells keep their mass."""
    n = len(local)
    if n <= limit:
        return np.arange(n)
    centre = local.mean(axis=0)
    first = int(np.argmax(np.einsum("ij,ij->i", local - centre, local - centre)))
    chosen = [first]
    dist = np.linalg.norm(local - local[first], axis=1)
    for _ in range(limit - 1):
        nxt = int(np.argmax(dist))
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(local - local[nxt], axis=1))
    return np.sort(np.array(chosen))


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(B, 4) quaternions (x, y, z, w) to (B, 3, 3) rotation matrices."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    out = np.empty((len(q), 3, 3))
    out[:, 0, 0] = 1 - 2 * (y * y + z * z)
    out[:, 0, 1] = 2 * (x * y - z * w)
    out[:, 0, 2] = 2 * (x * z + y * w)
    out[:, 1, 0] = 2 * (x * y + z * w)
    out[:, 1, 1] = 1 - 2 * (x * x + z * z)
    out[:, 1, 2] = 2 * (y * z - x * w)
    out[:, 2, 0] = 2 * (x * z - y * w)
    out[:, 2, 1] = 2 * (y * z + x * w)
    out[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def matrix_to_quat(r: np.ndarray) -> list[float]:
    """(3, 3) rotation matrix to a quaternion [x, y, z, w]."""
    from scipy.spatial.transform import Rotation

    return [float(v) for v in Rotation.from_matrix(r).as_quat()]


class World:
    """A connected PyBullet client holding the scene and the creature.

    Use as a context manager (or call :meth:`close`): the client is always
    disconnected.
    """

    def __init__(self, plan: Plan, scene: Scene, settings: PhysicsSettings) -> None:
        self.plan, self.scene, self.settings = plan, scene, settings
        self.h = settings.dt / settings.substeps
        self.cid = p.connect(p.DIRECT)
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    # --- building ---------------------------------------------------------

    def _build(self) -> None:
        cid, s, sc, plan = self.cid, self.settings, self.scene, self.plan
        p.resetSimulation(physicsClientId=cid)
        p.setGravity(0, 0, -sc.gravity, physicsClientId=cid)
        p.setPhysicsEngineParameter(fixedTimeStep=self.h, numSubSteps=1,
                                    numSolverIterations=s.solver_iterations,
                                    deterministicOverlappingPairs=1, physicsClientId=cid)
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
        self.floor = p.createMultiBody(0, plane, physicsClientId=cid)
        p.changeDynamics(self.floor, -1, lateralFriction=sc.floor.friction,
                         restitution=sc.floor.restitution, physicsClientId=cid)
        self.world_bodies = [self.floor]
        if sc.stairs is not None:
            st = sc.stairs
            for i in range(st.count):
                half = [(st.count - i) * st.run / 2, st.width / 2, st.rise / 2]
                centre = [st.start + (i + st.count) * st.run / 2, 0.0, (i + 0.5) * st.rise]
                self._box(half, centre, 0.0)
        for box in sc.boxes:
            self._box([v / 2 for v in box.size], list(box.position), box.mass)
        self.ball = None
        if sc.ball is not None:
            b = sc.ball
            if b.relative_to == "front":
                front = float(plan.x0[:, 0].max()) + plan.radius
                centre = [front + b.position[0] + b.radius, b.position[1],
                          b.position[2] + b.radius]
            else:
                centre = list(b.position)
            shape = p.createCollisionShape(p.GEOM_SPHERE, radius=b.radius, physicsClientId=cid)
            self.ball = p.createMultiBody(b.mass, shape, basePosition=centre,
                                          physicsClientId=cid)
            p.changeDynamics(self.ball, -1, lateralFriction=b.friction, rollingFriction=1e-4,
                             physicsClientId=cid)
            self.world_bodies.append(self.ball)
        for wb in self.world_bodies:
            p.setCollisionFilterGroupMask(wb, -1, WORLD_GROUP, WORLD_GROUP | CELL_GROUP,
                                          physicsClientId=cid)
        self._cells()

    def _box(self, half: list[float], centre: list[float], mass: float) -> None:
        cid = self.cid
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
        bid = p.createMultiBody(mass, shape, basePosition=centre, physicsClientId=cid)
        p.changeDynamics(bid, -1, lateralFriction=self.scene.floor.friction,
                         physicsClientId=cid)
        self.world_bodies.append(bid)

    def _cells(self) -> None:
        cid, s, plan = self.cid, self.settings, self.plan
        sphere = p.createCollisionShape(p.GEOM_SPHERE, radius=plan.radius, physicsClientId=cid)
        self.ids: list[int] = []
        for rb in plan.bodies:
            if len(rb.cells) == 1:
                shape = sphere
            else:
                hit = collision_cells(rb.local)
                shape = p.createCollisionShapeArray(
                    [p.GEOM_SPHERE] * len(hit), radii=[plan.radius] * len(hit),
                    collisionFramePositions=rb.local[hit].tolist(), physicsClientId=cid)
            bid = p.createMultiBody(rb.mass, shape, basePosition=rb.com.tolist(),
                                    baseOrientation=matrix_to_quat(rb.rotation),
                                    useMaximalCoordinates=1, physicsClientId=cid)
            hoof = bool(np.any(plan.tissue[rb.cells] == HOOF))
            # mass must come with the inertia: alone, localInertiaDiagonal sets the
            # inverse mass of a maximal-coordinates body to inf (NaN at once)
            p.changeDynamics(bid, -1, mass=rb.mass, localInertiaDiagonal=rb.inertia.tolist(),
                             lateralFriction=s.hoof_friction if hoof else s.cell_friction,
                             restitution=0.0, frictionAnchor=1, linearDamping=s.linear_damping,
                             angularDamping=s.angular_damping, physicsClientId=cid)
            if np.any((plan.tissue[rb.cells] == BONE) | (plan.tissue[rb.cells] == JOINT)):
                p.changeDynamics(bid, -1, rollingFriction=s.bone_rolling_friction,
                                 spinningFriction=s.bone_rolling_friction, physicsClientId=cid)
            p.setCollisionFilterGroupMask(bid, -1, CELL_GROUP, WORLD_GROUP, physicsClientId=cid)
            self.ids.append(bid)
        for a, b in plan.fixed:  # softbody backend: bone links (spheres start unrotated)
            ba, bb = plan.cell_body[a], plan.cell_body[b]
            p.createConstraint(self.ids[ba], -1, self.ids[bb], -1, p.JOINT_FIXED, [0, 0, 0],
                               (plan.x0[b] - plan.x0[a]).tolist(), [0, 0, 0],
                               physicsClientId=cid)
        mask = np.zeros(len(plan.x0), bool)
        mask[plan.springs.ravel()] = True
        self._loaded = np.flatnonzero(mask)  # cells with at least one spring
        self._loaded_ids = [self.ids[plan.cell_body[c]] for c in self._loaded]
        self.compound = np.array([len(rb.cells) > 1 for rb in plan.bodies])
        self.x_prev = plan.x0.copy()

    # --- stepping ---------------------------------------------------------

    def positions(self) -> np.ndarray:
        """(M, 3) current centres of the active cells, m."""
        cid, plan = self.cid, self.plan
        states = [p.getBasePositionAndOrientation(b, physicsClientId=cid) for b in self.ids]
        pos = np.array([st[0] for st in states])
        x = pos[plan.cell_body]
        if self.compound.any():
            quat = np.array([st[1] for st in states])
            rot = quat_to_matrix(quat)
            x = x + np.einsum("nij,nj->ni", rot[plan.cell_body], plan.local)
        return x

    def set_gravity(self, fraction: float) -> None:
        """Gravity at ``fraction`` of the scene's (the settling ramp)."""
        p.setGravity(0, 0, -self.scene.gravity * fraction, physicsClientId=self.cid)

    def ball_position(self) -> np.ndarray | None:
        if self.ball is None:
            return None
        return np.array(p.getBasePositionAndOrientation(self.ball, physicsClientId=self.cid)[0])

    def step(self, x: np.ndarray, v: np.ndarray, rest: np.ndarray) -> None:
        """Apply the spring forces for positions ``x`` and velocities ``v``
        ((M, 3), m and m/s) with the springs' current ``rest`` lengths (S,),
        then advance one PyBullet step."""
        plan, cid = self.plan, self.cid
        if len(plan.springs):
            a, b = plan.springs[:, 0], plan.springs[:, 1]
            d = x[b] - x[a]
            length = np.sqrt(np.einsum("ij,ij->i", d, d))
            u = d / np.maximum(length, 1e-12)[:, None]
            vrel = np.einsum("ij,ij->i", v[b] - v[a], u)
            f = plan.stiffness * (length - rest) + plan.damping * vrel
            fu = f[:, None] * u
            m = len(x)
            force = np.stack([np.bincount(a, fu[:, k], m) - np.bincount(b, fu[:, k], m)
                              for k in range(3)], axis=1)
            loaded = self._loaded
            apply, frame = p.applyExternalForce, p.WORLD_FRAME
            for bid, fc, xc in zip(self._loaded_ids, force[loaded].tolist(),
                                   x[loaded].tolist(), strict=True):
                apply(bid, -1, fc, xc, frame, physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)

    def floor_contacts(self) -> np.ndarray:
        """(K, 3) points where cells touch the floor plane now, m."""
        pts = p.getContactPoints(bodyA=self.floor, physicsClientId=self.cid)
        cells = set(self.ids)
        out = [c[5] for c in pts if c[2] in cells]
        return np.array(out, float).reshape(-1, 3)

    def close(self) -> None:
        if getattr(self, "cid", None) is not None and self.cid >= 0:
            try:
                p.disconnect(physicsClientId=self.cid)
            finally:
                self.cid = -1

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
