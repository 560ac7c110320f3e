"""Work-precision benchmark of the integrators: error against a tight reference vs wall time.

What it measures
----------------
Scenes without division, run through the real :class:`morphogen.Simulation` (solid
core projected after every development step, the blow-up guard on), with
``genomes/blob.yaml``'s self-assembly parameters. The links are built once at t = 0
and kept (``development.numerics.skin`` 10^9), so that every method integrates the same ODE:
with the skin on, a pair that comes within r_0 is linked at the first rebuild, at a
time that depends on the development step, which adds an O(dt) error of its own that
no integrator controls (it is measured apart, on development outcomes, by the skin
study below). The scenes stay clear of the solid core for the same reason (the
projection runs at step ends).

* ``lattice``: a face-centred cubic ball of N cells at nearest-neighbour distance
  r_e (a stable equilibrium of the springs: every nearest-neighbour link at rest,
  the next shell at √2 r_e beyond r_0), each coordinate jittered by a normal deviate
  (``--jitter``, default 0.05 r_e), relaxing for T = ``--time`` (default 2).
* ``blob``: blob.yaml grown by division to N cells and settled (cached under
  ``--out``), then squashed by 5% along z (volume kept) plus a 0.01 r_e jitter, and
  relaxing for the same T: the slow, global elastic modes. (A 15% squash compresses
  links below r_e, where the spring Hessian is indefinite: the compressed blob
  buckles, differences grow and the error at T measures that sensitivity, not the
  integrator: Euler's error then stops converging, observed at 10^4 cells.)
* ``stiff``: the jittered lattice with differential adhesion: the cells within half
  the ball's radius are a second module with k = 100 (``--stiffness``), a bone-like
  stiff core in soft flesh (k = 1; links between the two take the mean). The
  explicit bound drops ~100-fold while the flesh still relaxes on the slow scale.

Each is run at 10^3 and 10^4 cells (``--sizes``), with each method over a range of
settings: ``euler`` and ``implicit`` over the development step dt (one substep per
step), ``rk23`` and ``rkc`` over rtol at development steps of 0.1 (the shipped
cadence) and 0.5. The error is the RMS over cells of the distance to the
reference positions at T, in units of r_e; the time is the wall time of the run
(after the first link build) per simulated time unit.

The reference is ``rk23`` at rtol 1e-7 (development steps of 0.1). It is
validated twice: against ``rk23`` at rtol 1e-6 (the reference's own error must be
far below the errors measured) and by the observed convergence order of explicit
Euler (slope of log error vs log dt over its stable settings, expected 1: a
reference that were off would flatten it).

How to run
----------
From the repository root::

    .venv/bin/python tools/work_precision.py --out out/precision          # full (~10 min)
    .venv/bin/python tools/work_precision.py --quick --out out/precision  # < 1 min

Writes ``DIR/work_precision.json`` (``{"machine", "options", "reference", "rows",
"summary"}``; every row has ``method``, ``setting``, ``scene``, ``error``,
``seconds``), ``DIR/work_precision.png`` (log error vs log seconds per time unit,
one line per method, one panel per scene; needs matplotlib, skipped without it)
and prints the markdown table of the README (cheapest setting of each method
reaching 1% and 0.1% error, and the speed-up over explicit Euler at that error).
Timings are wall-clock on a shared machine: compare rows of one run only.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

import morphogen
from morphogen import Simulation, SimulationError

ROOT = Path(__file__).resolve().parents[1]
BLOB = ROOT / "genomes" / "blob.yaml"
TARGETS = (1e-2, 1e-3)

#: (method, development dt, extra numerics) settings of the full run, per method.
FULL_SETTINGS: dict[str, list[dict[str, Any]]] = {
    "euler": [{"dt": dt} for dt in (0.005, 0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.25)]
    + [{"dt": 0.5, "substeps": k} for k in (2, 3, 4, 5, 10, 20)],
    "rk23": [{"dt": dt, "rtol": tol} for dt in (0.1, 0.5)
             for tol in (3e-2, 1e-2, 3e-3, 1e-3, 1e-4, 1e-5)],
    "rkc": [{"dt": dt, "rtol": tol} for dt in (0.1, 0.5)
            for tol in (3e-2, 1e-2, 3e-3, 1e-3, 1e-4, 1e-5)],
    "implicit": [{"dt": dt} for dt in (0.05, 0.1, 0.2, 0.5, 1.0, 2.0)]
    + [{"dt": 0.5, "cg_rtol": tol} for tol in (1e-1, 1e-3, 1e-4)],
}
QUICK_SETTINGS: dict[str, list[dict[str, Any]]] = {
    "euler": [{"dt": dt} for dt in (0.01, 0.05, 0.1, 0.2)]
    + [{"dt": 0.5, "substeps": k} for k in (3, 5)],
    "rk23": [{"dt": 0.5, "rtol": tol} for tol in (1e-2, 1e-3, 1e-4)],
    "rkc": [{"dt": 0.5, "rtol": tol} for tol in (1e-2, 1e-3)],
    "implicit": [{"dt": dt} for dt in (0.1, 0.5, 1.0)],
}
REFERENCE = {"method": "rk23", "dt": 0.1, "rtol": 1e-7}
REFERENCE_CHECK = {"method": "rk23", "dt": 0.1, "rtol": 1e-6}
#: The links are kept for the whole relaxation (see the module docstring).
FROZEN_SKIN = 1e9


def log(message: str) -> None:
    """One progress line on stderr."""
    print(f"[work_precision {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr,
          flush=True)


# --- scenes -------------------------------------------------------------------------

def base_genome() -> dict[str, Any]:
    """blob.yaml as a mapping."""
    return yaml.safe_load(BLOB.read_text(encoding="utf-8"))


def fcc_ball(n_cells: int, spacing: float = 1.0, jitter: float = 0.05,
             seed: int = 0, dim: int = 3) -> np.ndarray:
    """(n_cells, dim) points of a jittered close packing, the n_cells nearest the centre.

    3D: face-centred cubic; 2D: triangular. Nearest neighbours are ``spacing`` apart.

    Args:
        n_cells: how many points.
        spacing: nearest-neighbour distance (r_e: the springs are at rest).
        jitter: standard deviation of the normal jitter per coordinate (× spacing).
        seed: seed of the jitter.
        dim: 2 or 3.
    """
    rng = np.random.default_rng(seed)
    if dim == 3:
        m = math.ceil((n_cells / 4.0) ** (1.0 / 3.0)) + 3
        axis = np.arange(-m, m + 1, dtype=np.float64)
        cube = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
        basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
        points = (cube[:, None, :] + basis[None]).reshape(-1, 3) * math.sqrt(2.0)
    else:
        m = math.ceil(math.sqrt(n_cells)) + 3
        axis = np.arange(-m, m + 1, dtype=np.float64)
        i, j = (a.reshape(-1) for a in np.meshgrid(axis, axis, indexing="ij"))
        points = np.stack([i + 0.5 * j, j * math.sqrt(3.0) / 2.0], axis=1)
    order = np.argsort(np.einsum("ij,ij->i", points, points), kind="stable")
    points = points[order[:n_cells]] * spacing
    return np.ascontiguousarray(points + rng.normal(0.0, jitter * spacing, points.shape))


def grown_blob(n_cells: int, cache: Path | None, seed: int = 0) -> np.ndarray:
    """blob.yaml grown to ``n_cells`` (p = 0.2 to grow fast) and settled; cached as npz."""
    path = cache / f"grown_blob_{n_cells}_seed{seed}.npz" if cache is not None else None
    if path is not None and path.exists():
        return np.load(path)["positions"]
    genome = base_genome()
    genome["development"]["modules"]["body"]["sa"]["p"] = 0.2
    genome["development"]["limits"] = {"max_cells": n_cells, "max_steps": 3000,
                                       "settle_speed": 1e-3}
    t0 = time.perf_counter()
    embryo = morphogen.develop(genome, seed=seed)
    log(f"  grew blob of {embryo.n_cells} cells in {embryo.step} steps "
        f"({embryo.stop_reason}, {time.perf_counter() - t0:.1f} s)")
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, positions=embryo.positions)
    return embryo.positions


def squash(positions: np.ndarray, factor: float = 0.95, jitter: float = 0.01,
           seed: int = 0) -> np.ndarray:
    """Scale the last axis by ``factor`` and the others by 1/√factor, then jitter."""
    rng = np.random.default_rng(seed)
    dim = positions.shape[1]
    scale = np.full(dim, factor ** (-1.0 / (dim - 1)))
    scale[-1] = factor
    centred = positions - positions.mean(axis=0)
    return centred * scale + rng.normal(0.0, jitter, positions.shape)


class AssignModules:
    """Gives each founder cell a module (``module`` (N,) indices) at ``on_start``."""

    def __init__(self, module: np.ndarray) -> None:
        self.module = np.asarray(module, dtype=np.int16)

    @morphogen.hookimpl
    def on_start(self, ctx: Any) -> None:
        ctx.column("module")[:] = self.module
        ctx.invalidate_links()


@dataclass
class Scene:
    """Initial positions of a relaxation, plus a second stiff module where asked."""

    name: str
    positions: np.ndarray
    stiff: np.ndarray | None = None  # (N,) bool: cells of the stiff module
    stiffness: float = 1.0

    def genome(self, sim_time: float, method: str, dt: float, **numerics: Any
               ) -> dict[str, Any]:
        return relaxation_genome(self.positions, sim_time, method, dt,
                                 stiffness=self.stiffness if self.stiff is not None else None,
                                 **numerics)

    def plugins(self) -> list[Any]:
        return [] if self.stiff is None else [AssignModules(self.stiff.astype(np.int16))]


def scene_positions(scene: str, n_cells: int, jitter: float, cache: Path | None,
                    seed: int = 0, stiffness: float = 100.0) -> Scene:
    """A benchmark scene: ``lattice``, ``blob`` or ``stiff``."""
    if scene == "lattice":
        return Scene(scene, fcc_ball(n_cells, jitter=jitter, seed=seed))
    if scene == "blob":
        return Scene(scene, squash(grown_blob(n_cells, cache, seed), seed=seed))
    if scene == "stiff":
        x = fcc_ball(n_cells, jitter=jitter, seed=seed)
        radius = np.sqrt(np.einsum("ij,ij->i", x, x))
        return Scene(scene, x, stiff=radius < 0.5 * radius.max(), stiffness=stiffness)
    raise ValueError(f"unknown scene {scene!r}")


def relaxation_genome(positions: np.ndarray, sim_time: float, method: str, dt: float,
                      stiffness: float | None = None, **numerics: Any) -> dict[str, Any]:
    """blob.yaml without division, started from ``positions``, run for ``sim_time``.

    ``stiffness``: add a second module ``bone`` with k multiplied by it (cells are
    put in it by :class:`AssignModules`).
    """
    genome = base_genome()
    genome["name"] = f"work-precision-{len(positions)}"
    genome["dimensions"] = positions.shape[1]
    for module in genome["development"]["modules"].values():
        module["sa"]["p"] = 0.0
    if stiffness is not None:
        body = genome["development"]["modules"]["body"]
        bone = {"sa": {**body["sa"], "k": body["sa"].get("k", 1.0) * stiffness}}
        genome["development"]["modules"]["bone"] = bone
    steps = max(1, round(sim_time / dt))
    development = genome["development"]
    development["limits"] = {"max_cells": len(positions), "max_steps": steps,
                             "settle_speed": None}
    development["start"] = {"positions": positions.tolist()}
    development["numerics"] = {**development.get("numerics", {}), "method": method, "dt": dt,
                               "skin": FROZEN_SKIN, **numerics}
    if method in ("rk23", "rkc"):  # measure tight tolerances instead of stopping them
        development["numerics"].setdefault("max_substeps", 1_000_000)
    return genome


# --- runs ---------------------------------------------------------------------------

def run_setting(scene: Scene, sim_time: float, method: str,
                setting: dict[str, Any], seed: int = 0, repeats: int = 1) -> dict[str, Any]:
    """A run (the fastest of ``repeats``); the final positions and costs, or the failure."""
    extra = {k: v for k, v in setting.items() if k != "dt"}
    genome = scene.genome(sim_time, method, setting["dt"], **extra)
    row: dict[str, Any] = {"method": method, "setting": label(method, setting),
                           "line": line_of(method, setting), "dt": setting["dt"],
                           "substeps": setting.get("substeps", 1), "rtol": setting.get("rtol")}
    best = math.inf
    for _ in range(max(repeats, 1)):
        sim = Simulation(genome, seed=seed, plugins=scene.plugins())
        sim.start()
        t0 = time.perf_counter()
        try:
            sim.run()
        except SimulationError as exc:
            row.update(status="unstable", message=str(exc).split(". The method")[0],
                       step=exc.step, seconds=time.perf_counter() - t0, positions=None)
            return row
        best = min(best, time.perf_counter() - t0)
    seconds = best
    stats = sim.integrator.stats
    row.update(status="ok", seconds=seconds, seconds_per_time=seconds / sim_time,
               steps=sim.step, substeps_total=stats.substeps, rejected=stats.rejected,
               force_evals=stats.force_evals, jacobian_evals=stats.jacobian_evals,
               linear_iterations=stats.linear_iterations, max_stages=stats.max_stages,
               mechanics_s=sim.timings["mechanics"], neighbours_s=sim.timings["neighbours"],
               positions=sim.state.positions.copy())
    return row


def euler_bound(scene: Scene, seed: int = 0) -> float:
    """2/ρ(M K) at the scene's start (power iteration on the assembled Jacobian)."""
    sim = Simulation(scene.genome(1.0, "euler", 0.1), seed=seed, plugins=scene.plugins())
    sim.start()
    sim.update_links()
    return float(sim.stability()["dt_euler"])


