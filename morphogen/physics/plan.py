"""From a PhysicalBody to what a physics backend builds (numpy only, no pybullet).

The plan holds, in metres and kilograms: which cells take part, how cells
are grouped into rigid bodies (one per connected bone component, or one per
cell), each cell's offset in its body's principal-axes frame, the elastic
links (springs, joints included) with their rest lengths.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from morphogen.physics.body import BONE, FLESH, HOOF, JOINT, MUSCLE, TISSUE_NAMES, PhysicalBody
from morphogen.physics.placement import rest_face
from morphogen.physics.settings import PhysicsSettings

#: Moment of inertia of a non-bone cell sphere, in units of m·r² (0.4 for a ball).
ROLL_INERTIA = 1e4


@dataclass
class RigidBody:
    """One PyBullet body: a sphere (one cell) or a compound of bone cells.

    Attributes:
        cells: (n,) indices into the plan's active cells.
        com: (3,) centre of mass at the start, m.
        rotation: (3, 3) principal axes as columns (body frame to world), det +1.
        local: (n, 3) cell centres in the body frame, m.
        inertia: (3,) principal moments, kg·m².
        mass: kg.
    """

    cells: np.ndarray
    com: np.ndarray
    rotation: np.ndarray
    local: np.ndarray
    inertia: np.ndarray
    mass: float


@dataclass
class Hinge:
    """An articulation between two rigid bodies, held by two ball joints on its axis.

    Attributes:
        bodies: (a, b) body indices.
        pivots_a, pivots_b: (2, 3) the two pivots in the frames of ``a`` and
            ``b``, m (the same world points at the start).
        axis: (3,) unit hinge axis at the start, world frame.
        centre: (3,) centre of the articulation at the start, m.
    """

    bodies: tuple[int, int]
    pivots_a: np.ndarray
    pivots_b: np.ndarray
    axis: np.ndarray
    centre: np.ndarray


def _hinges(links: np.ndarray, x: np.ndarray, cell_body: np.ndarray,
            bodies: list[RigidBody], axis: np.ndarray, radius: float) -> list[Hinge]:
    """One hinge per pair of bodies joined by joint ``links`` (J, 2): centred on the
    links' midpoints, about ``axis`` (3,), its two pivots as far apart as the
    articulation is wide along the axis (at least a cell diameter)."""
    out: list[Hinge] = []
    if not len(links):
        return out
    pairs = np.sort(cell_body[links], axis=1)
    for a, b in np.unique(pairs[pairs[:, 0] != pairs[:, 1]], axis=0).tolist():
        mine = links[(pairs[:, 0] == a) & (pairs[:, 1] == b)]
        mid = 0.5 * (x[mine[:, 0]] + x[mine[:, 1]])
        centre = mid.mean(axis=0)
        half = max(float(np.ptp(mid @ axis)) / 2, radius)
        world = np.stack([centre - half * axis, centre + half * axis])
        ra, rb = bodies[a], bodies[b]
        out.append(Hinge(bodies=(a, b), pivots_a=(world - ra.com) @ ra.rotation,
                         pivots_b=(world - rb.com) @ rb.rotation, axis=axis.copy(),
                         centre=centre))
    return out


@dataclass
class Plan:
    """A body laid out for a backend.

    Attributes:
        active: (M,) indices of the simulated cells in the PhysicalBody.
        x0: (M, 3) start positions, m (lowest cell touching the floor,
            centre of mass above the origin).
        tissue: (M,) tissue codes of the active cells.
        bodies: the rigid bodies; every active cell is in exactly one.
        cell_body: (M,) body index of every active cell.
        local: (M, 3) offset of every cell in its body's frame, m.
        springs: (S, 2) active-cell index pairs of the elastic links.
        rest: (S,) rest lengths, m.
        stiffness, damping: (S,) N/m and N·s/m.
        spring_group: (S,) muscle group of a muscle spring, -1 otherwise.
        fixed: (F, 2) active-cell pairs held by FIXED constraints (bone links
            of the one-sphere-per-cell backend).
        bone_pairs: (B, 2) active-cell pairs of the bone links (for strain).
        radius: sphere radius of a cell, m.
        radii: (M,) collision radius of every active cell, m (``radius``, or
            ``settings.horseshoe`` × it for a hoof cell).
        hinges: the articulations made hinges (``settings.joints`` "hinge" or
            "spring_hinge"); with "hinge" their joint links are not springs.
        placement: how the body was set down: ``mode`` (``settings.placement``),
            ``tilt_deg`` (the rest face's normal from straight down in the
            upright frame: 0 upright, 90 on its side), ``face_tissues`` (the
            tissues of the face's three corner cells) and ``stable_face``
            (False: none found, set down as grown; None in upright mode).
        forward: (3,) unit vector, the body's forward direction (+x of the
            upright frame) in the world as it is set down.
        lateral: (3,) unit vector, the body's lateral direction (+y of the
            upright frame, its W-E axis) in the world as it is set down.
    """

    active: np.ndarray
    x0: np.ndarray
    tissue: np.ndarray
    bodies: list[RigidBody]
    cell_body: np.ndarray
    local: np.ndarray
    springs: np.ndarray
    rest: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    spring_group: np.ndarray
    fixed: np.ndarray
    bone_pairs: np.ndarray
    radius: float
    radii: np.ndarray = field(default_factory=lambda: np.zeros(0))
    hinges: list[Hinge] = field(default_factory=list)
    placement: dict[str, Any] = field(default_factory=dict)
    forward: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    lateral: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))


def _rigid(cells: np.ndarray, x: np.ndarray, mass: float, radius: float) -> RigidBody:
    pts = x[cells]
    com = pts.mean(axis=0)
    r = pts - com
    m = mass
    sphere = 0.4 * m * radius**2
    tensor = m * (np.sum(r * r) * np.eye(3) - r.T @ r) + len(cells) * sphere * np.eye(3)
    moments, axes = np.linalg.eigh(tensor)
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    return RigidBody(cells=cells, com=com, rotation=axes, local=r @ axes,
                     inertia=np.maximum(moments, sphere), mass=m * len(cells))


#: Largest (omega * h)^2 a body's springs may reach: sum(k) * h^2 / mass (explicit
#: springs on symplectic Euler are unstable beyond omega * h = 2).
STABLE_KH2 = 2.0


def _stable(stiffness: np.ndarray, springs: np.ndarray, cell_body: np.ndarray,
            bodies: list[RigidBody], h: float) -> np.ndarray:
    """(S,) spring constants, N/m, scaled down where a light body carries too many.

    A body of mass m pulled by springs of total constant K oscillates at
    omega = sqrt(K / m); the explicit step ``h`` (s) = dt / substeps is stable for
    omega * h < 2. Springs on a body whose K * h^2 / m exceeds
    :data:`STABLE_KH2` are scaled down together (e.g. the hip of a leg whose
    skeleton is only two cells): the run stays stable at the cost of a softer
    link there.
    """
    if not len(springs):
        return stiffness
    nb = len(bodies)
    mass = np.array([rb.mass for rb in bodies])
    ends = cell_body[springs]
    total = np.bincount(ends[:, 0], stiffness, nb) + np.bincount(ends[:, 1], stiffness, nb)
    scale = np.minimum(1.0, STABLE_KH2 * mass / (h * h * np.maximum(total, 1e-12)))
    return stiffness * np.minimum(scale[ends[:, 0]], scale[ends[:, 1]])


def make_plan(body: PhysicalBody, settings: PhysicsSettings, *, dissolve_flesh: bool,
              rng: np.random.Generator, body_substeps: int | None = None) -> Plan:
    """Lay ``body`` out for the backend named in ``settings``.

    ``body_substeps``: the substeps whose step the springs are made stable for
    (default ``settings.substeps``). A run retried at more substeps passes its
    first attempt's, so that it integrates the same body more finely instead of
    a stiffer one.
    """
    body.validate()
    kind = body.link_kind()
    links = body.links
    skeletal = (kind == BONE) | (kind == JOINT)
    if dissolve_flesh:
        links, kind = links[skeletal], kind[skeletal]
        keep = np.zeros(body.n, bool)
        keep[links.ravel()] = True
        keep |= (body.tissue == BONE) | (body.tissue == JOINT)
    else:
        keep = np.ones(body.n, bool)
    active = np.flatnonzero(keep)
    if len(active) == 0:
        raise ValueError("PhysicalBody: nothing left to simulate (dissolve_flesh on a body "
                         "with no bone or joint cells)")
    index = np.full(body.n, -1, np.int64)
    index[active] = np.arange(len(active))
    links = index[links]
    tissue = body.tissue[active]
    group = body.muscle_group[active]

    x = body.positions[active] * settings.cell_size
    lateral = np.array([0.0, 1.0, 0.0])  # the body's W-E axis (see compile.upright)
    forward = np.array([1.0, 0.0, 0.0])
    placement: dict[str, Any] = {"mode": settings.placement, "tilt_deg": 0.0,
                                 "face_tissues": [], "stable_face": None}
    if settings.placement != "upright":  # the whole body's rest face, also when dissolved
        prefer = "tall" if settings.placement == "tall" else "upright"
        face = rest_face(body.positions, prefer)
        x = x @ face.rotation.T
        lateral = face.rotation @ lateral
        forward = face.rotation @ forward
        placement.update(tilt_deg=face.tilt_deg, face_tissues=[
            TISSUE_NAMES[t] for t in body.tissue[face.vertices]], stable_face=face.found)
    if settings.jitter > 0:
        x = x + rng.normal(0.0, settings.jitter * settings.cell_size, x.shape)
    radius = settings.cell_radius * settings.cell_size
    radii = np.where(tissue == HOOF, settings.horseshoe * radius, radius)
    x[:, :2] -= x[:, :2].mean(axis=0)
    if settings.horseshoe == 1.0:
        x[:, 2] += radius - x[:, 2].min()
    else:
        x[:, 2] -= (x[:, 2] - radii).min()

    m = len(active)
    bone_links = links[kind == BONE]
    compound = settings.backend in ("constraints", "mujoco")
    rigid = (tissue == BONE) | (tissue == JOINT)
    shod = np.zeros(0, np.int64).reshape(0, 2)
    if settings.horseshoe != 1.0:
        # a horseshoe is part of the leg: hoof cells join the bone they touch
        hoof = tissue == HOOF
        ends_skeletal = rigid[links[:, 0]] | rigid[links[:, 1]]
        ends_hoof = hoof[links[:, 0]] | hoof[links[:, 1]]
        shod = links[ends_hoof & (ends_skeletal | (kind == HOOF))]
    if compound and len(bone_links):
        tied = np.concatenate([bone_links, shod])
        adj = coo_matrix((np.ones(len(tied)), (tied[:, 0], tied[:, 1])), shape=(m, m))
        _, label = connected_components(adj, directed=False)
        if len(shod):
            skeleton = np.unique(label[rigid])
            rigid = rigid | ((tissue == HOOF) & np.isin(label, skeleton))
        label = np.where(rigid, label, -1)
    else:
        label = np.full(m, -1)
    bodies: list[RigidBody] = []
    cell_body = np.empty(m, np.int64)
    local = np.zeros((m, 3))
    for comp in np.unique(label[label >= 0]):
        cells = np.flatnonzero(label == comp)
        cell_body[cells] = len(bodies)
        rb = _rigid(cells, x, settings.cell_mass, radius)
        local[cells] = rb.local
        bodies.append(rb)
    for c in np.flatnonzero(label < 0):
        cell_body[c] = len(bodies)
        rb = _rigid(np.array([c]), x, settings.cell_mass, radius)
        if tissue[c] not in (BONE, JOINT):
            # A free sphere would roll: its springs pull at its centre, so floor
            # friction could not hold it. A huge moment of inertia keeps it from
            # rolling, and friction acts as sliding friction.
            rb.inertia = np.full(3, ROLL_INERTIA * rb.mass * radius**2)
        bodies.append(rb)

    hinges = _hinges(links[kind == JOINT], x, cell_body, bodies, lateral, radius) \
        if settings.joints != "spring" else []
    elastic = np.isin(kind, (FLESH, MUSCLE, HOOF) if settings.joints == "hinge"
                      else (FLESH, MUSCLE, HOOF, JOINT))
    springs = links[elastic]
    skind = kind[elastic]
    stiff = {FLESH: settings.flesh_stiffness, MUSCLE: settings.muscle_stiffness,
             HOOF: settings.hoof_stiffness, JOINT: settings.joint_stiffness}
    damp = {FLESH: settings.flesh_damping, MUSCLE: settings.muscle_damping,
            HOOF: settings.hoof_damping, JOINT: settings.joint_damping}
    stiffness = np.array([stiff[int(k)] for k in skind], float)
    damping = np.array([damp[int(k)] for k in skind], float)
    lgroup = np.maximum(group[springs[:, 0]], group[springs[:, 1]]) if len(springs) \
        else np.zeros(0, np.int64)
    h = settings.dt / (body_substeps or settings.substeps)
    stiffness = _stable(stiffness, springs, cell_body, bodies, h)
    spring_group = np.where(skind == MUSCLE, lgroup, -1)
    rest = np.linalg.norm(x[springs[:, 1]] - x[springs[:, 0]], axis=1) if len(springs) \
        else np.zeros(0)
    fixed = bone_links if not compound else np.zeros((0, 2), np.int64)
    return Plan(active=active, x0=x, tissue=tissue, bodies=bodies, cell_body=cell_body,
                local=local, springs=springs.reshape(-1, 2), rest=rest, stiffness=stiffness,
                damping=damping, spring_group=spring_group.astype(np.int64),
                fixed=fixed.reshape(-1, 2), bone_pairs=bone_links.reshape(-1, 2),
                radius=radius, radii=radii, hinges=hinges, placement=placement,
                forward=forward, lateral=lateral)
