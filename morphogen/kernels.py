"""Hot loops of development, compiled with numba.

Measuring every link (x[j] − x[i] and its length), scattering spring forces
back to cells, pushing cells out of each other's solid core, the Delaunay
tie check, the skin check's largest relative move and the explicit Euler
substep (``morphogen._numba_kernels``), a module's hop-counter step, its
region's links and its contacts (``morphogen._numba_hops``), the limbs'
leading tip (``morphogen._numba_fields``) and the gene network's layer sums
(``morphogen._numba_grn``) are the inner loops of
development. With numba installed they run as compiled loops; they do the
numpy expressions' operations in the same order, without ``fastmath``, so
the results are the numpy path's bit for bit. Where numpy would choose an
order itself (the squares of a vector in ``einsum``, the pairwise ``np.sum``),
the numpy path adds in the order :mod:`morphogen.ordered` fixes, and the loops
add in that order too: nothing depends on numpy's internals (see
``tests/test_neighbors.py``, ``tests/test_gradients.py`` and
``tests/test_limbs.py``). Without numba, or with the environment variable
``MORPHOGEN_NUMBA=0``, the numpy path is used: the same embryos, slower.

numba is loaded by the first graph of :data:`MIN_CELLS` cells, or when a run
that may grow that large and lasts :data:`PRELOAD_STEPS` steps starts
(:func:`worth_loading`); once it is loaded, graphs of any size use the loops
(:data:`LOADED_MIN_CELLS`). Small runs (growing ``genomes/blob.yaml`` for a
few dozen steps) never import it.

Graphs of at least :data:`PARALLEL_MIN_CELLS` cells run the per-link and per-cell
loops on several threads (:mod:`morphogen._numba_parallel`, as many as
:func:`morphogen.threads.count`), with the one-thread loops' bits: the same embryos
on any number of threads.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from morphogen import heap, threads

#: Graphs of at least this many cells use the compiled loops. The results are
#: the same either way; below it, a run too short to repay numba's load (0.5-1 s
#: in a fresh process: the import and its first compilation context) never
#: imports it. The quadruped (443 cells) grows faster with them, load
#: included. A benchmark sets it to compare the two paths.
MIN_CELLS = 256
#: Once the loops are loaded (by a larger graph, a long run, or earlier in a worker's
#: life), graphs of at least this many cells use them too: they are faster than numpy's
#: calls on a few cells as well (``tools/step_cost.py`` at 100 cells). A benchmark sets
#: it to compare the paths.
LOADED_MIN_CELLS = 1

#: Graphs of at least this many cells run the loops on several threads when more than
#: one is asked for. No size measured so far paid: on a 2-core machine shared with other
#: work, 2 threads took 1.4-2.4 times as long per step as 1 at 10^4 and 10^5 cells
#: (``tools/bench_sa.py --threads 1 2``, docs/performance.md), so the threshold lies
#: above them; lower it where that command shows a gain. A test or benchmark sets it to
#: compare the paths; the bits are the same either way.
PARALLEL_MIN_CELLS = 1_000_000

_compiled: Any = None  # None: not tried yet; False: unavailable; else the module
_hops: Any = None  # morphogen._numba_hops, loaded with it
_fields: Any = None  # morphogen._numba_fields, loaded with it
_grn: Any = None  # morphogen._numba_grn, loaded with it
_parallel: Any = None  # None: not loaded yet; else (numba, morphogen._numba_parallel, pool)
_blocks_memo: tuple | None = None  # (links, (N, blocks), spans) of the last forces
#: Seconds spent importing numba and loading (or compiling) the kernels, once.
load_seconds: float | None = None


def disabled_by_env() -> bool:
    """Whether the environment variable ``MORPHOGEN_NUMBA`` turns numba off (0/no/off/false)."""
    return os.environ.get("MORPHOGEN_NUMBA", "").strip().lower() in ("0", "no", "off", "false")


def _load() -> Any:
    global _compiled, _hops, _fields, _grn, load_seconds
    if _compiled is None:
        t0 = time.perf_counter()
        if disabled_by_env():
            _compiled = False
        else:
            threads.prepare_numba()
            try:
                from morphogen import _numba_fields, _numba_grn, _numba_hops, _numba_kernels
            except Exception:  # not installed, or an installation numba refuses
                _compiled = False
            else:
                _compiled, _hops, _fields = _numba_kernels, _numba_hops, _numba_fields
                _grn = _numba_grn
        load_seconds = time.perf_counter() - t0
    return _compiled or None


#: A run that may reach :data:`MIN_CELLS` cells and lasts at least this many steps loads
#: the loops when it starts instead of at MIN_CELLS cells: its steps before that run
#: compiled too (the quadruped's first 150), and the load is paid anyway.
PRELOAD_STEPS = 1000


def worth_loading(max_cells: int, max_steps: int) -> bool:
    """Whether a run of at most ``max_cells`` cells and ``max_steps`` steps should load
    the compiled loops when it starts (see :data:`PRELOAD_STEPS`)."""
    return max_cells >= MIN_CELLS and max_steps >= PRELOAD_STEPS and not disabled_by_env()


def available() -> bool:
    """Whether the compiled loops can be used (numba importable and not disabled)."""
    return _load() is not None


def loaded() -> bool:
    """Whether the compiled loops are loaded already (numba imported by this process)."""
    return bool(_compiled)


def all_finite(values: np.ndarray) -> bool:
    """Whether every entry of the float array ``values`` is finite (``np.isfinite(values)
    .all()``), compiled: one pass that stops at the first NaN or infinity."""
    return bool(_load().all_finite(np.ascontiguousarray(values, dtype=np.float64).reshape(-1)))


def same_words(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two C-contiguous arrays of one byte size, a multiple of 8, hold the same
    bytes, compiled: one pass over their 8-byte words that stops at the first that
    differs (``a.tobytes() == b.tobytes()`` copies both whole first)."""
    return bool(_load().same_words(a.reshape(-1).view(np.uint64), b.reshape(-1).view(np.uint64)))


