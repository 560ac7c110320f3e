"""The fixed cost of a development step at a given size, against a git revision.

Grows a genome (the quadruped by default) with ``development.limits.max_cells`` set to
``--cells``, so that it stops dividing there, then times ``--steps`` more
steps of the full step protocol (signals, expression, fields, division,
mechanics: every stage runs; no cell is born), after a whole growth in the
same process (numba's loops loaded, as in a sweep's worker). Both versions
run in fresh processes, alternating, ``--repeats`` times each; prints the
median milliseconds per step, in all and per stage. Writes
``DIR/step_cost.json``.

    .venv/bin/python tools/step_cost.py --against a7c946b
    .venv/bin/python tools/step_cost.py --against a7c946b --cells 400 --repeats 5

Exit status 1 when a version fails, 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from same_embryos import alternating, revision_workspace

ROOT = Path(__file__).resolve().parents[1]

#: Run in a fresh interpreter: a whole growth (loads every loop), then the timed steps.
STEPS = r"""
import json, sys, time, yaml, morphogen
from morphogen.scheduler import Simulation
with open(sys.argv[1]) as f:
    genome = yaml.safe_load(f)
genome.pop("expect", None)
cells, steps = int(sys.argv[2]), int(sys.argv[3])
morphogen.develop(genome, seed=1)
limits = (genome["development"].setdefault("limits", {}) if "development" in genome
          else genome.setdefault("run", {}))   # genome version 2, or a revision's version 1
limits.update(max_cells=cells, settle_speed=None, max_steps=10**6)
sim = Simulation(genome, seed=0)
sim.start()
while sim.state.n < cells:
    if sim.step_once() or sim.step > 20000:
        sys.exit(f"the embryo stopped at {sim.state.n} cells, before {cells}")
for _ in range(20):   # the last divisions' links settle
    sim.step_once()
before, t0 = dict(sim.timings), time.perf_counter()
for _ in range(steps):
    sim.step_once()
wall = time.perf_counter() - t0
out = {"step": 1e3 * wall / steps}
out.update({k: 1e3 * (v - before[k]) / steps for k, v in sim.timings.items()})
print(json.dumps(out))
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--against", required=True, metavar="REV",
                        help="git revision whose code is compared with the working tree's")
    parser.add_argument("--genome", type=Path, default=ROOT / "genomes" / "quadruped.yaml")
    parser.add_argument("--cells", type=int, default=100, help="size the embryo stops at")
    parser.add_argument("--steps", type=int, default=300, help="steps timed per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs per version")
    parser.add_argument("--out", type=Path, default=Path("out/step_cost"))
    args = parser.parse_args(argv)
    if args.cells < 2 or args.steps < 1 or args.repeats < 1:
        parser.error("--cells must be >= 2, --steps and --repeats >= 1")
    if not args.genome.is_file():
        parser.error(f"--genome: no genome file {args.genome}")
    args.out.mkdir(parents=True, exist_ok=True)
    with revision_workspace(parser, args.against, "step_cost") as (old, work):
        try:
            times = alternating(STEPS, str(args.genome.resolve()), args.repeats, old, work,
                                extra=(str(args.cells), str(args.steps)), what="steps")
        except RuntimeError as exc:
            print(f"step_cost: a version failed:\n{exc}", file=sys.stderr)
            return 1
    report = {"against": args.against, "genome": str(args.genome), "cells": args.cells,
              "steps": args.steps, "repeats": args.repeats, "ms_per_step": times}
    (args.out / "step_cost.json").write_text(json.dumps(report, indent=1) + "\n")
    print(f"{args.genome.stem} at {args.cells} cells: ms per step, medians of "
          f"{args.repeats} alternating runs of {args.steps} steps\n")
    print(f"| | {args.against} | working tree | ratio |\n|---|---:|---:|---:|")
    old_t, new_t = times["revision"], times["working tree"]
    for key in old_t:
        ratio = f"{old_t[key] / new_t[key]:.2f}x" if new_t[key] > 0 else "-"
        print(f"| {key} | {old_t[key]:.3f} | {new_t[key]:.3f} | {ratio} |")
    print(f"\nwrote {args.out / 'step_cost.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
