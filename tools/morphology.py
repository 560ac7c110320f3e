"""What do the bodies that walk share, and those that do not? One row per seed.

For each development seed: grows the genome, compiles its body, lets it stand
2 s with relaxed muscles and walk 10 s (the verdicts and runs of
``tools/walk_seeds.py``), and measures the body:

- from the compiled body (development units, the upright frame: +x ahead,
  +z up): its legs (:func:`morphogen.physics.legs.find_legs`), each leg's
  cells, bone, joint and hoof cells, its length (from its hip, the mean of
  its cells linked to the root module, to its farthest cell), the muscle
  cells of its muscle groups (and how many of them lie in the leg itself),
  its muscle's attachments to the leg's skeleton (muscle links to its bone
  or joint cells) and its joint links to the root;
- from the body at rest (metres, the end of the 2 s stand): the hips'
  heights, the centre of mass against the support polygon of the hooves on
  the floor (signed distance to its nearest edge: > 0 inside), the legs and
  root cells that touch the floor, the legs' lean from the vertical.

Writes DIR/morphology.json (the rows and the summary) and prints a markdown
table of the main features, then for every feature the walkers' median, the
non-walkers' median, the probability that a walker's value exceeds a
non-walker's (0.5: no separation) and the Spearman rank correlation with the
walk's distance. ``--seeds``, ``--split``, ``--set``, ``--behave-seed`` and
``--jobs`` as in ``tools/walk_seeds.py``::

    .venv/bin/python tools/morphology.py --split train+validate --jobs 2 --out out/morphology
    .venv/bin/python tools/morphology.py --seeds 0-3
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from walk_seeds import seed_parser, seed_rows, seeds_and_genome, stand_and_walk

from morphogen.physics.body import BONE, HOOF, JOINT, MUSCLE, PhysicalBody
from morphogen.physics.legs import Legs, find_legs

#: A cell touches the floor when its lowest point is within this fraction of its
#: radius of the floor.
CONTACT_FRACTION = 0.25


def spread(values: list[float]) -> dict[str, float]:
    """Max/min ratio (inf when the least is 0) and coefficient of variation of values."""
    v = np.asarray(values, float)
    if not len(v):
        return {"ratio": float("nan"), "cv": float("nan")}
    lo = float(v.min())
    return {"ratio": float(v.max() / lo) if lo > 0 else float("inf"),
            "cv": float(v.std() / v.mean()) if v.mean() > 0 else float("nan")}


def hips(body: PhysicalBody, legs: Legs) -> np.ndarray:
    """(L, 3) each leg's hip: the mean position of its cells linked to a root-module
    cell (of all its cells when none is), development units."""
    a, b = body.links[:, 0], body.links[:, 1]
    out = np.zeros((legs.count, 3))
    for leg in range(legs.count):
        mine = legs.cell_leg == leg
        at_root = np.concatenate([a[mine[a] & (body.module[b] == 0)],
                                  b[mine[b] & (body.module[a] == 0)]])
        cells = np.unique(at_root) if len(at_root) else np.flatnonzero(mine)
        out[leg] = body.positions[cells].mean(axis=0)
    return out


def leg_features(body: PhysicalBody, legs: Legs | None = None) -> dict[str, Any]:
    """Per-leg counts and lengths of a compiled body (lists: one value per leg, legs
    in :func:`find_legs` order; lengths in development units).

    Returns:
        legs, cells, leg_cells, root_cells; per leg: leg_length (hip to the farthest
        cell of the leg), leg_cells, bone, joint, hoof, muscle (cells of the leg's
        muscle groups), muscle_in_leg (of those, in the leg's own cells),
        attachments (muscle links to the leg's bone or joint cells), joint_links
        (the leg's skeletal links to the root's), fb_gap (:func:`fb_gap`), fore
        (its hip ahead of the body's centre); group_muscle: the cells of every
        muscle group with a leg.
    """
    legs = find_legs(body) if legs is None else legs
    hip = hips(body, legs)
    kind = body.link_kind()
    a, b = body.links[:, 0], body.links[:, 1]
    skeletal = (body.tissue == BONE) | (body.tissue == JOINT)
    per: dict[str, list[float]] = {k: [] for k in (
        "leg_length", "leg_cells", "bone", "joint", "hoof", "muscle", "muscle_in_leg",
        "attachments", "joint_links", "fb_gap")}
    fore: list[bool] = []
    for leg in range(legs.count):
        mine = legs.cell_leg == leg
        groups = np.flatnonzero(legs.group_leg == leg)
        muscle = np.isin(body.muscle_group, groups) & (body.muscle_group >= 0)
        bone_here = mine & skeletal
        per["leg_length"].append(float(np.linalg.norm(body.positions[mine] - hip[leg],
                                                      axis=1).max()) if mine.any() else 0.0)
        per["leg_cells"].append(int(mine.sum()))
        for name, code in (("bone", BONE), ("joint", JOINT), ("hoof", HOOF)):
            per[name].append(int((mine & (body.tissue == code)).sum()))
        per["muscle"].append(int(muscle.sum()))
        per["muscle_in_leg"].append(int((muscle & mine).sum()))
        per["attachments"].append(int(((kind == MUSCLE) & ((muscle[a] & bone_here[b])
                                                           | (muscle[b] & bone_here[a]))).sum()))
        per["joint_links"].append(int(((kind == JOINT) & (mine[a] | mine[b])).sum()))
        per["fb_gap"].append(fb_gap(body, groups))
        fore.append(bool(hip[leg, 0] > body.positions[:, 0].mean()))
    group_muscle = [int((body.muscle_group == g).sum())
                    for g in range(len(body.schedules)) if legs.group_leg[g] >= 0]
    return {"legs": legs.count, "cells": body.n, "leg_cells_total": int((legs.cell_leg >= 0).sum()),
            "root_cells": int((body.module == 0).sum()), **per, "fore": fore,
            "group_muscle": group_muscle}


def fb_gap(body: PhysicalBody, groups: np.ndarray) -> float:
    """How far ahead (+x, development units) the mean cell of a leg's front muscle
    groups (names ending ``.F``) lies of its back groups' (``.B``): > 0 when the
    swing and the power stroke pull the ways their names say; NaN without both."""
    names = body.group_names
    x = {side: [body.positions[body.muscle_group == g, 0].mean() for g in groups
                if len(names) > g and names[g].endswith(f".{side}")] for side in "FB"}
    if not x["F"] or not x["B"]:
        return float("nan")
    return float(np.mean(x["F"]) - np.mean(x["B"]))


def signed_margin(point: np.ndarray, polygon: np.ndarray) -> float:
    """Signed distance from the (2,) ``point`` to the convex hull of the (K, 2)
    ``polygon`` points: to its nearest edge, > 0 inside, < 0 outside (to the nearest
    point or segment when they are fewer than 3 or collinear; -inf when K = 0)."""
    pts = np.unique(np.asarray(polygon, float).reshape(-1, 2), axis=0)
    if not len(pts):
        return float("-inf")
    ring = pts
    if len(pts) >= 3:
        from scipy.spatial import ConvexHull, QhullError

        try:
            ring = pts[ConvexHull(pts).vertices]   # counter-clockwise
        except QhullError:
            ring = pts[np.lexsort((pts[:, 1], pts[:, 0]))][[0, -1]]
    if len(ring) == 1:
        return -float(np.linalg.norm(point - ring[0]))
    starts, ends = ring, np.roll(ring, -1, axis=0)
    if len(ring) == 2:
        starts, ends = ring[:1], ring[1:]
    edge = ends - starts
    t = np.clip(np.einsum("ij,ij->i", point - starts, edge) / np.einsum("ij,ij->i", edge, edge),
                0.0, 1.0)
    distance = float(np.linalg.norm(starts + t[:, None] * edge - point, axis=1).min())
    if len(ring) < 3:
        return -distance
    cross = edge[:, 0] * (point[1] - starts[:, 1]) - edge[:, 1] * (point[0] - starts[:, 0])
    return distance if np.all(cross >= 0) else -distance


def rest_features(body: PhysicalBody, legs: Legs, x: np.ndarray, radii: np.ndarray,
                  ) -> dict[str, Any]:
    """The body at rest: ``x`` (N, 3) cell centres, m (z up, floor at 0; NaN for a cell
    not simulated); ``radii`` (N,) their collision radii, m.

    Returns:
        com_height (m), com_margin (signed distance of the COM's floor projection to
        the nearest edge of the hull of the hooves touching the floor, m),
        com_margin_feet (the same for every leg cell touching it), support_area (m²,
        the hooves' hull), legs_down (legs with a cell on the floor), hooves_down,
        root_down (root-module cells on the floor); per leg: hip_height (m), lean_deg
        (hip to the leg's lowest cell, from straight down).
    """
    from morphogen.physics.metrics import hull_area

    ok = np.isfinite(x).all(axis=1)
    com = x[ok].mean(axis=0)
    down = ok & (np.where(ok, x[:, 2], np.inf) - radii <= CONTACT_FRACTION * radii)
    hooves = down & (body.tissue == HOOF) & (legs.cell_leg >= 0)
    feet = down & (legs.cell_leg >= 0)
    hip_height, lean = [], []
    a, b = body.links[:, 0], body.links[:, 1]
    for leg in range(legs.count):
        mine = ok & (legs.cell_leg == leg)
        at_root = np.concatenate([a[mine[a] & (body.module[b] == 0)],
                                  b[mine[b] & (body.module[a] == 0)]])
        top = np.unique(at_root) if len(at_root) else np.flatnonzero(mine)
        hip = x[top].mean(axis=0)
        foot = x[np.flatnonzero(mine)[np.argmin(x[mine, 2])]]
        hip_height.append(float(hip[2]))
        reach = foot - hip
        lean.append(float(np.degrees(np.arccos(np.clip(-reach[2] / max(np.linalg.norm(reach),
                                                                           1e-12), -1, 1)))))
    return {"com_height": float(com[2]),
            "com_margin": signed_margin(com[:2], x[hooves, :2]),
            "com_margin_feet": signed_margin(com[:2], x[feet, :2]),
            "support_area": hull_area(x[hooves, :2]),
            "legs_down": len(np.unique(legs.cell_leg[feet])),
            "hooves_down": int(hooves.sum()),
            "root_down": int((down & (body.module == 0)).sum()),
            "hip_height": hip_height, "lean_deg": lean}


def features(body: PhysicalBody, x_rest: np.ndarray, radii: np.ndarray,
             cell_size: float) -> dict[str, Any]:
    """Every measure of one body: :func:`leg_features`, :func:`rest_features` and the
    scalars the summary compares (spreads, least and mean per-leg values; lengths
    in m through ``cell_size``, m per development unit)."""
    legs = find_legs(body)
    leg = leg_features(body, legs)
    rest = rest_features(body, legs, x_rest, radii)
    lengths = np.asarray(leg["leg_length"]) * cell_size
    fore = np.asarray(leg["fore"], bool)
    hip = np.asarray(rest["hip_height"])
    scalars: dict[str, float] = {
        "cells": leg["cells"], "root_cells": leg["root_cells"], "legs": leg["legs"],
        "leg_length_mean_m": float(lengths.mean()) if len(lengths) else 0.0,
        "leg_length_ratio": spread(list(lengths))["ratio"],
        "leg_length_cv": spread(list(lengths))["cv"],
        "fore_hind_length": (float(lengths[fore].mean() / lengths[~fore].mean())
                             if fore.any() and (~fore).any() else float("nan")),
        "leg_cells_min": min(leg["leg_cells"], default=0),
        "leg_cells_cv": spread(leg["leg_cells"])["cv"],
        "leg_bone_min": min(leg["bone"], default=0),
        "leg_joint_min": min(leg["joint"], default=0),
        "muscle_per_leg_min": min(leg["muscle"], default=0),
        "muscle_per_leg_cv": spread(leg["muscle"])["cv"],
        "muscle_in_leg_min": min(leg["muscle_in_leg"], default=0),
        "muscle_in_leg_cv": spread(leg["muscle_in_leg"])["cv"],
        "group_muscle_cv": spread(leg["group_muscle"])["cv"],
        "attachments_min": min(leg["attachments"], default=0),
        "joint_links_min": min(leg["joint_links"], default=0),
        "fb_gap_min": float(np.nanmin(leg["fb_gap"])) if np.isfinite(leg["fb_gap"]).any()
        else float("nan"),
        "unattached_legs": sum(n == 0 for n in leg["attachments"]),
        "hip_height_mean_m": float(hip.mean()) if len(hip) else 0.0,
        "hip_height_range_m": float(np.ptp(hip)) if len(hip) else 0.0,
        "hip_pitch_m": (float(hip[fore].mean() - hip[~fore].mean())
                        if fore.any() and (~fore).any() else float("nan")),
        "com_height_m": rest["com_height"],
        "com_over_leg": rest["com_height"] / float(lengths.mean()) if len(lengths) else 0.0,
        "com_margin_m": rest["com_margin"], "com_margin_feet_m": rest["com_margin_feet"],
        "support_area_m2": rest["support_area"], "legs_down": rest["legs_down"],
        "hooves_down": rest["hooves_down"], "root_down": rest["root_down"],
        "lean_mean_deg": float(np.mean(rest["lean_deg"])) if rest["lean_deg"] else 0.0,
        "lean_max_deg": max(rest["lean_deg"], default=0.0),
    }
    return {"scalars": scalars, "per_leg": {**{k: v for k, v in leg.items()
                                              if isinstance(v, list)},
                                           "hip_height": rest["hip_height"],
                                           "lean_deg": rest["lean_deg"]}}


def one_seed(genome: dict[str, Any], seed: int, behave_seed: int) -> dict[str, Any]:
    """Grow, compile, stand and walk one seed; its verdicts and its :func:`features`."""
    from morphogen import pipeline
    from morphogen.physics.compile import compile_body

    embryo = pipeline.develop(genome, seed=seed)
    body = compile_body(embryo)
    runs: dict[str, Any] = {}
    verdict = stand_and_walk(embryo, behave_seed, results=runs)   # its genome's gait
    physics = embryo.genome.physics
    radius = physics.cell_radius * physics.cell_size
    radii = np.where(body.tissue == HOOF, physics.horseshoe * radius, radius)
    found = features(body, runs["stand"].final_positions, radii, physics.cell_size)
    walk = runs["walk"]
    early = walk.times <= 1.0
    found["scalars"]["walk_com_drop_1s_m"] = float(walk.com[0, 2] - walk.com[early, 2].min())
    found["scalars"]["tilt_deg"] = float(runs["stand"].metrics["placement"]["tilt_deg"])
    return {"seed": seed, **verdict, **found}


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """For every scalar feature: walkers' and non-walkers' medians, the probability
    that a walker's value exceeds a non-walker's (ties half; the Mann-Whitney U over
    the pairs) and Spearman's rank correlation with the walk's distance (rho, p)."""
    from scipy.stats import spearmanr

    out = []
    distance = np.array([r["distance_m"] for r in rows])
    walks = np.array([r["walks"] for r in rows], bool)
    for name in rows[0]["scalars"] if rows else []:
        v = np.array([r["scalars"][name] for r in rows], float)
        good = np.isfinite(v)
        w, n = v[good & walks], v[good & ~walks]
        above = (float(((w[:, None] > n[None, :]) + 0.5 * (w[:, None] == n[None, :])).mean())
                 if len(w) and len(n) else float("nan"))
        rho, p = (spearmanr(v[good], distance[good]) if good.sum() > 2 and np.ptp(v[good]) > 0
                  else (float("nan"), float("nan")))
        out.append({"feature": name, "walkers": float(np.median(w)) if len(w) else None,
                    "non_walkers": float(np.median(n)) if len(n) else None,
                    "walker_above": above, "spearman": float(rho), "p": float(p)})
    return out


def main(argv: list[str] | None = None) -> int:
    parser = seed_parser(__doc__.splitlines()[0], "out/morphology")
    args = parser.parse_args(argv)
    seeds, genome = seeds_and_genome(parser, args)
    rows = []
    for row in seed_rows(one_seed, genome, seeds, args):
        rows.append(row)
        if sys.stderr.isatty():
            sys.stderr.write(f"\rseed {row['seed']}: {len(rows)}/{len(seeds)}")
            sys.stderr.flush()
    if sys.stderr.isatty():
        sys.stderr.write("\n")
    summary = summarize(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "morphology.json").write_text(json.dumps(
        {"genome": args.genome, "set": args.set, "behave_seed": args.behave_seed,
         "split": args.split, "summary": summary, "rows": rows}, indent=2))
    print("| seed | walks | distance m | legs | leg length m (max/min) | hip height m "
          "| COM margin m | legs down | root down | muscle per leg (min, cv) |")
    print("|---:|---|---:|---:|---|---:|---:|---:|---:|---|")
    for r in rows:
        s = r["scalars"]
        print(f"| {r['seed']} | {'yes' if r['walks'] else 'no'} | {r['distance_m']:.2f} | "
              f"{s['legs']} | {s['leg_length_mean_m']:.3f} ({s['leg_length_ratio']:.2f}) | "
              f"{s['hip_height_mean_m']:.3f} | {s['com_margin_m']:+.3f} | {s['legs_down']} | "
              f"{s['root_down']} | {s['muscle_per_leg_min']}, {s['muscle_per_leg_cv']:.2f} |")
    walkers = sum(r["walks"] for r in rows)
    print(f"\nwalk {walkers}/{len(rows)}, median distance "
          f"{statistics.median(r['distance_m'] for r in rows):.2f} m\n")
    print("| feature | walkers' median | non-walkers' median | P(walker above) "
          "| Spearman with distance (p) |")
    print("|---|---:|---:|---:|---:|")
    for f in summary:
        def cell(v: float | None) -> str:
            return "–" if v is None else f"{v:.3g}"
        print(f"| {f['feature']} | {cell(f['walkers'])} | {cell(f['non_walkers'])} | "
              f"{f['walker_above']:.2f} | {f['spearman']:+.2f} ({f['p']:.2g}) |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
