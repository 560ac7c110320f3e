"""Stability stress suite: scenes that push the numerics, each method, every invariant.

What it checks
--------------
Every scene is run with each integrator (``euler``, ``rk23``, ``rkc``, ``implicit``)
through the real :class:`morphogen.Simulation`, with a probe plugin that records, at
every step, the potential energy after the neighbour update and after mechanics (same
links), the shortest linked distance relative to r_c, and finiteness. A run must end
one of two ways:

* ``stable``: it ran all its steps, positions finite, no linked pair closer than
  r_c / 2 at any step end, and, for scenes without division (relaxations), the
  energy never rose within a step (beyond 1e-9 relative, plus the method's own
  tolerance slack ``Integrator.energy_slack``: N·k·(rtol·r_e)² for rk23 / rkc, 0 for
  euler and implicit: see morphogen/integrate.py);
* ``stopped``: a :class:`morphogen.SimulationError` whose message names the step,
  with the worst cells (valid indices), a positive suggested dt and the last good
  state (finite positions) attached.

Anything else (an invariant broken silently, an error without those facts, another
exception) is ``FAIL``. Each row also reports the largest stable explicit-Euler dt
estimated at the end (or at the last good state), and the run's wall time.

Scenes (``--size ci`` is what ``tests/test_stress.py`` runs; ``full`` adds 10^5 cells
and 10^4-step runs at full size):

* ``stiff_x1000``: k × 1000, a jittered close packing relaxing at dt 0.1.
* ``dt_x10``: dt 10 × the explicit bound, same packing, k = 1.
* ``rc_near_re``: r_c = 0.95 r_e: growth from one cell (division p = 0.1) and the
  packing relaxing, the core projection working hard.
* ``tiny_delta``: δ = 1e-6: daughters placed almost on their mothers.
* ``extreme_*``: valid genomes at the edges of the schema: γ = 1e-3, r_c = 1e-6,
  d = r_0 (no spare cut-off), r_0 = d = 50 (every Delaunay link elastic), p = 1,
  k = 1e6.
* ``cells_1e5``: 10^5 cells relaxing (full only; 2·10^4 at ci size is too slow: skipped).
* ``steps_1e4``: 10^4 steps of a 2D disc growing to 60 cells then relaxing.

How to run
----------
::

    .venv/bin/python tools/stress.py --out out/stress               # ci + full scenes
    .venv/bin/python tools/stress.py --size ci --out out/stress     # the CI sizes (~1 min)

Writes ``DIR/stress.json`` (rows: scene, method, outcome, steps, seconds, details)
and prints the README's markdown table.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import morphogen
from morphogen import Simulation, SimulationError

METHODS = ("euler", "rk23", "rkc", "implicit")

SA = {"d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15, "p": 0.0, "delta": 0.5, "k": 1.0,
      "gamma": 1.0}


def log(message: str) -> None:
    """One progress line on stderr."""
    print(f"[stress {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def close_packing(n: int, dim: int = 3, jitter: float = 0.05, seed: int = 0) -> np.ndarray:
    """(n, dim) jittered FCC (3D) / triangular (2D) ball at nearest-neighbour distance 1."""
    rng = np.random.default_rng(seed)
    if dim == 3:
        m = math.ceil((n / 4.0) ** (1.0 / 3.0)) + 3
        axis = np.arange(-m, m + 1, dtype=np.float64)
        cube = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
        basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
        pts = (cube[:, None, :] + basis[None]).reshape(-1, 3) * math.sqrt(2.0)
    else:
        m = math.ceil(math.sqrt(n)) + 3
        axis = np.arange(-m, m + 1, dtype=np.float64)
        i, j = (a.reshape(-1) for a in np.meshgrid(axis, axis, indexing="ij"))
        pts = np.stack([i + 0.5 * j, j * math.sqrt(3.0) / 2.0], axis=1)
    pts = pts[np.argsort(np.einsum("ij,ij->i", pts, pts), kind="stable")[:n]]
    return np.ascontiguousarray(pts + rng.normal(0.0, jitter, pts.shape))


def genome(sa: dict[str, float] | None = None, *, dim: int = 3, positions: Any = None,
           steps: int = 20, max_cells: int = 1000, dt: float = 0.1,
           **numerics: Any) -> dict[str, Any]:
    """A one-module genome mapping with blob's SA parameters updated by ``sa``."""
    out: dict[str, Any] = {"name": "stress", "dimensions": dim, "development": {
        "limits": {"max_steps": steps, "max_cells": max_cells, "settle_speed": None},
        "numerics": {"dt": dt, **numerics},
        "modules": {"body": {"sa": {**SA, **(sa or {})}}},
    }}
    if positions is not None:
        out["development"]["start"] = {"positions": np.asarray(positions).tolist()}
    return out


