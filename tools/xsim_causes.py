"""Why PyBullet and MuJoCo disagree on who walks: one simulator difference at a time.

Grows the shipped genome's bodies once (``--seeds``, cached as pickles under
``--cache``), then for each variant runs every body 2 s on the floor with relaxed
muscles (does it stand?) and 10 s of its gait (does it walk?), with the criteria of
``tools/walk_seeds.py``. A variant is the genome's physics settings with a few fields
set (``VARIANTS``): PyBullet as shipped, MuJoCo as shipped (stiff contacts and
hinges, no slip, rolling friction), MuJoCo with its own soft defaults, that soft
MuJoCo with one of its differences from PyBullet switched to PyBullet's
(``physics.mujoco``, see ``morphogen/physics/settings.py``), all of them at once, and
each simulator again with another start jitter (behave seeds 1 and 2: how far a
simulator agrees with itself). Prints one table: for each variant how many stand and
walk, and on how many bodies it agrees with PyBullet, with soft MuJoCo and with
PyBullet at the same behave seed, on standing and on walking, with the Spearman ρ
of the walk distances; writes DIR/causes.json and one DIR/<variant>.json
each (a variant already there is read, not run again).

    .venv/bin/python tools/xsim_causes.py --seeds 0-31 --jobs 2 --out out/xsim/causes
    .venv/bin/python tools/xsim_causes.py --variants pybullet,mujoco,stiff_contacts
"""

from __future__ import annotations

import argparse
import json
import pickle
import statistics
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tools.walk_seeds import seed_list, stand_and_walk

#: A variant's key for the behave seed (the start jitter) instead of ``--behave-seed``.
BEHAVE_SEED = "behave_seed"
#: MuJoCo with its own soft defaults (the MuJoCo world as shipped before the rigid
#: defaults): the base of the rows that switch one difference to PyBullet's way.
SOFT: dict[str, Any] = {"backend": "mujoco", "mujoco.contact_timeconst": 0.02,
                        "mujoco.contact_impedance": [0.9, 0.95, 0.001],
                        "mujoco.hinge_timeconst": 0.02, "mujoco.rolling_friction": False,
                        "mujoco.noslip_iterations": 0}
#: Each variant: the physics fields it sets on the genome's (dotted below ``physics``).
VARIANTS: dict[str, dict[str, Any]] = {
    "pybullet": {},
    "mujoco": {"backend": "mujoco"},
    "mujoco_soft": SOFT,
    "stiff_contacts": {**SOFT, "mujoco.contact_timeconst": 0.0025,
                       "mujoco.contact_impedance": [0.99, 0.999, 0.001]},
    "stiff_hinges": {**SOFT, "mujoco.hinge_timeconst": 0.0025},
    "16_spheres": {**SOFT, "mujoco.collision_spheres": "pybullet"},
    "body_friction": {**SOFT, "mujoco.friction": "per_body"},
    "rolling_friction": {**SOFT, "mujoco.rolling_friction": True},
    "no_slip": {**SOFT, "mujoco.noslip_iterations": 10},
    # all six at once: the shipped MuJoCo world with PyBullet's spheres and friction too
    "all_pybullet_ways": {"backend": "mujoco", "mujoco.collision_spheres": "pybullet",
                          "mujoco.friction": "per_body"},
    # the noise floor: each simulator against itself with another start jitter
    "pybullet_jitter": {BEHAVE_SEED: 1},
    "pybullet_jitter2": {BEHAVE_SEED: 2},
    "mujoco_jitter": {"backend": "mujoco", BEHAVE_SEED: 1},
    "mujoco_jitter2": {"backend": "mujoco", BEHAVE_SEED: 2},
    "mujoco_soft_jitter": {**SOFT, BEHAVE_SEED: 1},
    "mujoco_soft_jitter2": {**SOFT, BEHAVE_SEED: 2},
}


def grow(genome: str, seed: int, cache: Path) -> Path:
    """The compiled body and physics settings of ``genome`` at ``seed``, pickled in
    ``cache`` (grown only when missing)."""
    path = cache / f"seed{seed}.pkl"
    if not path.exists():
        import morphogen
        from morphogen.physics.compile import compile_body

        embryo = morphogen.develop(genome, seed=seed)
        tmp = path.with_suffix(".tmp")
        tmp.write_bytes(pickle.dumps((compile_body(embryo),
                                       embryo.genome.physics.model_dump())))
        tmp.replace(path)
    return path


def with_fields(settings: Any, fields: dict[str, Any]) -> Any:
    """``settings`` (a PhysicsSettings, or its fields as a dict) with the dotted
    ``fields`` set, validated; fields it lacks (pickled by an older version) take their
    defaults."""
    from pydantic import BaseModel

    from morphogen.physics.settings import PhysicsSettings

    given = settings if isinstance(settings, dict) else vars(settings)
    data = {k: v.model_dump() if isinstance(v, BaseModel) else v for k, v in given.items()}
    for key, value in fields.items():
        *head, last = key.split(".")
        block = data
        for part in head:
            block = block.setdefault(part, {})
        block[last] = value
    return PhysicsSettings.model_validate(data)


