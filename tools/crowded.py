"""A crowded machine: many runs and sweeps at once give what each gives alone.

Starts ``--runs`` ``morphogen run`` processes (development seeds 0, 1, ...; each
into its own folder, with ``--physics floor`` unless ``--no-physics``) and
``--sweeps`` ``morphogen sweep`` processes (each its own folder and Dask cluster
of one worker) all at once, waits for all, then runs each again alone, one
after another, into other folders, and compares: every embryo array, every
behaviour metric but the wall times, every sweep's results table but its
timing columns. Prints the wall times (together, and the sum alone) and
whether everything is equal; writes ``DIR/crowded.json``. Exit status 1 when
anything failed or differs.

    .venv/bin/python tools/crowded.py --runs 8 --sweeps 2 --out out/crowded
    .venv/bin/python tools/crowded.py --runs 4 --sweeps 0 --genome disc2d --no-physics
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: Result columns that measure the machine, not the evaluation.
TIMING = ("develop_s", "behave_s", "worker", "wall_seconds")


def run_command(genome: str, seed: int, out: Path, physics: bool, steps: int | None
                ) -> list[str]:
    cmd = [sys.executable, "-m", "morphogen.cli", "run", genome, "--seed", str(seed),
           "--out", str(out), "--quiet"]
    if steps is not None:
        cmd += ["--steps", str(steps)]
    return cmd + (["--physics", "floor", "--seconds", "2"] if physics else [])


def sweep_command(genome: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "morphogen.cli", "sweep", str(genome), "--out", str(out),
            "--vary", "physics.muscle_stiffness=15000,20000", "--repeats", "2",
            "--seconds", "0.5", "--workers", "1", "--quiet", "--no-plots"]


def small_genome(folder: Path) -> Path:
    """The quadruped with a 3-hop body (about 30 cells): a sweep of seconds."""
    import yaml

    from morphogen.search.paths import plain
    from morphogen.shipped import genome_path

    data = plain(yaml.safe_load(genome_path("quadruped").read_text()))
    data["development"]["modules"]["body"]["behaviours"]["gradients"]["g_max"] = 3
    data.pop("expect", None)
    path = folder / "small.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def launch(commands: list[list[str]]) -> tuple[float, list[int]]:
    """Run the commands at once; the wall time and their exit codes."""
    t0 = time.perf_counter()
    procs = [subprocess.Popen(c, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
             for c in commands]
    codes = [p.wait() for p in procs]
    for p, code in zip(procs, codes, strict=True):
        if code != 0 and p.stderr is not None:
            print(p.stderr.read().decode(errors="replace")[-400:], file=sys.stderr)
    return time.perf_counter() - t0, codes


def one_by_one(commands: list[list[str]]) -> tuple[float, list[int]]:
    t0 = time.perf_counter()
    codes = [subprocess.run(c, capture_output=True, check=False).returncode for c in commands]
    return time.perf_counter() - t0, codes


def same_run(a: Path, b: Path) -> list[str]:
    """What differs between two runs' folders (arrays of embryo.npz, physics metrics)."""
    diff = []
    with np.load(a / "embryo.npz") as x, np.load(b / "embryo.npz") as y:
        diff += [f"embryo {k}" for k in sorted(set(x.files) | set(y.files))
                 if k not in x.files or k not in y.files or not np.array_equal(x[k], y[k])]
    pa = json.loads((a / "summary.json").read_text()).get("physics")
    pb = json.loads((b / "summary.json").read_text()).get("physics")
    if (pa is None) != (pb is None):
        diff.append("physics: only one ran")
    elif pa is not None:
        diff += [f"physics {k}" for k in sorted(set(pa) | set(pb))
                 if k not in TIMING and pa.get(k) != pb.get(k)]
    return diff


def same_sweep(a: Path, b: Path) -> list[str]:
    """Rows of two sweeps' results.csv that differ, timing columns left out."""
    def rows(folder: Path) -> list[dict[str, str]]:
        with open(folder / "results.csv", newline="") as f:
            return [{k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader(f)]
    ra, rb = rows(a), rows(b)
    if len(ra) != len(rb):
        return [f"results.csv: {len(ra)} rows against {len(rb)}"]
    return [f"results.csv row {i}" for i, (x, y) in enumerate(zip(ra, rb, strict=True))
            if x != y]


def crowded(out: Path, runs: int, sweeps: int, genome: str, physics: bool,
            steps: int | None = None) -> dict[str, Any]:
    """Everything at once, then one by one; the comparison (see the module)."""
    out.mkdir(parents=True, exist_ok=True)
    small = small_genome(out) if sweeps else None
    jobs: dict[str, list[list[str]]] = {"together": [], "alone": []}
    for label in jobs:
        jobs[label] = [run_command(genome, s, out / label / f"run{s}", physics, steps)
                       for s in range(runs)]
        jobs[label] += [sweep_command(small, out / label / f"sweep{k}")  # type: ignore[arg-type]
                        for k in range(sweeps)]
    together, codes_t = launch(jobs["together"])
    alone, codes_a = one_by_one(jobs["alone"])
    differs = {}
    for s in range(runs):
        if codes_t[s] == 0 and codes_a[s] == 0:
            differs[f"run{s}"] = same_run(out / "together" / f"run{s}", out / "alone" / f"run{s}")
    for k in range(sweeps):
        i = runs + k
        if codes_t[i] == 0 and codes_a[i] == 0:
            differs[f"sweep{k}"] = same_sweep(out / "together" / f"sweep{k}",
                                              out / "alone" / f"sweep{k}")
    failed = [i for i, (a, b) in enumerate(zip(codes_t, codes_a, strict=True)) if a or b]
    return {"runs": runs, "sweeps": sweeps, "genome": genome, "physics": physics,
            "together_s": together, "alone_s": alone, "exit_codes_together": codes_t,
            "exit_codes_alone": codes_a, "failed": failed,
            "differs": {k: v for k, v in differs.items() if v},
            "equal": not failed and not any(differs.values())}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--sweeps", type=int, default=2)
    parser.add_argument("--genome", default="quadruped", help="shipped name or file")
    parser.add_argument("--steps", type=int, default=None,
                        help="override development.limits.max_steps")
    parser.add_argument("--no-physics", action="store_true", help="development only")
    parser.add_argument("--out", type=Path, default=Path("out/crowded"))
    args = parser.parse_args(argv)
    if args.runs < 0 or args.sweeps < 0 or args.runs + args.sweeps == 0:
        parser.error("--runs and --sweeps: at least one job, none negative")
    report = crowded(args.out, args.runs, args.sweeps, args.genome, not args.no_physics,
                     args.steps)
    (args.out / "crowded.json").write_text(json.dumps(report, indent=2) + "\n")
    print(f"{args.runs} runs and {args.sweeps} sweeps together: {report['together_s']:.1f} s; "
          f"one by one: {report['alone_s']:.1f} s; "
          f"{'all equal' if report['equal'] else 'NOT EQUAL'}"
          + (f"; failed: {report['failed']}" if report["failed"] else "")
          + (f"; differ: {report['differs']}" if report["differs"] else ""))
    return 0 if report["equal"] else 1


if __name__ == "__main__":
    sys.exit(main())
