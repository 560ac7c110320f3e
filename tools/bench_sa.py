"""Benchmark of the self-assembly core: neighbour upkeep, mechanics, and growing a blob.

What it measures
----------------
1. **Fixed-size scenes** (10^3, 10^4, 10^5 cells by default). Cells sit on a cubic
   lattice of spacing r_e = 1 inside a ball, each coordinate jittered by a normal
   deviate (``--jitter``, default 0.1), so the packing is near mechanical rest but
   still relaxes. The genome is ``genomes/blob.yaml`` with ``p = 0``,
   ``max_cells = N``, ``settle_speed = null`` and ``development.start.positions`` set:
   nothing divides, the cell count stays N. K steps run through the real
   :class:`morphogen.Simulation` (``start()`` then ``run(steps=K, progress=...)``),
   and the per-stage timers ``Simulation.timings`` give, per step:

   * ``neighbours_ms_per_step``: link upkeep amortised over the run: the skin test
     every step plus the full Delaunay rebuilds it triggers (``rebuilds``), not
     counting the first build of ``start()``;
   * ``mechanics_ms_per_step``: force evaluation, integration and the solid-core
     projection (``constrain_positions``);
   * ``total_ms_per_step``: wall time per step (every stage, division planning with
     p = 0 included), and ``cpu_ms_per_step``: the process's CPU time per step (less
     sensitive than wall time to other load on a shared machine);
   * ``delaunay_build_ms``: the first full build (``start()``), and apart from the
     run, its parts: ``qhull_ms`` (``scipy.spatial.Delaunay`` alone), ``edges_ms``
     (``delaunay_edges``: Qhull plus edge extraction), ``linkgraph_ms`` (``LinkGraph``
     construction) and ``sparse_ms`` (its sparse incidence matrices, built on first
     use: by the numpy path only), best of a few tries;
   * ``compiled``: whether the scene ran the numba kernels (``morphogen.kernels``, from
     ``kernels.MIN_CELLS`` cells on), and ``mechanics_numpy_ms`` /
     ``mechanics_compiled_ms``: mechanics per step of the same scene with the numpy
     path and with the compiled one, alternated within this run (``--path-steps``
     steps each, twice, without neighbour rebuilds; best of the two).

   ``rebuild_ms_mean`` and ``check_ms_mean`` split the neighbour time into steps
   that rebuilt and steps that only ran the skin test.

2. **Kernel start-up** (``kernels`` in the JSON): in fresh subprocesses, the seconds
   to import numba and compile the kernels with an empty cache (``compile_s``, once
   per installation) and to load them from the cache (``warm_load_s``, once per run
   that uses them).

3. **Growing the blob**: ``morphogen.develop("genomes/blob.yaml", seed=s)`` from one
   cell until it stops (600 cells, settled), for several seeds; min and median
   seconds (and CPU seconds), and the cells and steps reached.

How to run
----------
From the repository root, with the project's virtualenv::

    .venv/bin/python tools/bench_sa.py --out out/bench     # full: 1e3, 1e4, 1e5 (~1-2 min)
    .venv/bin/python tools/bench_sa.py --quick             # 1e3 and 1e4 only (< 30 s)
    .venv/bin/python tools/bench_sa.py --sizes 2000 50000 --steps 100
    .venv/bin/python tools/bench_sa.py --profile 10        # + cProfile, 10 steps, largest N
    .venv/bin/python tools/bench_sa.py --skin 0.4          # rebuild threshold other than 0.2
    MORPHOGEN_NUMBA=0 .venv/bin/python tools/bench_sa.py   # numpy path at every size

Results go to ``DIR/bench_sa.json`` (``{"machine": {...}, "rows": [...]}``; one row per
scene plus one ``blob`` row) and a markdown table on stdout; progress goes to stderr.
Timings are wall-clock on whatever machine runs it; compare numbers from one machine
only, and rerun on a noisy one.
"""

from __future__ import annotations

import argparse
import cProfile
import functools
import io
import json
import math
import os
import platform
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy
import yaml
from scipy.spatial import Delaunay

import morphogen
from morphogen import Simulation, kernels, threads
from morphogen.neighbors import LinkGraph, build_graph, delaunay_edges

ROOT = Path(__file__).resolve().parents[1]
BLOB = ROOT / "genomes" / "blob.yaml"
DEFAULT_SIZES = (1_000, 10_000, 100_000)
QHULL_OPTIONS = "Qbb Qc Qz Q12"  # the options delaunay_edges tries first


