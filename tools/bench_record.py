"""Benchmark of the Rerun recorder: what recording costs per step, and that off costs 0.

What it measures
----------------
1. **Fixed-size scenes** at 10^3 and 10^4 cells (``--sizes``): the lattice-ball
   scenes of ``tools/bench_sa.py`` (blob.yaml, p = 0, no settling: N cells,
   nothing divides), K steps each through :class:`morphogen.Simulation`,
   alternately without a recorder ("off") and with
   ``Recorder(path, links_every=10)`` ("on", the defaults otherwise: cells
   every step, energy every 20 steps, per-stage timings on), ``--repeats``
   times each. Per step:

   * ``off_ms`` / ``on_ms``: wall time of ``run()`` (start, steps, finish:
     opening the file, the static logs and the final flush are counted; the
     one-time ``import rerun`` of a process is not) over K, the median of the
     repeats;
   * ``overhead_pct``: 100 · (on − off) / off, the number the target is about
     (≤ 10 % at 10^4 cells with links every 10 steps);
   * ``off_cpu_ms`` / ``on_cpu_ms`` / ``cpu_overhead_pct``: the same with CPU
     time of the whole process (every thread, Rerun's encoder and writer
     included), which other programs on a shared machine disturb less;
   * ``hooks_ms``: time per step spent inside the recorder's per-step hooks
     (``on_stage_end``, ``on_divided``) on the simulation's thread;
     ``start_finish_ms``: ``on_start`` (file, static logs, first state) plus
     ``on_finish`` (last state, flush, footer: it waits for Rerun's writer).
     The rest of the overhead is Rerun's encoder and writer threads competing
     for the 2 cores;
   * ``file_mb`` and ``kb_per_step`` of the recording.

2. **Growing the blob** (``genomes/blob.yaml`` from one cell to 600, settled):
   the same off/on comparison on a run with divisions, where every per-cell
   column changes at every step.

3. **Off costs 0**: with no recorder, ``on_stage_end`` is not implemented (so
   the scheduler calls no stage hook) and ``rerun`` is not imported; both are
   checked in this process before the first recorded run and written to the
   JSON (``off_is_free``).

How to run
----------
From the repository root, with the project's virtualenv::

    .venv/bin/python tools/bench_record.py --out out/bench        # ~1-2 min
    .venv/bin/python tools/bench_record.py --sizes 1000 --repeats 1 --no-blob   # quick

Results go to ``DIR/bench_record.json`` and a markdown table on stdout;
progress goes to stderr. Wall-clock numbers: compare them on one machine only.
"""

from __future__ import annotations

import argparse
import functools
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_sa import BLOB, lattice_ball, machine_info, scene_genome

from morphogen import Simulation
from morphogen.record import Recorder

HOOKS = ("on_start", "on_divided", "on_stage_end", "on_finish")


