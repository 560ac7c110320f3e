"""PyBullet against MuJoCo on one body: the 10 s walk, side by side, and where it goes.

Grows the shipped quadruped once (``--seed``), then runs its gait ``--seconds`` on the
floor in each backend, ``--rounds`` times alternately in this one process (the same
machine, the same load), and reports the CPU seconds of each run (the process's,
``time.process_time``) and the median per backend. Then one more MuJoCo run under
cProfile: the share of the walk spent in MuJoCo's step (its two halves), in the
cells' springs and the forces on the bodies, in the controllers, and in the rest
(the stepping loop, sensing, samples). ``--step-costs``: the CPU time of one
step of the MuJoCo world with and without its rigid settings. Writes
OUT/bench_backends.json.

    .venv/bin/python tools/bench_backends.py --rounds 3 --step-costs --out out/bench_backends
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import statistics
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

#: Where a profiled MuJoCo walk spends its time: label -> functions (file suffix, name).
PARTS = {
    "MuJoCo mj_step1 (positions, contacts, velocities)": [("", "mj_step1")],
    "MuJoCo mj_step2 (solver, integration)": [("", "mj_step2")],
    "MuJoCo mj_step (one call)": [("", "mj_step")],
    "MuJoCo mj_kinematics (state read each frame)": [("", "mj_kinematics")],
    "springs and body forces (compiled)": [("springs.py", "spring_forces"),
                                           ("rigid_state.py", "apply_forces"),
                                           ("rigid_state.py", "read_cells")],
    "controllers (gait, reflexes)": [("controller.py", "act")],
}


def walk(body: Any, settings: Any, seconds: float, backend: str) -> tuple[float, float]:
    """(CPU s, distance m) of one walk of ``body`` in ``backend``."""
    from morphogen.physics import behave

    chosen = settings.model_copy(update={"backend": backend})
    t0 = time.process_time()
    result = behave(body, "floor", seconds=seconds, seed=0, settings=chosen)
    return time.process_time() - t0, float(result.metrics["distance"])


def profile(body: Any, settings: Any, seconds: float) -> dict[str, float]:
    """Seconds of a profiled MuJoCo walk in each of :data:`PARTS` (inclusive), and
    its total."""
    from morphogen.physics import behave

    chosen = settings.model_copy(update={"backend": "mujoco"})
    prof = cProfile.Profile()
    prof.enable()
    behave(body, "floor", seconds=seconds, seed=0, settings=chosen)
    prof.disable()
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    total = sum(tt for (_, _, _), (_, _, tt, _, _) in stats.items())
    out = {"total": total}
    for label, wanted in PARTS.items():
        out[label] = sum(ct for (file, _, name), (_, _, _, ct, _) in stats.items()
                         for suffix, fn in wanted if (name == fn and file.endswith(suffix))
                         or (name == f"<built-in method mujoco._functions.{fn}>"))
    return out


#: ``--step-costs``: MuJoCo worlds whose step is timed, and their physics.mujoco fields.
STEP_ROWS = {
    "rigid (the default)": {},
    "soft (MuJoCo's own contacts and hinges)": {"contact_timeconst": 0.02,
        "contact_impedance": (0.9, 0.95, 0.001), "hinge_timeconst": 0.02,
        "rolling_friction": False, "noslip_iterations": 0},
    "rigid without the no-slip pass": {"noslip_iterations": 0},
    "rigid with three-dimensional contacts": {"rolling_friction": False},
}


def step_costs(body: Any, settings: Any, steps: int = 1500) -> dict[str, float]:
    """CPU ms of one step of each :data:`STEP_ROWS` world, the body standing (its
    springs at rest length, after 300 steps of settling)."""
    import numpy as np

    from morphogen.physics import load_scene
    from morphogen.physics.mujoco_world import MujocoWorld
    from morphogen.physics.plan import make_plan

    out = {}
    for label, fields in STEP_ROWS.items():
        chosen = settings.model_copy(update={"backend": "mujoco", "mujoco": (
            settings.mujoco.model_copy(update=fields))})
        plan = make_plan(body, chosen, dissolve_flesh=False, rng=np.random.default_rng(0))
        with MujocoWorld(plan, load_scene("floor"), chosen) as world:
            rest = plan.rest.copy()
            for _ in range(300):
                world.advance(rest)
            t0 = time.process_time()
            for _ in range(steps):
                world.advance(rest)
            out[label] = 1e3 * (time.process_time() - t0) / steps
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--genome", default="genomes/quadruped.yaml")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("out/bench_backends"))
    parser.add_argument("--step-costs", action="store_true",
                        help="also time one step of MuJoCo worlds with and without the "
                        "rigid settings (STEP_ROWS)")
    args = parser.parse_args(argv)
    import morphogen
    from morphogen.physics import compile_body

    embryo = morphogen.develop(args.genome, seed=args.seed)
    body, settings = compile_body(embryo), embryo.genome.physics
    for backend in ("constraints", "mujoco"):  # compilation and caches: not timed
        walk(body, settings, 0.1, backend)
    runs: dict[str, list[float]] = {"constraints": [], "mujoco": []}
    distance: dict[str, float] = {}
    for r in range(args.rounds):
        for backend in runs:
            cpu, distance[backend] = walk(body, settings, args.seconds, backend)
            runs[backend].append(cpu)
            print(f"round {r}: {backend:11s} {cpu:6.2f} s CPU, distance "
                  f"{distance[backend]:.3f} m", file=sys.stderr, flush=True)
    median = {b: statistics.median(v) for b, v in runs.items()}
    parts = profile(body, settings, args.seconds)
    summary = {"seed": args.seed, "seconds": args.seconds, "cpu_s": runs,
               "median_cpu_s": median, "distance_m": distance,
               "mujoco_speedup": median["constraints"] / median["mujoco"],
               "profile_s": parts,
               "step_ms": step_costs(body, settings) if args.step_costs else None}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_backends.json").write_text(json.dumps(summary, indent=1))
    print(f"| {args.seconds:g} s walk, seed {args.seed} | CPU s (median of {args.rounds}) "
          "| distance m |\n|---|---:|---:|")
    for backend, label in (("constraints", "PyBullet"), ("mujoco", "MuJoCo")):
        print(f"| {label} | {median[backend]:.2f} | {distance[backend]:.2f} |")
    print(f"\nMuJoCo is {summary['mujoco_speedup']:.2f}x PyBullet's speed.\n")
    print(f"| profiled MuJoCo walk ({parts['total']:.2f} s under cProfile) | s | share |"
          "\n|---|---:|---:|")
    for label in PARTS:
        if parts[label] > 0:
            print(f"| {label} | {parts[label]:.2f} | {parts[label] / parts['total']:.0%} |")
    if summary["step_ms"]:
        print("\n| MuJoCo world, standing | CPU ms per step |\n|---|---:|")
        for label, ms in summary["step_ms"].items():
            print(f"| {label} | {ms:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
