"""Does a genome's creature stand and walk for every development seed? One table.

For each development seed: grows the genome, then

- **stands**: 2 s on the floor with bone but relaxed muscles; it stands when
  the centre of mass keeps ≥ 80% of its start height and the body rests on
  three hooves;
- **walks**: 10 s of its gait on the floor (behave seed ``--behave-seed``);
  it walks when it covers ≥ 1 body length and keeps the centre of mass at
  ≥ 70% of its start height.

Prints a markdown table (cells, growth steps and seconds, distance in body
lengths, the COM's path and straightness, COM start → end, what it rests on)
and the counts, and writes
DIR/walk_seeds.json. ``--set KEY=VALUE`` overrides a genome field (dotted
path, YAML value) for every seed, e.g. ``--set development.numerics.settle=fire``.
``--split train|validate|test`` (or ``train+validate``) takes the seeds of the
held-out protocol (morphogen/protocol.py: train 0-15, validate 16-47, test
48-111) and counts each block of 16 too; choices are made on train and
validate, test reports them once. ``--stairs`` also runs 10 s of the gait on the
``stairs`` preset (three 5 cm steps, the first 5 cm ahead of the body's front)
and counts the bodies that walk on the floor and reach the first step
(``steps_reached`` ≥ 1).

    .venv/bin/python tools/walk_seeds.py --split validate --jobs 2 --out out/walk_validate
    .venv/bin/python tools/walk_seeds.py --seeds 0-15 --out out/walk_seeds
    .venv/bin/python tools/walk_seeds.py --seeds 0-7 --set development.numerics.settle=fire
    .venv/bin/python tools/walk_seeds.py --jobs 2 --set physics.horseshoe=2.0
    .venv/bin/python tools/walk_seeds.py --split test --jobs 2 --stairs --out out/walk_test
"""

from __future__ import annotations

import argparse
import functools
import json
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from morphogen.errors import UsageError
from morphogen.protocol import split_seeds


def seed_list(text: str) -> list[int]:
    """'0-15' or '0,3,5' → seeds."""
    seeds: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        seeds.extend(range(int(lo), int(hi or lo) + 1))
    if not seeds or min(seeds) < 0:
        raise ValueError(f"--seeds {text!r}: expected e.g. 0-15 or 0,3,5")
    return seeds


def apply_override(genome: dict[str, Any], assignment: str) -> dict[str, Any]:
    """A copy of ``genome`` with a dotted field set from ``KEY=VALUE`` (VALUE read as
    YAML). The copy shares no block with the file's anchors: setting a field of one
    module never changes another module that reused the block (``*limb_body``),
    as in ``morphogen sweep``."""
    from morphogen.errors import GenomeError, UsageError
    from morphogen.search.paths import apply_overrides, parse_assignment

    try:
        return apply_overrides(genome, [parse_assignment(assignment)])
    except (GenomeError, UsageError) as exc:
        raise ValueError(str(exc) if isinstance(exc, UsageError)
                         else f"--set {assignment!r}: {exc}") from None


def stairs_scene(rise: float | None) -> Any:
    """The ``stairs`` preset, with steps ``rise`` m high where given (a scene mapping)."""
    from morphogen.physics.scene import PRESETS

    if rise is None:
        return "stairs"
    return {**PRESETS["stairs"], "stairs": {**PRESETS["stairs"]["stairs"], "rise": rise}}


def one_seed(genome: dict[str, Any], seed: int, behave_seed: int, stairs: Any = None
             ) -> dict[str, Any]:
    """Grow ``genome`` at ``seed``, then :func:`stand_and_walk` it; with a ``stairs``
    scene (:func:`stairs_scene`) also ``steps_reached``: the highest of its steps the
    body reached in 10 s of its gait (behave seed ``behave_seed``)."""
    from morphogen import pipeline

    t0 = time.perf_counter()
    embryo = pipeline.develop(genome, seed=seed)
    grow_s = time.perf_counter() - t0
    row = {"seed": seed, "cells": embryo.n_cells, "steps": embryo.step, "grow_s": grow_s,
           **stand_and_walk(embryo, behave_seed)}
    if stairs is not None:
        climb = pipeline.behave(embryo, stairs, seconds=10.0, seed=behave_seed)
        row["steps_reached"] = int(climb.metrics["steps_reached"] or 0)
    return row