def scale_to_bound(method: str, settings: list[dict[str, Any]], bound: float,
                   quick: bool) -> list[dict[str, Any]]:
    """Explicit Euler's dt range put where the scene's stability bound says.

    The listed dt are kept when they are below 1.3 × the bound; fractions of the
    bound (0.1, 0.25, 0.5, 0.9 and one unstable 1.3) are added, and the substep
    counts at dt 0.5 are chosen for the same substep lengths.
    """
    if method != "euler":
        return settings
    fractions = (0.25, 0.9, 1.3) if quick else (0.25, 0.5, 0.9, 1.3)
    plain = sorted({s["dt"] for s in settings if s.get("substeps", 1) == 1
                    and s["dt"] <= 1.3 * bound} | {float(f"{f * bound:.3g}") for f in fractions})
    out: list[dict[str, Any]] = [{"dt": dt} for dt in plain]
    counts = sorted({max(2, math.ceil(0.5 / dt)) for dt in plain if dt < 0.5}
                    | {s["substeps"] for s in settings if s.get("substeps", 1) > 1
                       and 0.5 / s["substeps"] <= 1.3 * bound})
    return out + [{"dt": 0.5, "substeps": k} for k in counts if k <= 5000]


def label(method: str, setting: dict[str, Any]) -> str:
    """Short text of a setting, e.g. ``dt=0.1``, ``rtol=1e-3 dt=0.5``, ``substeps=4 dt=0.5``."""
    if "rtol" in setting:
        return f"rtol={setting['rtol']:g} dt={setting['dt']:g}"
    if setting.get("substeps", 1) > 1:
        return f"substeps={setting['substeps']} dt={setting['dt']:g}"
    if "cg_rtol" in setting:
        return f"cg_rtol={setting['cg_rtol']:g} dt={setting['dt']:g}"
    return f"dt={setting['dt']:g}"


