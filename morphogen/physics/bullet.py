"""The PyBullet world of one run (the only module that imports pybullet).

The world decides nothing: every frame the controllers
(:mod:`morphogen.physics.controller`) set the muscle springs' rest lengths
(:meth:`World.advance` gets them) and the hooves' friction
(:meth:`World.set_friction`), from what the world reports (the cells'
``x`` and ``v``, :meth:`World.body_rotations`, :meth:`World.ground_forces`).

Both backends share this code: a :class:`~morphogen.physics.plan.Plan` says
which cells form which rigid body (compound bone bodies for ``constraints``,
one sphere per cell for ``softbody``). Every body is created with maximal
coordinates (a plain rigid body, the fast path of PyBullet); cells collide
with the world (floor, stairs, ball, boxes) but not with each other.

Elastic links are springs evaluated every PyBullet step from the cell
positions (:mod:`morphogen.physics.springs`; velocities are finite
differences of the positions, exact for PyBullet's symplectic Euler step) and
applied with ``applyExternalForce``. Joints (the articulations between the
skeletons of two parts) are stiff springs too, spread over the contact patch,
so they resist bending yet muscles can bend them, or hinges of two ball-joint
constraints (``joints: hinge``); bone links of the ``softbody`` backend are
FIXED constraints.

A cell that cannot touch a world body during the next step (nothing but
gravity and its springs act on it) is advanced with PyBullet's own update,
bit for bit (:func:`morphogen.physics.springs.free_flight`), and taken out of
PyBullet (removed, or parked far away, weightless and asleep: :meth:`World._swap`)
until it comes near the world again (:meth:`World.advance`): PyBullet steps only
the bone bodies and the cells at the world. The rigid bodies' cells are placed from their poses
by a compiled loop (:func:`morphogen.physics.springs.rigid_poses`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from morphogen.physics.body import BONE, HOOF, JOINT
from morphogen.physics.compound import collision_cells
from morphogen.physics.plan import Plan
from morphogen.physics.quiet import import_pybullet
from morphogen.physics.scene import Scene, stairs_start
from morphogen.physics.settings import PhysicsSettings
from morphogen.physics.springs import (
    body_wrench,
    free_flight,
    rigid_poses,
    rotations,
    sphere_needs,
    spring_forces,
)

p = import_pybullet()

WORLD_GROUP, CELL_GROUP = 1, 2
#: Up to this many cells in PyBullet are read back row by row (fewer numpy calls).
FEW_CELLS = 8

def matrices_to_quats(r: np.ndarray) -> list[list[float]]:
    """(B, 3, 3) rotation matrices to B quaternions [x, y, z, w] (one scipy call; each
    the same as the matrix's own)."""
    from scipy.spatial.transform import Rotation

    if not len(r):
        return []
    return Rotation.from_matrix(r).as_quat().reshape(-1, 4).tolist()


class World:
    """A connected PyBullet client holding the scene and the creature.

    Use as a context manager (or call :meth:`close`): the client is always
    disconnected.

    Attributes:
        ids: PyBullet's body id of each of the plan's rigid bodies; −1 for a free
            sphere removed from PyBullet (see :meth:`_swap`).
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
                                    deterministicOverlappingPairs=1,
                                    contactBreakingThreshold=s.contact_threshold,
                                    physicsClientId=cid)
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
        self.floor = p.createMultiBody(0, plane, physicsClientId=cid)
        p.changeDynamics(self.floor, -1, lateralFriction=sc.floor.friction,
                         restitution=sc.floor.restitution, physicsClientId=cid)
        self.world_bodies = [self.floor]
        if sc.stairs is not None:
            st = sc.stairs
            first = stairs_start(st, float(plan.x0[:, 0].max()) + plan.radius)
            for i in range(st.count):
                half = [(st.count - i) * st.run / 2, st.width / 2, st.rise / 2]
                centre = [first + (i + st.count) * st.run / 2, 0.0, (i + 0.5) * st.rise]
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
        self.ids = self._create_bodies()
        for rb, bid in zip(plan.bodies, self.ids, strict=True):
            self._dress(bid, rb)
        for a, b in plan.fixed:  # softbody backend: bone links (spheres start unrotated)
            ba, bb = plan.cell_body[a], plan.cell_body[b]
            p.createConstraint(self.ids[ba], -1, self.ids[bb], -1, p.JOINT_FIXED, [0, 0, 0],
                               (plan.x0[b] - plan.x0[a]).tolist(), [0, 0, 0],
                               physicsClientId=cid)
        for hinge in plan.hinges:
            a, b = hinge.bodies
            for pa, pb in zip(hinge.pivots_a.tolist(), hinge.pivots_b.tolist(), strict=True):
                c = p.createConstraint(self.ids[a], -1, self.ids[b], -1, p.JOINT_POINT2POINT,
                                       [0, 0, 0], pa, pb, physicsClientId=cid)
                p.changeConstraint(c, maxForce=s.hinge_max_force, physicsClientId=cid)
        self._stepping()

    def _dress(self, bid: int, rb: Any) -> None:
        """Give PyBullet's body ``bid`` the mass, inertia, friction, damping and
        collision group of the plan's rigid body ``rb``."""
        cid, s, plan = self.cid, self.settings, self.plan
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

    def _create_bodies(self) -> list[int]:
        """Create the plan's rigid bodies, in plan order; returns their PyBullet ids.

        A run of consecutive spheres of one radius, mass and orientation is created
        by one call (PyBullet's batch of bodies: the same bodies as one call each,
        though PyBullet's client then lists only the first of them in
        ``getNumBodies``).
        """
        cid, plan = self.cid, self.plan
        turns = matrices_to_quats(np.array([rb.rotation for rb in plan.bodies]).reshape(-1, 3, 3))
        shapes: dict[float, int] = {}
        ids: list[int] = []
        run: list[list[float]] = []
        run_key: tuple[Any, ...] | None = None

        def flush() -> None:
            if not run:
                return
            assert run_key is not None
            shape, mass, turn = run_key
            if len(run) == 1:
                ids.append(p.createMultiBody(mass, shape, basePosition=run[0],
                                             baseOrientation=list(turn),
                                             useMaximalCoordinates=1, physicsClientId=cid))
            else:
                ids.extend(p.createMultiBody(mass, shape, baseOrientation=list(turn),
                                             batchPositions=run, useMaximalCoordinates=1,
                                             physicsClientId=cid))
            run.clear()

        for rb, turn in zip(plan.bodies, turns, strict=True):
            if len(rb.cells) == 1:
                r = self._radii(rb.cells[:1])[0]
                if r not in shapes:
                    shapes[r] = p.createCollisionShape(p.GEOM_SPHERE, radius=r,
                                                       physicsClientId=cid)
                key = (shapes[r], rb.mass, tuple(turn))
                if key != run_key:
                    flush()
                    run_key = key
                run.append(rb.com.tolist())
                continue
            flush()
            run_key = None
            hit = collision_cells(rb.local)
            shape = p.createCollisionShapeArray(
                [p.GEOM_SPHERE] * len(hit), radii=self._radii(rb.cells[hit]),
                collisionFramePositions=rb.local[hit].tolist(), physicsClientId=cid)
            ids.append(p.createMultiBody(rb.mass, shape, basePosition=rb.com.tolist(),
                                         baseOrientation=list(turn),
                                         useMaximalCoordinates=1, physicsClientId=cid))
        flush()
        self._shapes = shapes
        return ids

    def _radii(self, cells: np.ndarray) -> list[float]:
        """Collision radii of ``cells`` (active-cell indices), m."""
        plan = self.plan
        if not len(plan.radii):
            return [plan.radius] * len(cells)
        return plan.radii[cells].tolist()

    def _stepping(self) -> None:
        """Index arrays of the per-step work (see :meth:`advance`)."""
        plan, s = self.plan, self.settings
        nb = len(plan.bodies)
        self.compound = np.array([len(rb.cells) > 1 for rb in plan.bodies])
        sphere_bodies = np.flatnonzero(~self.compound)
        # one cell per sphere body: its index, and whether pybullet moves it by more
        # than gravity and our forces (a FIXED constraint of the softbody backend)
        self._sphere_cell = np.array([plan.bodies[b].cells[0] for b in sphere_bodies],
                                     np.int64)
        tied = np.zeros(nb, bool)
        if len(plan.fixed):
            tied[plan.cell_body[plan.fixed.ravel()]] = True
        for hinge in plan.hinges:
            tied[list(hinge.bodies)] = True
        self._sphere_tied = tied[sphere_bodies]
        self._compound_body = np.flatnonzero(self.compound)
        compound_cells = [plan.bodies[b].cells for b in self._compound_body]
        self._compound_all = np.concatenate(compound_cells).astype(np.int64) \
            if compound_cells else np.zeros(0, np.int64)
        self._compound_owner = np.repeat(np.arange(len(compound_cells)),
                                         [len(c) for c in compound_cells]).astype(np.int64)
        self._wrench_f = np.zeros((len(compound_cells), 3))
        self._wrench_t = np.zeros((len(compound_cells), 3))
        loaded = np.zeros(len(plan.x0), bool)
        loaded[plan.springs.ravel()] = True
        self._loaded_sphere = loaded[self._sphere_cell]
        self._compound_ids = [self.ids[b] for b in self._compound_body]
        self._sphere_ids = np.array([self.ids[b] for b in sphere_bodies], np.int64)
        self._sphere_inv_mass = 1.0 / np.array([plan.bodies[b].mass for b in sphere_bodies])
        self._sphere_bodies = sphere_bodies
        self._sphere_dynamics = [(plan.bodies[b].mass, plan.bodies[b].inertia.tolist())
                                 for b in sphere_bodies]
        self._damp = (1.0 - s.linear_damping) ** self.h
        self._gravity = np.array([0.0, 0.0, -self.scene.gravity])
        self._com = np.array([plan.bodies[b].com for b in self._compound_body]).reshape(-1, 3)
        self._states = np.zeros((len(compound_cells), 16))
        #: row of each rigid body of several cells (a plan index) in ``_states``
        self._state_row = {int(b): k for k, b in enumerate(self._compound_body)}
        self._poses_read = False  # whether ``_states`` holds the poses of the last step
        #: rows in ``_states`` of the bodies :meth:`body_rotations` was asked for
        self._rotation_rows: dict[tuple[int, ...], np.ndarray] = {}
        self._fixed_boxes: list[Any] | None = None
        self._no_box = np.zeros((0, 3))
        self._static_boxes = (self._no_box, self._no_box)
        self._movable: list[int] = []
        n = len(sphere_bodies)
        self._near = np.zeros(n, bool)
        self._near_before = np.ones(n, bool)
        self._always = self._sphere_tied | s.exact_reads
        # PyBullet keeps contact points up to contact_threshold apart: a sphere goes
        # back into PyBullet well before (1.5 radii + the threshold + 2 steps' travel)
        widest = float(plan.radii.max()) if len(plan.radii) else plan.radius
        self._reach = 1.5 * widest + s.contact_threshold
        self._in_world = np.ones(n, bool)
        self._need = np.zeros(n, bool)
        self._body_index = {bid: i for i, bid in enumerate(self.ids)}
        self._in_world_lists()
        self._removed = np.zeros(n, bool)  # taken out of PyBullet (see _swap)
        self._returned = np.zeros(n, bool)  # came back to PyBullet once
        # parked cells: far above the scene, apart (no broadphase pairs), colliding
        # with nothing
        self._parking = np.stack([1e4 + 2.0 * np.arange(n), np.full(n, 1e4),
                                  np.full(n, 1e5)], axis=1)
        for bid in self.ids:  # a body in PyBullet must not fall asleep
            p.changeDynamics(bid, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
                             physicsClientId=self.cid)
        self.x = plan.x0.copy()
        self.v = np.zeros_like(plan.x0)
        self.force = np.zeros_like(plan.x0)
        self._friction: dict[int, float] = {}

    # --- what the controllers set, and what the sensors read -------------

    def set_friction(self, bodies: list[int], friction: np.ndarray) -> None:
        """Give each of the rigid ``bodies`` (plan indices) its lateral ``friction``
        coefficient (one each) from the next step on; PyBullet is told only of a
        change."""
        cid = self.cid
        for b, mu in zip(bodies, friction.tolist(), strict=True):
            bid = self.ids[b]
            if self._friction.get(bid) != mu:
                p.changeDynamics(bid, -1, lateralFriction=mu, physicsClientId=cid)
                self._friction[bid] = mu

    def body_rotation(self, body: int) -> np.ndarray:
        """(3, 3) rotation of rigid body ``body`` (a plan index) now, its frame to the
        world's. A body of several cells has its orientation from the poses the last
        step read (the same quaternion PyBullet would give: nothing moved it since)."""
        row = self._state_row.get(body) if self._poses_read else None
        if row is not None:
            quat = self._states[row, 3:7].tolist()
        else:
            quat = p.getBasePositionAndOrientation(self.ids[body], self.cid)[1]
        return np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)

    def body_rotations(self, bodies: Sequence[int]) -> np.ndarray:
        """(K, 3, 3) rotations of the rigid ``bodies`` (plan indices) now, as
        :meth:`body_rotation` gives each (the same bits): those of several cells
        from the poses the last step read, in one compiled call."""
        key = tuple(bodies)
        rows = self._rotation_rows.get(key)
        if rows is None:
            found = [self._state_row.get(b) for b in key]
            rows = np.array(found if None not in found else [], np.int64)
            self._rotation_rows[key] = rows
        if not self._poses_read or len(rows) != len(key):
            return np.array([self.body_rotation(b) for b in key]).reshape(-1, 3, 3)
        return rotations(self._states, rows, np.empty((len(rows), 3, 3)))

    # --- stepping ---------------------------------------------------------

    def set_gravity(self, fraction: float) -> None:
        """Gravity at ``fraction`` of the scene's (the settling ramp)."""
        g = self.scene.gravity * fraction
        self._gravity = np.array([0.0, 0.0, -g])
        p.setGravity(0, 0, -g, physicsClientId=self.cid)

    def ball_position(self) -> np.ndarray | None:
        if self.ball is None:
            return None
        return np.array(p.getBasePositionAndOrientation(self.ball, physicsClientId=self.cid)[0])

    def _world_boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """(B, 3) lower and upper corners of the axis-aligned bounding boxes of the
        world bodies but the floor, m (static ones measured once, movable ones every
        call)."""
        cid = self.cid
        if self._fixed_boxes is None:
            self._fixed_boxes, self._movable = [], []
            for wb in self.world_bodies[1:]:
                if p.getDynamicsInfo(wb, -1, physicsClientId=cid)[0] > 0:
                    self._movable.append(wb)
                else:
                    self._fixed_boxes.append(p.getAABB(wb, physicsClientId=cid))
            if not self._movable:  # all static: the same corners at every step
                self._static_boxes = self._corners(self._fixed_boxes)
        if not self._movable:
            return self._static_boxes
        return self._corners(self._fixed_boxes + [p.getAABB(wb, physicsClientId=cid)
                                                  for wb in self._movable])

    def _corners(self, boxes: list[Any]) -> tuple[np.ndarray, np.ndarray]:
        """(B, 3) lower and upper corners of PyBullet's AABBs ``boxes``, m."""
        if not boxes:
            return self._no_box, self._no_box
        arr = np.array(boxes, float)
        return np.ascontiguousarray(arr[:, 0]), np.ascontiguousarray(arr[:, 1])

    def advance(self, rest: np.ndarray) -> None:
        """One step of ``h`` s with the spring forces of the current state and the
        springs' ``rest`` lengths (S,), m; then ``x`` and ``v`` ((M, 3), m and m/s)
        hold the new state.

        PyBullet moves the bone bodies, the cells held by constraints and every cell
        that could touch a world body during the step. The other cells are in free
        flight under gravity and the spring force: they are advanced here with
        PyBullet's own integrator, bit for bit (the velocity is damped, then the
        accelerations added; symplectic Euler), and taken out of PyBullet
        (:meth:`_swap`) until they come near the world again; then they are put back
        at their state. A free cell costs no PyBullet call and no broadphase work.
        ``settings.exact_reads`` keeps every cell in PyBullet instead (the reference).
        """
        plan, cid, h = self.plan, self.cid, self.h
        x, v = self.x, self.v
        force = spring_forces(x, v, plan.springs, rest, plan.stiffness, plan.damping,
                              self.force)
        new, vel = x.copy(), v.copy()
        lo, hi = self._world_boxes()
        near, need = self._near, self._need
        free_flight(x, v, force, self._sphere_cell, self._sphere_inv_mass, self._damp,
                    self._gravity, h, self._reach, lo, hi, new, vel, near)
        changed = sphere_needs(near, self._near_before, self._always, self._in_world, need)
        self._near, self._near_before = self._near_before, near  # the next step's buffer
        if changed:
            self._swap(need, x, v)

        apply, frame = p.applyExternalForce, p.WORLD_FRAME
        pushed = self._pushed_cells
        if len(pushed):
            for bid, fc, xc in zip(self._pushed_ids, force[pushed].tolist(),
                                   x[pushed].tolist(), strict=True):
                apply(bid, -1, fc, xc, frame, cid)
        compound = self._compound_ids
        if compound:
            body_wrench(x, force, self._compound_all, self._compound_owner, self._com,
                        self._wrench_f, self._wrench_t)
            torque = p.applyExternalTorque
            for bid, fc, tc, xc in zip(compound, self._wrench_f.tolist(),
                                       self._wrench_t.tolist(), self._com.tolist(),
                                       strict=True):
                apply(bid, -1, fc, xc, frame, cid)
                torque(bid, -1, tc, frame, cid)
        p.stepSimulation(physicsClientId=cid)

        get = p.getBasePositionAndOrientation
        cells = self._world_cells
        if len(cells) > FEW_CELLS:
            new[cells] = [get(bid, cid)[0] for bid in self._world_ids]
            vel[cells] = (new[cells] - x[cells]) / h
        else:  # the usual one or two cells near the floor: row by row, the same bits
            for c, bid in zip(cells.tolist(), self._world_ids, strict=True):
                new[c] = get(bid, cid)[0]
                vel[c] = (new[c] - x[c]) / h
        if compound:
            states = self._states
            states[:, :7] = [pos + orn for pos, orn in (get(bid, cid) for bid in compound)]
            rigid_poses(states, plan.local, self._compound_all, self._compound_owner, x, h,
                        new, vel)
            self._com[:] = states[:, :3]
            self._poses_read = True
        self.v = vel
        self.x = new

    def _swap(self, need: np.ndarray, x: np.ndarray, v: np.ndarray) -> None:
        """Put the sphere cells that ``need`` (n,) PyBullet back at their state
        ``x``, ``v`` ((M, 3), m and m/s) and take the others out of it (called
        when a cell comes or goes: a few steps of a walk).

        A cell leaving PyBullet for the first time is removed from it (made again,
        as at the start, if it comes back), so a world of mostly free cells steps
        at the cost of the few in it. A cell that has come back once is likely to
        come back again, and making a body costs PyBullet more than thousands of
        steps of a parked one: it is parked instead, far away, weightless (PyBullet
        steps a body of mass 0 as a static one), asleep and colliding with nothing.
        The world's gravity is set again when a body comes back (PyBullet gives it
        to the bodies awake only, and a parked one slept through the ramp).
        """
        cid, sc, ids = self.cid, self._sphere_cell, self._sphere_ids
        mask, dynamics = p.setCollisionFilterGroupMask, p.changeDynamics
        back = np.flatnonzero(need & ~self._in_world)
        for i in back.tolist():
            c = int(sc[i])
            if self._removed[i]:
                self._make_sphere(i, x[c].tolist(), v[c].tolist())
                continue
            bid = int(ids[i])
            mass, inertia = self._sphere_dynamics[i]
            dynamics(bid, -1, mass=mass, localInertiaDiagonal=inertia, physicsClientId=cid)
            p.resetBasePositionAndOrientation(bid, x[c].tolist(), [0, 0, 0, 1], cid)
            p.resetBaseVelocity(bid, v[c].tolist(), [0, 0, 0], cid)
            mask(bid, -1, CELL_GROUP, WORLD_GROUP, physicsClientId=cid)
            dynamics(bid, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
                     physicsClientId=cid)
        if len(back):
            p.setGravity(*self._gravity.tolist(), physicsClientId=cid)
            self._returned[back] = True
        away = np.flatnonzero(~need & self._in_world)
        for i in away.tolist():
            bid = int(ids[i])
            if not self._returned[i]:
                p.removeBody(bid, physicsClientId=cid)
                self._removed[i] = True
                ids[i] = -1  # PyBullet may give the id to a body made later
                self.ids[int(self._sphere_bodies[i])] = -1
                continue
            mask(bid, -1, 0, 0, physicsClientId=cid)
            p.resetBasePositionAndOrientation(bid, self._parking[i].tolist(), [0, 0, 0, 1],
                                              cid)
            p.resetBaseVelocity(bid, [0, 0, 0], [0, 0, 0], cid)
            dynamics(bid, -1, mass=0.0, physicsClientId=cid)
            dynamics(bid, -1, activationState=p.ACTIVATION_STATE_SLEEP, physicsClientId=cid)
        self._in_world = need.copy()
        self._in_world_lists()
        self._body_index = {bid: i for i, bid in enumerate(self.ids) if bid >= 0}

    def _make_sphere(self, i: int, x: list[float], v: list[float]) -> None:
        """Make the removed sphere ``i`` (of the sphere cells) again, at position ``x``
        (m) with velocity ``v`` (m/s), unrotated, as it was made at the start."""
        cid, plan = self.cid, self.plan
        b = int(self._sphere_bodies[i])
        rb = plan.bodies[b]
        bid = p.createMultiBody(rb.mass, self._shapes[self._radii(rb.cells[:1])[0]],
                                basePosition=x, baseOrientation=[0, 0, 0, 1],
                                useMaximalCoordinates=1, physicsClientId=cid)
        self._dress(bid, rb)
        p.resetBaseVelocity(bid, v, [0, 0, 0], cid)
        p.changeDynamics(bid, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
                         physicsClientId=cid)
        self._sphere_ids[i] = bid
        self.ids[b] = bid
        self._friction.pop(bid, None)  # an id PyBullet gave before is a new body now
        self._removed[i] = False

    def _in_world_lists(self) -> None:
        """The sphere cells in PyBullet now (those :meth:`advance` reads back), and those
        of them a spring pulls (those it pushes), with their body ids."""
        inside = np.flatnonzero(self._in_world)
        pushed = inside[self._loaded_sphere[inside]]
        self._world_cells = self._sphere_cell[inside]
        self._world_ids = self._sphere_ids[inside].tolist()
        self._pushed_cells = self._sphere_cell[pushed]
        self._pushed_ids = self._sphere_ids[pushed].tolist()

    def ground_forces(self) -> np.ndarray:
        """(B,) normal force the ground (floor, stairs, boxes; not the ball) exerts on
        each of the plan's rigid bodies in the last PyBullet step, N."""
        out = np.zeros(len(self.ids))
        index = self._body_index
        for wb in self.world_bodies:
            if wb == self.ball:
                continue
            for c in p.getContactPoints(bodyA=wb, physicsClientId=self.cid):
                i = index.get(c[2])
                if i is not None:
                    out[i] += c[9]
        return out

    def floor_contacts(self) -> np.ndarray:
        """(K, 3) points where cells touch the floor plane now, m."""
        pts = p.getContactPoints(bodyA=self.floor, physicsClientId=self.cid)
        cells = self._body_index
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