def log(message: str) -> None:
    """One progress line on stderr."""
    print(f"[bench_sa {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def default_steps(n_cells: int, quick: bool) -> int:
    """K for N cells: 1000 at 10^3, ~316 at 10^4, 100 at 10^5 (a quarter with --quick)."""
    k = 1000.0 / math.sqrt(max(n_cells, 1) / 1000.0)
    if quick:
        k /= 4
    return int(min(max(round(k), 20), 2000))


# --- scene ----------------------------------------------------------------------------

def lattice_ball(n_cells: int, spacing: float = 1.0, jitter: float = 0.1,
                 seed: int = 0) -> np.ndarray:
    """(n_cells, 3) points of a jittered cubic lattice, the n_cells nearest the centre.

    Args:
        n_cells: how many points.
        spacing: lattice spacing (set to r_e so nearest-neighbour springs are at rest).
        jitter: standard deviation of the normal jitter per coordinate, in units of
            ``spacing``; it also breaks the lattice's Delaunay degeneracy.
        seed: seed of the jitter.
    """
    rng = np.random.default_rng(seed)
    radius = (3.0 * n_cells / (4.0 * math.pi)) ** (1.0 / 3.0) + 2.0
    m = math.ceil(radius)
    axis = np.arange(-m, m + 1, dtype=np.float64)
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    grid += rng.normal(0.0, jitter, grid.shape)
    order = np.argsort(np.einsum("ij,ij->i", grid, grid), kind="stable")
    return np.ascontiguousarray(grid[order[:n_cells]] * spacing)


def fcc_ball(n_cells: int, spacing: float = 1.0, jitter: float = 0.05,
             seed: int = 0) -> np.ndarray:
    """(n_cells, 3) points of a jittered face-centred cubic packing inside a ball.

    Each point has 12 neighbours at ``spacing`` (= r_e), the packing a settled
    swarm approaches, so this scene measures the steady state of a tissue at
    rest; the cubic lattice keeps rearranging and measures a relaxation.

    Args:
        n_cells: how many points (the nearest the centre).
        spacing: nearest-neighbour distance.
        jitter: standard deviation of the normal jitter per coordinate, in units
            of ``spacing``.
        seed: seed of the jitter.
    """
    a = spacing * math.sqrt(2.0)
    m = math.ceil((4.0 * n_cells) ** (1.0 / 3.0) / 2.0) + 2
    axis = np.arange(-m, m, dtype=np.float64)
    cells = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    points = (cells[:, None, :] + basis[None]).reshape(-1, 3) * a
    order = np.argsort(np.einsum("ij,ij->i", points, points), kind="stable")
    points = points[order[:n_cells]]
    rng = np.random.default_rng(seed)
    return np.ascontiguousarray(points + rng.normal(0.0, jitter * spacing, points.shape))


LATTICES = {"cubic": lattice_ball, "fcc": fcc_ball}
SCENE_NAMES = {"cubic": "lattice_ball", "fcc": "fcc_ball"}
SCENE_LABELS = {"lattice_ball": "cubic, relaxing", "fcc_ball": "fcc, at rest"}


def scene_genome(positions: np.ndarray, steps: int,
                 skin: float | None = None) -> dict[str, Any]:
    """blob.yaml with no division, N = len(positions) cells given, no settle stop.

    ``skin`` overrides ``development.numerics.skin`` (None: keep blob.yaml's).
    """
    genome = yaml.safe_load(BLOB.read_text(encoding="utf-8"))
    if skin is not None:
        genome["development"].setdefault("numerics", {})["skin"] = skin
    genome["name"] = f"bench-sa-{len(positions)}"
    for module in genome["development"]["modules"].values():
        module["sa"]["p"] = 0.0
    genome["development"].setdefault("limits", {}).update(
        max_cells=len(positions), max_steps=steps, settle_speed=None)
    genome["development"]["start"] = {"positions": positions.tolist()}
    return genome


# --- fixed-size scenes ----------------------------------------------------------------

def _best_ms(fn: Any, tries: int) -> tuple[float, Any]:
    best, out = math.inf, None
    for _ in range(tries):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best * 1e3, out


def build_breakdown(positions: np.ndarray, cutoff: float, tries: int) -> dict[str, float]:
    """Qhull alone, Delaunay edges (Qhull + extraction), and LinkGraph construction (ms)."""
    qhull_ms, _ = _best_ms(lambda: Delaunay(positions, qhull_options=QHULL_OPTIONS), tries)
    edges_ms, _ = _best_ms(lambda: delaunay_edges(positions), tries)
    module = np.zeros(len(positions), dtype=np.int16)
    graph = build_graph(positions, cutoff, module, 0)
    linkgraph_ms, _ = _best_ms(lambda: LinkGraph(links=graph.links, n_cells=len(positions),
                                                 reference=positions), max(tries, 3))

    def sparse() -> Any:
        g = LinkGraph(links=graph.links, n_cells=len(positions), reference=positions)
        return g.gather, g.scatter

    sparse_ms, _ = _best_ms(sparse, max(tries, 3))
    return {"qhull_ms": qhull_ms, "edges_ms": edges_ms, "linkgraph_ms": linkgraph_ms,
            "sparse_ms": sparse_ms}


def mechanics_paths(positions: np.ndarray, steps: int, seed: int) -> dict[str, float]:
    """Mechanics ms per step with the numpy and the compiled path, alternated, best of two.

    The skin is set huge so that no rebuild happens; both paths start from the same
    state and run the same ``steps`` steps.
    """
    saved = kernels.MIN_CELLS, kernels.LOADED_MIN_CELLS
    best = {"numpy": math.inf, "compiled": math.inf}
    try:
        for _ in range(2):
            for path in best:
                kernels.MIN_CELLS = kernels.LOADED_MIN_CELLS = (0 if path == "compiled"
                                                                else 2**62)
                sim = Simulation(scene_genome(positions, steps + 1, skin=1e9), seed=seed)
                sim.start()
                marks: list[tuple[float, float]] = []
                sim.run(steps=steps + 1, progress=functools.partial(_mark, marks))
                # the first step apart (compiles on a cold cache); a second run() would
                # not step (the first one's stop reason holds)
                best[path] = min(best[path], (marks[-1][1] - marks[0][1]) / steps * 1e3)
    finally:
        kernels.MIN_CELLS, kernels.LOADED_MIN_CELLS = saved
    return {"mechanics_numpy_ms": best["numpy"], "mechanics_compiled_ms": best["compiled"]}


def _mark(marks: list[tuple[float, float]], sim: Simulation) -> None:
    """Append the wall clock and the mechanics stage's seconds after a step."""
    marks.append((time.perf_counter(), sim.timings["mechanics"]))


def thread_timings(positions: np.ndarray, steps: int, seed: int,
                   counts: Sequence[int], repeats: int = 3) -> dict[str, Any]:
    """ms per step (wall and mechanics) of the scene on each thread count, alternated,
    best of ``repeats``; and whether every count grew the same positions, bit for bit.

    ``kernels.PARALLEL_MIN_CELLS`` is 0 meanwhile, so that every size runs the
    parallel loops when a count is above 1 (the cost of waking threads included).
    """
    saved = kernels.PARALLEL_MIN_CELLS
    best: dict[int, dict[str, float]] = {}
    finals: dict[int, bytes] = {}
    try:
        kernels.PARALLEL_MIN_CELLS = 0
        for _ in range(repeats):
            for n in counts:
                threads.set_count(n)
                sim = Simulation(scene_genome(positions, steps + 1), seed=seed)
                sim.start()
                marks: list[tuple[float, float]] = []  # (wall, mechanics s) after each step
                sim.run(steps=steps + 1, progress=functools.partial(_mark, marks))
                # the first step apart (it compiles on a cold cache)
                wall = (marks[-1][0] - marks[0][0]) / steps * 1e3
                mech = (marks[-1][1] - marks[0][1]) / steps * 1e3
                row = best.setdefault(n, {"total_ms": math.inf, "mechanics_ms": math.inf})
                row["total_ms"] = min(row["total_ms"], wall)
                row["mechanics_ms"] = min(row["mechanics_ms"], mech)
                finals.setdefault(n, sim.state.positions.tobytes())
    finally:
        kernels.PARALLEL_MIN_CELLS = saved
        threads.set_count(None)
    return {"thread_steps": steps, "threads_ms": {str(n): best[n] for n in counts},
            "threads_same_bits": len(set(finals.values())) == 1,
            "threads_load": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
            "threading_layer": _threading_layer()}


def _threading_layer() -> str | None:
    """numba's threading layer once a parallel loop ran (None before, or without numba)."""
    try:
        import numba

        return str(numba.threading_layer())
    except (ImportError, ValueError):  # not installed, or no parallel loop ran yet
        return None


KERNEL_PROBE = """
import time
t0 = time.perf_counter()
import numpy as np
from morphogen import kernels
x = np.random.default_rng(0).uniform(0, 3, (50, 3))
links = np.array([[0, 1], [1, 2], [2, 3]], dtype=np.int64)
vec, r = kernels.link_vectors(x, links)
vec.flags.writeable = False
r.flags.writeable = False
kernels.spring_forces(vec, r, links, 50, 1.0, 1.0, 1.15)
print(time.perf_counter() - t0)
"""


def kernel_startup() -> dict[str, Any]:
    """Seconds to import numba and get the kernels: cold cache (compile), then warm."""
    if not kernels.available():
        return {"numba": None}
    import numba

    out: dict[str, Any] = {"numba": numba.__version__, "min_cells": kernels.MIN_CELLS}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for name in ("compile_s", "warm_load_s"):
            result = subprocess.run([sys.executable, "-c", KERNEL_PROBE], env=env, cwd=ROOT,
                                    capture_output=True, text=True, check=True)
            out[name] = float(result.stdout.strip().splitlines()[-1])
    return out


def bench_scene(n_cells: int, steps: int, jitter: float, seed: int,
                breakdown_tries: int, skin: float | None = None,
                path_steps: int = 10, lattice: str = "cubic",
                thread_counts: Sequence[int] = (), thread_steps: int = 10) -> dict[str, Any]:
    """Run ``steps`` steps of the no-division lattice scene of ``n_cells`` cells."""
    t_setup = time.perf_counter()
    positions = LATTICES[lattice](n_cells, jitter=jitter, seed=seed)
    genome = scene_genome(positions, steps, skin)
    sim = Simulation(genome, seed=seed)
    setup_s = time.perf_counter() - t_setup

    sim.start()
    start_build_ms = sim.timings["neighbours"] * 1e3
    assert sim.graph is not None
    first_links = sim.graph.n_links
    base = dict(sim.timings)

    graph_now = sim.graph
    rebuild_steps: list[int] = []
    rebuild_ms: list[float] = []
    check_ms: list[float] = []
    last_nb = sim.timings["neighbours"]
    every = max(steps // 5, 1)
    t_prev = time.perf_counter()
    t_run = t_prev
    step_wall: list[float] = []

    def on_step(s: Simulation) -> None:
        nonlocal graph_now, last_nb, t_prev
        now = time.perf_counter()
        step_wall.append(now - t_prev)
        nb = s.timings["neighbours"]
        if s.graph is not graph_now:
            graph_now = s.graph
            rebuild_steps.append(s.step - 1)
            rebuild_ms.append((nb - last_nb) * 1e3)
        else:
            check_ms.append((nb - last_nb) * 1e3)
        last_nb = nb
        if s.step % every == 0 or s.step == steps:
            log(f"  n={n_cells}: step {s.step}/{steps}, {len(rebuild_steps)} rebuilds, "
                f"{(now - t_run) / s.step * 1e3:.1f} ms/step so far")
        t_prev = time.perf_counter()

    cpu0 = time.process_time()
    sim.run(steps=steps, progress=on_step)
    cpu = time.process_time() - cpu0
    wall = sum(step_wall)
    done = len(step_wall)
    if done != steps:
        log(f"  n={n_cells}: stopped after {done} steps ({sim.stop_reason})")
    spent = {k: sim.timings[k] - base.get(k, 0.0) for k in sim.timings}
    n_links = sim.graph.n_links if sim.graph is not None else 0
    per = 1e3 / max(done, 1)

    log(f"  n={n_cells}: timing the Delaunay build apart ({breakdown_tries} tries)")
    parts = build_breakdown(positions, float(sim.genome.development.modules["body"].sa.d),
                            breakdown_tries)
    compiled = bool(getattr(sim.graph, "compiled", False))
    paths: dict[str, float | None] = {"mechanics_numpy_ms": None, "mechanics_compiled_ms": None}
    if path_steps > 0 and kernels.available() and n_cells >= kernels.MIN_CELLS:
        log(f"  n={n_cells}: mechanics with the numpy and the compiled path "
            f"({path_steps} steps each, twice)")
        paths = mechanics_paths(positions, path_steps, seed)
    if thread_counts:
        log(f"  n={n_cells}: {thread_steps} steps on {', '.join(map(str, thread_counts))} "
            "threads, alternated, three times")
        paths.update(thread_timings(positions, thread_steps, seed, thread_counts))
    return {
        "scene": SCENE_NAMES[lattice],
        "n_cells": int(sim.state.n),
        "steps": done,
        "jitter": jitter,
        "skin": float(sim.genome.development.numerics.skin),
        "seed": seed,
        "links_start": int(first_links),
        "links_end": int(n_links),
        "links_per_cell": n_links / max(sim.state.n, 1),
        "delaunay_build_ms": start_build_ms,
        **parts,
        "compiled": compiled,
        **paths,
        "rebuilds": len(rebuild_steps),
        "rebuild_steps": rebuild_steps,
        "rebuild_ms_mean": statistics.fmean(rebuild_ms) if rebuild_ms else None,
        "check_ms_mean": statistics.fmean(check_ms) if check_ms else None,
        "neighbours_ms_per_step": spent["neighbours"] * per,
        "mechanics_ms_per_step": spent["mechanics"] * per,
        "other_ms_per_step": sum(v for k, v in spent.items()
                                 if k not in ("neighbours", "mechanics")) * per,
        "total_ms_per_step": wall * per,
        "cpu_ms_per_step": cpu * per,
        "step_ms_median": statistics.median(step_wall) * 1e3 if step_wall else None,
        "stage_seconds": spent,
        "setup_s": setup_s,
        "last_speed": sim.last_speed,
    }


# --- growing the blob -----------------------------------------------------------------

def bench_blob(repeats: int) -> dict[str, Any]:
    """Grow genomes/blob.yaml from one cell with seeds 0..repeats-1."""
    seconds: list[float] = []
    cells: list[int] = []
    steps: list[int] = []
    reasons: list[str] = []
    stages: list[dict[str, float]] = []
    cpu: list[float] = []
    for seed in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        embryo = morphogen.develop(str(BLOB), seed=seed)
        seconds.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        cells.append(len(embryo.positions))
        steps.append(int(embryo.step))
        reasons.append(embryo.stop_reason)
        stages.append(dict(embryo.timings))
        log(f"  blob seed {seed}: {seconds[-1]:.3f} s, {cells[-1]} cells, {steps[-1]} steps "
            f"({embryo.stop_reason})")
    keys = stages[0].keys() if stages else ()
    return {
        "scene": "blob",
        "genome": str(BLOB.relative_to(ROOT)),
        "repeats": repeats,
        "seeds": list(range(repeats)),
        "grow_seconds_min": min(seconds),
        "grow_seconds_median": statistics.median(seconds),
        "grow_seconds": seconds,
        "grow_cpu_seconds_min": min(cpu),
        "grow_cpu_seconds": cpu,
        "n_cells": cells,
        "steps": steps,
        "stop_reasons": reasons,
        "stage_seconds_median": {k: statistics.median(s[k] for s in stages) for k in keys},
    }


# --- profile --------------------------------------------------------------------------

def profile_steps(n_cells: int, steps: int, jitter: float, seed: int,
                  skin: float | None = None, top: int = 25) -> str:
    """cProfile of ``steps`` steps (after ``start()``) of the lattice scene; stats text."""
    positions = lattice_ball(n_cells, jitter=jitter, seed=seed)
    sim = Simulation(scene_genome(positions, steps, skin), seed=seed)
    sim.start()
    base = dict(sim.timings)
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    sim.run(steps=steps)
    prof.disable()
    wall_ms = (time.perf_counter() - t0) * 1e3
    out = io.StringIO()
    stats = pstats.Stats(prof, stream=out)
    stats.sort_stats("tottime").print_stats(top)
    stats.sort_stats("cumulative").print_stats(top)
    timings = {k: round((v - base.get(k, 0.0)) * 1e3, 1) for k, v in sim.timings.items()
               if v - base.get(k, 0.0)}
    return (f"profile of {steps} steps at {n_cells} cells (after start()): {wall_ms:.0f} ms "
            f"wall under cProfile; stage ms {timings}\n{out.getvalue()}")


# --- report ---------------------------------------------------------------------------

def _numba_version() -> str | None:
    try:
        from importlib.metadata import version

        return version("numba")
    except Exception:  # not installed
        return None


def machine_info() -> dict[str, Any]:
    """Versions and CPU facts for the JSON."""
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        affinity = None
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                                capture_output=True, text=True, timeout=5,
                                check=False).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    return {
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": _numba_version(),
        "morphogen": morphogen.__version__,
        "git_commit": commit,
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "cpu_affinity": affinity,
        "threads_env": {k: os.environ[k] for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                                   "MKL_NUM_THREADS") if k in os.environ},
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def _fmt(value: Any, digits: int = 1) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def _paths(row: dict[str, Any]) -> str:
    numpy_ms, compiled_ms = row.get("mechanics_numpy_ms"), row.get("mechanics_compiled_ms")
    if numpy_ms is None or compiled_ms is None:
        return "-"
    return f"{numpy_ms:.1f} / {compiled_ms:.1f}"


def _thread_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Lines of the --threads table (none without it): ms per step per count, and
    the ratio to the first count."""
    timed = [r for r in rows if r.get("threads_ms")]
    if not timed:
        return []
    lines = ["", "| scene | cells | threads | total ms/step | mechanics ms/step "
             "| total / first count's | same bits | load (1 min) | layer |",
             "|---|---:|---:|---:|---:|---:|---|---:|---|"]
    for r in timed:
        kind = "fcc, at rest" if r["scene"] == "fcc_ball" else "cubic, relaxing"
        first = next(iter(r["threads_ms"].values()))["total_ms"]
        for n, t in r["threads_ms"].items():
            lines.append(f"| {kind} | {r['n_cells']:,} | {n} | {_fmt(t['total_ms'], 2)} "
                         f"| {_fmt(t['mechanics_ms'], 2)} | {_fmt(t['total_ms'] / first, 2)} "
                         f"| {'yes' if r['threads_same_bits'] else 'NO'} "
                         f"| {_fmt(r.get('threads_load'), 2)} | {r.get('threading_layer')} |")
    return lines


def table(rows: Sequence[dict[str, Any]], startup: dict[str, Any] | None = None) -> str:
    """Markdown tables of the scene rows and the blob row."""
    lines = [
        "| scene | cells | steps | links/cell | Delaunay build ms | rebuilds | rebuild ms "
        "| neighbours ms/step | mechanics ms/step | total ms/step | CPU ms/step | kernels "
        "| mechanics numpy / compiled ms |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|",
    ]
    for r in rows:
        if r["scene"] not in SCENE_NAMES.values():
            continue
        kind = "fcc, at rest" if r["scene"] == "fcc_ball" else "cubic, relaxing"
        lines.append(
            f"| {kind} | {r['n_cells']:,} | {r['steps']} | {_fmt(r['links_per_cell'], 2)} "
            f"| {_fmt(r['delaunay_build_ms'])} | {r['rebuilds']} | {_fmt(r['rebuild_ms_mean'])} "
            f"| {_fmt(r['neighbours_ms_per_step'], 2)} | {_fmt(r['mechanics_ms_per_step'], 2)} "
            f"| {_fmt(r['total_ms_per_step'], 2)} | {_fmt(r.get('cpu_ms_per_step'), 2)} "
            f"| {'numba' if r.get('compiled') else 'numpy'} "
            f"| {_paths(r)} |")
    lines += _thread_table(rows)
    blobs = [r for r in rows if r["scene"] == "blob"]
    if blobs:
        lines += ["", "| genome | repeats | cells | steps | grow s (min) | grow s (median) "
                  "| CPU s (min) |", "|---|---:|---:|---:|---:|---:|---:|"]
        for r in blobs:
            cells = sorted(set(r["n_cells"]))
            span = f"{min(r['steps'])}-{max(r['steps'])}"
            lines.append(f"| {r['genome']} | {r['repeats']} | {'/'.join(map(str, cells))} "
                         f"| {span} | {_fmt(r['grow_seconds_min'], 3)} "
                         f"| {_fmt(r['grow_seconds_median'], 3)} "
                         f"| {_fmt(r.get('grow_cpu_seconds_min'), 3)} |")
    if startup and startup.get("numba"):
        lines += ["", f"numba {startup['numba']} kernels (from {startup['min_cells']:,} cells): "
                  f"{startup['compile_s']:.2f} s to import and compile on an empty cache, "
                  f"{startup['warm_load_s']:.2f} s to import and load from the cache."]
    return "\n".join(lines)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("out/bench"),
                        help="directory for bench_sa.json (default out/bench)")
    parser.add_argument("--quick", action="store_true",
                        help="10^3 and 10^4 cells only, fewer steps and repeats (< 30 s)")
    parser.add_argument("--sizes", type=lambda s: int(float(s)), nargs="+", default=None,
                        metavar="N", help="cell counts of the fixed-size scenes "
                        "(default 1000 10000 100000; 1e5 is accepted)")
    parser.add_argument("--steps", type=int, default=None,
                        help="steps per scene (default: 1000/sqrt(N/1000), a quarter "
                        "with --quick)")
    parser.add_argument("--jitter", type=float, default=None,
                        help="lattice jitter (std per coordinate, units of r_e; default 0.1 "
                        "cubic, 0.05 fcc)")
    parser.add_argument("--lattice", choices=["cubic", "fcc", "both"], default="both",
                        help="scenes: a jittered cubic lattice relaxing (it keeps "
                        "rearranging), a jittered fcc packing at rest, or both (default)")
    parser.add_argument("--skin", type=float, default=None,
                        help="override development.numerics.skin of the scenes "
                        "(default: blob.yaml's)")
    parser.add_argument("--seed", type=int, default=0, help="seed of scene and run")
    parser.add_argument("--blob-repeats", type=int, default=None,
                        help="seeds for growing the blob (default 7, 3 with --quick; "
                        "0 skips it)")
    parser.add_argument("--path-steps", type=int, default=10, metavar="K",
                        help="steps per path when comparing numpy and compiled mechanics "
                        "(0 skips it; default 10)")
    parser.add_argument("--threads", type=int, nargs="+", default=[], metavar="N",
                        help="also time each scene on these thread counts (e.g. 1 2), "
                        "alternated, with the parallel loops at every size")
    parser.add_argument("--thread-steps", type=int, default=10, metavar="K",
                        help="steps per thread count with --threads (default 10)")
    parser.add_argument("--profile", type=int, default=0, metavar="K",
                        help="also cProfile K steps at the largest size and write "
                        "bench_sa_profile.txt")
    parser.add_argument("--against", metavar="REV", default=None,
                        help="time the scenes here and at git revision REV (its own "
                        "bench_sa.py), alternated, and print the ratios")
    parser.add_argument("--repeats", type=int, default=2, metavar="K",
                        help="alternating runs per version with --against (default 2)")
    args = parser.parse_args(argv)
    args.parser = parser
    if args.repeats < 1:
        parser.error(f"--repeats {args.repeats}: expected at least 1")
    if args.sizes is None:
        args.sizes = list(DEFAULT_SIZES[:2] if args.quick else DEFAULT_SIZES)
    if args.blob_repeats is None:
        args.blob_repeats = 3 if args.quick else 7
    if any(n < 1 for n in args.threads):
        parser.error("--threads: every count must be at least 1")
    if any(n < 5 for n in args.sizes):
        parser.error("--sizes: every size must be at least 5 cells")
    return args


def scene_args(args: argparse.Namespace, out: Path) -> list[str]:
    """The command-line options of the fixed-size scenes alone, for a child run of
    either version (no blob, no path comparison, no threads, no profile)."""
    options = ["--sizes", *map(str, args.sizes), "--lattice", args.lattice,
               "--seed", str(args.seed), "--blob-repeats", "0", "--path-steps", "0",
               "--out", str(out)]
    if args.steps is not None:
        options += ["--steps", str(args.steps)]
    if args.jitter is not None:
        options += ["--jitter", str(args.jitter)]
    if args.skin is not None:
        options += ["--skin", str(args.skin)]
    return options


def against(args: argparse.Namespace) -> int:
    """The scenes at ``args.against`` and here, alternated ``args.repeats`` times, each
    run a fresh process; prints each scene's median ms per step and their ratio, and
    writes ``bench_sa_against.json``."""
    from same_embryos import python_env, revision_workspace

    runs: dict[str, list[list[dict[str, Any]]]] = {"then": [], "now": []}
    with revision_workspace(args.parser, args.against, "bench_sa") as (source, work):
        for k in range(args.repeats):
            for label, tree, env_source in (("then", source, source), ("now", ROOT, None)):
                out = work / f"{label}_{k}"
                log(f"run {k + 1}/{args.repeats}: {label} "
                    f"({args.against if label == 'then' else 'this tree'})")
                subprocess.run([sys.executable, str(tree / "tools" / "bench_sa.py"),
                                *scene_args(args, out)], cwd=tree, env=python_env(env_source),
                               check=True, stdout=subprocess.DEVNULL)
                report = json.loads((out / "bench_sa.json").read_text(encoding="utf-8"))
                runs[label].append(report["rows"])
    rows = []
    for i, first in enumerate(runs["now"][0]):
        row: dict[str, Any] = {"scene": first["scene"], "n_cells": first["n_cells"],
                               "steps": first["steps"]}
        for label in ("then", "now"):
            for key in ("total_ms_per_step", "step_ms_median"):
                values = [run[i][key] for run in runs[label] if run[i].get(key) is not None]
                row[f"{label}_{key}"] = values
        rows.append(row)
    lines = [f"Scenes at {args.against} and here, {args.repeats} alternating runs each "
             "(ms per step: the runs' values; ratio of the medians, here / then)", "",
             "| scene | cells | steps | then, mean ms/step | now | ratio | then, median step"
             " ms | now | ratio |", "|---|---:|---:|---|---|---:|---|---|---:|"]
    for row in rows:
        cells = []
        for key in ("total_ms_per_step", "step_ms_median"):
            then, now = row[f"then_{key}"], row[f"now_{key}"]
            ratio = (statistics.median(now) / statistics.median(then)) if then and now else None
            row[f"ratio_{key}"] = ratio
            cells += [", ".join(f"{v:.2f}" for v in then), ", ".join(f"{v:.2f}" for v in now),
                      f"{ratio:.2f}" if ratio is not None else "-"]
        name = SCENE_LABELS.get(row["scene"], row["scene"])
        lines.append(f"| {name} | {row['n_cells']:,} | {row['steps']} | " + " | ".join(cells)
                     + " |")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "bench_sa_against.json"
    path.write_text(json.dumps({"benchmark": "bench_sa --against", "against": args.against,
                                "repeats": args.repeats, "machine": machine_info(),
                                "rows": rows}, indent=2) + "\n", encoding="utf-8")
    print("\n".join(lines), flush=True)
    log(f"wrote {path}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    if args.against is not None:
        return against(args)
    t_all = time.perf_counter()
    rows: list[dict[str, Any]] = []
    startup = kernel_startup()
    if startup.get("numba"):
        log(f"numba kernels: {startup['compile_s']:.2f} s cold (compile), "
            f"{startup['warm_load_s']:.2f} s warm (cache)")
        if any(n >= kernels.MIN_CELLS for n in args.sizes):
            # load them here, so that no scene's first build counts the import
            pair = np.array([[0, 1]], dtype=np.int64)
            vec, r = kernels.link_vectors(np.eye(3), pair)
            vec.flags.writeable = r.flags.writeable = False  # as LinkGraph.measure has them
            kernels.spring_forces(vec, r, pair, 3, 1.0, 1.0, 1.15)
    lattices = ["cubic", "fcc"] if args.lattice == "both" else [args.lattice]
    for n, lattice in ((n, lat) for n in args.sizes for lat in lattices):
        steps = args.steps or default_steps(n, args.quick)
        jitter = args.jitter if args.jitter is not None else (0.1 if lattice == "cubic"
                                                             else 0.05)
        log(f"scene n={n} ({lattice}): {steps} steps, jitter {jitter}")
        t0 = time.perf_counter()
        row = bench_scene(n, steps, jitter, args.seed,
                          breakdown_tries=1 if n >= 50_000 else 3, skin=args.skin,
                          path_steps=args.path_steps if lattice == "cubic" else 0,
                          lattice=lattice, thread_counts=args.threads,
                          thread_steps=args.thread_steps)
        row["wall_s"] = time.perf_counter() - t0
        rows.append(row)
        log(f"scene n={n}: {row['total_ms_per_step']:.2f} ms/step "
            f"(neighbours {row['neighbours_ms_per_step']:.2f}, mechanics "
            f"{row['mechanics_ms_per_step']:.2f}), {row['rebuilds']} rebuilds, "
            f"build {row['delaunay_build_ms']:.0f} ms, {row['wall_s']:.1f} s")
    if args.blob_repeats > 0:
        log(f"blob: growing {BLOB.name} with {args.blob_repeats} seeds")
        rows.append(bench_blob(args.blob_repeats))
    args.out.mkdir(parents=True, exist_ok=True)
    if args.profile > 0:
        n = max(args.sizes)
        log(f"profile: {args.profile} steps at n={n}")
        text = profile_steps(n, args.profile, args.jitter if args.jitter is not None else 0.1,
                             args.seed, args.skin)
        (args.out / "bench_sa_profile.txt").write_text(text, encoding="utf-8")
        log(f"profile written to {args.out / 'bench_sa_profile.txt'}")
    report = {
        "benchmark": "bench_sa",
        "command": [Path(sys.executable).name, *sys.argv],
        "options": {"sizes": args.sizes, "steps": args.steps, "quick": args.quick,
                    "jitter": args.jitter, "skin": args.skin, "seed": args.seed,
                    "blob_repeats": args.blob_repeats, "path_steps": args.path_steps,
                    "threads": args.threads, "thread_steps": args.thread_steps},
        "machine": machine_info(),
        "kernels": startup,
        "wall_seconds": time.perf_counter() - t_all,
        "rows": rows,
    }
    path = args.out / "bench_sa.json"
    path.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(table(rows, startup), flush=True)
    log(f"wrote {path} ({report['wall_seconds']:.1f} s in all)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