def run_one(path: Path, fields: dict[str, Any], behave_seed: int) -> dict[str, Any]:
    body, settings = pickle.loads(path.read_bytes())
    fields = dict(fields)
    behave_seed = fields.pop(BEHAVE_SEED, behave_seed)
    t0 = time.perf_counter()
    row = stand_and_walk(body, behave_seed, settings=with_fields(settings, fields))
    return {"seed": int(path.stem.removeprefix("seed")), "wall_s": time.perf_counter() - t0,
            **row}


def spearman(a: list[float], b: list[float]) -> float:
    """Spearman's rank correlation of two equally long samples (average ranks for ties)."""
    from scipy.stats import spearmanr

    return float(spearmanr(a, b).statistic)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--genome", default="genomes/quadruped.yaml")
    parser.add_argument("--seeds", default="0-31")
    parser.add_argument("--variants", default=",".join(VARIANTS),
                        help=f"comma-separated, of: {', '.join(VARIANTS)}")
    parser.add_argument("--behave-seed", type=int, default=0)
    parser.add_argument("--cache", type=Path, default=Path("out/xsim/bodies"))
    parser.add_argument("--out", type=Path, default=Path("out/xsim/causes"))
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--grow-only", action="store_true")
    args = parser.parse_args(argv)
    try:
        seeds = seed_list(args.seeds)
    except ValueError as exc:
        parser.error(str(exc))
    names = args.variants.split(",")
    unknown = [n for n in names if n not in VARIANTS]
    if unknown or args.jobs < 1:
        parser.error(f"unknown variants {unknown}" if unknown else "--jobs: at least 1")
    if "pybullet" not in names:
        names.insert(0, "pybullet")
    args.cache.mkdir(parents=True, exist_ok=True)
    args.out.mkdir(parents=True, exist_ok=True)
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(args.jobs) as pool:
        paths = list(pool.map(grow, [args.genome] * len(seeds), seeds,
                              [args.cache] * len(seeds)))
        if args.grow_only:
            return 0
        results: dict[str, list[dict[str, Any]]] = {}
        for name in names:
            file = args.out / f"{name}.json"
            if file.exists():
                rows = json.loads(file.read_text())["rows"]
                if [r["seed"] for r in rows] == seeds:
                    results[name] = rows
                    continue
            rows = []
            for row in pool.map(run_one, paths, [VARIANTS[name]] * len(paths),
                                [args.behave_seed] * len(paths)):
                rows.append(row)
                print(name, json.dumps(row), file=sys.stderr, flush=True)
            file.write_text(json.dumps({"variant": name, "fields": VARIANTS[name],
                                        "rows": rows}, indent=1))
            results[name] = rows
    table = summary(results)
    (args.out / "causes.json").write_text(json.dumps(table, indent=1))
    print(f"seeds {args.seeds}, behave seed {args.behave_seed}\n")
    print("| variant | stands | walks | median distance m | vs PyBullet: agree on standing, "
          "walking, ρ | vs soft MuJoCo: the same | vs PyBullet at its behave seed: the same |")
    print("|---|---:|---:|---:|---|---|---|")
    for t in table:
        vs = ["{stand}, {walk}, {rho:.2f}".format(**t[r]) if r in t else "" for r in
              ("pybullet", "mujoco_soft", "pybullet_same_seed")]
        print(f"| {t['variant']} | {t['stand']} | {t['walk']} | "
              f"{t['median_distance_m']:.2f} | {' | '.join(vs)} |")
    return 0


def summary(results: dict[str, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Per variant: counts, agreement with the pybullet rows (and with the mujoco_soft
    rows, when there, and with PyBullet at the same behave seed), ρ of distances."""
    twins = {VARIANTS[n].get(BEHAVE_SEED, 0): n for n in VARIANTS
             if "backend" not in VARIANTS[n] and n in results}
    out = []
    for name, rows in results.items():
        entry = {"variant": name, "fields": VARIANTS[name], "seeds": len(rows),
                 "stand": sum(r["stands"] for r in rows),
                 "walk": sum(r["walks"] for r in rows),
                 "median_distance_m": statistics.median(r["distance_m"] for r in rows),
                 "median_wall_s": statistics.median(r["wall_s"] for r in rows)}
        for ref in ("pybullet", "mujoco_soft"):
            if ref in results:
                entry[ref] = agreement(rows, results[ref])
        twin = twins.get(VARIANTS[name].get(BEHAVE_SEED, 0))
        if twin in results:
            entry["pybullet_same_seed"] = agreement(rows, results[twin])
        out.append(entry)
    return out


def agreement(rows: list[dict[str, Any]], ref: list[dict[str, Any]]) -> dict[str, Any]:
    """On how many bodies ``rows`` and ``ref`` agree on standing and on walking, and the
    Spearman ρ of their distances."""
    return {"stand": sum(a["stands"] == b["stands"] for a, b in zip(rows, ref, strict=True)),
            "walk": sum(a["walks"] == b["walks"] for a, b in zip(rows, ref, strict=True)),
            "rho": spearman([r["distance_m"] for r in rows], [r["distance_m"] for r in ref])}


if __name__ == "__main__":
    sys.exit(main())
