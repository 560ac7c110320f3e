"""The genome's ``body`` section: bone, muscle, joint and hoof fields, and muscle groups.

Like the division and type fields, each structural field of a module is a
Boolean function of the module's local gradients, evaluated at birth (when
development has stopped) in every cell of the module's region:

- ``bone``: rigid tissue (e.g. a thin S–N path along each limb and a cluster
  in the body);
- ``joint``: the articulations (e.g. the limb–body junction);
- ``muscle``: contractile tissue (e.g. the base section of a limb, g_S ≤ 5);
- ``hoof``: hardened flesh (e.g. the feet).

A field is a list of terms and holds where any term holds; a term holds where
all of its parts hold:

- ``weights`` with ``min``/``max``: min ≤ Σ_a w_a g_a ≤ max over the module's
  counters (a cell not reached by one of them is outside);
- ``path: [a, b]`` with ``width``: g_a + g_b ≤ d_ab + width, where d_ab is the
  hop distance between the two sources in the cell's connected piece of the
  region: the cells on a shortest a–b path (width 0), or near one;
- ``types``: the cell's identity is one of these (names of the module's
  identity genes);
- any letter ``a`` may also be written ``a.tip``: the hop counter from the
  cells with their piece's largest g_a (a limb's far end, signalling like a
  source), so ``path: [S, S.tip]`` is a rod from a limb's base to its end
  and ``{weights: {S.tip: 1}, max: 1}`` its foot, wherever the limb's own
  tip source ended up;
- ``borders``: the cell is linked to a cell of one of these modules (e.g. the
  body cells a limb is attached to).

With ``connected: true`` the bone of each connected piece of the module is
made one piece: every other bone piece is joined to the largest by the cells
of a shortest hop path between them (ossification along the links), so a
skeleton of plate, column and hip sockets is one rigid whole.

Where fields overlap, joint wins over bone, bone over hoof, hoof over muscle.

Link types follow from cell types (see :mod:`morphogen.physics.body`): a
link between two bone cells is bone, between two muscle cells of one muscle
group muscle, and so on; all others are flesh.

Muscle groups and the gait: the muscle cells of each connected piece of a
module (each limb) are split into the *region* the piece grew from and a
*side*. The region is named by the parent module's gradients read across the
piece's border: for each opposite pair of the parent's axes (W/E, N/S, F/B),
the letter whose counter is smaller there (``WSF``: the west-south-front
corner). The side is the half of the piece's muscle facing one source of the
``sides`` pair of the parent's axes (``F`` or ``B``), split through the
piece's own axis at birth. Group ``WSF.F`` is the front half of the muscle of
the leg grown from region WSF. Each group contracts on its own clock (period,
phase, amplitude, duty from the controller section's ``gait``): no central
controller. With ``matched_muscle`` every leg of a module is given the same
number of muscle cells, its own and then the body's flesh at its hip.

The fields are read when the born embryo is compiled to its body
(:func:`morphogen.physics.compile_body`, through this plugin's part of it in
``plugins/body.py``): :func:`born_tissues` gives every cell's tissue ((N,)
int8 codes 0 flesh, 1 bone, 2 muscle, 3 joint, 4 hoof), its muscle group
((N,) int64, −1 outside muscles), the group names and their schedules. The
embryo itself is never changed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
from morphogen.plugins.gradients import axes_of, axis_name
from morphogen.plugins.meristem import region_pieces
from pydantic import Field, RootModel, model_validator
from scipy.sparse.csgraph import connected_components, shortest_path

from morphogen import Behaviour, hookimpl
from morphogen.physics.body import MuscleSchedule
from morphogen.physics.compile import Tissues
from morphogen.physics.controller_settings import Gait
from morphogen.strict import StrictModel

FLESH, BONE, MUSCLE, JOINT, HOOF = 0, 1, 2, 3, 4
#: suffix of a letter naming the counter from its piece's far end (see the docstring)
TIP = ".tip"
TISSUES = ("flesh", "bone", "muscle", "joint", "hoof")
OPPOSITE_PAIRS = (("W", "E"), ("S", "N"), ("F", "B"))


class Term(StrictModel):
    """One term of a structural field: every part given must hold."""

    weights: dict[str, float] = Field(default_factory=dict, description="Gradient letter of "
                                      "this module -> weight of its counter in the sum.")
    min: float | None = Field(default=None, description="Least value of the weighted sum.")
    max: float | None = Field(default=None, description="Largest value of the weighted sum.")
    path: tuple[str, str] | None = Field(default=None, description="Two gradient letters a, "
                                         "b: the cells with g_a + g_b <= d_ab + width.")
    width: int = Field(default=0, ge=0, description="Hops a path term may stray from a "
                       "shortest path.")
    types: list[str] | None = Field(default=None, min_length=1, description="Identity names "
                                    "(this module's identity genes) the cell must have.")
    borders: list[str] | None = Field(default=None, min_length=1, description="Module names: "
                                      "the cell must be linked to a cell of one of them.")

    @model_validator(mode="after")
    def _some_part(self) -> Term:
        if self.weights and self.min is None and self.max is None:
            raise ValueError("weights need a min or a max")
        if not self.weights and (self.min is not None or self.max is not None):
            raise ValueError("min/max bound the weighted sum: give weights")
        if not self.weights and self.path is None and self.types is None \
                and self.borders is None:
            raise ValueError("a term needs weights with min/max, a path, types or borders")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"min {self.min} is above max {self.max}")
        return self

    def letters(self) -> set[str]:
        return set(self.weights) | set(self.path or ())


class MatchedMuscle(StrictModel):
    """Matched leg muscle: every leg of the module gets the same muscle however it grew."""

    cells: int = Field(default=24, ge=1, le=1000, description="Muscle cells given to every "
                       "piece of the module (each leg): its own muscle, then the root "
                       "module's flesh nearest to it, cut in its two sides (two groups of "
                       "one size); a leg whose muscle borders no root cell keeps its own.")
    take: Literal["muscle", "socket", "hip"] = Field(default="hip", description=
        "Where the matched muscle is found: muscle, breadth first from the leg's own muscle "
        "(its cells linked to the root where it has none) through root cells only; socket, "
        "the same from its own muscle and every one of its cells linked to the root, so "
        "that a leg whose muscle lies a joint cell away from the body gets its cells too "
        "(both cut in sides along the sides direction with the leg's own axis projected "
        "out); hip, the root flesh cells nearest (straight-line distance, lowest index on "
        "a tie) to the centre of those same cells, cut in sides along the root's sides "
        "axis itself, so every hip's muscle is placed and split by the body's frame.")


class ModuleBody(StrictModel):
    """Structural fields of a module (evaluated at birth) and how its muscle is grouped."""

    bone: list[Term] = Field(default_factory=list, description="Bone field (rigid tissue).")
    joint: list[Term] = Field(default_factory=list, description="Joint field (articulations).")
    muscle: list[Term] = Field(default_factory=list, description="Muscle field "
                               "(contractile tissue).")
    hoof: list[Term] = Field(default_factory=list, description="Hoof field (hardened flesh).")
    connected: bool = Field(default=False, description="Join the bone pieces of each "
                            "connected piece of the module to its largest by shortest "
                            "paths over the links.")
    sides: tuple[str, str] = Field(default=("F", "B"), description="Pair of the parent "
                                   "module's axes that splits each piece's muscle in two "
                                   "sides.")
    matched_muscle: MatchedMuscle | None = Field(default=None, description="Every leg the "
                                                 "same muscle; absent: the muscle field's "
                                                 "cells only.")


class BodyPlan(RootModel[dict[str, ModuleBody]]):
    """The body section: the structural fields of each module that has them, by name."""

    root: dict[str, ModuleBody] = Field(default_factory=dict)

    def get(self, module: str) -> ModuleBody | None:
        """The fields of ``module``, None when it has none."""
        return self.root.get(module)

    def __bool__(self) -> bool:
        return bool(self.root)


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="body", params=BodyPlan, scope="section", default=True,
                     description="The body compiled at birth: each module's bone, joint, "
                     "muscle and hoof fields from its local gradients, and its muscle "
                     "groups (module name -> fields).")


def _params(genome: Any, module: str) -> ModuleBody | None:
    body = getattr(genome, "body", None)
    return body.get(module) if body is not None else None


@hookimpl
def check_genome(genome) -> list[str] | None:
    problems = []
    body = getattr(genome, "body", None)
    for module in body.root if body is not None else ():
        if module not in genome.module_names:
            problems.append(f"body.{module}: {module!r} is not a module "
                            f"({', '.join(genome.module_names)})")
    for index, module in enumerate(genome.module_names):
        params = _params(genome, module)
        if params is None:
            continue
        where = f"body.{module}"
        letters = [a.source for a in axes_of(genome, module)]
        grn = genome.modules[module].behaviours.grn
        identities = [g.name for g in grn.identity] if grn is not None else []
        for field in ("bone", "joint", "muscle", "hoof"):
            for i, term in enumerate(getattr(params, field)):
                for letter in sorted(term.letters()):
                    if letter.removesuffix(TIP) not in letters:
                        problems.append(f"{where}.{field}.{i}: {letter!r} is not a gradient "
                                        f"of module {module} "
                                        f"({', '.join(letters) or 'it has none'})")
                for name in term.borders or ():
                    if name not in genome.module_names:
                        problems.append(f"{where}.{field}.{i}.borders: {name!r} is not a "
                                        f"module ({', '.join(genome.module_names)})")
                for name in term.types or ():
                    if name not in identities:
                        problems.append(f"{where}.{field}.{i}.types: {name!r} is not an "
                                        f"identity gene of module {module} "
                                        f"({', '.join(identities) or 'it has no GRN'})")
        if params.muscle and index > 0:
            parent = [a.source for a in axes_of(genome, genome.module_names[0])]
            for side in params.sides:
                if side not in parent:
                    problems.append(f"{where}.sides: {side!r} is not a gradient of the root "
                                    f"module ({', '.join(parent) or 'it has none'})")
    return problems or None


def pieces(links: np.ndarray, region: np.ndarray) -> np.ndarray:
    """(N,) label of each cell's connected piece over the links inside ``region``."""
    return region_pieces(links, region, len(region))