def log(message: str) -> None:
    """One progress line on stderr."""
    print(f"[bench_record {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


class TimedRecorder(Recorder):
    """A Recorder that adds up the seconds spent in each of its hooks (``seconds``)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.seconds = dict.fromkeys(HOOKS, 0.0)
        for name in HOOKS:
            setattr(self, name, self._timed(name, getattr(self, name)))

    def _timed(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(fn)
        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[name] += time.perf_counter() - t0
        return timed

    @property
    def step_seconds(self) -> float:
        """Seconds in the hooks called every step (not on_start, on_finish)."""
        return self.seconds["on_stage_end"] + self.seconds["on_divided"]

    @property
    def ends_seconds(self) -> float:
        """Seconds in on_start and on_finish (opening; the last flush and footer)."""
        return self.seconds["on_start"] + self.seconds["on_finish"]


def run_once(genome: Any, steps: int | None, recorder: TimedRecorder | None,
             seed: int) -> tuple[float, float, int, Simulation]:
    """Wall and CPU seconds (all threads of this process) of ``run()``, start to
    finish; steps run; the simulation."""
    sim = Simulation(genome, seed=seed, recorder=recorder)
    t0, c0 = time.perf_counter(), time.process_time()
    sim.run(steps=steps)
    return time.perf_counter() - t0, time.process_time() - c0, sim.step, sim


def compare(label: str, genome: Any, steps: int | None, repeats: int, links_every: int,
            seed: int, folder: Path) -> dict[str, Any]:
    """Off and on, alternately, ``repeats`` times; one row."""
    off: list[float] = []
    on: list[float] = []
    off_cpu: list[float] = []
    on_cpu: list[float] = []
    hooks: list[float] = []
    ends: list[float] = []
    size = 0
    done = 0
    n_cells = 0
    for r in range(repeats):
        seconds, cpu, done, sim = run_once(genome, steps, None, seed)
        off.append(seconds / done)
        off_cpu.append(cpu / done)
        path = folder / f"{label}-{r}.rrd"
        recorder = TimedRecorder(path, links_every=links_every)
        seconds, cpu, done_on, sim = run_once(genome, steps, recorder, seed)
        assert done_on == done, "recording changed the run"
        on.append(seconds / done)
        on_cpu.append(cpu / done)
        hooks.append(recorder.step_seconds / done)
        ends.append(recorder.ends_seconds)
        size = path.stat().st_size
        n_cells = sim.state.n
        path.unlink()
        log(f"  {label} repeat {r + 1}/{repeats}: off {off[-1] * 1e3:.3f} ms/step, "
            f"on {on[-1] * 1e3:.3f} ms/step (step hooks {hooks[-1] * 1e3:.3f}, start and "
            f"finish {ends[-1] * 1e3:.0f} ms), "
            f"{size / 1e6:.1f} MB")
    off_ms, on_ms = statistics.median(off) * 1e3, statistics.median(on) * 1e3
    off_cpu_ms, on_cpu_ms = statistics.median(off_cpu) * 1e3, statistics.median(on_cpu) * 1e3
    return {
        "scene": label,
        "n_cells": n_cells,
        "steps": done,
        "links_every": links_every,
        "repeats": repeats,
        "off_ms": off_ms,
        "on_ms": on_ms,
        "overhead_ms": on_ms - off_ms,
        "overhead_pct": 100.0 * (on_ms - off_ms) / off_ms,
        "off_cpu_ms": off_cpu_ms,
        "on_cpu_ms": on_cpu_ms,
        "cpu_overhead_pct": 100.0 * (on_cpu_ms - off_cpu_ms) / off_cpu_ms,
        "hooks_ms": statistics.median(hooks) * 1e3,
        "hooks_pct": 100.0 * statistics.median(hooks) * 1e3 / off_ms,
        "start_finish_ms": statistics.median(ends) * 1e3,
        "off_ms_all": [v * 1e3 for v in off],
        "on_ms_all": [v * 1e3 for v in on],
        "file_mb": size / 1e6,
        "kb_per_step": size / 1e3 / max(done, 1),
    }


def off_is_free(genome: Any, seed: int) -> dict[str, bool]:
    """Before any recording in this process: no stage hook, no rerun import.

    Then imports rerun (about 0.4 s, once per process), so that every
    recorded repeat below pays the same.
    """
    sim = Simulation(genome, seed=seed)
    sim.run(steps=5)
    found = {"on_stage_end_implemented": sim.implemented("on_stage_end"),
             "rerun_imported": "rerun" in sys.modules}
    import rerun  # noqa: F401
    return found


def table(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown table of the rows."""
    lines = ["| scene | cells | steps | links every | off ms/step | on ms/step "
             "| wall overhead | CPU overhead | step hooks ms | start+finish ms | file MB "
             "| kB/step |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['n_cells']:,} | {r['steps']} | {r['links_every']} "
                     f"| {r['off_ms']:.2f} | {r['on_ms']:.2f} | {r['overhead_pct']:+.1f}% "
                     f"| {r['cpu_overhead_pct']:+.1f}% "
                     f"| {r['hooks_ms']:.2f} ({r['hooks_pct']:.1f}%) "
                     f"| {r['start_finish_ms']:.0f} | {r['file_mb']:.1f} "
                     f"| {r['kb_per_step']:.1f} |")
    return "\n".join(lines)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("out/bench"),
                        help="directory for bench_record.json (default out/bench)")
    parser.add_argument("--sizes", type=lambda s: int(float(s)), nargs="+",
                        default=[1_000, 10_000], metavar="N", help="cells per scene")
    parser.add_argument("--steps", type=int, default=None,
                        help="steps per scene (default 1000 at 10^3 cells, 200 at 10^4: "
                        "2·10^6 / N, at least 50, at most 1000)")
    parser.add_argument("--links-every", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-blob", action="store_true", help="skip growing the blob")
    parser.add_argument("--seed", type=int, default=0)
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    t_all = time.perf_counter()
    free = off_is_free(str(BLOB), args.seed)
    log(f"off: {free}")
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            steps = args.steps or int(min(max(2_000_000 // n, 50), 1000))
            genome = scene_genome(lattice_ball(n, seed=args.seed), steps)
            log(f"scene n={n}: {steps} steps, {args.repeats} repeats")
            rows.append(compare(f"lattice {n}", genome, steps, args.repeats,
                                args.links_every, args.seed, Path(tmp)))
        if not args.no_blob:
            log("blob: growing genomes/blob.yaml to 600 cells")
            rows.append(compare("blob growth", str(BLOB), None, args.repeats,
                                args.links_every, args.seed, Path(tmp)))
    report = {
        "benchmark": "bench_record",
        "command": [Path(sys.executable).name, *sys.argv],
        "options": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
        "machine": machine_info(),
        "off_is_free": {**free, "ok": not any(free.values())},
        "wall_seconds": time.perf_counter() - t_all,
        "rows": rows,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "bench_record.json"
    path.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(table(rows), flush=True)
    print(f"\noff: on_stage_end implemented {free['on_stage_end_implemented']}, "
          f"rerun imported {free['rerun_imported']}")
    log(f"wrote {path} ({report['wall_seconds']:.1f} s in all)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
