"""Two genomes on the same bodies: the ratio of their mean distances, with a paired bootstrap.

Reads two ``walk_seeds.json`` files of ``tools/walk_seeds.py`` run on the same
development seeds (and behave seed) and prints, for the second genome against
the first: walkers and fallers of each, the mean distance of each, their ratio
with a 95% interval from a paired bootstrap over the bodies (the same bodies
drawn for both), the ratio per block of 16 seeds, and on how many bodies the
second went farther. The acceptance of an evolved genome against the shipped
one is this ratio on the test seeds.

    .venv/bin/python tools/paired_ratio.py out/walk_test/walk_seeds.json \\
        out/walk_evolved_test/walk_seeds.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from morphogen.plugins.physics_settings import WalksCheck

from morphogen.protocol import BLOCK

#: Bootstrap resamples of the bodies.
RESAMPLES = 10_000


#: What each row of a walk_seeds.json must hold here.
FIELDS = ("seed", "distance_m", "walks", "com_start", "com_min")


def load_rows(path: Path) -> dict[int, dict[str, Any]]:
    """The rows of a walk_seeds.json by development seed."""
    try:
        rows = json.loads(path.read_text(encoding="utf-8"))["rows"]
        out = {}
        for k, row in enumerate(rows):
            missing = [f for f in FIELDS if f not in row]
            if missing:
                raise ValueError(f"row {k} has no {', '.join(missing)}")
            out[int(row["seed"])] = row
        return out
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SystemExit(f"paired_ratio: {path}: not a walk_seeds.json ({exc})") from None


def paired_interval(first: np.ndarray, second: np.ndarray, resamples: int = RESAMPLES,
                    seed: int = 0) -> tuple[float, float]:
    """95% interval of mean(second) / mean(first) over bodies drawn with replacement,
    the same draw for both ((B,) distances each)."""
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(first), size=(resamples, len(first)))
    ratios = second[draws].mean(axis=1) / np.maximum(first[draws].mean(axis=1), 1e-300)
    low, high = np.percentile(ratios, [2.5, 97.5])
    return float(low), float(high)


def compare(first: dict[int, dict[str, Any]], second: dict[int, dict[str, Any]]
            ) -> dict[str, Any]:
    """The comparison of the module docstring, over the seeds both files hold."""
    seeds = sorted(set(first) & set(second))
    if not seeds:
        raise SystemExit("paired_ratio: the two files share no development seed")
    a = np.array([float(first[s]["distance_m"]) for s in seeds])
    b = np.array([float(second[s]["distance_m"]) for s in seeds])
    blocks = []
    for start in range(0, len(seeds), BLOCK):
        part = slice(start, start + BLOCK)
        blocks.append({"seeds": f"{seeds[start]}-{seeds[min(start + BLOCK, len(seeds)) - 1]}",
                       "ratio": float(b[part].mean() / max(a[part].mean(), 1e-300))})
    low, high = paired_interval(a, b)

    lowest = WalksCheck(kind="walks").height  # the COM share a walk must keep

    def fell(rows: dict[int, dict[str, Any]], s: int) -> bool:
        r = rows[s]
        return float(r["com_min"]) < lowest * float(r["com_start"])

    return {"seeds": len(seeds),
            "walks": [sum(bool(first[s]["walks"]) for s in seeds),
                      sum(bool(second[s]["walks"]) for s in seeds)],
            "falls": [sum(fell(first, s) for s in seeds), sum(fell(second, s) for s in seeds)],
            "mean_m": [float(a.mean()), float(b.mean())],
            "ratio": float(b.mean() / max(a.mean(), 1e-300)), "interval": [low, high],
            "farther": int((b > a).sum()), "blocks": blocks}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("first", type=Path, help="walk_seeds.json of the reference genome")
    parser.add_argument("second", type=Path, help="walk_seeds.json of the genome compared")
    args = parser.parse_args(argv)
    out = compare(load_rows(args.first), load_rows(args.second))
    lo, hi = out["interval"]
    print(f"| {out['seeds']} bodies | {args.first.parent.name} | {args.second.parent.name} |")
    print("|---|---:|---:|")
    print(f"| walk | {out['walks'][0]} | {out['walks'][1]} |")
    print(f"| falls (COM under 70%) | {out['falls'][0]} | {out['falls'][1]} |")
    print(f"| mean distance | {out['mean_m'][0]:.2f} m | {out['mean_m'][1]:.2f} m |")
    print(f"| × the first's mean (95% paired bootstrap) | | {out['ratio']:.2f}× "
          f"({lo:.2f}-{hi:.2f}) |")
    by_block = ", ".join(f"{b['ratio']:.2f}" for b in out["blocks"])
    print(f"| by block | | {by_block} |")
    print(f"| farther than the first | | {out['farther']} of {out['seeds']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