def evaluate_field(terms: list[Term], counters: dict[str, np.ndarray], identity: np.ndarray,
                   piece: np.ndarray, borders: dict[str, np.ndarray] | None = None
                   ) -> np.ndarray:
    """(n,) bool: where a structural field holds, over one module's n cells.

    Args:
        terms: the field.
        counters: gradient letter -> (n,) hop counters (−1 where unreached).
        identity: (n,) identity names of the cells ('' where none).
        piece: (n,) connected-piece label of each cell.
        borders: module name -> (n,) bool, the cells linked to a cell of that
            module (needed by ``borders`` terms).
    """
    n = len(identity)
    out = np.zeros(n, dtype=bool)
    for term in terms:
        holds = np.ones(n, dtype=bool)
        if term.weights:
            total = np.zeros(n)
            for letter, weight in term.weights.items():
                g = counters[letter]
                holds &= g >= 0
                total += weight * g
            if term.min is not None:
                holds &= total >= term.min
            if term.max is not None:
                holds &= total <= term.max
        if term.path is not None:
            a, b = counters[term.path[0]], counters[term.path[1]]
            reached = (a >= 0) & (b >= 0)
            through = np.where(reached, a.astype(np.int64) + b, np.iinfo(np.int64).max)
            shortest = np.full(piece.max() + 1 if n else 0, np.iinfo(np.int64).max)
            np.minimum.at(shortest, piece, through)
            holds &= reached & (through <= shortest[piece] + term.width)
        if term.types is not None:
            holds &= np.isin(identity, term.types)
        if term.borders is not None:
            touching = np.zeros(n, dtype=bool)
            for name in term.borders:
                touching |= (borders or {}).get(name, np.zeros(n, dtype=bool))
            holds &= touching
        out |= holds
    return out


