"""morphogen against a Mesa 3 model of the same self-assembly rules, per cell-step.

Both run a 3D swarm by the same rules, two ways: a tissue of N cells (a
jittered cubic lattice) for 20 steps, dividing (up to 1.1 N), and a swarm
grown from one cell to N. Each step,
neighbour links are the Delaunay triangulation of the cells with links longer
than d cut; every linked pair closer than r_0 pulls or pushes with
F = −k (r − r_e) along the link; cells move overdamped (x += dt F / γ); a
linked pair closer than r_c is pushed apart to r_c; each cell divides with
probability p, its daughter δ away along a random direction. Parameters are
``genomes/blob.yaml``'s (the Mesa model omits nothing morphogen does, and
does no more: no energy guard, no skin, a rebuild every step).

The Mesa model is written in Mesa's own idiom (Mesa 3's n-dimensional
``ContinuousSpace``, one ``ContinuousSpaceAgent`` per cell, simultaneous
activation with ``agents.shuffle_do("step")`` then ``agents.do("advance")``,
randomness from ``model.rng``); the model builds the Delaunay links once per
step with scipy (Mesa has no neighbour graph of its own). The cost is the
wall time of the steps divided by the cell-steps done (Σ cells over steps),
and a profile says where Mesa's time goes. With ``--scaling`` it also runs
morphogen's tissue at each size in ``--scaling-sizes`` for its cost per
cell-step against N.

Writes DIR/bench_peers.json and DIR/bench_peers.png; prints the tables.

    .venv/bin/pip install mesa==3.3.1   # not a morphogen dependency
    .venv/bin/python tools/bench_peers.py --sizes 1000 10000 --scaling --out out/bench
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

SA = {"d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15, "p": 0.05, "delta": 0.5, "k": 1.0,
      "gamma": 1.0}
DT = 0.1


def mesa_model_class():
    """The Mesa model (imported lazily: mesa is not a morphogen dependency)."""
    import mesa
    from mesa.experimental.continuous_space import ContinuousSpace, ContinuousSpaceAgent

    from morphogen.delaunay import qhull_edges

    class Cell(ContinuousSpaceAgent):
        """One cell: sums its links' spring forces, then moves and maybe divides."""

        def __init__(self, model: TissueModel, position: np.ndarray) -> None:
            super().__init__(model.space, model)
            self.position = position
            self.neighbours: list[Cell] = []
            self.step_to = position

        def step(self) -> None:
            force = np.zeros(3)
            for other in self.neighbours:
                v = other.position - self.position
                r = float(np.sqrt(v @ v))
                if r <= SA["r_0"]:
                    force += SA["k"] * (r - SA["r_e"]) / r * v
            self.step_to = self.position + DT * force / SA["gamma"]

        def advance(self) -> None:
            self.position = self.step_to
            model = self.model
            if len(model.agents) < model.n_max and model.rng.random() < SA["p"]:
                u = model.rng.normal(size=3)
                u *= 0.5 * SA["delta"] / np.sqrt(u @ u)
                centre = self.position.copy()
                self.position = centre - u
                Cell(model, centre + u)

    class TissueModel(mesa.Model):
        """A swarm that grows from one cell to ``n_max`` cells."""

        def __init__(self, n_max: int, start: np.ndarray, seed: int = 0) -> None:
            super().__init__(seed=seed)
            self.n_max = n_max
            half = 10.0 * n_max ** (1 / 3) + 10.0
            self.space = ContinuousSpace([[-half, half]] * 3, torus=False, random=self.random,
                                         n_agents=n_max)
            for x in start:
                Cell(self, np.array(x, dtype=float))

        def link(self) -> None:
            cells = list(self.agents)
            for c in cells:
                c.neighbours = []
            if len(cells) < 2:
                return
            x = np.array([c.position for c in cells])
            edges = qhull_edges(x) if len(cells) > 4 else np.array(
                [(i, j) for i in range(len(cells)) for j in range(i + 1, len(cells))])
            for i, j in edges:
                a, b = cells[i], cells[j]
                v = b.position - a.position
                if float(np.sqrt(v @ v)) <= SA["d"]:
                    a.neighbours.append(b)
                    b.neighbours.append(a)

        def core(self) -> None:
            for a in self.agents:
                for b in a.neighbours:
                    v = b.position - a.position
                    r = float(np.sqrt(v @ v))
                    if 0 < r < SA["r_c"]:
                        push = 0.5 * (SA["r_c"] - r) / r * v
                        a.position = a.position - push
                        b.position = b.position + push

        def step(self) -> None:
            self.link()
            self.agents.shuffle_do("step")
            self.agents.do("advance")
            self.link()
            self.core()

    return TissueModel


def tissue(n: int, seed: int = 0) -> np.ndarray:
    """(n, 3) cells of a jittered cubic lattice at spacing r_e: a tissue of n cells."""
    side = int(np.ceil(n ** (1 / 3)))
    grid = np.stack(np.meshgrid(*[np.arange(side, dtype=float)] * 3), -1).reshape(-1, 3)[:n]
    return grid + np.random.default_rng(seed).normal(0.0, 0.05, grid.shape)


def start_of(mode: str, n: int) -> tuple[np.ndarray, int, int]:
    """Initial cells, the cell cap and the step limit of a run in ``mode``.

    grow: one cell grown to n; tissue: n cells for TISSUE_STEPS steps,
    dividing until there are 1.1 n.
    """
    if mode == "grow":
        return np.zeros((1, 3)), n, 10**9
    return tissue(n), int(1.1 * n), TISSUE_STEPS


TISSUE_STEPS = 20


