"""Evolutionary search (issue 7): genes, body-plan mutations, a seeded CMA-ES run on a
LocalCluster, resume by replay, best genomes as valid genome files."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from morphogen.errors import UsageError
from morphogen.genome import load_genome
from morphogen.search.bodyplan import BodyPlan
from morphogen.search.genes import find_genes, parse_param
from morphogen.search.paths import get_path, plain

ROOT = Path(__file__).resolve().parents[1]
QUADRUPED = ROOT / "genomes" / "quadruped.yaml"
SECONDS = 0.3


@pytest.fixture(scope="module")
def quadruped_data():
    return yaml.safe_load(QUADRUPED.read_text())


@pytest.fixture(scope="module")
def small_genome(tmp_path_factory) -> Path:
    """The quadruped file with a 3-hop body (~30 cells), its anchors kept."""
    text = QUADRUPED.read_text().replace("gradients: {g_max: 6}", "gradients: {g_max: 3}")
    assert "g_max: 3" in text
    path = tmp_path_factory.mktemp("genome") / "small.yaml"
    path.write_text(text)
    return path


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# --- genes ----------------------------------------------------------------------

def test_default_genes_are_the_gait_and_the_stiffnesses(quadruped_data):
    genes = find_genes(quadruped_data)
    names = [g.name for g in genes]
    # the gait's period and amplitude (the file's), its duty (a default the file leaves
    # out), the phase of each of the 4 groups it writes, and the 4 tissue stiffnesses
    # (defaults too)
    assert names[:3] == ["controller.gait.period", "controller.gait.amplitude",
                         "controller.gait.duty"]
    assert len(genes) == 3 + 4 + 4
    period = genes[0]
    assert period.paths == ("controller.gait.period",)
    base = quadruped_data["controller"]["gait"]["period"]   # the shipped gait's
    assert (period.base, period.lo, period.hi) == (base, base / 2, 2 * base)
    duty = genes[2]
    assert (duty.base, duty.lo, duty.hi) == (0.2, 0.1, 1.0)   # the default, to its bound
    phase = next(g for g in genes if g.name.endswith("[WSF.B].phase"))
    assert (phase.base, phase.lo, phase.hi) == (0.5, 0.0, 0.99)
    assert "physics.muscle_stiffness" in names
    assert math.isclose(genes[0].value(genes[0].coordinate()), base)


def test_param_patterns_and_ranges(quadruped_data):
    genes = find_genes(quadruped_data, [parse_param("development.modules.body.sa.p=0.01:0.2"),
                                        parse_param("physics.cell_mass")])
    assert [(g.name, g.lo, g.hi) for g in genes] == [
        ("development.modules.body.sa.p", 0.01, 0.2), ("physics.cell_mass", 0.015, 0.045)]
    for bad, what in [("x=1:0", "LO < HI"), ("x=a:b", "LO < HI"), ("=1:2", "PATTERN")]:
        with pytest.raises(UsageError, match=what):
            parse_param(bad)
    with pytest.raises(UsageError, match="matches no float of the genome"):
        find_genes(quadruped_data,
                   [parse_param("development.modules.body.behaviours.gradients.g_max")])


# --- body-plan mutations --------------------------------------------------------

def test_every_body_plan_operator_gives_a_valid_genome(quadruped_data):
    base = plain(quadruped_data)
    plan = BodyPlan.of(base)
    assert plan.triggers == (("WSF", "short_limb"), ("WSB", "long_limb"),
                             ("ESF", "long_limb"), ("ESB", "short_limb"))
    assert dict(plan.g_max) == {"body": 6, "short_limb": 12, "long_limb": 12}
    assert set(plan.applicable()) == {"move", "add", "remove", "swap", "limb_size",
                                      "body_size"}
    rng = np.random.default_rng(3)
    seen: dict[str, BodyPlan] = {}
    for _ in range(200):
        new, op = plan.mutate(rng)
        seen.setdefault(op, new)
    assert set(seen) == set(plan.applicable())
    for op, new in seen.items():
        data = plain(base)
        new.apply(data)
        load_genome(data)   # valid
        triggers = get_path(data, "development.modules.body.behaviours.grn.triggers")
        if op == "add":
            assert len(triggers) == 5
        if op == "remove":
            assert len(triggers) == 3
        if op == "move":
            (old, region), = new.renames
            assert old not in triggers and region in triggers
            assert sum(a != b for a, b in zip(old, region, strict=True)) == 1
            groups = get_path(data, "controller.gait.groups")
            legs = {name.rpartition(".")[0] for name in groups}
            assert region in legs and old not in legs, "the moved leg keeps its gait"
        if op in ("limb_size", "body_size"):
            changed = [m for (m, g), (_, g0) in zip(new.g_max, plan.g_max, strict=True)
                       if g != g0]
            assert len(changed) == 1 and (changed[0] == "body") == (op == "body_size")
    a = [plan.mutate(np.random.default_rng(7))[0] for _ in range(2)]
    assert a[0] == a[1], "mutation is a function of the generator"


# --- the search -----------------------------------------------------------------

def test_evolve_runs_seeded_saves_valid_best_genomes_and_resumes_by_replay(
        small_genome, client, tmp_path):
    from morphogen.search.evolve import run_evolve

    kwargs = dict(task="walk", budget=12, population=4, seconds=SECONDS,
                  structure_rate=0.5, seed=5, client=client, progress=False)
    out = tmp_path / "run"
    outcome = run_evolve(small_genome, out=out, **kwargs)
    assert outcome.generations == 3 and outcome.evaluations == outcome.evaluated == 12
    assert math.isfinite(outcome.per_minute) and outcome.per_minute > 0
    rows = _rows(out / "results.csv")
    assert [int(r["key"]) for r in rows] == list(range(12))
    assert {r["generation"] for r in rows} == {"0", "1", "2"}
    assert any(r["operator"] for r in rows), "some candidates got a mutated body plan"
    assert len({r["genome"] for r in rows}) == 12, "every candidate is a different genome"
    ok = [float(r["fitness"]) for r in rows if r["status"] == "ok"]
    assert ok and outcome.best_score == max(ok)
    best = load_genome(out / "best.yaml")      # a valid genome file
    assert best.modules["body"].behaviours.gradients.g_max >= 3
    assert (out / "best_2.yaml").exists() and (out / "evolve.png").exists()
    assert str(outcome.best_score) in (out / "best.yaml").read_text().splitlines()[0]
    # mean.yaml: CMA-ES's mean after the last generation, in the genes' ranges and not
    # one of the evaluated candidates
    load_genome(out / "mean.yaml")
    mean = yaml.safe_load((out / "mean.yaml").read_text())
    genes = find_genes(yaml.safe_load(small_genome.read_text()), ())
    point = [get_path(mean, g.name) for g in genes]
    assert all(g.lo <= v <= g.hi for g, v in zip(genes, point, strict=True))
    assert all(point != [float(r[g.name]) for g in genes] for r in rows)
    assert "generation 2 (12 evaluations)" in (out / "mean.yaml").read_text()
    history = _rows(out / "generations.csv")
    assert [float(h["best_so_far"]) for h in history] == sorted(
        float(h["best_so_far"]) for h in history)

    # the same seed gives the same search: kill it after 5 rows (a partial sixth line
    # too), resume, and the table is the uninterrupted one, with 7 evaluations redone
    again = tmp_path / "resumed"
    again.mkdir()
    (again / "evolve.json").write_bytes((out / "evolve.json").read_bytes())
    lines = (out / "results.csv").read_text().splitlines(keepends=True)
    (again / "results.csv").write_text("".join(lines[:6]) + lines[6][:20])
    resumed = run_evolve(small_genome, out=again, resume=True, **kwargs)
    assert resumed.evaluated == 7
    assert (again / "results.csv").read_bytes() == (out / "results.csv").read_bytes()
    assert (again / "best.yaml").read_bytes() == (out / "best.yaml").read_bytes()
    assert (again / "mean.yaml").read_bytes() == (out / "mean.yaml").read_bytes()

    assert math.isnan(run_evolve(small_genome, out=again, resume=True,
                                 **kwargs).per_minute)  # nothing left to evaluate

    with pytest.raises(UsageError, match="different run"):
        run_evolve(small_genome, out=again, resume=True, **{**kwargs, "seed": 6})


def test_cli_evolve_bad_input_exits_2(small_genome, tmp_path, capsys):
    from morphogen.cli import main

    cases = [(["--param", "physics.nothing_here"], "matches no float"),
             (["--param", "physics.cell_mass=2:1"], "LO < HI"),
             (["--structure-rate", "1.5"], "--structure-rate must be in [0, 1]"),
             (["--task", "fly"], "not a task"),
             (["--budget", "1"], "at least two candidates")]
    for extra, message in cases:
        args = ["evolve", str(small_genome), "--out", str(tmp_path / "x"), "--seconds", "0.2"]
        if "--budget" not in extra:
            args += ["--budget", "4"]
        assert main([*args, *extra]) == 2, extra
        assert message in capsys.readouterr().err, extra


def test_a_candidates_score_is_the_mean_lower_quartile_or_worst_of_its_seeds():
    from morphogen.cli import build_parser
    from morphogen.search.evolve import SCORES, reduce_repeats

    fitness = [4.0, 1.0, 3.0, 2.0, 10.0]
    assert reduce_repeats(fitness, "mean") == 4.0
    assert reduce_repeats(fitness, "q25") == 2.0
    assert reduce_repeats(fitness, "min") == 1.0
    evolve = next(a for a in build_parser()._subparsers._group_actions[0].choices.values()
                  if a.prog.endswith("evolve"))
    assert tuple(next(a.choices for a in evolve._actions if a.dest == "score")) == SCORES
    with pytest.raises(SystemExit) as exit_:
        evolve.parse_args(["g.yaml", "--out", "x", "--budget", "4", "--score", "median"])
    assert exit_.value.code == 2


def test_a_failed_repeat_fails_its_candidate_or_counts_as_the_generations_worst():
    from morphogen.cli import build_parser
    from morphogen.search.evolve import FAILED_REPEATS, fill_failed, run_evolve

    nan = math.nan
    generation = [[2.0, nan, 4.0], [1.5, 3.0, 5.0], [nan, nan, nan]]
    failed = fill_failed(generation, "fail")
    assert math.isnan(failed[0][1]) and failed[1] == [1.5, 3.0, 5.0]
    worst = fill_failed(generation, "worst")
    assert worst[0] == [2.0, 1.5, 4.0] and worst[1] == [1.5, 3.0, 5.0]
    assert all(map(math.isnan, worst[2])), "a candidate with no success has failed"
    assert generation[0][1] != generation[0][1], "the input is not changed"
    assert all(map(math.isnan, fill_failed([[nan], [nan]], "worst")[0]))
    evolve = next(a for a in build_parser()._subparsers._group_actions[0].choices.values()
                  if a.prog.endswith("evolve"))
    assert tuple(next(a.choices for a in evolve._actions
                      if a.dest == "failed_repeat")) == FAILED_REPEATS
    with pytest.raises(UsageError, match="--failed-repeat 'skip'"):
        run_evolve("unread.yaml", out="unwritten", failed_repeat="skip")


def test_a_worker_grows_a_seed_once_while_only_gaits_and_physics_vary():
    """Development never reads the gaits, the physics or the expectations: a process
    keeps its born embryos, and an evaluation that differs from a kept one only there
    gets that embryo with its own schedules, the row it would get when grown."""
    from morphogen.search import evaluation as ev

    data = yaml.safe_load(QUADRUPED.read_text().replace("gradients: {g_max: 6}",
                                                        "gradients: {g_max: 5}"))
    body = data["development"]["modules"]["body"]
    assert body["behaviours"]["gradients"]["g_max"] == 5  # legged, 249 cells
    gait = ("controller.gait.period", 0.3)
    stiff = ("physics.muscle_stiffness", 15000.0)

    def spec(*overrides):
        return ev.EvalSpec(key="k", genome=data, overrides=overrides, seed=1, scene="floor",
                           fitness="distance", seconds=0.6)

    ev._BORN.clear()
    grown = ev.evaluate_spec(spec(gait, stiff))
    ev._BORN.clear()
    base = ev.evaluate_spec(spec())
    reborn = ev.evaluate_spec(spec(gait, stiff))
    assert len(ev._BORN) == 1  # the second evaluation grew nothing
    timed = {"develop_s", "behave_s", "worker"}
    assert grown["status"] == "ok"
    assert {k: v for k, v in reborn.items() if k not in timed} == \
        {k: v for k, v in grown.items() if k not in timed}
    assert reborn["distance"] != base["distance"]  # its own gait and physics did behave
    ev.evaluate_spec(spec(("development.modules.body.behaviours.gradients.g_max", 4)))
    assert len(ev._BORN) == 2  # a development gene: grown anew
    ev._BORN.clear()