def tissues(embryo: Any, genome: Any) -> np.ndarray:
    """(N,) int8 tissue code of every cell of ``embryo``, from the structural fields of
    ``genome``'s modules."""
    tissue = np.zeros(embryo.n_cells, dtype=np.int8)
    names = np.array([t.rpartition(".")[2] if "." in t else "" for t in embryo.type_names])
    for index, module in enumerate(genome.module_names):
        params = _params(genome, module)
        region = embryo.module == index
        if params is None or not region.any():
            continue
        cells = np.flatnonzero(region)
        counters = {a.source: embryo.gradients[axis_name(genome, module, a.source)][cells]
                    for a in axes_of(genome, module)}
        identity = names[embryo.cell_type[cells]]
        full_piece = pieces(embryo.links, region)
        piece = full_piece[cells]
        wanted = {letter for f in (params.muscle, params.hoof, params.bone, params.joint)
                  for term in f for letter in term.letters() if letter.endswith(TIP)}
        for letter in wanted:
            counters[letter] = tip_counter(embryo.links, cells, counters[letter[:-len(TIP)]],
                                           piece)
        borders = _borders(embryo, genome, cells)
        for code, field in ((MUSCLE, params.muscle), (HOOF, params.hoof),
                            (BONE, params.bone), (JOINT, params.joint)):
            if field:
                holds = evaluate_field(field, counters, identity, piece, borders)
                tissue[cells[holds]] = code
                if code == BONE and params.connected:
                    tissue[_connect(embryo.links, region, tissue == BONE)] = BONE
    return tissue