def time_mesa(n: int, mode: str, seed: int = 0, profile: bool = False) -> dict:
    start, cap, limit = start_of(mode, n)
    model = mesa_model_class()(cap, start, seed=seed)
    cell_steps, steps = 0, 0
    profiler = cProfile.Profile() if profile else None
    t0 = time.perf_counter()
    if profiler:
        profiler.enable()
    while (len(model.agents) < cap) if mode == "grow" else (steps < limit):
        cell_steps += len(model.agents)
        model.step()
        steps += 1
    if profiler:
        profiler.disable()
    wall = time.perf_counter() - t0
    out = {"cells": len(model.agents), "steps": steps, "cell_steps": cell_steps, "wall_s": wall,
           "us_per_cell_step": 1e6 * wall / cell_steps}
    if profiler:
        stats = pstats.Stats(profiler)
        total = sum(v[2] for v in stats.stats.values())  # type: ignore[attr-defined]
        top = sorted(stats.stats.items(), key=lambda kv: -kv[1][2])[:8]  # type: ignore
        out["profile_top_tottime"] = [
            {"function": f"{Path(k[0]).name}:{k[2]}", "share": v[2] / total} for k, v in top]
    return out


def time_morphogen(n: int, mode: str = "grow", seed: int = 0) -> dict:
    from morphogen.scheduler import Simulation

    start, cap, limit = start_of(mode, n)
    genome = {"schema_version": 2, "dimensions": 3, "development": {
        "limits": {"max_steps": 10**9, "max_cells": cap, "settle_speed": None},
        "start": {"positions": start.tolist()},
        "numerics": {"method": "euler", "dt": DT, "skin": 0.2},
        "modules": {"body": {"sa": SA, "division": {"kind": "random"}}}}}
    sim = Simulation(genome, seed=seed)
    sim.start()
    cell_steps, steps = 0, 0
    t0 = time.perf_counter()
    while (sim.state.n < cap) if mode == "grow" else (steps < limit):
        cell_steps += sim.state.n
        sim.step_once()
        steps += 1
    wall = time.perf_counter() - t0
    return {"cells": sim.state.n, "steps": steps, "cell_steps": cell_steps, "wall_s": wall,
            "us_per_cell_step": 1e6 * wall / cell_steps,
            "stages_s": {k: round(v, 3) for k, v in sim.timings.items()}}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000])
    parser.add_argument("--scaling", action="store_true")
    parser.add_argument("--scaling-sizes", type=int, nargs="+",
                        default=[1000, 3000, 10_000, 30_000, 100_000])
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    args = parser.parse_args(argv)
    if any(n < 10 for n in args.sizes + args.scaling_sizes):
        parser.error("sizes must be ≥ 10")
    try:
        import mesa
    except ImportError:
        parser.error("needs mesa: .venv/bin/pip install mesa==3.3.1")
    rows = []
    for mode in ("tissue", "grow"):
        for n in args.sizes:
            ours = time_morphogen(n, mode)
            peer = time_mesa(n, mode, profile=True)
            rows.append({"mode": mode, "cells": n, "morphogen": ours, "mesa": peer,
                         "ratio": peer["us_per_cell_step"] / ours["us_per_cell_step"]})
            print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    scaling = [time_morphogen(n, "tissue") for n in args.scaling_sizes] if args.scaling else []
    args.out.mkdir(parents=True, exist_ok=True)
    result = {"mesa": mesa.__version__, "rows": rows, "scaling": scaling}
    (args.out / "bench_peers.json").write_text(json.dumps(result, indent=2))
    print(f"| run | cells | morphogen µs/cell-step | Mesa {mesa.__version__} µs/cell-step | "
          "morphogen × faster |")
    print("|---|---:|---:|---:|---:|")
    for r in rows:
        what = (f"tissue of N cells, {TISSUE_STEPS} steps" if r["mode"] == "tissue"
                else "grown from one cell to N")
        print(f"| {what} | {r['cells']:,} | {r['morphogen']['us_per_cell_step']:.2f} | "
              f"{r['mesa']['us_per_cell_step']:.1f} | {r['ratio']:.0f}× |")
    for r in rows:
        where = ", ".join(f"{p['function']} {p['share']:.0%}"
                          for p in r["mesa"]["profile_top_tottime"][:5])
        print(f"\nMesa, {r['mode']} {r['cells']:,} cells, own time by function: {where}")
    if scaling:
        print("\n| cells (tissue) | steps | cell-steps | wall s | µs per cell-step |")
        print("|---:|---:|---:|---:|---:|")
        for s in scaling:
            print(f"| {s['cells']:,} | {s['steps']} | {s['cell_steps']:,} | {s['wall_s']:.1f} | "
                  f"{s['us_per_cell_step']:.2f} |")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return 0
    fig, ax = plt.subplots(figsize=(5.5, 4))
    tissue_rows = [r for r in rows if r["mode"] == "tissue"]
    ax.loglog([r["cells"] for r in tissue_rows],
              [r["mesa"]["us_per_cell_step"] for r in tissue_rows],
              "s-", label=f"Mesa {mesa.__version__} (one agent per cell)")
    ax.loglog([r["cells"] for r in tissue_rows],
              [r["morphogen"]["us_per_cell_step"] for r in tissue_rows], "o-", label="morphogen")
    if scaling:
        ax.loglog([s["cells"] for s in scaling], [s["us_per_cell_step"] for s in scaling],
                  "o--", color="C1", alpha=0.6, label="morphogen, 10^3 to 10^5")
    ax.set_xlabel("cells")
    ax.set_ylabel("µs per cell-step")
    ax.set_title(f"A dividing tissue, same rules ({TISSUE_STEPS} steps)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out / "bench_peers.png", dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main())
