"""Is ``mujoco.rollout`` worth it for a batch of bodies? B runs of one body, three ways.

The body (the shipped quadruped at ``--seed``) is stepped ``--seconds`` in B runs
(``--batch``; a worker's batch of candidates that share a body and differ in their
gaits), every run on its own gait clock shifted by a fraction of the period:

- **world**: the MuJoCo world of ``physics.backend: mujoco`` (its springs applied
  between ``mj_step1`` and ``mj_step2``, the controllers each frame), one run after
  the other: what a worker does now;
- **loop**: the exported MJCF (MuJoCo's own tendon springs, the muscles as its
  actuators), one ``MjData``, a frame's ``mj_step`` calls per run with the frame's
  controls;
- **rollout**: that model on ``mujoco.rollout`` with ``--threads`` threads, one call
  per frame for all B runs (the controls of a frame computed for every run between
  calls: rollout steps open-loop controls). A call starts from the state it is given
  (``mjSTATE_FULLPHYSICS``: no solver warm start), so each frame starts the solver
  cold, and loop does the same.

rollout must give loop's states bit for bit (checked and printed). Reports the
CPU and wall seconds of each and the steps per second. Writes OUT/bench_rollout.json.

    .venv/bin/python tools/bench_rollout.py --batch 4 --seconds 1 --threads 1,2
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv: list[str] | None = None) -> int:
    import morphogen
    from morphogen.physics import compile_body, load_scene
    from morphogen.physics.mujoco_batch import MuscleModel, loop_frames, rollout_frames
    from morphogen.physics.plan import make_plan

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--genome", default="genomes/quadruped.yaml")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--batch", type=int, default=4)
    parser.add_argument("--seconds", type=float, default=1.0)
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--out", type=Path, default=Path("out/bench_rollout"))
    args = parser.parse_args(argv)
    embryo = morphogen.develop(args.genome, seed=args.seed)
    body, settings = compile_body(embryo), embryo.genome.physics.model_copy(
        update={"backend": "mujoco"})
    scene = load_scene("floor")
    plan = make_plan(body, settings, dissolve_flesh=False, rng=np.random.default_rng(0))
    muscles = MuscleModel(plan, body, settings, scene)
    period = body.schedules[0].period if body.schedules else 1.0
    shifts = np.arange(args.batch) * period / max(args.batch, 1)
    frames, sub = round(args.seconds / settings.dt), settings.substeps
    ramp = embryo.genome.controller.gait.ramp
    schedule = [muscles.controls(np.array([[s.activation(f * settings.dt + dt, ramp)
                                             for s in body.schedules] for dt in shifts]))
                for f in range(frames)]
    out: dict[str, Any] = {"batch": args.batch, "seconds": args.seconds,
                           "steps": args.batch * frames * sub}

    def timed(label: str, fn: Any) -> Any:
        c0, w0 = time.process_time(), time.perf_counter()
        result = fn()
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        out[label] = {"cpu_s": cpu, "wall_s": wall, "steps_per_s": out["steps"] / wall}
        print(f"{label:12s} {cpu:7.2f} s CPU {wall:7.2f} s wall "
              f"{out['steps'] / wall:9.0f} steps/s", file=sys.stderr, flush=True)
        return result

    def world_runs() -> None:
        for dt in shifts:
            shifted = [dataclasses.replace(s, phase=(s.phase + dt / s.period) % 1.0)
                       for s in body.schedules]
            moved = dataclasses.replace(body, schedules=type(body.schedules)(shifted))
            morphogen.behave(moved, scene, seconds=args.seconds, seed=0, settings=settings)

    morphogen.behave(body, scene, seconds=0.05, seed=0, settings=settings)  # compile, cache
    timed("world", world_runs)
    reference = timed("loop", lambda: loop_frames(muscles, schedule, sub))
    for threads in [int(t) for t in args.threads.split(",")]:
        got = timed(f"rollout x{threads}", lambda threads=threads: rollout_frames(
            muscles, schedule, sub, threads))
        same = bool(np.array_equal(got, reference))
        out[f"rollout x{threads}"]["same_as_loop"] = same
        print(f"rollout x{threads}: the loop's states bit for bit: {same}", file=sys.stderr)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_rollout.json").write_text(json.dumps(out, indent=1))
    print(f"| {args.batch} runs x {args.seconds:g} s ({out['steps']} steps) | CPU s | wall s "
          "| steps/s |\n|---|---:|---:|---:|")
    for label in [k for k in out if isinstance(out[k], dict)]:
        r = out[label]
        print(f"| {label} | {r['cpu_s']:.2f} | {r['wall_s']:.2f} | {r['steps_per_s']:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