def tip_counter(links: np.ndarray, cells: np.ndarray, counter: np.ndarray,
                piece: np.ndarray) -> np.ndarray:
    """(n,) hops from the cells with their piece's largest ``counter`` (−1: unreached).

    Args:
        links: (E, 2) the embryo's links. cells: (n,) the module's cells.
        counter: (n,) a hop counter over those cells (−1 where unreached).
        piece: (n,) connected-piece label of each cell.
    """
    n = len(cells)
    top = np.full(piece.max() + 1 if n else 0, -1, dtype=np.int64)
    np.maximum.at(top, piece, counter.astype(np.int64))
    far = (counter >= 0) & (counter == top[piece])
    local = np.full(int(links.max()) + 1 if len(links) else 0, -1, dtype=np.int64)
    local[cells] = np.arange(n)
    i, j = local[links[:, 0]], local[links[:, 1]]
    inside = (i >= 0) & (j >= 0)
    adjacency = sp.csr_matrix((np.ones(int(inside.sum())), (i[inside], j[inside])),
                              shape=(n, n))
    if not far.any():
        return np.full(n, -1, dtype=np.int64)
    hops = shortest_path(adjacency, unweighted=True, directed=False,
                         indices=np.flatnonzero(far)).min(axis=0)
    return np.where(np.isfinite(hops), hops, -1).astype(np.int64)


def _borders(embryo: Any, genome: Any, cells: np.ndarray) -> dict[str, np.ndarray]:
    """Module name -> (n,) bool over ``cells``: linked to a cell of that module."""
    i, j = embryo.links[:, 0], embryo.links[:, 1]
    out = {}
    for index, name in enumerate(genome.module_names):
        mine = np.zeros(embryo.n_cells, dtype=bool)
        other = embryo.module == index
        mine[i[other[j]]] = True
        mine[j[other[i]]] = True
        out[name] = mine[cells]
    return out


def _connect(links: np.ndarray, region: np.ndarray, bone: np.ndarray) -> np.ndarray:
    """(N,) bool: ``bone`` inside ``region`` plus the cells that join its pieces.

    In every connected piece of the region, each bone piece (over the links
    between bone cells) other than the largest is joined to the growing
    skeleton by the cells of one shortest hop path (breadth-first, visiting
    neighbours in index order: deterministic).
    """
    i, j = links[:, 0], links[:, 1]
    adjacency = _adjacency(links[region[i] & region[j]], len(region))
    out = bone & region
    region_piece = connected_components(adjacency, directed=False)[1]
    for rp in np.unique(region_piece[out]):
        while True:
            bone_piece = pieces(links, out & (region_piece == rp))
            labels, counts = np.unique(bone_piece[out & (region_piece == rp)],
                                       return_counts=True)
            if len(labels) < 2:
                break
            main = out & (bone_piece == labels[np.argmax(counts)])
            path = _nearest_path(adjacency, main, out & ~main)
            if path is None:
                break
            out[path] = True
    return out


