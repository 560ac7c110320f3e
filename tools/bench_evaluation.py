"""What one evaluation costs: grow the quadruped, walk it 10 s on the floor; against a revision.

One evaluation is what a sweep or an evolution pays per candidate and seed:
``develop`` then ``behave`` (the stages of :mod:`morphogen.pipeline`; a revision
before them runs its ``morphogen.develop`` and ``morphogen.behave``). Each run is
a fresh interpreter that first grows and walks a warm-up body (seed 1; imports,
numba's compiled loops and pybullet loaded, as in a long-lived worker), then
times the evaluation of
``--seed`` (default 0), split into growth and behaviour, in wall and CPU seconds. Runs
alternate between the revision and the working tree (``--repeats`` pairs) so that
both see the same machine load; prints the medians (``--fastest``: the fastest run
of each, which a machine whose speed drifts disturbs least) and their ratio, and
writes ``DIR/bench_evaluation.json``.

    .venv/bin/python tools/bench_evaluation.py --against a7c946b --repeats 5
    .venv/bin/python tools/bench_evaluation.py --against HEAD~3 --seconds 2 --genome blob
    .venv/bin/python tools/bench_evaluation.py --against b433187 --own-genome --repeats 9 --fastest

Exit status 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from same_embryos import alternating, revision_workspace  # noqa: E402

from morphogen.shipped import resolve  # noqa: E402

#: Run in a fresh interpreter: a warm-up evaluation (seed 1), then the timed one.
EVALUATION = r"""
import json, sys, time, yaml
try:  # the stages of morphogen run, sweeps and evolve
    from morphogen.pipeline import behave, develop
except ImportError:  # a revision before them: its public develop and behave
    from morphogen import develop
    from morphogen.physics.embryo_run import behave
with open(sys.argv[1]) as f:
    genome = yaml.safe_load(f)
genome.pop("expect", None)
seconds, seed = float(sys.argv[2]), int(sys.argv[3])
behave(develop(genome, seed=1), "floor", seconds=min(seconds, 1.0), seed=0)
t0, c0 = time.perf_counter(), time.process_time()
embryo = develop(genome, seed=seed)
t1, c1 = time.perf_counter(), time.process_time()
behave(embryo, "floor", seconds=seconds, seed=0)
t2, c2 = time.perf_counter(), time.process_time()
print(json.dumps({"grow_s": t1 - t0, "behave_s": t2 - t1, "evaluation_s": t2 - t0,
                  "grow_cpu_s": c1 - c0, "behave_cpu_s": c2 - c1, "evaluation_cpu_s": c2 - c0}))
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", required=True, metavar="REV",
                        help="the git revision to compare with")
    parser.add_argument("--genome", default="quadruped",
                        help="a shipped genome's name or a file (default quadruped)")
    parser.add_argument("--seed", type=int, default=0, help="development seed (default 0)")
    parser.add_argument("--seconds", type=float, default=10.0, help="walk, s (default 10)")
    parser.add_argument("--repeats", type=int, default=5, help="pairs of runs (default 5)")
    parser.add_argument("--own-genome", action="store_true",
                        help="each version evaluates its own copy of the shipped --genome "
                        "(the revision's genomes/NAME.yaml): what evaluating the shipped "
                        "genome cost then and costs now")
    parser.add_argument("--fastest", action="store_true",
                        help="report each version's fastest run instead of the median")
    parser.add_argument("--out", type=Path, default=Path("out/bench_evaluation"))
    args = parser.parse_args(argv)
    if args.repeats < 1 or not args.seconds > 0 or args.seed < 0:
        parser.error("--repeats must be >= 1, --seconds > 0 and --seed >= 0")
    genome = resolve(args.genome)  # a file, or a shipped genome's name
    if not genome.is_file():
        parser.error(f"--genome {args.genome}: no such file or shipped genome")
    with revision_workspace(parser, args.against, "bench_evaluation") as (source, work):
        old_genome, new_genome = str(genome.resolve()), None
        if args.own_genome:
            try:
                own = source / genome.resolve().relative_to(ROOT)
            except ValueError:
                parser.error(f"--own-genome: --genome {args.genome} is not a file of "
                             "this repository")
            if not own.is_file():
                parser.error(f"--own-genome: {args.against} has no {own.relative_to(source)}")
            old_genome, new_genome = str(own), str(genome.resolve())
        try:
            medians = alternating(EVALUATION, old_genome, args.repeats, source,
                                  work, new_genome=new_genome,
                                  extra=(str(args.seconds), str(args.seed)),
                                  what="evaluation",
                                  statistic=min if args.fastest else statistics.median)
        except RuntimeError as exc:
            print(f"bench_evaluation: a version failed:\n{exc}", file=sys.stderr)
            return 1
    old, new = medians["revision"], medians["working tree"]
    ratios = {k: old[k] / new[k] for k in old}
    kind = "fastest" if args.fastest else "median"
    print(f"| {kind} of {args.repeats} | {args.against} | working tree | faster |")
    print("|---|---:|---:|---:|")
    for key in ("grow_s", "behave_s", "evaluation_s", "grow_cpu_s", "behave_cpu_s",
                "evaluation_cpu_s"):
        print(f"| {key} | {old[key]:.3f} | {new[key]:.3f} | {ratios[key]:.2f}x |")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_evaluation.json").write_text(json.dumps(
        {"against": args.against, "genome": str(genome), "own_genome": args.own_genome,
         "seed": args.seed,
         "seconds": args.seconds, "repeats": args.repeats, "statistic": kind,
         "medians": medians,
         "ratios": ratios}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