def explicit_bound(g: dict[str, Any]) -> float:
    """2/ρ at the genome's initial cells (links built)."""
    euler = {**g["development"], "numerics": {**g["development"]["numerics"], "method": "euler"}}
    sim = Simulation({**g, "development": euler}, seed=0)
    sim.start()
    return float(sim.stability()["dt_euler"])


@dataclass
class Scene:
    """A stress scene: a genome per method, and what counts as its invariants."""

    name: str
    description: str
    build: Callable[[str], dict[str, Any]]  # method -> genome mapping
    relaxation: bool  # no division: the energy must never rise within a step
    methods: tuple[str, ...] = METHODS
    expect: dict[str, str] = field(default_factory=dict)  # method -> required outcome


class Probe:
    """Records energy before/after mechanics, shortest link / r_c, finiteness."""

    def __init__(self) -> None:
        self.before: list[float] = []
        self.after: list[float] = []
        self.min_ratio = math.inf
        self.finite = True

    @morphogen.hookimpl
    def declare_behaviour(self):
        return morphogen.Behaviour(name="stress_probe", scope="genome")

    @morphogen.hookimpl
    def compute_fields(self, ctx):
        self.before.append(ctx.energy())

    @morphogen.hookimpl
    def on_step_end(self, ctx):
        self.after.append(ctx.energy())
        x = ctx.positions
        self.finite = self.finite and bool(np.isfinite(x).all())
        if ctx.graph is not None and ctx.graph.n_links:
            v = ctx.graph.vectors(x)
            r = np.sqrt(np.einsum("ij,ij->i", v, v))
            r_c = ctx.sa["r_c"]
            self.min_ratio = min(self.min_ratio, float(r.min() / r_c.min()))


def check(scene: Scene, method: str, seed: int = 0) -> dict[str, Any]:
    """Run one scene with one method; the outcome row."""
    g = scene.build(method)
    development = g["development"]
    development.setdefault("numerics", {})["method"] = method
    probe = Probe()
    sim = Simulation(g, seed=seed, plugins=[probe])
    row: dict[str, Any] = {"scene": scene.name, "method": method,
                           "cells_start": len(development.get("start", {}).get("positions")
                                              or [0]),
                           "dt": development["numerics"]["dt"],
                           "steps_asked": development["limits"]["max_steps"]}
    t0 = time.perf_counter()
    problems: list[str] = []
    try:
        sim.run()
        outcome = "stable"
    except SimulationError as exc:
        outcome = "stopped"
        row["error"] = str(exc)
        last = exc.last_good or {}
        if f"step {exc.step}" not in str(exc):
            problems.append("the message does not name the step")
        if not exc.cells or not all(0 <= c < max(sim.state.n, 1) for c in exc.cells):
            problems.append(f"bad worst cells {exc.cells}")
        if not (exc.suggested_dt and math.isfinite(exc.suggested_dt) and exc.suggested_dt > 0):
            problems.append(f"bad suggested dt {exc.suggested_dt}")
        if "positions" not in last or not np.isfinite(last["positions"]).all():
            problems.append("no finite last good state")
        row["suggested_dt"] = exc.suggested_dt
    except Exception as exc:  # anything else is a failure of the suite
        outcome = "FAIL"
        problems.append(f"{type(exc).__name__}: {exc}")
    row["seconds"] = time.perf_counter() - t0
    row["steps"] = sim.step
    row["cells_end"] = sim.state.n
    if not probe.finite:
        problems.append("non-finite positions at a step end")
    if probe.min_ratio < 0.5:
        problems.append(f"linked pair at {probe.min_ratio:.3f} r_c (< r_c/2)")
    rise = 0.0
    if scene.relaxation and probe.after:
        slack = sim.integrator.energy_slack(sim.state.n, float(np.max(sim.sa_table["k"])),
                                            float(np.min(sim.sa_table["r_e"])))
        e0 = np.asarray(probe.before[: len(probe.after)])
        e1 = np.asarray(probe.after)
        excess = e1 - e0 - (1e-9 * np.maximum(np.abs(e0), np.abs(e1)) + slack)
        rise = float(np.max(e1 - e0))
        if (excess > 0).any():
            problems.append(f"energy rose by {rise:.3g} in step {int(np.argmax(excess))}")
    row["max_energy_change"] = rise
    row["min_link_over_rc"] = probe.min_ratio if math.isfinite(probe.min_ratio) else None
    try:
        row["dt_euler_end"] = sim.stability().get("dt_euler")
    except Exception:  # a blown-up state may have no meaningful estimate
        row["dt_euler_end"] = None
    stats = sim.integrator.stats
    row.update(substeps=stats.substeps, force_evals=stats.force_evals,
               linear_iterations=stats.linear_iterations)
    if problems:
        outcome = "FAIL"
    required = scene.expect.get(method)
    if required and outcome != required and outcome != "FAIL":
        problems.append(f"expected {required}")
        outcome = "FAIL"
    row["outcome"] = outcome
    row["problems"] = problems
    return row


