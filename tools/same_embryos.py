"""Do two versions of the code grow the same embryos, bit for bit, and which is faster?

Grows genomes at seeds with the working tree's code and with the code of a
git revision, each in fresh processes, from the same genome files (the
working tree's), and compares every array of the embryos: positions, links,
cell types, modules, every column (the compiled body's tissue columns too) and
gradient, the step count, stop reason and energy. With ``--time N`` it also
times the quadruped (seed 0, or ``--time-seed``) N times per version, alternating the two so that
both see the same machine load, and prints the medians with the per-stage
times; ``--warm`` times each growth after a whole growth in the same process
(numba's loops loaded, as in a sweep's worker) instead of after a 50-step
warm-up. Writes
``DIR/same_embryos.json``.

    .venv/bin/python tools/same_embryos.py --against e77968a
    .venv/bin/python tools/same_embryos.py --against HEAD~1 --time 4 --cases quadruped:0
    .venv/bin/python tools/same_embryos.py --against a47c1cc --time 3 --cases blob:0 \
        --time-genome genomes/quadruped.yaml:out/quadruped_fire.yaml

Exit status 1 when an embryo differs (or a version fails to grow one), 2 on
bad arguments.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CASES = ([f"quadruped:{s}" for s in range(4)]
                 + [f"{g}:{s}" for g in ("gradients", "regions", "blob", "disc2d",
                                         "disc2d_regions") for s in (0, 1)])

#: Run in a fresh interpreter: grow the cases and save each embryo's arrays.
GROW = r"""
import json, sys, numpy as np, yaml, morphogen
try:  # the compiled body's tissue columns, beside the embryo's own
    from morphogen.physics.compile import body_columns
except ImportError:  # a revision whose embryos carry them as columns of their own
    body_columns = lambda embryo: {}
out, cases = sys.argv[1], json.loads(sys.argv[2])
for genome, seed in cases:
    with open(genome) as f:
        data = yaml.safe_load(f)
    data.pop("expect", None)  # what the genome is for: not read by development
    e = morphogen.develop(data, seed=seed)
    arrays = {"positions": e.positions, "links": e.links, "cell_type": e.cell_type,
              "module": e.module, "step": np.array(e.step),
              "stop_reason": np.array(e.stop_reason), "energy": np.array(e.energy)}
    arrays.update({f"column {k}": v for k, v in {**e.columns, **body_columns(e)}.items()})
    arrays.update({f"gradient {k}": v for k, v in e.gradients.items()})
    name = genome.rsplit("/", 1)[-1].removesuffix(".yaml")
    np.savez(f"{out}/{name}_{seed}.npz", **arrays)
"""

#: Run in a fresh interpreter: one timed growth at the seed given after a warm-up of
#: 50 steps (the imports), or with ``warm`` of a whole growth (also numba's compiled
#: loops, which load at 256 cells, or when a long run starts), at another seed.
TIME = r"""
import json, sys, time, yaml, morphogen
with open(sys.argv[1]) as f:
    genome = yaml.safe_load(f)
genome.pop("expect", None)  # what the genome is for: not read by development
seed = int(sys.argv[2])
morphogen.develop(genome, seed=1 if seed == 0 else 0,
                  steps=None if sys.argv[3:] == ["warm"] else 50)