def _adjacency(links: np.ndarray, n: int) -> sp.csr_matrix:
    """(n, n) symmetric adjacency of the (E, 2) ``links``, each row's neighbours in
    index order (breadth-first searches over it are deterministic)."""
    i, j = links[:, 0], links[:, 1]
    adjacency = sp.csr_matrix((np.ones(2 * len(i)), (np.r_[i, j], np.r_[j, i])), shape=(n, n))
    adjacency.sort_indices()
    return adjacency


def _nearest_path(adjacency: sp.csr_matrix, sources: np.ndarray,
                  targets: np.ndarray) -> list[int] | None:
    """Cells of a shortest hop path from any source cell to the nearest target."""
    parent = np.full(adjacency.shape[0], -2, dtype=np.int64)
    frontier = list(np.flatnonzero(sources))
    parent[frontier] = -1
    ptr, ind = adjacency.indptr, adjacency.indices
    while frontier:
        following = []
        for c in frontier:
            for d in ind[ptr[c]:ptr[c + 1]]:
                if parent[d] != -2:
                    continue
                parent[d] = c
                if targets[d]:
                    path, k = [], int(c)
                    while parent[k] != -1:
                        path.append(k)
                        k = int(parent[k])
                    return path
                following.append(d)
        frontier = following
    return None


def muscle_groups(embryo: Any, genome: Any, tissue: np.ndarray
                  ) -> tuple[np.ndarray, list[str]]:
    """Muscle group of every muscle cell and the group names (``genome``'s sides).

    Returns:
        (N,) int64 group index (−1 outside muscles) and the names
        (``REGION.SIDE``, in order of first appearance over the modules and
        pieces); :func:`gait_schedules` gives their schedules.
    """
    root = genome.module_names[0]
    group = np.full(embryo.n_cells, -1, dtype=np.int64)
    names: list[str] = []
    root_letters = [a.source for a in axes_of(genome, root)]
    source_of = {a: np.flatnonzero(embryo.columns.get(f"source:{a}", np.zeros(0, bool)))
                 for a in root_letters}
    i, j = embryo.links[:, 0], embryo.links[:, 1]
    for index, module in enumerate(genome.module_names):
        params = _params(genome, module)
        region = embryo.module == index
        if params is None or not region.any():
            continue
        piece = pieces(embryo.links, region)
        for label in np.unique(piece[region]):
            members = region & (piece == label)
            muscle = members & (tissue == MUSCLE)
            if not muscle.any():
                continue
            region_name = _region_name(embryo, members, i, j, root_letters) if index else root
            side = _sides(embryo, members, muscle, params.sides, source_of)
            for s in params.sides:
                chosen = np.flatnonzero(muscle & (side == s))
                if not len(chosen):
                    continue
                name = f"{region_name}.{s}"
                if name in names:  # a second piece from the same region shares the group
                    group[chosen] = names.index(name)
                    continue
                group[chosen] = len(names)
                names.append(name)
    return group, names


def _group_module(module: np.ndarray, group: np.ndarray, g: int) -> int:
    """The module muscle group ``g`` was made in: the lowest limb module among its
    cells, else the root (0).

    Args:
        module: (N,) module index per cell. group: (N,) muscle group per cell.
    """
    modules = np.unique(module[group == g])
    return int(modules[modules > 0].min()) if (modules > 0).any() else 0


def gait_schedules(genome: Any, names: Sequence[str]) -> list[dict[str, float]]:
    """The schedules the gait of ``genome``'s controller section gives the muscle groups
    ``names`` (an embryo grown under another genome can be given this one's: development
    never reads the gait).

    Returns:
        One dict (period, phase, amplitude, duty) per name, in order.
    """
    controller = getattr(genome, "controller", None)
    gait = controller.gait if controller is not None else Gait()
    return [gait.schedule(name) for name in names]


def _region_name(embryo: Any, members: np.ndarray, i: np.ndarray, j: np.ndarray,
                 letters: list[str]) -> str:
    """The root-module region a piece borders, e.g. ``WSF``, from the root's counters."""
    root_cells = embryo.module == 0
    across = np.concatenate([j[members[i] & root_cells[j]], i[members[j] & root_cells[i]]])
    if not len(across):
        return "detached"
    name = ""
    for low, high in OPPOSITE_PAIRS:
        if low in letters and high in letters:
            g_low = embryo.gradients[low][across].astype(float)
            g_high = embryo.gradients[high][across].astype(float)
            name += low if g_low.mean() <= g_high.mean() else high
    return name or "root"