def stairs_counts(rows: list[dict[str, Any]]) -> dict[str, int]:
    """Of the rows (with ``steps_reached``), how many walk on the floor, how many of
    those reach the first step, and how many of all reach it."""
    walkers = [r for r in rows if r["walks"]]
    return {"walkers": len(walkers),
            "walkers_on_a_step": sum(r["steps_reached"] >= 1 for r in walkers),
            "on_a_step": sum(r["steps_reached"] >= 1 for r in rows)}


def stand_and_walk(embryo: Any, behave_seed: int, settings: Any = None,
                   results: dict[str, Any] | None = None) -> dict[str, Any]:
    """The born embryo (or its compiled body) 2 s on the floor with relaxed muscles
    (does it stand?), then 10 s of its gait (does it walk?): the criteria of the module
    docstring, which are the ``stands`` (on hooves) and ``walks`` expectation kinds with
    their defaults. ``settings``: the physics settings (default: the embryo genome's).
    An embryo behaves as ``morphogen run`` lets it (:func:`morphogen.pipeline.behave`).
    ``results``: a dict that receives the two runs' BehaviourResults (``stand``, ``walk``)."""
    from morphogen.plugins.physics_settings import (
        StandsCheck,
        WalksCheck,
        stand_verdict,
        walk_verdict,
    )

    from morphogen import pipeline
    from morphogen.physics import PhysicalBody
    from morphogen.physics import behave as behave_body

    behave = behave_body if isinstance(embryo, PhysicalBody) else pipeline.behave
    stands, walks = StandsCheck(kind="stands", resting_on="hoof"), WalksCheck(kind="walks")
    runs = {"stand": behave(embryo, "floor", seconds=stands.seconds, seed=behave_seed,
                            settings=settings, muscles=False),
            "walk": behave(embryo, walks.scene, seconds=walks.seconds, seed=behave_seed,
                           settings=settings)}
    if results is not None:
        results.update(runs)
    stand, walk = runs["stand"].metrics, runs["walk"].metrics
    stood, walked = stand_verdict(stand, stands), walk_verdict(walk, walks)
    return {
        "stand_height": stood.value, "rests_on": stand["placement"].get("face_tissues", []),
        "stands": bool(stood.passed),
        "distance_m": walk["distance"], "body_lengths": walked.value, "sway_m": walk["sway"],
        "path_m": walk["path_length"], "straightness": walk["straightness"],
        "com_start": walk["com_start"][2], "com_end": walk["com_final_height"],
        "com_min": walk["com_min_height"], "walks": bool(walked.passed),
    }


def seed_parser(description: str, out: str) -> argparse.ArgumentParser:
    """The arguments of a tool that grows a genome over development seeds: --genome,
    --seeds or --split, --behave-seed, --set, --out (default ``out``), --jobs."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--genome", default="genomes/quadruped.yaml")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--seeds", default=None, help="e.g. 0-15 or 0,3,5 (default 0-15)")
    which.add_argument("--split", default=None, metavar="NAME",
                       help="the seeds of a split of the protocol: train, validate, test, "
                       "or joined by + (train+validate)")
    parser.add_argument("--behave-seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--out", type=Path, default=Path(out))
    parser.add_argument("--jobs", type=int, default=1, help="seeds run at once (processes)")
    return parser


def seeds_and_genome(parser: argparse.ArgumentParser, args: argparse.Namespace
                     ) -> tuple[list[int], dict[str, Any]]:
    """The seeds and the genome (its file with each --set applied) that ``args`` name;
    a bad one exits 2 through ``parser``."""
    try:
        seeds = split_seeds(args.split) if args.split else seed_list(args.seeds or "0-15")
        with open(args.genome) as f:
            genome = yaml.safe_load(f)
        for assignment in args.set:
            genome = apply_override(genome, assignment)
    except (ValueError, OSError, UsageError, yaml.YAMLError) as exc:
        parser.error(str(exc))
    if args.jobs < 1:
        parser.error(f"--jobs {args.jobs}: expected at least 1")
    return seeds, genome


def seed_rows(one: Callable[[dict[str, Any], int, int], dict[str, Any]],
              genome: dict[str, Any], seeds: list[int], args: argparse.Namespace
              ) -> Iterator[dict[str, Any]]:
    """``one(genome, seed, args.behave_seed)`` for every seed, on ``args.jobs``
    processes, each row as it comes, in seed order."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(args.jobs) as pool:
        yield from pool.map(one, [genome] * len(seeds), seeds,
                            [args.behave_seed] * len(seeds))