def fresh_cells(module: np.ndarray, index: int, polarity: np.ndarray) -> np.ndarray | None:
    """(N,) bool: the cells of module ``index`` (``module`` (N,)) with an all-zero row of
    the (N, dim) ``polarity``, compiled; None when there is none."""
    fresh, count = _load().fresh_cells(module, int(index), polarity)
    return fresh if count else None


def enabled(n_cells: int) -> bool:
    """Whether a graph of ``n_cells`` cells uses the compiled loops: at any size once
    they are loaded (they are faster than numpy's calls on a few cells too), else
    from :data:`MIN_CELLS` cells on (which loads them)."""
    if n_cells >= MIN_CELLS or (_compiled and n_cells >= LOADED_MIN_CELLS):
        return exact_available()
    return False


def _threaded(n_cells: int) -> Any:
    """:mod:`morphogen._numba_parallel` with numba's thread count set, for a graph of
    ``n_cells`` cells that runs on several threads; None for the one-thread loops."""
    global _parallel
    if n_cells < PARALLEL_MIN_CELLS or _load() is None:
        return None
    wanted = threads.count()
    if wanted < 2:
        return None
    if _parallel is None:
        import numba

        pool = threads.configure_numba(numba)
        from morphogen import _numba_parallel

        _parallel = (numba, _numba_parallel, pool)
    numba, mod, pool = _parallel
    n = min(wanted, pool)
    if n < 2:
        return None
    numba.set_num_threads(n)
    return mod


def par_threads() -> int:
    """The threads the parallel loops run on (after :func:`_threaded` chose them)."""
    return int(_parallel[0].get_num_threads())


def _block_spans(links: np.ndarray, n_cells: int, n_blocks: int) -> np.ndarray:
    """(blocks, 2) link spans of the blocks of cells (``_numba_parallel.block_spans``),
    kept for the last graph's links (the same array object) until another's come."""
    global _blocks_memo
    memo = _blocks_memo
    if memo is None or memo[0] is not links or memo[1] != (n_cells, n_blocks):
        spans = _parallel[1].block_spans(links, int(n_cells), int(n_blocks))
        memo = _blocks_memo = (links, (n_cells, n_blocks), spans)
    return memo[2]