def _sides(embryo: Any, members: np.ndarray, muscle: np.ndarray, sides: tuple[str, str],
           source_of: dict[str, np.ndarray]) -> np.ndarray:
    """(N,) side letter of each muscle cell of one piece ('' elsewhere).

    The muscle is cut by the plane through the piece's principal axis whose
    normal is the root module's ``sides[0]`` → ``sides[1]`` direction with
    the axis projected out.
    """
    side = np.full(embryo.n_cells, "", dtype=object)
    first, second = (source_of.get(s, np.zeros(0, np.int64)) for s in sides)
    x = embryo.positions
    cells = np.flatnonzero(members)
    centre = x[cells].mean(axis=0)
    if len(cells) > 1:
        axis = np.linalg.svd(x[cells] - centre, full_matrices=False)[2][0]
    else:
        axis = np.zeros(embryo.dim)
    if not len(first) or not len(second):
        normal = np.zeros(embryo.dim)
    else:
        normal = x[first[0]] - x[second[0]]
        normal -= (normal @ axis) * axis
    chosen = np.flatnonzero(muscle)
    toward_first = (x[chosen] - x[chosen].mean(axis=0)) @ normal >= 0
    side[chosen] = np.where(toward_first, sides[0], sides[1])
    return side


def _side_direction(embryo: Any, sides: Sequence[str]) -> np.ndarray:
    """(D,) from the root's source of ``sides[1]`` to its source of ``sides[0]``
    (zeros without those sources)."""
    ends = [np.flatnonzero(embryo.columns.get(f"source:{a}", np.zeros(0, bool)))
            for a in sides]
    return (embryo.positions[ends[0][0]] - embryo.positions[ends[1][0]]
            if all(len(e) for e in ends) else np.zeros(embryo.dim))


def _nearest(x: np.ndarray, free: np.ndarray, centre: np.ndarray, count: int) -> list[int]:
    """The ``count`` cells of ``free`` (N,) bool nearest ``centre`` (D,) among the (N, D)
    positions ``x``, nearest first, lowest index on a tie."""
    pool = np.flatnonzero(free)
    distance = np.linalg.norm(x[pool] - centre, axis=1)
    return pool[np.lexsort((pool, distance))][:max(count, 0)].tolist()


def _nearest_by_hops(ptr: np.ndarray, ind: np.ndarray, root: np.ndarray, free: np.ndarray,
                     start: np.ndarray, count: int) -> list[int]:
    """Up to ``count`` cells of ``free`` (N,) bool found breadth first from the cells
    ``start`` (indices) over links into ``root`` (N,) bool cells (CSR ``ptr``, ``ind``),
    nearest layer first, lowest index first within a layer."""
    seen = np.zeros(len(root), dtype=bool)
    seen[start] = True
    frontier: list[int] = start.tolist()
    found: list[int] = []
    while len(found) < count and frontier:
        following: list[int] = []
        for c in frontier:
            for d in ind[ptr[c]:ptr[c + 1]]:
                if seen[d] or not root[d]:
                    continue
                seen[d] = True
                following.append(int(d))
        following.sort()
        found += [d for d in following if free[d]][:count - len(found)]
        frontier = following
    return found


