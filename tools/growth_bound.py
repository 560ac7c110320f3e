"""How much faster can growth get by faster links and faster settling alone?

Grows a genome (seed 0, after a 50-step warm-up at seed 1) with the code of a
git revision and with the working tree's, alternating the two, and splits each
growth's wall time three ways: the neighbours stage (Delaunay builds and the
link graph, every step), the other stages of the steps after the last birth
(settling), and the rest (the other stages while cells are still born:
patterning, expression, division, mechanics). A backend that built links in
no time and a minimiser that settled in no time would leave the rest, so

    bound = revision's wall / revision's rest

is the largest speed-up over the revision that links and settling can give;
a larger one needs the rest itself faster. Writes ``DIR/growth_bound.json``.

    .venv/bin/python tools/growth_bound.py --against a47c1cc --genome q_a47.yaml --time 3

Exit status 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from same_embryos import alternating, revision_workspace

#: Run in a fresh interpreter: one growth after a warm-up, its time split by stage and
#: by phase (up to and including the last birth, then settling), s.
SPLIT = r"""
import json, sys, time, yaml
import numpy as np
from morphogen.scheduler import Simulation
with open(sys.argv[1]) as f:
    genome = yaml.safe_load(f)
genome.pop("expect", None)  # what the genome is for: not read by development
Simulation(genome, seed=1).run(50)
marks = []
def mark(sim):
    marks.append((len(sim.state.positions), time.perf_counter(), dict(sim.timings)))
sim = Simulation(genome, seed=0)
t0 = time.perf_counter()
sim.run(progress=mark)
wall = time.perf_counter() - t0
cells = np.array([m[0] for m in marks])
before_last = np.flatnonzero(cells != cells[-1])  # steps before the final count
last = int(before_last[-1]) + 1 if len(before_last) else 0
at_last = marks[last]
settle = marks[-1][1] - at_last[1]
settle_links = marks[-1][2]["neighbours"] - at_last[2]["neighbours"]
links = marks[-1][2]["neighbours"]
print(json.dumps({"wall": wall, "steps": len(marks), "last_birth_step": last + 1,
                  "cells": int(cells[-1]), "neighbours": links,
                  "settling_other": settle - settle_links,
                  "rest": wall - links - (settle - settle_links)}))
"""


def split(genome: Path, repeats: int, old: Path, work: Path) -> dict[str, dict[str, float]]:
    """Median split of ``repeats`` growths per version (alternating), s."""
    return alternating(SPLIT, str(genome), repeats, old, work, what="growth_bound")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--against", required=True, metavar="REV",
                        help="git revision whose growth is split and bounded")
    parser.add_argument("--genome", type=Path, required=True, help="genome file to grow")
    parser.add_argument("--time", type=int, default=3, metavar="N",
                        help="growths per version, alternating (medians reported)")
    parser.add_argument("--out", type=Path, default=Path("out/growth_bound"))
    args = parser.parse_args(argv)
    if args.time < 1:
        parser.error("--time must be >= 1")
    if not args.genome.is_file():
        parser.error(f"--genome: no genome file {args.genome}")
    args.out.mkdir(parents=True, exist_ok=True)
    with revision_workspace(parser, args.against, "growth_bound") as (old, work):
        try:
            times = split(args.genome.resolve(), args.time, old, work)
        except RuntimeError as exc:
            print(f"growth_bound: a version failed to grow the genome:\n{exc}", file=sys.stderr)
            return 1
    rev, now = times["revision"], times["working tree"]
    report: dict[str, Any] = {"against": args.against, "genome": str(args.genome),
                              "repeats": args.time, "split": times,
                              "ratio": rev["wall"] / now["wall"],
                              "bound": rev["wall"] / rev["rest"]}
    (args.out / "growth_bound.json").write_text(json.dumps(report, indent=1) + "\n")
    print(f"{args.genome.name}, seed 0: medians of {args.time} alternating growths, s\n")
    print(f"| | {args.against} | working tree |\n|---|---:|---:|")
    for key in ("wall", "neighbours", "settling_other", "rest", "steps", "last_birth_step",
                "cells"):
        digits = 0 if key in ("steps", "last_birth_step", "cells") else 3
        print(f"| {key} | {rev[key]:.{digits}f} | {now[key]:.{digits}f} |")
    print(f"\nworking tree {report['ratio']:.2f}x faster than {args.against}; links and "
          f"settling in no time would make it at most {report['bound']:.2f}x")
    print(f"wrote {args.out / 'growth_bound.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
