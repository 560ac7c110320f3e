"""The ``morphogen`` command.

Exit status: 0 on success, 2 on bad input (a genome: ``GenomeError``; an
argument: argparse's own errors and ``UsageError``, whose message names the
argument; a plugin; a checkpoint of another run; an output folder that another
live command holds, :mod:`morphogen.folder_lock`) and on
an unstable run (a ``SimulationError``: the message names the step, the worst
cells and a suggested dt, and the last good state is written to
``last_good.npz`` in ``--out``, or in the current folder without it), 1 on
other failures (a file that cannot be written, ``OutputError``: one line
``cannot write FILE: CAUSE``). Errors are one paragraph on stderr, never a
traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from morphogen import extras
from morphogen.atomic import atomic_write_text
from morphogen.checkpoint import CheckpointError
from morphogen.errors import (
    GenomeError,
    MorphogenError,
    PluginError,
    SimulationError,
    UsageError,
)

EXIT_BAD_INPUT = 2
EXIT_UNSTABLE = 2  # the contract: an unstable run exits 2, like bad input
EXIT_FAILED = 1


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # exit 2 with a short usage line
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"morphogen: error: {message}\n")


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def _positive_int(text: str) -> int:
    value = _non_negative_int(text)
    if value == 0:
        raise argparse.ArgumentTypeError("expected an integer >= 1, got 0")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def _at_least_two(text: str) -> int:
    value = _positive_int(text)
    if value < 2:
        raise argparse.ArgumentTypeError(f"expected at least 2, got {value} (CMA-ES "
                                         "recombines several candidates)")
    return value


def _rrd_file(text: str) -> Path:
    path = Path(text)
    if path.suffix != ".rrd":
        raise argparse.ArgumentTypeError(f"expected a file name ending in .rrd, got {text!r}")
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, expected an .rrd file")
    return path


def _port(text: str) -> int:
    value = _non_negative_int(text)
    if value > 65535:
        raise argparse.ArgumentTypeError(f"expected a port 0-65535 (0: a free one), got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="morphogen", description="Grow multicellular creatures from a "
                     "genome by local rules.")
    parser.add_argument("--version", action="version", version=f"morphogen {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_run_parser(sub)
    _add_genome_parsers(sub)
    _add_search_parsers(sub)
    _add_export_parser(sub)
    _add_view_parser(sub)
    return parser


def _add_run_parser(sub: Any) -> None:
    run = sub.add_parser("run", help="develop a genome and write the embryo")
    run.add_argument("genome", help="genome YAML file, or the name of a shipped genome "
                     "(morphogen genomes)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     dest="overrides", help="override a genome field for this run (dotted "
                     "path, YAML value; repeatable), e.g. --set development.limits.max_cells=300")
    run.add_argument("--seed", type=_non_negative_int, default=0, help="random seed (default 0)")
    run.add_argument("--steps", type=_positive_int, default=None,
                     help="override development.limits.max_steps")
    run.add_argument("--out", type=Path, default=None,
                     help="directory for embryo.npz and summary.json")
    run.add_argument("--environment", type=Path, default=None, metavar="FILE.yaml",
                     help="develop in this environment (obstacles: what the genome's "
                     "development.behaviours.environment holds), replacing the genome's own")
    run.add_argument("--ablate", action="append", default=[], metavar="SELECTOR",
                     help="cut cells out during development: a module, a cell type "
                     "(patterns allowed) or a half-space of the body's frame such as x>0; "
                     "repeatable, each with its --at")
    run.add_argument("--at", action="append", default=[], metavar="STEP|end",
                     help="when the matching --ablate cuts: at the start of step STEP, or "
                     "'end' (after development stopped; it then resumes)")
    run.add_argument("--profile", action="store_true", help="print time per stage")
    run.add_argument("--quiet", action="store_true", help="no progress line")
    run.add_argument("--png", type=Path, default=None, metavar="FILE.png",
                     help="write a picture of the final embryo")
    run.add_argument("--color-by", default="type", metavar="WHAT",
                     help="colour of the picture: type (default), module, tissue, or a "
                     "gradient such as g_W or limb.S")
    run.add_argument("--rerun", type=_rrd_file, default=None, metavar="FILE.rrd",
                     help="record every stage to this Rerun file (with the genome's "
                     "development.behaviours.recorder settings, if any)")
    run.add_argument("--checkpoint-every", type=_positive_int, default=0, metavar="N",
                     help="write the whole development state to OUT/checkpoint.npz every N "
                     "steps (atomically), for --resume")
    run.add_argument("--resume", type=Path, default=None, metavar="DIR",
                     help="continue the run whose --out was DIR from its last checkpoint "
                     "(same genome and --seed; the outputs go to DIR)")
    run.add_argument("--allow-outside-paths", action="store_true",
                     help="let the genome name output paths outside the --out folder "
                     "(absolute or with '..'); refused by default, as a genome is data")

    _add_physics_options(run)
    _add_threads_option(run)


def _add_physics_options(run: argparse.ArgumentParser) -> None:
    phys = run.add_argument_group("physical phase (after development)")
    phys.add_argument("--physics", default=None, metavar="SCENE",
                      help="put the born creature into a PyBullet world: floor, stairs, ball, "
                      "or a scene YAML file; writes DIR/summary.json's 'physics' object and "
                      "track/pose pictures into --out")
    phys.add_argument("--seconds", type=_positive_float, default=10.0,
                      help="simulated seconds of the physical phase (default 10)")
    phys.add_argument("--dissolve", choices=["flesh"], default=None,
                      help="'flesh': remove every non-bone link at birth (the naked skeleton)")
    phys.add_argument("--no-bone", action="store_true",
                      help="bone differentiation off (the starfish control)")
    phys.add_argument("--no-muscles", action="store_true", help="muscles stay relaxed")



def _add_genome_parsers(sub: Any) -> None:
    """validate, test, plugin new, migrate, schema, plugins, genomes."""
    val = sub.add_parser("validate", help="check genome files; exit 2 if any is bad")
    val.add_argument("genomes", nargs="+", help="genome YAML files")

    test = sub.add_parser("test", help="grow genomes over seeds and check their expect: "
                          "blocks; exit 1 if a check misses its quorum, 2 on a bad genome")
    test.add_argument("genomes", nargs="+", help="genome YAML files with an expect: block")
    test.add_argument("--seeds", type=_positive_int, default=None,
                      help="grow seeds 0..N-1 instead of each block's seeds")
    test.add_argument("--workers", type=_positive_int, default=1,
                      help="processes growing seeds at once (default 1)")
    test.add_argument("--scheduler", type=_scheduler_address, default=None,
                      help="grow the seeds as tasks of the Dask cluster at this address "
                      "(tcp://HOST:PORT) instead, as sweeps do")
    test.add_argument("--junit", type=Path, default=None, metavar="FILE",
                      help="also write the results as JUnit XML to FILE")
    test.add_argument("--snapshot", type=Path, default=None, metavar="DIR",
                      help="compare every embryo with the snapshot in DIR (written there "
                      "when DIR has none for the genome) and report what changed")
    test.add_argument("--update-snapshot", action="store_true",
                      help="with --snapshot: replace the stored snapshot by this run's")
    _add_threads_option(test)

    plugin = sub.add_parser("plugin", help="plugin packages: 'plugin new NAME' writes one")
    plugin_sub = plugin.add_subparsers(dest="plugin_command", required=True,
                                       parser_class=_Parser)
    new = plugin_sub.add_parser("new", help="write an installable plugin package whose "
                                "tests pass as written")
    new.add_argument("name", help="the behaviour's name (lower-case letters, digits, _)")
    new.add_argument("--dir", type=Path, default=Path("."),
                     help="where to put the package folder morphogen-NAME (default: here)")

    mig = sub.add_parser("migrate", help="rewrite version-1 genome files as version 2")
    mig.add_argument("genomes", nargs="+", help="genome YAML files")
    mig.add_argument("--in-place", action="store_true",
                     help="replace each file (its version-1 text is kept as FILE.v1.yaml); "
                     "default: print the one file's version 2")

    sch = sub.add_parser("schema", help="print the JSON Schema of genome files")
    sch.add_argument("--out", type=Path, default=None, help="write to this file instead")

    sub.add_parser("plugins", help="list plugins, their hooks and parameters")
    sub.add_parser("genomes", help="list the shipped genomes (morphogen run NAME grows one)")


def _add_view_parser(sub: Any) -> None:
    view = sub.add_parser("view", help="open a recording in the Rerun viewer")
    view.add_argument("recording", type=Path, help=".rrd file (morphogen run --rerun)")
    view.add_argument("--web", action="store_true",
                      help="serve the web viewer on 127.0.0.1 and print its address")
    view.add_argument("--web-port", type=_port, default=9090,
                      help="HTTP port of the web viewer (default 9090; 0: a free one)")
    view.add_argument("--grpc-port", type=_port, default=9876,
                      help="gRPC port serving the recording (default 9876; 0: a free one)")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("morphogen")
    except PackageNotFoundError:  # a source tree on sys.path, not installed
        from morphogen import __version__

        return __version__


def _scheduler_address(text: str) -> str:
    if "://" not in text or not text.split("://", 1)[1]:
        raise argparse.ArgumentTypeError(f"expected a Dask scheduler address such as "
                                         f"tcp://HOST:PORT, got {text!r}")
    return text


def _add_search_options(p: argparse.ArgumentParser, default_task: str) -> None:
    """Options shared by ``sweep`` and ``evolve``."""
    p.add_argument("genome", help="genome YAML file")
    p.add_argument("--task", default=default_task, metavar="TASK",
                   help=f"a task (walk, stairs, kick, or a plugin's), a scene as for run "
                   f"--physics (floor, stairs, ball, or a scene YAML file); default "
                   f"{default_task}")
    p.add_argument("--fitness", default=None, metavar="NAME",
                   help="fitness function (straightness, distance, forward, climb, "
                   "climb_max, steps_reached, ball_displacement, or a plugin's); "
                   "default: the task's")
    p.add_argument("--seconds", type=_positive_float, default=10.0,
                   help="simulated seconds of each evaluation's physical phase (default 10)")
    p.add_argument("--seed", type=_non_negative_int, default=0,
                   help="first seed (seeds seed, seed+1, ... per repeat; default 0)")
    p.add_argument("--out", type=Path, required=True,
                   help="folder for results.csv (appended as evaluations finish) and the rest")
    p.add_argument("--resume", action="store_true",
                   help="go on with the run in --out: finished evaluations are not redone")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", type=_scheduler_address, default=None,
                       metavar="tcp://HOST:PORT",
                       help="run on this existing Dask cluster (default: an embedded "
                       "LocalCluster)")
    where.add_argument("--workers", type=_positive_int, default=None,
                       help="worker processes of the embedded LocalCluster (default: one "
                       "per core)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--no-plots", action="store_true", help="write no PNG")
    _add_threads_option(p)


def _add_threads_option(p: argparse.ArgumentParser) -> None:
    """``--threads N`` of the commands that develop embryos (:func:`_apply_threads`)."""
    p.add_argument("--threads", type=_positive_int, default=None, metavar="N",
                   help="threads of the compiled loops on large embryos, the same embryos "
                   "on any number (default: the environment variable MORPHOGEN_THREADS, "
                   "else every core; 1 per worker process of sweep, evolve and test "
                   "--workers/--scheduler)")


def _apply_threads(args: argparse.Namespace) -> None:
    """Use ``--threads`` in this process and the worker processes it starts; without
    it, check ``MORPHOGEN_THREADS`` (a bad value is a UsageError: exit 2) and give each
    worker process of a sweep, evolve or test --workers one thread, as the workers use
    the cores already."""
    from morphogen import threads

    if not hasattr(args, "threads"):
        return
    if args.threads is not None:
        threads.set_count(args.threads)
        os.environ["MORPHOGEN_THREADS"] = str(args.threads)  # for the worker processes
    elif threads.from_env() is None and (
            args.command in ("sweep", "evolve") or getattr(args, "workers", 1) > 1
            or getattr(args, "scheduler", None) is not None):
        os.environ["MORPHOGEN_THREADS"] = "1"


def _add_search_parsers(sub: Any) -> None:
    sweep = sub.add_parser("sweep", help="evaluate a grid of genome variants x seeds on Dask "
                           "(the paper's Fig. 6)")
    _add_search_options(sweep, "stairs")
    sweep.add_argument("--vary", action="append", default=[], metavar="PATH=VALUES",
                       help="a sweep axis: a dotted genome path (list items by index) and "
                       "comma-separated values; PATH+PATH=a/b,c/d ties paths (one value "
                       "each, or one for all); repeat for more axes")
    sweep.add_argument("--repeats", type=_positive_int, default=16,
                       help="evaluations (seeds) per grid point (default 16)")
    sweep.add_argument("--no-fork", action="store_true",
                       help="grow every evaluation from one cell (by default, values of an "
                       "axis inside a module founded during development, e.g. a limb's "
                       "g_max, grow their shared prefix once: the same embryos, bit for bit)")

    evolve = sub.add_parser("evolve", help="evolutionary search (CMA-ES + body-plan "
                            "mutations) on Dask")
    _add_search_options(evolve, "walk")
    evolve.add_argument("--budget", type=_positive_int, required=True,
                        help="most evaluations (develop + behave runs)")
    evolve.add_argument("--param", action="append", default=[], metavar="PATTERN[=LO:HI]",
                        help="continuous genes to search: a dotted path or fnmatch pattern of "
                        "floats in the genome file, with an optional range; default: the "
                        "gait and tissue stiffnesses")
    evolve.add_argument("--population", type=_at_least_two, default=None,
                        help="candidates per generation (default CMA-ES's 4 + 3 ln n)")
    evolve.add_argument("--sigma", type=_positive_float, default=0.2,
                        help="initial CMA-ES step as a fraction of each gene's range "
                        "(default 0.2)")
    evolve.add_argument("--split", default=None, metavar="NAME",
                        help="score each candidate on the development seeds of this split "
                        "of the held-out protocol (train 0-15, validate 16-47, test 48-111; "
                        "joined by +, e.g. train+validate: 48 seeds); instead of --repeats")
    evolve.add_argument("--repeats", type=_positive_int, default=None,
                        help="evaluations (development seeds) per candidate (default 1)")
    evolve.add_argument("--score", choices=("mean", "q25", "min"), default="mean",
                        help="a candidate's score from its repeats' fitness: mean, q25 (the "
                        "lower quartile: robust to development) or min (default mean)")
    evolve.add_argument("--failed-repeat", choices=("fail", "worst"), default="fail",
                        help="a repeat that blew up or raised: fail fails its candidate "
                        "(it ranks last); worst counts it as the generation's lowest "
                        "fitness, so one accident among many seeds costs one poor body "
                        "(default fail)")
    evolve.add_argument("--structure-rate", type=float, default=0.25,
                        help="probability that a candidate's body plan is mutated (limb "
                        "triggers moved, added, removed, swapped; body or limb g_max +-1; "
                        "default 0.25)")
    evolve.add_argument("--keep", type=_positive_int, default=3,
                        help="how many best genomes to save (default 3)")


def _cmd_sweep(args: argparse.Namespace) -> int:
    from morphogen.search.paths import parse_vary
    from morphogen.search.sweep import run_sweep

    if not args.vary:
        raise UsageError("give at least one --vary PATH=VALUES (e.g. --vary "
                         "development.modules.body.behaviours.gradients.g_max=4,6,8)")
    varies = [parse_vary(v) for v in args.vary]
    outcome = _search_call(args, lambda: run_sweep(
        args.genome, varies, out=args.out, repeats=args.repeats, task=args.task,
        seconds=args.seconds, seed=args.seed, fitness=args.fitness, scheduler=args.scheduler,
        workers=args.workers, resume=args.resume, progress=not args.quiet,
        plots=plots_wanted(args), fork=not args.no_fork))
    if isinstance(outcome, int):
        return outcome
    lines = [f"sweep       {len(outcome.summary)} points x {args.repeats} seeds; "
             f"{outcome.evaluated} evaluated now{_rate(outcome.per_minute)}"]
    for e in outcome.summary:
        where = "  ".join(f"{v.label}={e[v.label]}".ljust(len(v.label) + 1 +
                          max(map(len, v.texts))) for v in varies)
        stat = ("failed" if e["n_ok"] == 0 else f"{e['mean']:.4g}" + (
            f" ± {e['std']:.2g}" if e["n_ok"] > 1 else ""))
        lines.append(f"            {where}  {stat}  ({e['n_ok']}/{e['n']} ok)")
    lines.append("wrote       " + "  ".join(str(p) for p in outcome.files.values()))
    print("\n".join(lines))
    return 0


def _cmd_evolve(args: argparse.Namespace) -> int:
    from morphogen.search.evolve import run_evolve
    from morphogen.search.genes import parse_param

    if not 0 <= args.structure_rate <= 1:
        raise UsageError(f"--structure-rate must be in [0, 1], got {args.structure_rate}")
    if args.split is not None and args.repeats is not None:
        raise UsageError(f"--split {args.split} and --repeats {args.repeats}: the split's "
                         "seeds are the repeats; give one of them")
    params = [parse_param(p) for p in args.param]
    outcome = _search_call(args, lambda: run_evolve(
        args.genome, out=args.out, task=args.task, budget=args.budget,
        population=args.population, sigma=args.sigma, repeats=args.repeats or 1,
        split=args.split, score=args.score,
        failed_repeat=args.failed_repeat,
        structure_rate=args.structure_rate, seed=args.seed, params=params,
        fitness=args.fitness, seconds=args.seconds, scheduler=args.scheduler,
        workers=args.workers, resume=args.resume, progress=not args.quiet, keep=args.keep,
        plots=plots_wanted(args)))
    if isinstance(outcome, int):
        return outcome
    print(f"evolve      {outcome.generations} generations, {outcome.evaluations} evaluations "
          f"({outcome.evaluated} now{_rate(outcome.per_minute)}); "
          f"best {outcome.best_score:.4g}\n"
          f"best        {outcome.best_file}\n"
          "wrote       " + "  ".join(str(p) for p in outcome.files.values()))
    return 0


def _rate(per_minute: float) -> str:
    """', N per minute' of a search's evaluations run now ('' when none ran)."""
    import math

    return "" if math.isnan(per_minute) else f", {per_minute:.1f} per minute"