# --- scenes -------------------------------------------------------------------------

def scenes(size: str) -> list[Scene]:
    """The stress scenes at ``size`` ``ci`` (tests) or ``full``."""
    ci = size == "ci"
    n = 300 if ci else 10_000
    steps = 10 if ci else 30
    packing = close_packing(n)
    bound = explicit_bound(genome(positions=packing))
    out = [
        Scene("stiff_x1000", f"k = 1000, {n} cells relaxing at dt 0.1 "
              f"(explicit bound ~{bound / 1000:.1e})",
              lambda m: genome({"k": 1000.0}, positions=packing, steps=steps),
              relaxation=True, expect={"euler": "stopped", "rkc": "stable",
                                       "implicit": "stable"}),
        Scene("dt_x10", f"dt = 10 x the explicit bound ({10 * bound:.2f}), {n} cells",
              lambda m: genome(positions=packing, steps=steps, dt=10 * bound),
              relaxation=True, expect={"euler": "stopped", "rk23": "stable", "rkc": "stable",
                                       "implicit": "stable"}),
        Scene("rc_near_re_relax", f"r_c = 0.95 r_e, {n} cells (jitter 0.1) relaxing",
              lambda m: genome({"r_c": 0.95}, positions=close_packing(n, jitter=0.1),
                               steps=steps), relaxation=True),
        Scene("rc_near_re_growth", "r_c = 0.95 r_e, growth from one cell, p = 0.1",
              lambda m: genome({"r_c": 0.95, "p": 0.1}, steps=60 if ci else 200,
                               max_cells=200 if ci else 2000), relaxation=False),
        Scene("tiny_delta", "delta = 1e-6: daughters almost on their mothers, p = 0.2",
              lambda m: genome({"delta": 1e-6, "p": 0.2}, steps=40 if ci else 100,
                               max_cells=200 if ci else 3000), relaxation=False),
        Scene("extreme_gamma", "gamma = 1e-3 (mobility x1000), 200 cells relaxing",
              lambda m: genome({"gamma": 1e-3}, positions=close_packing(200), steps=steps),
              relaxation=True, expect={"euler": "stopped", "implicit": "stable"}),
        Scene("extreme_tiny_core", "r_c = 1e-6, growth p = 0.2",
              lambda m: genome({"r_c": 1e-6, "p": 0.2}, steps=40, max_cells=200),
              relaxation=False),
        Scene("extreme_d_eq_r0", "d = r_0 = 1.15 (no spare cut-off), growth p = 0.2",
              lambda m: genome({"d": 1.15, "p": 0.2}, steps=40, max_cells=200),
              relaxation=False),
        Scene("extreme_long_range", "r_0 = d = 50: every Delaunay link elastic, 200 cells",
              lambda m: genome({"d": 50.0, "r_0": 50.0}, positions=close_packing(200),
                               steps=steps), relaxation=True),
        Scene("extreme_p1", "p = 1: every cell divides every step, to 500 cells",
              lambda m: genome({"p": 1.0}, steps=15, max_cells=500), relaxation=False),
        Scene("extreme_k1e6", "k = 1e6, 200 cells relaxing",
              lambda m: genome({"k": 1e6}, positions=close_packing(200), steps=steps),
              relaxation=True, methods=("euler", "implicit") if ci else METHODS,
              expect={"euler": "stopped", "implicit": "stable"}),
        Scene("steps_1e4", "10^4 steps: a 2D disc growing to 60 cells, then relaxing",
              lambda m: genome({"p": 0.05}, dim=2, steps=10_000, max_cells=60),
              relaxation=False, methods=("euler",) if ci else METHODS),
    ]
    if not ci:
        big = close_packing(100_000)
        out.append(Scene("cells_1e5", "10^5 cells relaxing, 5 steps",
                         lambda m: genome(positions=big, steps=5, max_cells=100_000),
                         relaxation=True, methods=("euler", "rk23", "rkc", "implicit")))
    return out


