"""The explicit body description the physical phase starts from (no pybullet here).

A :class:`PhysicalBody` is cells (positions in development length units, one
tissue code each) and links between them. Link kinds follow from the tissues
of the two ends (:meth:`PhysicalBody.link_kind`); muscle cells belong to a
muscle group, and each group contracts on its :class:`MuscleSchedule`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

#: Tissue codes of cells, also used as link kinds.
FLESH, BONE, MUSCLE, JOINT, HOOF = 0, 1, 2, 3, 4
TISSUE_NAMES = ("flesh", "bone", "muscle", "joint", "hoof")


@dataclass(frozen=True)
class MuscleSchedule:
    """When and how much one muscle group contracts.

    Attributes:
        period: seconds per cycle, > 0.
        phase: start of the contraction as a fraction of the period, in [0, 1).
        amplitude: fractional shortening of the rest length while contracted,
            in [0, 0.9] (0.3: a muscle link's rest length becomes 0.7 L0).
        duty: fraction of the period spent contracted, in (0, 1].
    """

    period: float
    phase: float = 0.0
    amplitude: float = 0.3
    duty: float = 0.5

    def __post_init__(self) -> None:
        checks = (("period", self.period > 0, "> 0"),
                  ("phase", 0 <= self.phase < 1, "in [0, 1)"),
                  ("amplitude", 0 <= self.amplitude <= 0.9, "in [0, 0.9]"),
                  ("duty", 0 < self.duty <= 1, "in (0, 1]"))
        for name, ok, want in checks:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
                raise ValueError(f"MuscleSchedule.{name} must be {want}, got {value!r}")

    def activation(self, t: float, ramp: float = 0.1) -> float:
        """Contraction level in [0, 1] at time ``t`` (s).

        The muscle is on from ``phase`` for ``duty`` of the period. Both edges
        are raised-cosine ramps of ``ramp`` of the period (capped so that a
        ramp never exceeds the on or the off time), so the rest length changes
        smoothly and no impulse is applied; the ramps start at the edges.
        """
        if self.duty >= 1.0:
            return 1.0
        u = (t / self.period - self.phase) % 1.0
        w = max(min(ramp, self.duty, 1.0 - self.duty), 1e-9)
        if u < w:  # rising
            return 0.5 * (1.0 - math.cos(math.pi * u / w))
        if u < self.duty:
            return 1.0
        if u < self.duty + w:  # falling
            return 0.5 * (1.0 + math.cos(math.pi * (u - self.duty) / w))
        return 0.0


@dataclass
class PhysicalBody:
    """Cells and links of a creature at birth.

    Attributes:
        positions: (N, 3) float64, development length units (cell spacing ~1).
        links: (E, 2) int64 cell indices, each pair once.
        tissue: (N,) int8 tissue codes (FLESH, BONE, MUSCLE, JOINT, HOOF).
        muscle_group: (N,) int64, -1 for none, else an index into ``schedules``.
        schedules: one :class:`MuscleSchedule` per muscle group.
        module: (N,) int64 part of the body each cell belongs to (the module
            it grew in; default all 0). Skeletal links between two parts are
            the articulations (joints), within a part they are rigid.
        group_names: one name per muscle group (e.g. ``WSF.F``), or none.
    """

    positions: np.ndarray
    links: np.ndarray
    tissue: np.ndarray
    muscle_group: np.ndarray = None  # type: ignore[assignment]  # None: all -1
    schedules: tuple[MuscleSchedule, ...] = field(default_factory=tuple)
    module: np.ndarray = None  # type: ignore[assignment]  # None: all 0
    group_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=np.float64)
        self.links = np.asarray(self.links, dtype=np.int64).reshape(-1, 2) \
            if np.size(self.links) else np.zeros((0, 2), np.int64)
        self.tissue = np.asarray(self.tissue, dtype=np.int8)
        n = len(self.positions)
        self.muscle_group = (np.full(n, -1, np.int64) if self.muscle_group is None
                             else np.asarray(self.muscle_group, dtype=np.int64))
        self.schedules = tuple(self.schedules)
        self.group_names = tuple(self.group_names)
        self.module = (np.zeros(n, np.int64) if self.module is None
                       else np.asarray(self.module, dtype=np.int64))

    @property
    def n(self) -> int:
        """Number of cells N."""
        return len(self.positions)

    def validate(self) -> PhysicalBody:
        """Check shapes, codes and ranges; return ``self``.

        Raises:
            ValueError: naming the field that is wrong and what was expected.
        """
        pos, n = self.positions, len(self.positions)
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise ValueError(f"PhysicalBody.positions must have shape (N, 3), got {pos.shape}")
        if n == 0:
            raise ValueError("PhysicalBody.positions: the body has no cells")
        if not np.all(np.isfinite(pos)):
            raise ValueError("PhysicalBody.positions: contains NaN or infinite values")
        if self.links.ndim != 2 or self.links.shape[1] != 2:
            raise ValueError(f"PhysicalBody.links must have shape (E, 2), got {self.links.shape}")
        if len(self.links) and (self.links.min() < 0 or self.links.max() >= n):
            raise ValueError(f"PhysicalBody.links: cell indices must be in [0, {n}), "
                             f"got [{self.links.min()}, {self.links.max()}]")
        if len(self.links) and np.any(self.links[:, 0] == self.links[:, 1]):
            raise ValueError("PhysicalBody.links: a link joins a cell to itself")
        if self.tissue.shape != (n,):
            raise ValueError(f"PhysicalBody.tissue must have shape ({n},), "
                             f"got {self.tissue.shape}")
        bad = ~np.isin(self.tissue, (FLESH, BONE, MUSCLE, JOINT, HOOF))
        if bad.any():
            codes = ", ".join(f"{i} {t}" for i, t in enumerate(TISSUE_NAMES))
            raise ValueError(f"PhysicalBody.tissue: unknown code {int(self.tissue[bad][0])} "
                             f"(codes: {codes})")
        if self.muscle_group.shape != (n,):
            raise ValueError(f"PhysicalBody.muscle_group must have shape ({n},), "
                             f"got {self.muscle_group.shape}")
        if self.module.shape != (n,):
            raise ValueError(f"PhysicalBody.module must have shape ({n},), "
                             f"got {self.module.shape}")
        k = len(self.schedules)
        g = self.muscle_group
        if np.any((g < -1) | (g >= k)):
            raise ValueError(f"PhysicalBody.muscle_group: groups must be -1 or in [0, {k}) "
                             f"(one per schedule), got {int(g[(g < -1) | (g >= k)][0])}")
        if self.group_names and len(self.group_names) != k:
            raise ValueError(f"PhysicalBody.group_names: {len(self.group_names)} names for "
                             f"{k} muscle groups (one per schedule, or none)")
        for i, s in enumerate(self.schedules):
            if not isinstance(s, MuscleSchedule):
                raise ValueError(f"PhysicalBody.schedules[{i}] must be a MuscleSchedule, "
                                 f"got {type(s).__name__}")
        if np.any((g >= 0) & (self.tissue != MUSCLE)):
            i = int(np.flatnonzero((g >= 0) & (self.tissue != MUSCLE))[0])
            raise ValueError(f"PhysicalBody.muscle_group: cell {i} has group {int(g[i])} "
                             f"but tissue {TISSUE_NAMES[self.tissue[i]]}, not muscle")
        return self

    def link_kind(self) -> np.ndarray:
        """(E,) int8 kind of every link.

        Skeletal cells are bone and joint cells (joint cells: the bone at an
        articulation). A link between two skeletal cells is BONE (rigid)
        within one part (``module``), JOINT (the articulation, an elastic
        hinge) between two parts. MUSCLE if both ends are
        muscle of the same group, or one end is muscle and the other skeletal
        (the muscle's attachment: it pulls on the bone); HOOF if both are
        hoof; FLESH otherwise.
        """
        ea, eb = self.links[:, 0], self.links[:, 1]
        a, b = self.tissue[ea], self.tissue[eb]
        ga, gb = self.muscle_group[ea], self.muscle_group[eb]
        skel_a, skel_b = (a == BONE) | (a == JOINT), (b == BONE) | (b == JOINT)
        kind = np.full(len(self.links), FLESH, np.int8)
        kind[(a == HOOF) & (b == HOOF)] = HOOF
        kind[((a == MUSCLE) & (b == MUSCLE) & (ga == gb)) | ((a == MUSCLE) & skel_b)
             | (skel_a & (b == MUSCLE))] = MUSCLE
        skeletal = skel_a & skel_b
        kind[skeletal] = BONE
        kind[skeletal & (self.module[ea] != self.module[eb])] = JOINT
        return kind

    def link_group(self) -> np.ndarray:
        """(E,) int64 muscle group of every link's muscle end (-1 if none)."""
        return np.maximum(self.muscle_group[self.links[:, 0]],
                          self.muscle_group[self.links[:, 1]])

    def without_bone(self) -> PhysicalBody:
        """A copy in which every bone cell is flesh (the "no bone" control).

        Joint cells stay joints, but with no bone left their links are joint
        only between two joint cells.
        """
        tissue = self.tissue.copy()
        tissue[tissue == BONE] = FLESH
        return replace(self, positions=self.positions.copy(), links=self.links.copy(),
                       tissue=tissue, muscle_group=self.muscle_group.copy(),
                       module=self.module.copy())