def _without_axis(direction: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(D,) ``direction`` with the principal axis of the (k, D) ``points`` projected
    out (unchanged for fewer than two points)."""
    if len(points) < 2:
        return direction
    axis = np.linalg.svd(points - points.mean(axis=0), full_matrices=False)[2][0]
    return direction - (direction @ axis) * axis


def matched_muscle(embryo: Any, genome: Any, tissue: np.ndarray, group: np.ndarray,
                   names: list[str]) -> tuple[np.ndarray, np.ndarray, list[str], list[int]]:
    """Every leg of a module with ``matched_muscle`` gets its ``cells`` muscle cells in
    two groups of one size (see :class:`MatchedMuscle`).

    Returns:
        The (N,) tissue and (N,) group (new arrays), the group names (legs without
        ``matched_muscle`` keep theirs; empty groups dropped) and the module index
        each group was made in.
    """
    root = genome.module_names[0]
    tissue, group = tissue.copy(), group.copy()
    made_in = [_group_module(embryo.module, group, g) for g in range(len(names))]
    names = list(names)
    root_cells = embryo.module == 0
    i, j = embryo.links[:, 0], embryo.links[:, 1]
    n = embryo.n_cells
    adjacency = _adjacency(embryo.links, n)
    ptr, ind = adjacency.indptr, adjacency.indices
    linked_to_root = np.bincount(np.r_[i[root_cells[j]], j[root_cells[i]]], minlength=n) > 0
    root_letters = [a.source for a in axes_of(genome, root)]
    x = embryo.positions
    for index, module in enumerate(genome.module_names):
        params = _params(genome, module)
        region = embryo.module == index
        if not index or params is None or params.matched_muscle is None or not region.any():
            continue
        take, cells = params.matched_muscle.take, params.matched_muscle.cells
        sides_direction = _side_direction(embryo, params.sides)
        piece = pieces(embryo.links, region)
        for label in np.unique(piece[region]):
            members = region & (piece == label)
            own = members & (tissue == MUSCLE)
            socket = members & linked_to_root
            start = np.flatnonzero(own | socket if take in ("socket", "hip")
                                   else own if own.any() else socket)
            if not len(start):   # a piece with no muscle and no cell at the body
                continue
            need = cells - int(own.sum())
            free = root_cells & (tissue == FLESH)
            found = (_nearest(x, free, x[start].mean(axis=0), need)
                     if take == "hip"
                     else _nearest_by_hops(ptr, ind, root_cells, free, start, need))
            chosen = np.flatnonzero(own).tolist() + found
            picked = np.array(sorted(chosen), dtype=np.int64)
            if not len(picked):
                continue
            tissue[picked] = MUSCLE
            normal = (sides_direction if take == "hip"
                      else _without_axis(sides_direction, x[np.flatnonzero(members)]))
            ahead = (x[picked] - x[picked].mean(axis=0)) @ normal
            order = picked[np.lexsort((picked, -ahead))]
            region_name = _region_name(embryo, members, i, j, root_letters)
            for s, part in zip(params.sides, (order[:(len(order) + 1) // 2],
                                              order[(len(order) + 1) // 2:]), strict=True):
                if not len(part):
                    continue
                name = f"{region_name}.{s}"
                if name not in names:
                    names.append(name)
                    made_in.append(index)
                g = names.index(name)
                group[part] = g
                made_in[g] = index
    if not names:  # no leg has grown muscle yet (development stopped early)
        return tissue, group, names, made_in
    used = np.zeros(len(names), dtype=bool)
    used[group[group >= 0]] = True
    new_index = np.cumsum(used) - 1
    group = np.where(group >= 0, new_index[np.maximum(group, 0)], -1)
    keep = np.flatnonzero(used)
    return tissue, group, [names[k] for k in keep], [made_in[k] for k in keep]


def enabled(genome: Any) -> bool:
    """Whether any module of ``genome`` has structural fields."""
    return any(_params(genome, m) is not None for m in genome.module_names)


def born_tissues(embryo: Any, genome: Any) -> Tissues | None:
    """The tissues, muscle groups and gait schedules of a born ``embryo`` under
    ``genome``'s structural fields (None when no module has them); the embryo is
    only read. ``report`` holds the tissue counts, the group names, the module
    each group was made in (``group_modules``, with matched muscle) and the
    schedules (``summary.json``'s ``structure`` block)."""
    if not enabled(genome):
        return None
    tissue = tissues(embryo, genome)
    group, names = muscle_groups(embryo, genome, tissue)
    recorded: dict[str, Any] = {}
    if any(p is not None and p.matched_muscle is not None
           for p in (_params(genome, m) for m in genome.module_names)):
        tissue, group, names, made_in = matched_muscle(embryo, genome, tissue, group, names)
        recorded["group_modules"] = made_in
    schedules = gait_schedules(genome, names)
    report = {
        "tissues": {name: int((tissue == code).sum()) for code, name in enumerate(TISSUES)},
        "muscle_groups": names,
        **recorded,
        "schedules": schedules,
    }
    return Tissues(tissue=tissue, muscle_group=group, group_names=tuple(names),
                   schedules=tuple(MuscleSchedule(**s) for s in schedules), report=report)