t0 = time.perf_counter()
e = morphogen.develop(genome, seed=seed)
print(json.dumps({"wall": time.perf_counter() - t0, **e.timings}))
"""


def log(message: str) -> None:
    """One progress line on stderr."""
    print(f"[same_embryos {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def export_revision(revision: str, into: Path) -> Path:
    """The revision's source tree under ``into``, laid out to import as ``morphogen``.

    ``plugins/`` is installed as ``morphogen.plugins`` (pyproject's package
    map), so it is moved there. Returns the folder to put on ``PYTHONPATH``.

    Raises:
        ValueError: git does not know the revision.
    """
    done = subprocess.run(["git", "-C", str(ROOT), "archive", revision],
                          capture_output=True, check=False)
    if done.returncode != 0:
        raise ValueError(f"--against {revision!r}: {done.stderr.decode().strip()}")
    with tarfile.open(fileobj=io.BytesIO(done.stdout)) as tar:
        tar.extractall(into, filter="data")
    if (into / "plugins").is_dir():
        shutil.move(str(into / "plugins"), str(into / "morphogen" / "plugins"))
    return into


@contextlib.contextmanager
def revision_workspace(parser: argparse.ArgumentParser, revision: str,
                       tool: str) -> Iterator[tuple[Path, Path]]:
    """A scratch folder holding the revision's source: yields ``(source, work)``,
    the folder to put on ``PYTHONPATH`` and the folder to run children in; removed
    afterwards. Exits 2 through ``parser`` naming a revision git does not know."""
    with tempfile.TemporaryDirectory(prefix=f"{tool}_") as tmp:
        work = Path(tmp)
        try:
            source = export_revision(revision, work / "src")
        except ValueError as exc:
            parser.error(str(exc))
        yield source, work


def python_env(source: Path | None) -> dict[str, str]:
    """The environment of a child interpreter: ``source`` first on its path, or as is."""
    env = dict(os.environ)
    if source is not None:
        env["PYTHONPATH"] = str(source) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def run_child(code: str, args: list[str], source: Path | None, cwd: Path) -> str:
    """Stdout of ``python -c code args`` with ``source``'s morphogen.

    Raises:
        RuntimeError: the child failed (its stderr's last lines in the message).
    """
    done = subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, env=python_env(source),
                          capture_output=True, text=True, check=False)
    if done.returncode != 0:
        tail = "\n".join(done.stderr.strip().splitlines()[-5:])
        raise RuntimeError(tail)
    return done.stdout


def parse_cases(specs: list[str]) -> list[tuple[str, int]]:
    """``genome:seed`` specs as (genome file path, seed); genome names are genomes/NAME.yaml.

    Raises:
        ValueError: a malformed spec or a missing genome file.
    """
    cases = []
    for spec in specs:
        name, _, seed = spec.rpartition(":")
        if not name or not seed.lstrip("-").isdigit():
            raise ValueError(f"--cases {spec!r}: expected GENOME:SEED, e.g. quadruped:0")
        path = Path(name) if name.endswith((".yaml", ".yml")) else ROOT / "genomes" / f"{name}.yaml"
        if not path.is_file():
            raise ValueError(f"--cases {spec!r}: no genome file {path}")
        cases.append((str(path.resolve()), int(seed)))
    return cases


def for_revision(genome: str, source: Path, grown_only: bool = False) -> str:
    """The genome file the revision in ``source`` grows for ``genome``: ``genome``
    itself, or, for a file of this repository written in genome version 2 whose copy
    in the revision is version 1 (which that code reads) and is the same genome once
    migrated (:func:`same_genome`; with ``grown_only``, the same development: for a
    growth, which never reads the body, physics or controller), that copy."""
    import yaml

    from morphogen.genome import load_genome
    from morphogen.migrate import is_v1

    path = Path(genome).resolve()
    try:
        own = source / path.relative_to(ROOT)
    except ValueError:
        return genome
    if not own.is_file() or is_v1(yaml.safe_load(path.read_text())):
        return genome
    if not is_v1(yaml.safe_load(own.read_text())):
        return genome
    with contextlib.redirect_stderr(io.StringIO()):  # the note that it read version 1
        old = load_genome(own)
    return str(own) if same_genome(old, load_genome(path), grown_only) else genome


def same_genome(a: Any, b: Any, grown_only: bool = False) -> bool:
    """Whether the loaded genomes ``a`` and ``b`` grow the same embryo and behave the
    same: equal but for their words (name, description, expect), the physics and
    controller of a genome without a body (which never behaves), a gait written per
    group or once (the schedules of the groups either names are compared, or, when
    neither names one, the gaits' own) and the splay frame of a polarity without
    splay (unread). With ``grown_only``, whether they grow the same embryo: the
    body, physics and controller are not compared."""
    gaits = [g.controller.gait for g in (a, b) if getattr(g, "controller", None)]
    groups = set().union(*(gait.groups for gait in gaits)) or {""}
    return _as_grown(a, groups, grown_only) == _as_grown(b, groups, grown_only)


def _as_grown(genome: Any, groups: set[str], grown_only: bool = False) -> dict[str, Any]:
    """The fields of ``genome`` that :func:`same_genome` compares, gaits as the
    schedules of ``groups`` ("": the gait's own, for a group it does not name)."""
    data = genome.model_dump(exclude={"expect", "name", "description"})
    if grown_only:
        for part in ("body", "physics", "controller"):
            data.pop(part, None)
    if not data.get("body"):
        data.pop("physics", None)
        data.pop("controller", None)
    elif data.get("controller"):
        gait = genome.controller.gait
        data["controller"]["gait"] = {"ramp": gait.ramp,
                                      **{name: gait.schedule(name) for name in groups}}
    for module in data["development"]["modules"].values():
        polarity = (module.get("division") or {}).get("polarity")
        if isinstance(polarity, dict) and polarity.get("splay") is None:
            polarity.pop("splay_frame", None)
    return data


def differing_arrays(a: Path, b: Path) -> list[str]:
    """Names of the arrays that differ between two saved embryos (value, dtype or presence)."""
    with np.load(a) as x, np.load(b) as y:
        names = sorted(set(x.files) | set(y.files))
        return [n for n in names if n not in x.files or n not in y.files
                or x[n].dtype != y[n].dtype
                or not np.array_equal(x[n], y[n], equal_nan=x[n].dtype.kind == "f")]


def compare(cases: list[tuple[str, int]], old: Path, work: Path) -> list[dict[str, Any]]:
    """Grow every case with both versions; one row per case."""
    dirs = {"revision": work / "revision", "working tree": work / "tree"}
    for label, source in (("revision", old), ("working tree", None)):
        dirs[label].mkdir()
        log(f"growing {len(cases)} embryos with the {label}'s code")
        mine = cases if source is None else [(for_revision(g, source, grown_only=True), s)
                                             for g, s in cases]
        run_child(GROW, [str(dirs[label]), json.dumps(mine)], source, work)
    rows = []
    for genome, seed in cases:
        name = f"{Path(genome).stem}_{seed}.npz"
        diff = differing_arrays(dirs["revision"] / name, dirs["working tree"] / name)
        rows.append({"genome": Path(genome).stem, "seed": seed, "same": not diff,
                     "differing": diff})
    return rows


def alternating(code: str, genome: str, repeats: int, old: Path, work: Path,
                new_genome: str | None = None, extra: tuple[str, ...] = (),
                what: str = "timing", grown_only: bool = False,
                statistic: Callable[[list[float]], float] = statistics.median
                ) -> dict[str, dict[str, float]]:
    """Medians (or another ``statistic``, e.g. ``min``) of the JSON numbers that
    ``code`` prints, per version, over ``repeats`` runs alternating between the
    revision (``old``) and the working tree.

    ``code`` runs as ``python -c code GENOME *extra``; ``new_genome``: the working
    tree runs on this genome instead (e.g. the same genome with a setting the
    revision does not know); ``grown_only``: ``code`` only grows the genome (the
    revision may take its copy of a genome that grows alike, see :func:`for_revision`).
    """
    runs: dict[str, list[dict[str, float]]] = {"revision": [], "working tree": []}
    versions = (("revision", old, for_revision(genome, old, grown_only)),
                ("working tree", None, new_genome or genome))
    for k in range(repeats):
        for label, source, path in versions:
            runs[label].append(json.loads(run_child(code, [path, *extra], source, work)))
        log(f"{what}: {k + 1}/{repeats} pairs")
    return {label: {key: statistic([r[key] for r in rs]) for key in rs[0]}
            for label, rs in runs.items()}


def timing(genome: str, repeats: int, old: Path, work: Path,
           new_genome: str | None = None, warm: bool = False, seed: int = 0
           ) -> dict[str, dict[str, float]]:
    """Median wall and stage seconds per version of growing ``genome`` at ``seed``, runs
    alternating between the two.

    ``new_genome``: as in :func:`alternating`. ``warm``: each timed growth follows
    a whole growth in its process (a long-lived worker's case).
    """
    return alternating(TIME, genome, repeats, old, work, new_genome,
                       (str(seed), "warm") if warm else (str(seed),), grown_only=True)


def add_comparison_args(parser: argparse.ArgumentParser, cases: list[str], cases_help: str,
                        time_help: str) -> None:
    """The flags both comparison tools take: ``--against``, ``--cases``, ``--time``."""
    parser.add_argument("--against", required=True, metavar="REV",
                        help="git revision whose code is compared with the working tree's")
    parser.add_argument("--cases", nargs="+", default=cases, metavar="GENOME:SEED",
                        help=cases_help)
    parser.add_argument("--time", type=int, default=0, metavar="N", help=time_help)


def checked_cases(parser: argparse.ArgumentParser, args: argparse.Namespace
                  ) -> list[tuple[str, int]]:
    """The parsed ``--cases``, or exit 2 through ``parser`` on a bad case or ``--time``."""
    if args.time < 0:
        parser.error("--time must be >= 0")
    try:
        return parse_cases(args.cases)
    except ValueError as exc:
        parser.error(str(exc))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_comparison_args(parser, DEFAULT_CASES,
                        "genomes (names in genomes/ or YAML paths) and seeds to grow",
                        "also time genomes/quadruped.yaml (seed 0, or --time-seed) N times "
                        "per version")
    parser.add_argument("--time-genome", default=None, metavar="FILE[:NEW_FILE]",
                        help="time this genome instead of the quadruped; with :NEW_FILE the "
                        "working tree grows NEW_FILE (a variant with a new setting)")
    parser.add_argument("--time-seed", type=int, default=0, metavar="SEED",
                        help="the seed of the timed growth (default 0)")
    parser.add_argument("--warm", action="store_true",
                        help="time each growth after a whole growth in the same process "
                        "(numba loaded), not after a 50-step warm-up")
    parser.add_argument("--out", type=Path, default=Path("out/same_embryos"))
    args = parser.parse_args(argv)
    cases = checked_cases(parser, args)
    timed, _, timed_new = (args.time_genome or str(ROOT / "genomes" / "quadruped.yaml")
                           ).partition(":")
    for path in filter(None, (timed, timed_new)):
        if not Path(path).is_file():
            parser.error(f"--time-genome: no genome file {path}")
    args.out.mkdir(parents=True, exist_ok=True)
    with revision_workspace(parser, args.against, "same_embryos") as (old, work):
        try:
            rows = compare(cases, old, work)
            times = (timing(str(Path(timed).resolve()), args.time, old, work,
                            str(Path(timed_new).resolve()) if timed_new else None, args.warm,
                            args.time_seed)
                     if args.time else {})
        except RuntimeError as exc:
            print(f"same_embryos: a version failed to grow an embryo:\n{exc}", file=sys.stderr)
            return 1
    report = {"against": args.against, "cases": rows, "timing": times, "repeats": args.time,
              "warm": args.warm, "seed": args.time_seed,
              "timed": [timed, timed_new or timed]}
    (args.out / "same_embryos.json").write_text(json.dumps(report, indent=1) + "\n")
    print(f"Embryos of the working tree against {args.against}\n")
    print("| genome | seed | bit for bit | differing arrays |\n|---|---:|---|---|")
    for r in rows:
        print(f"| {r['genome']} | {r['seed']} | {'yes' if r['same'] else 'NO'} | "
              f"{', '.join(r['differing']) or '–'} |")
    if times:
        label = Path(timed).stem + (f" (working tree: {Path(timed_new).stem})" if timed_new
                                    else "")
        warm = " after a whole growth (warm)" if args.warm else ""
        print(f"\n{label}, seed {args.time_seed}: medians of {args.time} alternating "
              f"runs{warm}, s\n")
        print(f"| | {args.against} | working tree |\n|---|---:|---:|")
        for key in times["revision"]:
            print(f"| {key} | {times['revision'][key]:.3f} | {times['working tree'][key]:.3f} |")
    print(f"\nwrote {args.out / 'same_embryos.json'}")
    return 0 if all(r["same"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