# --- report -------------------------------------------------------------------------

def table(rows: Sequence[dict[str, Any]]) -> str:
    """The README's markdown table of outcomes."""
    lines = ["| size | scene | method | outcome | steps | cells | largest stable Euler dt "
             "at end | min link / r_c | seconds | note |",
             "|---|---|---|---|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        note = "; ".join(r["problems"]) if r["problems"] else ""
        if r["outcome"] == "stopped":
            note = r["error"].split(";")[0] + f"; suggested dt {r['suggested_dt']:.2g}"
        dt_end = f"{r['dt_euler_end']:.2g}" if r.get("dt_euler_end") else "-"
        ratio = f"{r['min_link_over_rc']:.2f}" if r.get("min_link_over_rc") else "-"
        lines.append(f"| {r.get('size', '')} | {r['scene']} | {r['method']} | {r['outcome']} "
                     f"| {r['steps']} "
                     f"| {r['cells_end']} | {dt_end} | {ratio} | {r['seconds']:.2f} "
                     f"| {note} |")
    return "\n".join(lines)


def readme_table(rows: Sequence[dict[str, Any]], size: str = "full") -> str:
    """Compact markdown: one row per scene of ``size``, one column per method."""
    sub = [r for r in rows if r.get("size", size) == size]
    scenes_seen = list(dict.fromkeys(r["scene"] for r in sub))
    lines = [f"| scene ({size} size) | cells | {' | '.join(METHODS)} |",
             "|---|---:|" + "---|" * len(METHODS)]
    for name in scenes_seen:
        cells = []
        for method in METHODS:
            r = next((r for r in sub if (r["scene"], r["method"]) == (name, method)), None)
            if r is None:
                cells.append("-")
            elif r["outcome"] == "stable":
                cells.append(f"stable, {r['steps']} steps, {r['seconds']:.1f} s")
            elif r["outcome"] == "stopped":
                cells.append(f"**stopped** at step {r['steps']}, suggests dt "
                             f"{r['suggested_dt']:.2g}")
            else:
                cells.append(f"FAIL: {'; '.join(r['problems'])}")
        n = max(r["cells_end"] for r in sub if r["scene"] == name)
        lines.append(f"| {name} | {n:,} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("out/stress"))
    parser.add_argument("--size", choices=["ci", "full", "both"], default="both",
                        help="ci: the sizes tests/test_stress.py runs; full: 10^4-10^5 "
                        "cells (default both)")
    parser.add_argument("--scenes", nargs="+", default=None, help="only these scenes")
    parser.add_argument("--from-json", type=Path, default=None, metavar="JSON",
                        help="print the table of an earlier run's stress.json (nothing runs)")
    args = parser.parse_args(argv)
    if args.from_json is not None:
        old = json.loads(args.from_json.read_text(encoding="utf-8"))["rows"]
        sizes = dict.fromkeys(r.get("size", "ci") for r in old)
        print("\n\n".join(readme_table(old, size) for size in sizes) + "\n\n" + table(old))
        return 0
    rows = []
    t_all = time.perf_counter()
    for size in (("ci", "full") if args.size == "both" else (args.size,)):
        for scene in scenes(size):
            if args.scenes and scene.name not in args.scenes:
                continue
            for method in scene.methods:
                row = check(scene, method)
                row["size"] = size
                rows.append(row)
                log(f"{size} {scene.name:20s} {method:8s} {row['outcome']:8s} "
                    f"{row['steps']} steps {row['seconds']:.2f} s "
                    f"{'; '.join(row['problems'])}")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "stress.json"
    path.write_text(json.dumps({"rows": rows, "wall_seconds": time.perf_counter() - t_all},
                               indent=2, default=float) + "\n", encoding="utf-8")
    print(table(rows), flush=True)
    log(f"wrote {path}")
    return 1 if any(r["outcome"] == "FAIL" for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