def line_of(method: str, setting: dict[str, Any]) -> str:
    """Which line of the diagram a setting belongs to."""
    if "rtol" in setting:
        return f"{method} (dt {setting['dt']:g})"
    if setting.get("substeps", 1) > 1:
        return f"{method} substeps (dt {setting['dt']:g})"
    if "cg_rtol" in setting:
        return f"{method} cg_rtol (dt {setting['dt']:g})"
    return method


def rms(a: np.ndarray, b: np.ndarray) -> float:
    """RMS over cells of the distance between (N, dim) ``a`` and ``b``."""
    d = a - b
    return float(np.sqrt(np.mean(np.einsum("ij,ij->i", d, d))))


def convergence_order(rows: Sequence[dict[str, Any]]) -> float | None:
    """Least-squares slope of log error vs log dt of the stable Euler rows."""
    pts = [(r["dt"], r["error"]) for r in rows
           if r["line"] == "euler" and r["status"] == "ok" and r["error"] > 0]
    if len(pts) < 3:
        return None
    pts.sort()
    # fit on the settings clearly inside the stability bound (smallest dt half)
    pts = pts[: max(3, len(pts) // 2 + 1)]
    x = np.log([p[0] for p in pts])
    y = np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def bench_scene(scene: str, n_cells: int, args: argparse.Namespace,
                settings: dict[str, list[dict[str, Any]]]) -> tuple[list[dict], dict]:
    """Every setting of every method on one scene; rows with errors filled in."""
    spec = scene_positions(scene, n_cells, args.jitter, args.out / "scenes", args.seed,
                           args.stiffness)
    positions = spec.positions
    n = len(positions)
    log(f"{scene} n={n}: reference ({REFERENCE['method']} rtol {REFERENCE['rtol']:g})")
    # warm-up (imports, caches) so that the first timed setting is not penalised
    run_setting(spec, min(args.time, 0.2), "euler", {"dt": 0.1}, args.seed)
    bound = euler_bound(spec, args.seed)
    settings = {m: scale_to_bound(m, v, bound, args.quick) for m, v in settings.items()}
    log(f"{scene} n={n}: largest stable explicit-Euler dt ~ {bound:.3g}")
    ref = run_setting(spec, args.time, REFERENCE["method"],
                      {k: v for k, v in REFERENCE.items() if k != "method"}, args.seed)
    if ref["status"] != "ok":
        raise RuntimeError(f"reference run failed: {ref['message']}")
    check = run_setting(spec, args.time, REFERENCE_CHECK["method"],
                        {k: v for k, v in REFERENCE_CHECK.items() if k != "method"}, args.seed)
    x_ref = ref["positions"]
    reference = {"scene": scene, "n_cells": n, **REFERENCE,
                 "seconds": ref["seconds"], "substeps": ref["substeps_total"],
                 "displacement": rms(x_ref, positions),
                 "check_setting": label("rk23", REFERENCE_CHECK),
                 "check_error": rms(check["positions"], x_ref)
                 if check["status"] == "ok" else None}
    rows = []
    for method, method_settings in settings.items():
        for setting in method_settings:
            row = run_setting(spec, args.time, method, setting, args.seed, args.repeats)
            out = row.pop("positions")
            row.update(scene=scene, n_cells=n,
                       error=rms(out, x_ref) if out is not None else None)
            rows.append(row)
            err = f"{row['error']:.2e}" if row["error"] is not None else "unstable"
            log(f"  {scene} n={n} {method:8s} {row['setting']:18s} error {err:>9s}  "
                f"{row['seconds']:.3f} s")
    reference["euler_order"] = convergence_order(rows)
    return rows, reference


# --- summary ------------------------------------------------------------------------

def cheapest(rows: Sequence[dict[str, Any]], line: str, target: float) -> dict | None:
    """The fastest stable row of diagram line ``line`` with error ≤ ``target``."""
    ok = [r for r in rows if r["line"] == line and r["status"] == "ok"
          and r["error"] is not None and r["error"] <= target]
    return min(ok, key=lambda r: r["seconds"]) if ok else None


def summarise(rows: Sequence[dict[str, Any]], methods: Sequence[str]) -> list[dict[str, Any]]:
    """Per scene, size, target and line: the cheapest setting and its speed-up.

    The baseline is fixed-dt explicit Euler (line ``euler``: one Euler step per
    development step), at its own cheapest setting reaching the same target.
    """
    out = []
    keys = sorted({(r["scene"], r["n_cells"]) for r in rows}, key=lambda k: (k[1], k[0]))
    order = {m: i for i, m in enumerate(methods)}
    lines = sorted({r["line"] for r in rows if r["method"] in order},
                   key=lambda name: (order[name.split()[0]], name))
    for scene, n in keys:
        sub = [r for r in rows if r["scene"] == scene and r["n_cells"] == n]
        for target in TARGETS:
            euler = cheapest(sub, "euler", target)
            for line in lines:
                best = cheapest(sub, line, target)
                out.append({
                    "scene": scene, "n_cells": n, "target": target, "method": line,
                    "setting": best["setting"] if best else None,
                    "error": best["error"] if best else None,
                    "seconds": best["seconds"] if best else None,
                    "force_evals": best.get("force_evals") if best else None,
                    "speedup_vs_euler": (euler["seconds"] / best["seconds"]
                                         if best and euler else None),
                })
    return out


def readme_table(summary: Sequence[dict[str, Any]]) -> str:
    """Compact markdown for the README: per scene and target, each method's cheapest
    setting reaching it (error, ms, speed-up over fixed-dt Euler at that target)."""
    groups = {"euler": ["euler"], "euler substeps": ["euler substeps (dt 0.5)"],
              "rk23": ["rk23 (dt 0.1)", "rk23 (dt 0.5)"], "rkc": ["rkc (dt 0.1)", "rkc (dt 0.5)"],
              "implicit": ["implicit", "implicit cg_rtol (dt 0.5)"]}
    head = " | ".join(groups)
    lines = [f"| scene | cells | target | {head} |", "|---|---:|---:|" + "---|" * len(groups)]
    keys = sorted({(s["scene"], s["n_cells"], s["target"]) for s in summary},
                  key=lambda k: (-k[2], k[0], k[1]))
    for scene, n, target in keys:
        sub = {s["method"]: s for s in summary
               if (s["scene"], s["n_cells"], s["target"]) == (scene, n, target)}
        out = []
        for members in groups.values():
            found = [sub[m] for m in members if m in sub and sub[m]["seconds"] is not None]
            if not found:
                out.append("none reaches it")
                continue
            best = min(found, key=lambda s: s["seconds"])
            out.append(f"{best['setting']}: {best['error']:.1e}, "
                       f"{1e3 * best['seconds']:.0f} ms, **{best['speedup_vs_euler']:.2f}×**")
        lines.append(f"| {scene} | {n:,} | {target:g} | " + " | ".join(out) + " |")
    return "\n".join(lines)


def _fmt(v: Any, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def table(summary: Sequence[dict[str, Any]], references: Sequence[dict[str, Any]]) -> str:
    """The README's markdown tables."""
    lines = ["| scene | cells | target | method | cheapest setting | error | seconds "
             "| force evals | × vs euler |", "|---|---:|---:|---|---|---:|---:|---:|---:|"]
    for s in summary:
        lines.append(
            f"| {s['scene']} | {s['n_cells']:,} | {s['target']:g} | {s['method']} "
            f"| {s['setting'] or 'none reaches it'} | {_fmt(s['error'], '.2e')} "
            f"| {_fmt(s['seconds'], '.3f')} | {_fmt(s['force_evals'], 'd')} "
            f"| {_fmt(s['speedup_vs_euler'], '.2f')} |")
    lines += ["", "| scene | cells | displacement | reference | reference s | check error "
              "| euler order |", "|---|---:|---:|---|---:|---:|---:|"]
    for r in references:
        lines.append(
            f"| {r['scene']} | {r['n_cells']:,} | {r['displacement']:.4f} "
            f"| {r['method']} rtol={r['rtol']:g} dt={r['dt']:g} | {r['seconds']:.2f} "
            f"| {_fmt(r['check_error'], '.1e')} | {_fmt(r['euler_order'], '.2f')} |")
    return "\n".join(lines)


def plot(rows: Sequence[dict[str, Any]], path: Path, sim_time: float) -> bool:
    """Work-precision diagram (log error vs log s per time unit); False without matplotlib."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        log("matplotlib not installed: no PNG (pip install morphogen[plot])")
        return False
    scenes = sorted({r["scene"] for r in rows})
    sizes = sorted({r["n_cells"] for r in rows})
    fig, axes = plt.subplots(len(sizes), len(scenes), figsize=(4.4 * len(scenes),
                             3.8 * len(sizes)), squeeze=False)
    styles = {"euler": "o", "rk23": "s", "rkc": "^", "implicit": "D"}
    lines = sorted({r["line"] for r in rows})
    cells = [(axes[i][j], (scene, n)) for i, n in enumerate(sizes)
             for j, scene in enumerate(scenes)]
    for ax, (scene, n) in cells:
        for name in lines:
            pts = [r for r in rows if (r["scene"], r["n_cells"], r["line"]) == (scene, n, name)
                   and r["status"] == "ok" and r["error"]]
            if not pts:
                continue
            pts.sort(key=lambda r: r["seconds"])
            method = pts[0]["method"]
            style = ("--" if "substeps" in name or "(dt 0.1)" in name
                     else ":" if "cg_rtol" in name else "-")
            ax.loglog([r["seconds"] / sim_time for r in pts], [r["error"] for r in pts],
                      styles[method] + style, label=name, markersize=4,
                      color=f"C{list(styles).index(method)}")
        for target in TARGETS:
            ax.axhline(target, color="grey", lw=0.6, ls=":")
        ax.set_title(f"{scene}, {n:,} cells")
        ax.set_xlabel("wall seconds per simulated time unit")
        ax.set_ylabel("RMS position error at T (r_e)")
        ax.grid(True, which="both", lw=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


# --- the neighbour skin: measured on development outcomes -----------------------------

def shape_metrics(embryo: Any) -> dict[str, float]:
    """Outcome of growing blob: size, shape and mesh quality of the final embryo."""
    x = embryo.positions
    centred = x - x.mean(axis=0)
    extent = np.ptp(x, axis=0)
    sa = next(iter(embryo.genome.modules.values())).sa
    lengths = embryo.link_lengths()
    bearing = lengths <= sa.r_0
    return {
        "cells": float(embryo.n_cells),
        "steps": float(embryo.step),
        "radius_of_gyration": float(np.sqrt(np.mean(np.sum(centred ** 2, axis=1)))),
        "extent_ratio": float(extent.max() / extent.min()),
        "bearing_link_length": float(lengths[bearing].mean()),
        "links_per_cell": 2.0 * float(bearing.sum()) / embryo.n_cells,
        "energy_per_cell": float(embryo.energy) / embryo.n_cells,
    }


def stale_links(sim: Simulation) -> dict[str, float]:
    """How far the kept links are from a fresh Delaunay build at the final positions.

    Returns the fraction of force-bearing links (r ≤ r_0) that differ, and the RMS
    force difference relative to the RMS force magnitude of bearing links (k r_e).
    """
    from morphogen.plugins.links import link_cutoff

    from morphogen.neighbors import build_graph

    x = sim.state.positions.copy()
    ctx = next(iter(sim.contexts.values()))
    fresh = build_graph(x, link_cutoff(ctx), sim.state.column("module"), sim.step)
    r_0 = float(sim.sa_table["r_0"].min())

    def bearing(graph: Any) -> set[tuple[int, int]]:
        v = graph.vectors(x)
        r = np.sqrt(np.einsum("ij,ij->i", v, v))
        return {tuple(p) for p in graph.links[r <= r_0].tolist()}

    kept, new = bearing(sim.graph), bearing(fresh)
    f_kept = sim.total_force(x)
    old_graph, sim.data.graph = sim.graph, fresh
    try:
        f_new = sim.total_force(x)
    finally:
        sim.data.graph = old_graph
    return {"bearing_links_differing": len(kept ^ new) / max(len(new), 1),
            "force_error": rms(f_kept, f_new)}


class _BuildCounter:
    """Progress callback counting steps whose link graph is a new object."""

    def __init__(self) -> None:
        self.builds = 0
        self._last: Any = None

    def __call__(self, sim: Simulation) -> None:
        if sim.graph is not self._last:
            self.builds += 1
            self._last = sim.graph


def skin_study(skins: Sequence[float], seeds: Sequence[int]) -> list[dict[str, Any]]:
    """Grow blob.yaml with each skin and seed; outcomes, neighbour time, staleness."""
    rows = []
    for skin in skins:
        for seed in seeds:
            genome = base_genome()
            development = genome["development"]
            development["numerics"] = {**development.get("numerics", {}), "skin": skin}
            sim = Simulation(genome, seed=seed)
            counter = _BuildCounter()
            t0 = time.perf_counter()
            embryo = sim.run(progress=counter)
            seconds = time.perf_counter() - t0
            rows.append({"skin": skin, "seed": seed, "seconds": seconds,
                         "neighbours_s": sim.timings["neighbours"],
                         "rebuilds": counter.builds, **shape_metrics(embryo),
                         **stale_links(sim)})
            log(f"  skin {skin:g} seed {seed}: {seconds:.2f} s, {counter.builds} link builds, "
                f"{embryo.step} steps")
    return rows


def skin_table(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown: per skin, the mean outcome over seeds and its shift from skin 0."""
    metrics = ("steps", "radius_of_gyration", "extent_ratio", "bearing_link_length",
               "links_per_cell", "energy_per_cell")
    skins = sorted({r["skin"] for r in rows})
    ref = [r for r in rows if r["skin"] == skins[0]]
    spread = {m: float(np.std([r[m] for r in ref])) for m in metrics}
    base = {m: float(np.mean([r[m] for r in ref])) for m in metrics}
    lines = ["| skin | seconds | neighbours s | steps with a link build | steps | R_g "
             "| extent ratio | bearing length | links/cell | stale bearing links | force error "
             "| largest shift / seed spread |", "|---:" * 12 + "|"]
    for skin in skins:
        sub = [r for r in rows if r["skin"] == skin]

        def mean(key: str, sub: list = sub) -> float:
            return float(np.mean([r[key] for r in sub]))

        shift = max(abs(mean(m) - base[m]) / spread[m] if spread[m] > 0 else 0.0
                    for m in metrics)
        lines.append(
            f"| {skin:g} | {mean('seconds'):.2f} | {mean('neighbours_s'):.2f} "
            f"| {mean('rebuilds'):.0f} | {mean('steps'):.0f} | {mean('radius_of_gyration'):.3f} "
            f"| {mean('extent_ratio'):.3f} | {mean('bearing_link_length'):.4f} "
            f"| {mean('links_per_cell'):.2f} | {100 * mean('bearing_links_differing'):.2f}% "
            f"| {mean('force_error'):.1e} | {shift:.2f} |")
    return "\n".join(lines)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("out/precision"),
                        help="directory for work_precision.json/.png (default out/precision)")
    parser.add_argument("--quick", action="store_true",
                        help="10^3 cells, fewer settings (under a minute)")
    parser.add_argument("--sizes", type=lambda s: int(float(s)), nargs="+", default=None,
                        metavar="N", help="cell counts (default 1000 10000; --quick 1000)")
    parser.add_argument("--scenes", nargs="+", default=["lattice", "blob", "stiff"],
                        choices=["lattice", "blob", "stiff"])
    parser.add_argument("--stiffness", type=float, default=100.0,
                        help="k of the stiff core of scene stiff, in units of blob's k "
                        "(default 100)")
    parser.add_argument("--methods", nargs="+", default=list(FULL_SETTINGS),
                        choices=list(FULL_SETTINGS))
    parser.add_argument("--time", type=float, default=2.0, help="simulated time T (default 2)")
    parser.add_argument("--jitter", type=float, default=0.05,
                        help="lattice jitter per coordinate, units of r_e (default 0.05)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--skins", type=float, nargs="*", default=None,
                        help="neighbour skins of the development study (default 0 0.05 0.1 "
                        "0.2 0.3 0.5; --quick 0 0.2 0.5; none: skip it)")
    parser.add_argument("--skin-seeds", type=int, default=None,
                        help="seeds per skin (default 4; --quick 2)")
    parser.add_argument("--from-json", type=Path, default=None, metavar="JSON",
                        help="redraw the PNG and print the tables of an earlier run's JSON "
                        "(nothing is run)")
    parser.add_argument("--repeats", type=int, default=None,
                        help="timed runs per setting, fastest kept (default 2; --quick 1)")
    args = parser.parse_args(argv)
    if args.repeats is None:
        args.repeats = 1 if args.quick else 2
    if args.skins is None:
        args.skins = [0.0, 0.2] if args.quick else [0.0, 0.05, 0.1, 0.2, 0.3, 0.5]
    if args.skin_seeds is None:
        args.skin_seeds = 1 if args.quick else 4
    if args.sizes is None:
        args.sizes = [1000] if args.quick else [1000, 10000]
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    if args.from_json is not None:
        report = json.loads(args.from_json.read_text(encoding="utf-8"))
        plot(report["rows"], args.from_json.with_suffix(".png"), report["time"])
        print(readme_table(report["summary"]) + "\n\n" + table(report["summary"],
                                                               report["reference"]))
        if report.get("skin"):
            print("\n" + skin_table(report["skin"]))
        return 0
    t_all = time.perf_counter()
    args.out.mkdir(parents=True, exist_ok=True)
    base = QUICK_SETTINGS if args.quick else FULL_SETTINGS
    settings = {m: base[m] for m in args.methods}
    rows: list[dict[str, Any]] = []
    references: list[dict[str, Any]] = []
    for n in args.sizes:
        for scene in args.scenes:
            scene_rows, reference = bench_scene(scene, n, args, settings)
            rows += scene_rows
            references.append(reference)
    summary = summarise(rows, args.methods)
    skin_rows = []
    if args.skins:
        log(f"skin study: blob.yaml, skins {args.skins}, {args.skin_seeds} seeds")
        skin_rows = skin_study(args.skins, range(args.skin_seeds))
    report = {
        "benchmark": "work_precision",
        "command": [Path(sys.executable).name, *sys.argv],
        "options": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "morphogen": morphogen.__version__, "platform": platform.platform(),
                    "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")},
        "time": args.time,
        "reference": references,
        "rows": rows,
        "summary": summary,
        "skin": skin_rows,
        "wall_seconds": time.perf_counter() - t_all,
    }
    path = args.out / "work_precision.json"
    path.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    png = args.out / "work_precision.png"
    plotted = plot(rows, png, args.time)
    print(readme_table(summary) + "\n\n" + table(summary, references), flush=True)
    if skin_rows:
        print("\n" + skin_table(skin_rows), flush=True)
    log(f"wrote {path}{' and ' + str(png) if plotted else ''} "
        f"({report['wall_seconds']:.1f} s in all)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