def plots_wanted(args: argparse.Namespace) -> bool:
    """Whether a sweep or search writes its PNGs: unless --no-plots, where matplotlib is."""
    if args.no_plots:
        return False
    if not extras.has("plot"):
        print(f"note        {extras.skipped('pictures', 'plot')}")
        return False
    return True


def _search_call(args: argparse.Namespace, call: Any) -> Any:
    """Run a sweep or search; bad folders and unreachable schedulers exit 2.

    Morphogen's own errors (:class:`UsageError`, :class:`GenomeError`, ...)
    go on to :func:`main`, which maps them to exit codes.
    """
    try:
        return call()
    except (FileExistsError, ValueError) as exc:
        if isinstance(exc, MorphogenError):
            raise
        print(f"morphogen {args.command}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:   # includes TimeoutError: no scheduler at --scheduler
        if args.scheduler is None or isinstance(exc, MorphogenError):
            raise
        print(f"morphogen {args.command}: --scheduler {args.scheduler}: cannot connect "
              f"({exc})", file=sys.stderr)
        return EXIT_BAD_INPUT


def _cmd_run(args: argparse.Namespace) -> int:
    from morphogen.pipeline import RunRequest, run

    request = RunRequest(
        genome=args.genome, seed=args.seed, steps=args.steps, out=args.out,
        overrides=tuple(args.overrides), environment=args.environment,
        ablate=tuple(args.ablate), at=tuple(args.at), rerun=args.rerun,
        checkpoint_every=args.checkpoint_every, resume=args.resume,
        allow_outside_paths=args.allow_outside_paths, png=args.png, color_by=args.color_by,
        physics=args.physics, seconds=args.seconds, dissolve=args.dissolve,
        bone=not args.no_bone, muscles=not args.no_muscles, progress=not args.quiet)
    result = run(request)
    lines = _development_lines(result, args.profile)
    if result.disconnected:
        print("\n".join(lines))
        print(f"morphogen run: the embryo ended with no link between its "
              f"{result.embryo.n_cells} cells (stopped: disconnected): its cells flew apart "
              "or never met. Outputs are written; set run.expect_disconnected: true if that "
              "is intended.", file=sys.stderr)
        return EXIT_UNSTABLE
    if result.physics is not None:
        lines += _physics_lines(result)
    if "recording" in result.files:
        lines.append(f"recording   {result.files['recording']}  "
                     f"(morphogen view {result.files['recording']})")
    if "picture" in result.files:
        lines.append(f"picture     {result.files['picture']}")
    lines += [f"note        {note}" for note in result.notes]
    print("\n".join(lines))
    return 0


def _development_lines(result: Any, profile: bool) -> list[str]:
    """The summary of the grown embryo, a line each (with ``--profile``, the stages)."""
    embryo, request = result.embryo, result.request
    summary = embryo.summary()
    lines = [
        f"genome      {summary['genome'] or request.genome}  (seed {request.seed})",
        f"cells       {summary['n_cells']}  links {summary['n_links']}  "
        f"dimensions {summary['dimensions']}",
        f"steps       {summary['steps']}  stopped: {summary['stop_reason']}",
        f"links       mean length {summary['mean_link_length']:.4f}  "
        f"min {summary['min_link_length']:.4f}" if summary["n_links"] else "links       none",
        f"extent      {' x '.join(f'{v:.2f}' for v in summary['extent'])}",
        f"energy      {summary['energy']:.6g}" if summary["energy"] is not None else "",
        f"types       {json.dumps(summary['cell_types'])}",
        f"modules     {json.dumps(summary['modules'])}",
        *[f"ablation    step {a['step']}: {a['selector']} cut {a['cells_removed']} cells"
          + (f"; {a['cells_at_end']} cells {a['steps_after']} steps later "
             f"({a['stop_reason']})" if "cells_at_end" in a else "")
          for a in summary.get("ablation", [])],
        f"time        {sum(embryo.timings.values()):.3f} s",
        _numerics_line(embryo.numerics, result.stability),
    ]
    if profile:
        total = sum(embryo.timings.values()) or 1.0
        lines.append("profile     stage          seconds   share")
        for stage, seconds in embryo.timings.items():
            lines.append(f"            {stage:<12} {seconds:9.4f}  {100 * seconds / total:5.1f}%")
    if "npz" in result.files:
        lines.append(f"wrote       {result.files['npz']}  {result.files['summary']}")
    return [line for line in lines if line]


def _physics_lines(result: Any) -> list[str]:
    """The summary of the physical phase, a line each."""
    m, files = result.physics, result.files
    written = "  ".join(str(files[k]) for k in ("physics", "track", "pose") if k in files)
    return [f"physics     {m['scene']}: {m['sim_seconds']:g} s simulated in "
            f"{m['wall_seconds']:.1f} s; distance {m['distance']:.3f} m "
            f"(body length {m['body_length']:.3f} m), straightness {m['straightness']:.2f}",
            f"            COM height {m['com_start'][2]:.3f} -> {m['com_final_height']:.3f} m, "
            f"footprint area {m['footprint_area']:.4f} m2, bone strain "
            f"{m['bone_max_strain']:.2e}",
            *([] if m.get("steps_reached") is None else [
                f"stairs      {m['steps_reached']} steps reached; COM climb "
                f"{m['climb']:+.3f} m (highest {m['climb_max']:+.3f} m)"]),
            f"placement   {_placement_line(m['placement'])}",
            f"wrote       {files['summary']} (physics)  {written}"
            + (f"  {files['poses']} ({result.poses} poses)" if "poses" in files else "")]


def _placement_line(placement: dict[str, Any]) -> str:
    """One line on how the body was set down (``behave``'s ``placement`` metric)."""
    mode = placement["mode"]
    if placement["stable_face"] is None:
        return f"{mode}: set down as grown, lowest cell on the floor"
    if not placement["stable_face"]:
        return f"{mode}: no stable face on the hull; set down as grown"
    tissues = placement["face_tissues"]
    on = ("three hooves" if tissues == ["hoof"] * 3
          else f"{', '.join(tissues)} cells (not on three hooves)")
    return f"{mode}: rests on {on}, {placement['tilt_deg']:.0f}° from upright"


def _numerics_line(numerics: dict[str, Any], stability: dict[str, Any]) -> str:
    """``numerics`` line of the run summary: method, work done, largest stable dt."""
    work = f"{numerics.get('substeps', 0)} substeps, {numerics.get('force_evals', 0)} force evals"
    if numerics.get("rejected"):
        work += f", {numerics['rejected']} rejected"
    if numerics.get("linear_iterations"):
        work += f", {numerics['linear_iterations']} CG iterations"
    text = f"numerics    {numerics.get('method')} dt {numerics.get('dt'):g}: {work}"
    if stability.get("dt_euler"):
        text += (f"\n            largest stable dt (explicit Euler) ~ {stability['dt_euler']:.3g}"
                 f" (spectral radius {stability['spectral_radius']:.3g}")
        if stability.get("dt_euler_safe"):
            text += f"; Gershgorin-safe {stability['dt_euler_safe']:.3g}"
        text += ")"
    return text


def _cmd_validate(args: argparse.Namespace) -> int:
    from morphogen.genome import load_genome
    from morphogen.registry import PluginRegistry

    registry = PluginRegistry()
    bad = 0
    for path in args.genomes:
        try:
            load_genome(Path(path), registry=registry)
        except GenomeError as exc:
            bad += 1
            print(str(exc), file=sys.stderr)
        else:
            print(f"{path}: ok")
    return EXIT_BAD_INPUT if bad else 0


def _cmd_test(args: argparse.Namespace) -> int:
    from morphogen.genome_tests import progress_line, run_expectations

    if args.update_snapshot and args.snapshot is None:
        print("morphogen test: --update-snapshot needs --snapshot DIR", file=sys.stderr)
        return EXIT_BAD_INPUT
    reports, bad = [], 0
    with contextlib.ExitStack() as stack:
        client = None
        if args.scheduler is not None:
            from morphogen.search.runner import DaskRunner

            try:
                client = stack.enter_context(DaskRunner(scheduler=args.scheduler)).client
            except OSError as exc:
                print(f"morphogen test: --scheduler {args.scheduler}: cannot connect "
                      f"({exc})", file=sys.stderr)
                return EXIT_BAD_INPUT
        for path in args.genomes:
            try:
                report = run_expectations(Path(path), seeds=args.seeds,
                                          workers=args.workers, client=client,
                                          snapshot=args.snapshot is not None,
                                          on_seed=progress_line(f"morphogen test {path}"))
            except GenomeError as exc:
                bad += 1
                print(str(exc), file=sys.stderr)
                continue
            reports.append(report)
            _report_genome(args, path, report)
    return _test_summary(args, reports, bad)


def _report_genome(args: argparse.Namespace, path: str, report: Any) -> None:
    """Print a genome's table and, with --snapshot, what changed since."""
    from morphogen import snapshot
    from morphogen.genome_tests import format_report

    print(format_report(report))
    if args.snapshot is not None:
        stored = snapshot.load(args.snapshot, path)
        if not stored or args.update_snapshot:
            where = snapshot.save(args.snapshot, path, report.embryos)
            print(f"snapshot {'updated' if stored else 'written'}: {where.parent}")
        else:
            changed = snapshot.changes(stored, report.embryos)
            print("snapshot: unchanged" if not changed else
                  "snapshot: CHANGED\n" + "\n".join(f"  seed {s}: {how}"
                                                   for s, how in changed.items()))
    print()


def _test_summary(args: argparse.Namespace, reports: list[Any], bad: int) -> int:
    """Write --junit, print the totals; the exit status of morphogen test."""
    from morphogen.genome_tests import write_junit

    if args.junit is not None:
        write_junit(reports, args.junit)
    failed = sum(not r.passed for r in reports)
    checks = sum(len(r.checks) for r in reports)
    missed = sum(not c.passed for r in reports for c in r.checks)
    print(f"{len(reports)} genome(s), {checks} check(s): {checks - missed} passed, "
          f"{missed} failed" + (f"; {bad} bad genome(s)" if bad else ""))
    if bad:
        return EXIT_BAD_INPUT
    return EXIT_FAILED if failed else 0


def _cmd_plugin(args: argparse.Namespace) -> int:
    from morphogen.scaffold import new_plugin

    try:
        root = new_plugin(args.name, args.dir)
    except MorphogenError as exc:
        print(f"morphogen plugin new: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"wrote {root}: pip install -e {root} && pytest {root}")
    return 0


def _cmd_migrate(args: argparse.Namespace) -> int:
    from morphogen.atomic import atomic_write_text
    from morphogen.migrate import migrated_text

    if not args.in_place and len(args.genomes) > 1:
        raise UsageError("several files: give --in-place (or one file to print)")
    texts = {Path(p): migrated_text(p) for p in args.genomes}  # all valid, or none written
    kept = {path: path.with_name(path.stem + ".v1" + path.suffix) for path in texts}
    taken = [str(kept[p]) for p, text in texts.items() if text is not None
             and args.in_place and kept[p].exists()]
    if taken:
        raise UsageError(f"{', '.join(taken)} exist already; move them away first "
                         "(nothing was written)")
    for path, text in texts.items():
        if text is None:
            print(f"{path}: version 2 already", file=sys.stderr)
        elif not args.in_place:
            sys.stdout.write(text)
        else:
            atomic_write_text(kept[path], path.read_text(encoding="utf-8"))
            atomic_write_text(path, text)
            print(f"{path}: version 2 (version 1 kept as {kept[path]})", file=sys.stderr)
    return 0


def _cmd_schema(args: argparse.Namespace) -> int:
    from morphogen.genome import genome_schema

    text = json.dumps(genome_schema(), indent=2) + "\n"
    if args.out is not None:
        atomic_write_text(args.out, text)
    else:
        sys.stdout.write(text)
    return 0


def _cmd_plugins(args: argparse.Namespace) -> int:
    from morphogen.registry import PluginRegistry, new_manager

    registry = PluginRegistry()
    for entry in registry:
        b = entry.behaviour
        pm = new_manager()
        pm.register(entry.plugin)
        hooks = sorted(h.name for h in pm.get_hookcallers(entry.plugin) or []
                       if h.name != "declare_behaviour")
        where = {"genome": "genome: plugins.", "section": "genome: "}.get(b.scope,
                                                                         "module: behaviours.")
        state = "always on" if b.default else "enable in genome"
        print(f"{b.name}  [{entry.origin}; {state}; {where}{b.name}]")
        if b.description:
            print(f"    {b.description}")
        print(f"    hooks: {', '.join(hooks) or '-'}")
        if b.params is not None and b.params.model_fields:
            for fname, f in b.params.model_fields.items():
                default = ("" if f.is_required()
                           else f" = {f.get_default(call_default_factory=True)!r}")
                print(f"    param {fname}{default}: {f.description or ''}")
        for col in b.columns:
            dtype = np.dtype(col.dtype).name
            print(f"    column {col.name} ({dtype}, inherit {col.inherit})")
    return 0


def _cmd_genomes(args: argparse.Namespace) -> int:
    from morphogen.shipped import shipped_genomes

    found = shipped_genomes()
    width = max(len(g.name) for g in found)
    print(f"{'name':<{width}}  dim  cells    description")
    for g in found:
        print(f"{g.name:<{width}}  {g.dimensions}D   {g.cells:<7}  {g.summary}")
    print(f"\n{len(found)} genomes in {found[0].path.parent}; grow one with "
          "morphogen run NAME --out DIR")
    return 0


def _add_export_parser(sub: Any) -> None:
    export = sub.add_parser("export", help="write a run in another tool's format (VTK for "
                            "ParaView)")
    export.add_argument("run_dir", type=Path, metavar="RUN_DIR",
                        help="the run's --out folder (its embryo.npz)")
    formats = export.add_mutually_exclusive_group(required=True)
    formats.add_argument("--vtk", type=Path, metavar="FILE.vtu",
                         help="a VTK unstructured grid: cells as points with every column "
                         "as point data, links as lines")
    formats.add_argument("--mjcf", type=Path, metavar="FILE.xml",
                         help="the body as MuJoCo's MJCF: bones, cells, springs as tendons, "
                         "hinges, muscles as actuators")
    formats.add_argument("--urdf", type=Path, metavar="FILE.urdf",
                         help="the skeleton as URDF: the hinged bones as links and joints")
    export.add_argument("--every", type=_positive_int, default=None, metavar="N",
                        help="with --vtk: a series from the run's recording every N steps, "
                        "FILE_0000.vtu ... and FILE.pvd for ParaView")
    export.add_argument("--recording", type=_rrd_file, default=None, metavar="FILE.rrd",
                        help="with --every: this recording (default: the one .rrd in RUN_DIR)")


def _cmd_export(args: argparse.Namespace) -> int:
    from morphogen.export.vtk import export_vtk

    if args.vtk is None:
        from morphogen.export.body import export_body

        kind, path = ("mjcf", args.mjcf) if args.mjcf is not None else ("urdf", args.urdf)
        if args.every is not None or args.recording is not None:
            raise UsageError(f"--every and --recording go with --vtk, not --{kind}")
        try:
            print(f"wrote       {export_body(args.run_dir, path, kind=kind)}")
        except OSError as exc:
            print(f"morphogen export: --{kind} {path}: {exc.strerror or exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        return 0

    try:
        result = export_vtk(args.run_dir, args.vtk, every=args.every, recording=args.recording)
    except OSError as exc:   # the output cannot be written
        print(f"morphogen export: --vtk {args.vtk}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for note in result.notes:
        print(f"note        {note}")
    first, last = result.files[0], result.files[-1]
    shown = str(first) if first == last else f"{first} ... {last} ({len(result.files)} files)"
    print(f"wrote       {shown}" + (f"  {result.pvd}" if result.pvd is not None else ""))
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from morphogen.record import viewer

    problem = viewer.rerun_missing() or viewer.recording_problem(args.recording)
    for port in (args.web_port, args.grpc_port) if args.web else ():
        if port and problem is None and viewer.port_in_use(port):
            problem = f"port {port} is in use; pick another (0: a free one)"
    if problem is not None:
        print(f"morphogen view: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.web:
        return viewer.serve_web(args.recording, web_port=args.web_port,
                                grpc_port=args.grpc_port)
    return viewer.open_native(args.recording)


COMMANDS = {"run": _cmd_run, "validate": _cmd_validate, "test": _cmd_test,
            "plugin": _cmd_plugin,
            "schema": _cmd_schema, "migrate": _cmd_migrate,
            "plugins": _cmd_plugins, "genomes": _cmd_genomes, "view": _cmd_view,
            "sweep": _cmd_sweep, "evolve": _cmd_evolve, "export": _cmd_export}


def _resolve_genome_names(args: argparse.Namespace) -> None:
    """``GENOME`` arguments that name no file but a shipped genome become its path."""
    from morphogen.shipped import resolve

    if isinstance(getattr(args, "genome", None), str):
        args.genome = str(resolve(args.genome))
    if isinstance(getattr(args, "genomes", None), list):
        args.genomes = [str(resolve(g)) for g in args.genomes]


def _output_folder(args: argparse.Namespace) -> contextlib.AbstractContextManager[Any]:
    """The lock on the folder that ``run``, ``sweep`` or ``evolve`` writes to, for the
    whole command (:mod:`morphogen.folder_lock`); a null context for the others."""
    from morphogen import folder_lock

    if args.command == "run" and args.resume is not None:
        return folder_lock.hold(args.resume, "--resume", create=False)
    if args.command in ("run", "sweep", "evolve") and args.out is not None:
        return folder_lock.hold(args.out, "--out")
    return contextlib.nullcontext()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``morphogen`` console script."""
    args = build_parser().parse_args(argv)
    try:
        _apply_threads(args)
        _resolve_genome_names(args)
        with _output_folder(args):
            return COMMANDS[args.command](args)
    except (UsageError, GenomeError, PluginError, CheckpointError) as exc:
        saved = getattr(exc, "saved_to", None)
        where = f" The last good state is written to {saved}." if saved is not None else ""
        print(f"morphogen {args.command}: {exc}{where}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulationError as exc:
        saved = getattr(exc, "saved_to", None)
        where = (f" Written to {saved}." if saved is not None
                 else " (It could not be written.)" if exc.last_good else "")
        print(f"morphogen {args.command}: unstable run: {exc}{where}", file=sys.stderr)
        return EXIT_UNSTABLE
    except MorphogenError as exc:  # OutputError included: "cannot write FILE: CAUSE"
        print(f"morphogen {args.command}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except BrokenPipeError:  # the reader went away (| head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:  # a file that no writer names (those raise OutputError)
        where = f"{exc.filename}: " if exc.filename is not None else ""
        print(f"morphogen {args.command}: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("morphogen: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