def main(argv: list[str] | None = None) -> int:
    parser = seed_parser(__doc__.splitlines()[0], "out/walk_seeds")
    parser.add_argument("--stairs", action="store_true",
                        help="also 10 s on the stairs preset: which floor walkers reach a step")
    parser.add_argument("--rise", type=float, metavar="M",
                        help="with --stairs: the height of each step, m (the preset's 0.05)")
    args = parser.parse_args(argv)
    if args.rise is not None and not (args.stairs and args.rise > 0):
        parser.error(f"--rise {args.rise}: a step height above 0 m, with --stairs")
    seeds, genome = seeds_and_genome(parser, args)
    rows = []
    stairs = stairs_scene(args.rise) if args.stairs else None
    for row in seed_rows(functools.partial(one_seed, stairs=stairs), genome, seeds, args):
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    summary = {"genome": args.genome, "set": args.set, "behave_seed": args.behave_seed,
               "rise_m": args.rise,
               "split": args.split, "blocks": block_counts(rows),
               "rows": rows, "stand": sum(r["stands"] for r in rows),
               "walk": sum(r["walks"] for r in rows), "seeds": len(rows),
               "median_distance_m": statistics.median(r["distance_m"] for r in rows),
               "median_sway_m": statistics.median(r["sway_m"] for r in rows),
               "median_path_m": statistics.median(r["path_m"] for r in rows),
               "median_straightness": statistics.median(r["straightness"] for r in rows),
               "median_grow_s": statistics.median(r["grow_s"] for r in rows)}
    if args.stairs:
        summary["stairs"] = stairs_counts(rows)
    (args.out / "walk_seeds.json").write_text(json.dumps(summary, indent=2))
    print("| seed | cells | steps | grow s | stands (height kept) | distance m (body lengths) "
          "| path m (straightness) | sway m | COM start → end (min) | rests on | walks |")
    print("|---:|---:|---:|---:|---|---:|---:|---:|---|---|---|")
    for r in rows:
        print(f"| {r['seed']} | {r['cells']} | {r['steps']} | {r['grow_s']:.1f} | "
              f"{'yes' if r['stands'] else 'no'} ({r['stand_height']:.0%}) | "
              f"{r['distance_m']:.2f} ({r['body_lengths']:.2f}) | "
              f"{r['path_m']:.2f} ({r['straightness']:.2f}) | {r['sway_m']:.3f} | "
              f"{r['com_start']:.2f} → "
              f"{r['com_end']:.2f} ({r['com_min']:.2f}) | {', '.join(r['rests_on'])} | "
              f"{'yes' if r['walks'] else 'no'} |")
    print(f"\nstand {summary['stand']}/{len(rows)}, walk {summary['walk']}/{len(rows)}, "
          f"median distance {summary['median_distance_m']:.2f} m, median sway "
          f"{summary['median_sway_m']:.3f} m, median path {summary['median_path_m']:.2f} m "
          f"(straightness {summary['median_straightness']:.2f}), median growth "
          f"{summary['median_grow_s']:.1f} s")
    if len(summary["blocks"]) > 1:
        print("by block of 16: " + "; ".join(
            f"{b['seeds']}: stand {b['stand']}, walk {b['walk']}" for b in summary["blocks"]))
    if args.stairs:
        st = summary["stairs"]
        print(f"stairs: {st['walkers_on_a_step']} of the {st['walkers']} floor walkers reach "
              f"the first step ({st['on_a_step']} of all {len(rows)} bodies)")
    return 0


def block_counts(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Stand and walk counts per block of 16 seeds (0-15, 16-31, ...) that the rows touch."""
    from morphogen.protocol import BLOCK

    out: dict[int, dict[str, Any]] = {}
    for r in rows:
        k = r["seed"] // BLOCK
        b = out.setdefault(k, {"seeds": f"{k * BLOCK}-{k * BLOCK + BLOCK - 1}", "n": 0,
                               "stand": 0, "walk": 0})
        b["n"] += 1
        b["stand"] += bool(r["stands"])
        b["walk"] += bool(r["walks"])
    return [out[k] for k in sorted(out)]


if __name__ == "__main__":
    sys.exit(main())
