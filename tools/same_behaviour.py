"""Do two versions of the code make a creature behave the same, bit for bit, and which is faster?

For each case (genome, development seed) and scene, both versions grow the
creature and run its physical phase (behave seed 0), each in a fresh process,
from the same genome files (the working tree's); the centre-of-mass track,
the final cell positions, the footprints and the ball's track are compared
bit for bit. With ``--time N`` it also times the first case's behaviour on
the first scene N times per version, alternating the two so that both see the
same machine load, and prints the medians of PyBullet's wall seconds (the
stepping, without the development). Writes ``DIR/same_behaviour.json``.

    .venv/bin/python tools/same_behaviour.py --against HEAD~1
    .venv/bin/python tools/same_behaviour.py --against 6700e60 --cases quadruped:0 \\
        --scenes stairs --time 3

Exit status 1 when a behaviour differs (or a version fails), 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from same_embryos import (
    add_comparison_args,
    checked_cases,
    for_revision,
    revision_workspace,
    run_child,
)

DEFAULT_CASES = [f"quadruped:{s}" for s in range(3)]
DEFAULT_SCENES = ["floor", "stairs", "ball"]

#: Run in a fresh interpreter: grow each case, behave in each scene, hash the tracks.
BEHAVE = r"""
import hashlib, json, sys, numpy as np, yaml
try:  # the stages of morphogen run, sweeps and evolve
    from morphogen.pipeline import behave, develop
except ImportError:  # a revision before them: its public develop and behave
    from morphogen import develop
    from morphogen.physics.embryo_run import behave
cases, scenes, seconds = json.loads(sys.argv[1]), json.loads(sys.argv[2]), float(sys.argv[3])
rows = []
for genome, seed in cases:
    with open(genome) as f:
        data = yaml.safe_load(f)
    data.pop("expect", None)
    embryo = develop(data, seed=seed)
    for scene in scenes:
        r = behave(embryo, scene, seconds=seconds, seed=0)
        tracks = [r.com, r.final_positions, r.footprints]
        if r.ball_track is not None:
            tracks.append(r.ball_track)
        digest = hashlib.sha256(b"".join(np.ascontiguousarray(t).tobytes() for t in tracks))
        rows.append({"genome": genome, "seed": seed, "scene": scene,
                     "digest": digest.hexdigest()[:20], "distance": r.metrics["distance"],
                     "wall": r.metrics["wall_seconds"]})
print(json.dumps(rows))
"""


def log(message: str) -> None:
    """One progress line on stderr."""
    print(f"[same_behaviour {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr,
          flush=True)


def behaviours(cases: list[tuple[str, int]], scenes: list[str], seconds: float,
               source: Path | None, work: Path) -> list[dict[str, Any]]:
    """One row per case and scene, run with ``source``'s code (None: the working tree)."""
    if source is not None:
        cases = [(for_revision(genome, source), seed) for genome, seed in cases]
    out = run_child(BEHAVE, [json.dumps(cases), json.dumps(scenes), str(seconds)], source, work)
    return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_comparison_args(parser, DEFAULT_CASES,
                        "genomes (names in genomes/ or YAML paths) and development seeds",
                        "also time the first case in the first scene N times per version")
    parser.add_argument("--scenes", nargs="+", default=DEFAULT_SCENES,
                        help="scenes (presets or scene files) each case behaves in")
    parser.add_argument("--seconds", type=float, default=10.0,
                        help="simulated seconds of each behaviour (default 10)")
    parser.add_argument("--out", type=Path, default=Path("out/same_behaviour"))
    args = parser.parse_args(argv)
    cases = checked_cases(parser, args)
    if not args.seconds > 0:
        parser.error("--seconds must be > 0")
    args.out.mkdir(parents=True, exist_ok=True)
    runs: dict[str, list[float]] = {"revision": [], "working tree": []}
    with revision_workspace(parser, args.against, "same_behaviour") as (old, work):
        try:
            log(f"{len(cases)} creatures x {len(args.scenes)} scenes with the revision's code")
            before = behaviours(cases, args.scenes, args.seconds, old, work)
            log("the same with the working tree's code")
            after = behaviours(cases, args.scenes, args.seconds, None, work)
            for k in range(args.time):
                for label, source in (("revision", old), ("working tree", None)):
                    row = behaviours(cases[:1], args.scenes[:1], args.seconds, source, work)[0]
                    runs[label].append(row["wall"])
                log(f"timing: {k + 1}/{args.time} pairs")
        except RuntimeError as exc:
            print(f"same_behaviour: a version failed:\n{exc}", file=sys.stderr)
            return 1
    rows = [{"genome": Path(a["genome"]).stem, "seed": a["seed"], "scene": a["scene"],
             "same": a["digest"] == b["digest"], "distance": [a["distance"], b["distance"]]}
            for a, b in zip(before, after, strict=True)]
    times = {label: statistics.median(w) for label, w in runs.items() if w}
    report = {"against": args.against, "seconds": args.seconds, "rows": rows,
              "timing": times, "timing_runs": runs}
    (args.out / "same_behaviour.json").write_text(json.dumps(report, indent=1) + "\n")
    print(f"Behaviour of the working tree against {args.against} ({args.seconds:g} s)\n")
    print(f"| genome | seed | scene | bit for bit | distance m ({args.against} / now) |")
    print("|---|---:|---|---|---|")
    for r in rows:
        print(f"| {r['genome']} | {r['seed']} | {r['scene']} | {'yes' if r['same'] else 'NO'} "
              f"| {r['distance'][0]:.4f} / {r['distance'][1]:.4f} |")
    if times:
        rev, now = times["revision"], times["working tree"]
        print(f"\n{rows[0]['genome']} seed {rows[0]['seed']}, {rows[0]['scene']}: physics "
              f"wall s, medians of {args.time} alternating runs: {args.against} {rev:.2f}, "
              f"working tree {now:.2f} ({rev / now:.2f}x)")
    print(f"\nwrote {args.out / 'same_behaviour.json'}")
    return 0 if all(r["same"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