def _params(value: Any) -> np.ndarray:
    if (type(value) is np.ndarray and value.dtype == np.float64 and value.ndim == 1
            and value.flags.c_contiguous):
        return value  # a link table already as the loops take it
    return np.ascontiguousarray(np.atleast_1d(np.asarray(value, dtype=np.float64)))


def link_vectors(x: np.ndarray, links: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E, dim) link vectors x[j] − x[i] and (E,) lengths, compiled.

    Args:
        x: (N, dim) positions.
        links: (E, 2) int64 pairs.
    """
    if len(links) >= heap.MIN_LINKS:
        heap.keep_freed_memory()
    mod = _threaded(len(x)) or _load()
    return mod.link_vectors(np.ascontiguousarray(x, dtype=np.float64),
                            np.ascontiguousarray(links, dtype=np.int64))


def spring_forces(vec: np.ndarray, r: np.ndarray, links: np.ndarray, n_cells: int, k: Any,
                  r_e: Any, r_0: Any) -> np.ndarray:
    """(N, dim) forces of the springs k (r − r_e) on links with r ≤ r_0, compiled.

    Each link adds f = k (r − r_e) / r · (x_j − x_i) to cell i and −f to cell j.

    Args:
        vec: (E, dim) link vectors. r: (E,) their lengths.
        links: (E, 2) int64 pairs. n_cells: N.
        k, r_e, r_0: floats or (E,) per-link values.
    """
    par = _threaded(int(n_cells))
    if par is not None:
        pairs = np.ascontiguousarray(links, dtype=np.int64)
        spans = _block_spans(pairs, int(n_cells), par_threads())
        return par.spring_forces(np.ascontiguousarray(vec), np.ascontiguousarray(r), pairs,
                                 int(n_cells), _params(k), _params(r_e), _params(r_0), spans)
    mod = _load()
    return mod.spring_forces(np.ascontiguousarray(vec), np.ascontiguousarray(r),
                             np.ascontiguousarray(links, dtype=np.int64), int(n_cells),
                             _params(k), _params(r_e), _params(r_0))


def tie_scan(points: np.ndarray, tets: np.ndarray, neighbours: np.ndarray,
             tolerance: float, rounding: float) -> np.ndarray | None:
    """Compiled :func:`morphogen.delaunay._tie_scan` (same arguments and answer)."""
    mod = _load()
    tied = np.zeros(len(points), dtype=np.bool_)
    uncertain = mod.tie_scan(np.ascontiguousarray(points, dtype=np.float64),
                             np.ascontiguousarray(tets, dtype=np.int64),
                             np.ascontiguousarray(neighbours, dtype=np.int64),
                             float(tolerance), float(rounding), tied)
    return None if uncertain else tied


def exact_available() -> bool:
    """Whether the compiled loops can run here (numba importable and not disabled)."""
    return _load() is not None


def core_projection(x: np.ndarray, links: np.ndarray, rc: np.ndarray, max_sweeps: int,
                    sweeps: int, sweeps_per_pass: int) -> tuple[int, int, np.ndarray, int]:
    """Compiled passes of :func:`plugins.adhesion.project_solid_core`, bit for bit,
    moving ``x`` in place.

    Args:
        x: (N, dim) C-contiguous float64 positions (modified).
        links: (E, 2) int64 pairs. rc: (E,) core radius per link.
        max_sweeps: most sweeps in all. sweeps: sweeps already done.
        sweeps_per_pass: sweeps over one candidate set before re-measuring.

    Returns:
        (0, sweeps done, −, 0) when no link is violated or the sweeps are
        spent; (1, sweeps done, (L,) the pass's candidate links, sweeps left in
        the pass) when a sweep met coincident ends, which need random directions.
    """
    mod = _load()
    # a writable rc always (a read-only one would load a second compiled variant)
    status, done, cand, left = mod.core_projection(
        x, np.ascontiguousarray(links, dtype=np.int64),
        np.require(rc, np.float64, ("C", "W")), int(max_sweeps), int(sweeps),
        int(sweeps_per_pass))
    return int(status), int(done), cand, int(left)


def spring_energy(r: np.ndarray, half_k: Any, r_e: Any, r_0: Any, floor: Any) -> float:
    """Σ half_k ((min(r, r_0) − r_e)² − floor) over the (E,) link lengths ``r``, compiled,
    summed in link order (:func:`morphogen.ordered.sequential_sum`): the numpy path's
    value, bit for bit.

    Args:
        r: (E,) link lengths. half_k, r_e, r_0, floor: floats or (E,) per-link values.
    """
    mod = _load()
    return float(mod.spring_energy(np.ascontiguousarray(r, dtype=np.float64), _params(half_k),
                                   _params(r_e), _params(r_0), _params(floor)))


def relative_max_move(x: np.ndarray, reference: np.ndarray) -> float:
    """Largest |d_i − mean(d)| over the cells, d = x − reference ((N, dim) each, N ≥ 1),
    compiled: :meth:`morphogen.neighbors.LinkGraph.max_displacement`'s value with
    ``relative=True``, bit for bit."""
    mod = _threaded(len(x)) or _load()
    worst = mod.relative_max_move(np.ascontiguousarray(x, dtype=np.float64),
                                  np.ascontiguousarray(reference, dtype=np.float64))
    return float(np.sqrt(worst))


def euler_update(x: np.ndarray, h: float, mobility: np.ndarray, force: np.ndarray) -> np.ndarray:
    """(N, dim) ``x + h * mobility[:, None] * force``, compiled, bit for bit: one
    explicit Euler substep of h (time) with mobilities (N,) and forces (N, dim)."""
    mod = _threaded(len(x)) or _load()
    return mod.euler_update(np.ascontiguousarray(x, dtype=np.float64), float(h),
                            np.ascontiguousarray(mobility, dtype=np.float64),
                            np.ascontiguousarray(force, dtype=np.float64))


def build_region(links: np.ndarray, inside: np.ndarray, touching: np.ndarray | None
                 ) -> tuple[np.ndarray, ...]:
    """A region's CSR links over a graph's (E, 2) sorted ``links``, compiled: the
    cells ``inside`` (N,) bool, the links ``touching`` (E,) bool (None: all).

    Returns:
        cells (n,) int64, indptr (n + 1,) int32, indices (nnz,) int32, degree (n,)
        int64, outside (n,) int64 (links leaving the region) and (n,) int64
        connected-piece labels (numbered by each piece's lowest cell).
    """
    _load()
    return _hops.build_region(np.ascontiguousarray(links, dtype=np.int64),
                              np.ascontiguousarray(inside, dtype=np.bool_),
                              _NONE_KEPT if touching is None else np.ascontiguousarray(
                                  touching, dtype=np.bool_))


_NONE_KEPT = np.zeros(0, dtype=np.bool_)
_NO_BIAS = np.zeros((0, 0))


def hop_rule(hops: int, source_hops: int,
             plan: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
             equator_weight: float, g_max: int | None, reversible: bool) -> tuple:
    """The constants of a module's counter step, as :func:`module_step` and
    :func:`step_columns` take them.

    Args:
        hops: counter hops per step (−1: exact distances). source_hops: hops a
            source may make (0: none). plan: the seek rules' tables ``far, p, q,
            border`` (int64, int64, int64, float64). equator_weight: its penalty.
        g_max: the quorum threshold or None. reversible: the quorum's mode.
    """
    far, p, q, border = plan
    return (int(hops), int(source_hops), far, p, q, border, float(equator_weight),
            -1 if g_max is None else int(g_max), bool(reversible))


def _bias(bias: np.ndarray | None) -> tuple[np.ndarray, bool]:
    return (_NO_BIAS, False) if bias is None else (
        np.ascontiguousarray(bias, dtype=np.float64), True)


def module_step(region: tuple[np.ndarray, ...], g_in: np.ndarray, src_in: np.ndarray,
                stop_in: np.ndarray | None, bias: np.ndarray | None, rule: tuple
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, bool]:
    """One step of a module's hop counters, sources and quorum stop, compiled: the
    values of ``plugins.gradients.counter_step``, bit for bit.

    Args:
        region: the region's ``indptr, indices, component, outside`` (n cells).
        g_in: (n, A) int counters (−1 where unreached). src_in: (n, A) bool sources.
        stop_in: (n,) bool, with a quorum; else None.
        bias: (n, A) float64 added to the seek scores, or None.
        rule: :func:`hop_rule`.

    Returns:
        (n, A) int64 counters, (n, A) bool sources, (n,) stops or None, and whether
        the three equal the inputs.
    """
    _load()
    g, sources, stop_out, fixed = _hops.module_step(
        *region, np.ascontiguousarray(g_in), np.ascontiguousarray(src_in),
        _NONE_KEPT if stop_in is None else np.ascontiguousarray(stop_in), *_bias(bias), *rule)
    return g, sources, None if stop_in is None else stop_out, bool(fixed)


def clear_outside(module: np.ndarray, m: int, g_cols: tuple[np.ndarray, ...],
                  src_cols: tuple[np.ndarray, ...]) -> bool:
    """Counters −1 and source flags False in the (N,) columns (one per axis) for the
    cells not of module ``m``; returns whether some cell is of module ``m``."""
    _load()
    return bool(_hops.clear_outside(module, int(m), g_cols, src_cols))


class FixedPoint:
    """The inputs of a region's last step that changed nothing, for :func:`step_columns`
    (a step is a pure function of its region, rule and inputs: the same inputs again
    change nothing again).

    Args:
        cells: n, the region's cells. axes: A, its axes.
    """

    def __init__(self, cells: int, axes: int) -> None:
        self.counters = np.zeros((cells, axes), dtype=np.int32)
        self.sources = np.zeros((cells, axes), dtype=np.bool_)
        self.stops = np.zeros(cells, dtype=np.bool_)
        self.known = np.zeros(1, dtype=np.bool_)  # whether the arrays hold such inputs


def step_columns(cells: np.ndarray, region: tuple[np.ndarray, ...],
                 g_cols: tuple[np.ndarray, ...], src_cols: tuple[np.ndarray, ...],
                 stopped: np.ndarray | None, bias: np.ndarray | None, rule: tuple,
                 fixed: FixedPoint | None = None) -> bool:
    """:func:`module_step` on the region ``cells`` (n,) of the (N,) columns (int32
    counters and bool source flags, one per axis; bool stops or None without a quorum),
    read and written back in place; returns whether nothing changed.

    With ``fixed`` (kept by the caller for this region and rule, without a bias),
    inputs equal to those of the last step that changed nothing are not stepped again.
    """
    _load()
    if fixed is None or bias is not None:
        fixed = FixedPoint(0, 0)
    return bool(_hops.step_columns(cells, *region, g_cols, src_cols,
                                   _NONE_KEPT if stopped is None else stopped,
                                   *_bias(bias), *rule, fixed.counters, fixed.sources,
                                   fixed.stops, fixed.known))


def contacts(x: np.ndarray, links: np.ndarray, limit2: Any) -> np.ndarray:
    """(E,) bool: links no longer than their limit, |x[j] − x[i]|² <= ``limit2`` (a float
    or (E,) per link), compiled: ``ordered.squared_norms(v) <= limit2`` bit for bit.

    Args:
        x: (N, dim) positions. links: (E, 2) int64 pairs.
    """
    mod = _threaded(len(x))
    if mod is None:
        _load()
        mod = _hops
    return mod.contacts(np.ascontiguousarray(x, dtype=np.float64),
                          np.ascontiguousarray(links, dtype=np.int64), _params(limit2))


def leading_tip(x: np.ndarray, links: np.ndarray, region: np.ndarray, polarity: np.ndarray,
                counter: np.ndarray, width: int, radius: int, piece: np.ndarray,
                ahead_cos: float) -> np.ndarray:
    """(N,) bool: :func:`plugins.meristem.leading_tip`'s cells, compiled, bit for bit

    Args:
        x: (N, dim) positions. links: (E, 2) int64, any links (those inside
        ``region`` (N,) bool are used). polarity: (N, dim). counter: (N,) int.
        width, radius: the tip's. piece: (N,) piece labels. ahead_cos: the cone's cos.
    """
    _load()
    return _fields.leading_tip(np.ascontiguousarray(x, dtype=np.float64),
                               np.ascontiguousarray(links, dtype=np.int64),
                               np.ascontiguousarray(region), np.ascontiguousarray(
                                   polarity, dtype=np.float64),
                               np.ascontiguousarray(counter), int(width), int(radius),
                               np.ascontiguousarray(piece, dtype=np.int64), float(ahead_cos))


def row_logits(x: np.ndarray, w: np.ndarray, theta: np.ndarray, s: float) -> np.ndarray:
    """(n, m) s · (x @ wᵀ − θ) of (n, k) ``x``, (m, k) ``w``, (m,) ``theta``: one gene
    layer's logits, compiled; each entry's products added in column order, as
    ``s * (ordered.row_products(x, w) - theta)`` adds them, bit for bit."""
    _load()
    return _grn.row_logits(np.ascontiguousarray(x, dtype=np.float64),
                           np.ascontiguousarray(w, dtype=np.float64),
                           np.ascontiguousarray(theta, dtype=np.float64), float(s))


def region_pieces(links: np.ndarray, region: np.ndarray, n: int) -> np.ndarray:
    """(N,) connected-piece labels over the links inside ``region`` (N,) bool, compiled:
    ``plugins.meristem.region_pieces``'s labels (scipy's ``connected_components``)."""
    _load()
    return _fields.region_pieces(np.ascontiguousarray(links, dtype=np.int64),
                                 np.ascontiguousarray(region, dtype=np.bool_), int(n))


def link_moments(vec: np.ndarray, links: np.ndarray, values: np.ndarray, cells: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(K, dim, dim) Σ Δx Δxᵀ and (K, dim) Σ Δc Δx over the links of ``cells`` (K,),
    compiled: ``neighbors.link_gradient``'s sparse sums, bit for bit.

    Args:
        vec: (E, dim) link vectors. links: (E, 2) pairs. values: (N,) per-cell values.
    """
    _load()
    return _fields.link_moments(np.ascontiguousarray(vec, dtype=np.float64),
                                np.ascontiguousarray(links, dtype=np.int64),
                                np.ascontiguousarray(values, dtype=np.float64),
                                np.ascontiguousarray(cells, dtype=np.int64))


