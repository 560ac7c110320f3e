"""Soak: many genomes and seeds back to back for a fixed time, watching for leaks.

Grows the shipped genomes at successive seeds in this one process (the way
a sweep worker or a notebook does) for ``--minutes``, and checks that

- memory stays flat: the resident set size after the warm-up runs and at
  the end (and its largest value) are reported, and a rise beyond
  ``--max-growth-mb`` fails the soak;
- nothing leaks: open file descriptors and child processes are counted
  before and after, and every run writes its outputs into a temporary folder
  that must be empty of strays once the run's files are taken away;
- results do not drift: every ``--check-every``-th run is grown again in a
  fresh interpreter and must give the same embryo bit for bit;
- a Dask sweep (embedded LocalCluster, 2 workers) runs every
  ``--sweep-every`` runs and leaves no worker process behind.

Prints progress lines (one per run on a terminal, one a minute in a log)
and a summary table; writes DIR/soak.json. Exit 1 on a leak or a mismatch.

    .venv/bin/python tools/soak.py --minutes 30 --out out/soak
    .venv/bin/python tools/soak.py --minutes 2 --out out/soak_quick
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: (genome, development steps or None for the genome's own stop)
CASES = (("blob", None), ("disc2d", None), ("gradients", 300), ("regions", 300),
         ("disc2d_regions", 300), ("quadruped", 600))

DIGEST = r"""
import hashlib, sys, numpy as np, morphogen
genome, seed, steps = sys.argv[1], int(sys.argv[2]), sys.argv[3]
e = morphogen.develop(genome, seed=seed, steps=None if steps == "None" else int(steps))
h = hashlib.sha256()
for a in (e.positions, e.links, e.cell_type, e.module):
    h.update(np.ascontiguousarray(a).tobytes())
print(h.hexdigest())
"""


def digest(embryo) -> str:
    h = hashlib.sha256()
    for a in (embryo.positions, embryo.links, embryo.cell_type, embryo.module):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def children() -> list[int]:
    me = str(os.getpid())
    found = []
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                with open(f"/proc/{pid}/stat") as f:
                    if f.read().split(") ", 1)[1].split()[1] == me:
                        found.append(int(pid))
            except (OSError, IndexError):
                continue
    return found


def _tracker(pid: int) -> bool:
    """Whether ``pid`` is multiprocessing's resource tracker (one per process, by design)."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return b"resource_tracker" in f.read()
    except OSError:
        return False


def small_sweep(out: Path) -> int:
    """A 2 × 2 sweep of the quadruped on 2 workers; returns its rows."""
    import contextlib
    import io

    from morphogen.cli import main

    with contextlib.redirect_stdout(io.StringIO()):
        code = main(["sweep", str(ROOT / "genomes" / "quadruped.yaml"), "--task", "walk",
                     "--seconds", "0.3", "--repeats", "1", "--workers", "2", "--quiet",
                     "--no-plots", "--out", str(out),
                     "--vary", "development.modules.body.behaviours.gradients.g_max=2,3",
                     "--vary", "development.modules.short_limb.behaviours.gradients.g_max=3,4"])
    if code != 0:
        raise RuntimeError(f"the soak's sweep exited {code}")
    return sum(1 for _ in open(out / "results.csv")) - 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--check-every", type=int, default=10)
    parser.add_argument("--sweep-every", type=int, default=60)
    parser.add_argument("--warmup", type=int, default=12, help="runs (and one sweep) before "
                        "the reference memory is taken")
    parser.add_argument("--max-growth-mb", type=float, default=50.0)
    parser.add_argument("--out", type=Path, default=Path("out/soak"))
    args = parser.parse_args(argv)
    if args.minutes <= 0 or args.check_every < 1 or args.sweep_every < 1:
        parser.error("--minutes, --check-every and --sweep-every must be positive")
    import morphogen

    terminal = sys.stderr.isatty()
    start, last_line = time.monotonic(), 0.0
    fds0, kids0 = open_fds(), children()
    rss_warm, rss_max = None, rss_mb()
    runs, checks, mismatches, strays, sweeps, sweep_rows = 0, 0, [], [], 0, 0
    with tempfile.TemporaryDirectory(prefix="soak_") as tmp:
        scratch = Path(tmp)
        while time.monotonic() - start < 60 * args.minutes:
            name, steps = CASES[runs % len(CASES)]
            seed = runs // len(CASES)
            genome = str(ROOT / "genomes" / f"{name}.yaml")
            embryo = morphogen.develop(genome, seed=seed, steps=steps)
            run_dir = scratch / f"run{runs}"
            files = embryo.save(run_dir)
            for path in files.values():
                path.unlink()
            if any(run_dir.iterdir()):
                strays.append(sorted(p.name for p in run_dir.iterdir()))
            run_dir.rmdir()
            if runs % args.check_every == 0:
                fresh = subprocess.run([sys.executable, "-c", DIGEST, genome, str(seed),
                                        str(steps)], capture_output=True, text=True,
                                       check=True, cwd=ROOT).stdout.strip()
                checks += 1
                if fresh != digest(embryo):
                    mismatches.append({"genome": name, "seed": seed})
            if runs and runs % args.sweep_every == 0:
                sweep_rows += small_sweep(scratch / f"sweep{sweeps}")
                sweeps += 1
            runs += 1
            rss = rss_mb()
            rss_max = max(rss_max, rss)
            if rss_warm is None and runs >= args.warmup and sweeps:
                rss_warm = rss  # after the first sweep too: dask's imports are not a leak
            now = time.monotonic()
            if terminal or now - last_line > 60:
                last_line = now
                print(f"[soak {(now - start) / 60:5.1f} min] runs {runs}  rss {rss:.0f} MB  "
                      f"checks {checks}  mismatches {len(mismatches)}", file=sys.stderr,
                      flush=True)
    rss_end = rss_mb()
    fds1, kids1 = open_fds(), [k for k in children() if k not in kids0 and not _tracker(k)]
    growth = rss_end - (rss_warm if rss_warm is not None else rss_end)
    report = {"minutes": args.minutes, "runs": runs, "fresh_process_checks": checks,
              "mismatches": mismatches, "sweeps": sweeps, "sweep_rows": sweep_rows,
              "rss_after_warmup_mb": rss_warm, "rss_end_mb": rss_end, "rss_max_mb": rss_max,
              "rss_growth_mb": growth, "open_fds_start": fds0, "open_fds_end": fds1,
              "leaked_children": kids1, "stray_files": strays}
    ok = (not mismatches and not strays and not kids1 and fds1 <= fds0 + 2
          and growth <= args.max_growth_mb)
    report["ok"] = ok
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "soak.json").write_text(json.dumps(report, indent=2))
    print("| minutes | runs | fresh-process checks (equal) | sweeps | RSS after warm-up → end "
          "(max), MB | open files start → end | leaked processes | stray files |")
    print("|---:|---:|---|---:|---|---|---:|---:|")
    print(f"| {args.minutes:g} | {runs} | {checks} ({checks - len(mismatches)}) | {sweeps} | "
          f"{rss_warm or 0:.0f} → {rss_end:.0f} ({rss_max:.0f}) | {fds0} → {fds1} | "
          f"{len(kids1)} | {len(strays)} |")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