def segmentation_logits(inputs: np.ndarray, reached: np.ndarray, w: np.ndarray,
                        theta: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
    """(n, m) the segmentation genes' logits s · (x @ wᵀ − θ), x the (n, k) ``inputs``
    where ``reached`` (n, k) and 0 elsewhere, and (n, m) bool: the genes that read an
    unreached axis; compiled, the numpy path's bits (``plugins.grn.evaluate``)."""
    _load()
    return _grn.segmentation_logits(np.ascontiguousarray(inputs, dtype=np.float64),
                                    np.ascontiguousarray(reached, dtype=np.bool_),
                                    np.ascontiguousarray(w, dtype=np.float64),
                                    np.ascontiguousarray(theta, dtype=np.float64), float(s))


def identities(ident: np.ndarray, min_expression: float, codes: np.ndarray, fallback: int
               ) -> tuple[np.ndarray, np.ndarray]:
    """(n,) cell types and (n,) identity gene index (−1: none) of (n, n_I) identity
    levels, compiled: the first most expressed gene where it reaches
    ``min_expression``, else ``fallback`` and −1."""
    _load()
    return _grn.identities(np.ascontiguousarray(ident, dtype=np.float64),
                           float(min_expression),
                           np.ascontiguousarray(codes, dtype=np.int64), int(fallback))


#: Most points whose Delaunay edges are read from the tetrahedra by a compiled loop
#: (:func:`tet_edges`, an (n, n) table: 4 MB at this size) instead of TetGen's own edge
#: output, which costs more than the loop up to here (0.35 ms of 1.9 at 440 points).
TET_EDGES_MAX_POINTS = 2048


def tet_edges(tets: np.ndarray, n: int) -> np.ndarray:
    """(E, 2) int64 sorted edges i < j of the (T, 4) tetrahedra ``tets`` of ``n``
    points, compiled (at most :data:`TET_EDGES_MAX_POINTS`)."""
    mod = _load()
    return mod.tet_edges(np.ascontiguousarray(tets, dtype=np.int64), int(n))
