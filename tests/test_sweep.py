"""Sweeps (issue 7): paths and --vary, one evaluation, tasks as plugins, the reduced
Fig. 6 sweep on a LocalCluster, kill -9 + --resume, a worker killed mid-sweep.

Evaluations use a small variant of the quadruped (body g_max 2-3: a few dozen
cells, no limbs yet at these sizes) and 0.5 s of physics, so each takes
well under a second; the machinery is what is tested, not the walk.
"""

from __future__ import annotations

import csv
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

import morphogen
from morphogen.errors import GenomeError, UsageError
from morphogen.search.paths import apply_overrides, get_path, parse_vary, plain, split_path
from morphogen.search.tasks import SearchRegistry

ROOT = Path(__file__).resolve().parents[1]
QUADRUPED = ROOT / "genomes" / "quadruped.yaml"
BODY = "development.modules.body.behaviours.gradients.g_max"
LIMBS = ("development.modules.short_limb.behaviours.gradients.g_max+"
         "development.modules.long_limb.behaviours.gradients.g_max")
VARY = [f"{BODY}=2,3", f"{LIMBS}=3/4,4/5"]
SECONDS = 0.5
REPEATS = 2
TOTAL = 2 * 2 * REPEATS   # evaluations of the reduced sweep


@pytest.fixture(scope="module")
def small_genome(tmp_path_factory) -> Path:
    data = plain(yaml.safe_load(QUADRUPED.read_text()))
    data["development"]["modules"]["body"]["behaviours"]["gradients"]["g_max"] = 3
    path = tmp_path_factory.mktemp("genome") / "small.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def reference(small_genome, client, tmp_path_factory):
    """The reduced Fig. 6 sweep, uninterrupted: 2 body x 2 limb sizes x 2 seeds."""
    from morphogen.search.sweep import run_sweep

    out = tmp_path_factory.mktemp("reference")
    outcome = run_sweep(small_genome, [parse_vary(v) for v in VARY], out=out, repeats=REPEATS,
                        task="walk", seconds=SECONDS, client=client, progress=False)
    return out, outcome


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# --- paths and --vary --------------------------------------------------------

def test_dotted_paths_reach_mapping_keys_and_list_items():
    data = yaml.safe_load(QUADRUPED.read_text())
    assert split_path("a.b[0].c") == ("a", "b", 0, "c") == split_path("a.b.0.c")
    assert get_path(data, BODY) == 6
    seg = "development.modules.body.behaviours.grn.segmentation.0.threshold"
    assert get_path(data, seg) == 2.5
    changed = apply_overrides(data, [(seg, 3.5), (BODY, 8)])
    assert get_path(changed, seg) == 3.5 and get_path(changed, BODY) == 8
    assert get_path(data, seg) == 2.5, "the file's data is not changed"
    with pytest.raises(GenomeError, match="modules has no key 'bdy'"):
        get_path(data, "development.modules.bdy.sa.p")
    with pytest.raises(GenomeError, match="list of 6 items"):
        apply_overrides(
            data, [("development.modules.body.behaviours.grn.segmentation.9.threshold", 1)])


def test_overrides_do_not_leak_through_yaml_anchors():
    """The two limbs share their body block by a YAML anchor; setting one limb's
    bone must not change the other's."""
    data = yaml.safe_load(QUADRUPED.read_text())
    path = "body.short_limb.bone.0.min"
    other = "body.long_limb.bone.0.min"
    first = get_path(data, other)
    assert get_path(data, path) == first and first != 2
    changed = apply_overrides(data, [(path, 2)])
    assert get_path(changed, path) == 2
    assert get_path(changed, other) == first


def test_vary_syntax_single_tied_and_per_path_values():
    v = parse_vary(f"{BODY}=4,5,6")
    assert v.paths == (BODY,) and v.values == ((4,), (5,), (6,)) and v.label == "body.g_max"
    tied = parse_vary(f"{LIMBS}=10/14,12")
    assert tied.values == ((10, 14), (12, 12))
    assert tied.overrides(0) == [(tied.paths[0], 10), (tied.paths[1], 14)]
    assert tied.label == "short_limb.g_max+long_limb.g_max"
    assert parse_vary("physics.cell_mass=0.03,1e-2").values == ((0.03,), (0.01,))
    for bad, what in [(BODY, "expected PATH=V1"), (f"{BODY}=4,,5", "empty value"),
                      (f"{BODY}=4,4", "given twice"), (f"{LIMBS}=1/2/3", "3 parts for 2")]:
        with pytest.raises(UsageError, match=what):
            parse_vary(bad)


# --- tasks and fitness are plugins --------------------------------------------

def test_builtin_tasks_and_scene_names_resolve():
    reg = SearchRegistry()
    assert {"walk", "stairs", "kick"} <= set(reg.tasks)
    assert {"straightness", "distance", "forward", "climb", "climb_max", "steps_reached",
            "ball_displacement"} <= set(reg.fitness)
    label, scene, fit = reg.resolve("stairs")
    assert (label, fit) == ("stairs", "straightness") and scene["stairs"]["count"] == 3
    assert scene["stairs"]["relative_to"] == "front"
    assert reg.resolve("floor")[0] == "walk" and reg.resolve("ball")[2] == "ball_displacement"
    assert reg.resolve("walk", "straightness")[2] == "straightness"
    with pytest.raises(UsageError, match="not a task"):
        reg.resolve("swim")
    with pytest.raises(UsageError, match="not a fitness function"):
        reg.resolve("walk", "speed")


def test_every_search_hook_is_documented_and_implemented():
    from morphogen.search import hookspecs

    builtin = (ROOT / "plugins" / "tasks.py").read_text()
    for name in hookspecs.ALL_HOOKS:
        doc = getattr(hookspecs, name).__doc__ or ""
        assert "When:" in doc and "Returns:" in doc, name
        assert f"def {name}(" in builtin, name


def test_a_plugin_adds_its_own_task_and_fitness(tmp_path):
    from morphogen.search.tasks import Fitness, Task

    class Mine:
        @morphogen.hookimpl
        def search_tasks(self):
            return [Task("far_floor", {"name": "slippery", "floor": {"friction": 0.3}},
                         "height")]

        @morphogen.hookimpl
        def search_fitness(self):
            return [Fitness("height", lambda m, r: m["com_final_height"], "final COM height")]

    reg = SearchRegistry(extra=(Mine(),))
    label, scene, fit = reg.resolve("far_floor")
    assert label == "far_floor"
    assert fit == "height" and scene["floor"]["friction"] == 0.3
    scene_file = tmp_path / "ice.yaml"
    scene_file.write_text("floor: {friction: 0.1}\n")
    assert reg.resolve(str(scene_file))[1]["floor"]["friction"] == 0.1

    class Clash:
        @morphogen.hookimpl
        def search_tasks(self):
            return [Task("walk", "floor", "distance")]

    with pytest.raises(morphogen.PluginError, match="two search plugins declare the task"):
        SearchRegistry(extra=(Clash(),))


def _dist(folder: Path, name: str, entry_points: str) -> None:
    """A distribution ``name`` 1.0 in ``folder`` declaring ``entry_points``."""
    info = folder / f"{name.replace('-', '_')}-1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(entry_points)


def test_installed_tasks_and_behaviours_load_through_one_loader_naming_a_broken_one(
        tmp_path, monkeypatch, request):
    from morphogen.registry import PluginRegistry, load_entry_points

    request.addfinalizer(lambda: sys.modules.pop("ice_tasks", None))

    good = tmp_path / "good"
    good.mkdir()
    (good / "ice_tasks.py").write_text(
        "import morphogen\nfrom morphogen.search.tasks import Task\n\n"
        "@morphogen.hookimpl\ndef search_tasks():\n"
        "    return [Task('ice', {'floor': {'friction': 0.05}}, 'distance')]\n")
    _dist(good, "ice-tasks", "[morphogen.search]\nice = ice_tasks\n")
    monkeypatch.syspath_prepend(str(good))
    assert [o for _, o in load_entry_points("morphogen.search")] == [
        "entry point ice (ice-tasks)"]
    assert "ice" in SearchRegistry().tasks
    broken = tmp_path / "broken"
    _dist(broken, "broken-plugins", "[morphogen.search]\nwrong = no_such_module_here\n"
          "[morphogen.plugins]\nwrong = no_such_module_here\n")
    monkeypatch.syspath_prepend(str(broken))
    message = r"entry point 'wrong' \(no_such_module_here\) failed to load"
    with pytest.raises(morphogen.PluginError, match=message):
        SearchRegistry()
    with pytest.raises(morphogen.PluginError, match=message):
        PluginRegistry()


# --- one evaluation, without Dask ---------------------------------------------

def test_evaluate_without_dask_is_deterministic_and_scores_the_task(small_genome):
    from morphogen.search import evaluate

    a = evaluate(small_genome, task="stairs", seconds=SECONDS, seed=1,
                 overrides=[(BODY, 2)], fitness="straightness")
    b = evaluate(small_genome, task="stairs", seconds=SECONDS, seed=1,
                 overrides=[(BODY, 2)], fitness="straightness")
    assert a["status"] == "ok", a["error"]
    # the straightness fitness is 0 for a body that did not move (0.5 s is short)
    assert a["fitness"] == (a["straightness"] if a["moved"] else 0.0)
    assert 0 < a["straightness"] <= 1
    assert a["steps_reached"] in (0, 1, 2, 3), "behave passes the stairs to summarize"
    assert a["n_cells"] > 1 and a["task"] == "stairs"
    same = ("fitness", "distance", "path_length", "com_final_height", "climb_max", "moved",
            "steps_reached", "n_cells")
    assert [a[k] for k in same] == [b[k] for k in same]
    c = evaluate(small_genome, task="walk", seconds=SECONDS, seed=1, overrides=[(BODY, 2)])
    assert c["fitness"] == c["distance"] and c["fitness_name"] == "distance"


def test_a_bad_value_is_a_recorded_failure_not_a_crash(small_genome):
    from morphogen.search import evaluate

    row = evaluate(small_genome, task="walk", seconds=SECONDS, overrides=[(BODY, -1)])
    assert row["status"] == "failed" and math.isnan(row["fitness"])
    assert BODY in row["error"] and "greater than or equal to 1" in row["error"]
    assert str(small_genome) in row["error"]


# --- the reduced Fig. 6 sweep on a LocalCluster -------------------------------

def test_reduced_fig6_sweep_on_a_local_cluster(reference):
    out, outcome = reference
    rows = _rows(out / "results.csv")
    assert len(rows) == 2 * 2 * REPEATS
    assert [int(r["key"]) for r in rows] == list(range(TOTAL)), "sorted, each evaluation once"
    assert {r["status"] for r in rows} <= {"ok", "unstable", "failed"}
    ok = [r for r in rows if r["status"] == "ok"]
    assert len(ok) >= 2 * TOTAL // 3, [r["error"] for r in rows if r["status"] != "ok"]
    first = rows[REPEATS + 1]   # point (0, 1), repeat 1
    assert (first[BODY], first["development.modules.short_limb.behaviours.gradients.g_max"],
            first["development.modules.long_limb.behaviours.gradients.g_max"], first["seed"]) == \
        ("2", "4", "5", "1")
    assert len(outcome.summary) == 4
    p = outcome.summary[0]
    mine = [float(r["fitness"]) for r in rows[:REPEATS] if r["status"] == "ok"]
    assert p["n_ok"] == len(mine) and math.isclose(p["mean"], sum(mine) / len(mine))
    summary = _rows(out / "summary.csv")
    assert len(summary) == 4 and summary[0]["body.g_max"] == "2"
    for name in ("heatmap.png", "lines.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    timings = _rows(out / "timings.csv")
    assert len(timings) == TOTAL and len({t["worker"] for t in timings}) == 2, \
        "both workers of the cluster evaluated"


def test_kill_9_midway_then_resume_equals_an_uninterrupted_run(reference, small_genome,
                                                               client, tmp_path):
    from morphogen.search.sweep import run_sweep

    ref_out, _ = reference
    out = tmp_path / "killed"
    cmd = [str(Path(sys.executable).parent / "morphogen"), "sweep", str(small_genome),
           "--vary", VARY[0], "--vary", VARY[1], "--repeats", str(REPEATS), "--task", "walk",
           "--seconds", str(SECONDS), "--out", str(out), "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    results = out / "results.csv"
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if results.exists() and len(results.read_bytes().splitlines()) > 3:
                break
            time.sleep(0.02)
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
        os.killpg(proc.pid, signal.SIGKILL)   # the sweep and its worker processes
    finally:
        proc.wait(timeout=30)
    partial = _rows(results)
    assert 2 <= len(partial) < TOTAL, "killed midway"
    outcome = run_sweep(small_genome, [parse_vary(v) for v in VARY], out=out,
                        repeats=REPEATS, task="walk", seconds=SECONDS, client=client,
                        progress=False, resume=True, plots=False)
    assert outcome.evaluated == TOTAL - len(partial), "finished evaluations are not redone"
    final = _rows(results)
    assert [int(r["key"]) for r in final] == list(range(TOTAL))
    assert results.read_bytes() == (ref_out / "results.csv").read_bytes()
    # a folder holding another sweep is refused, and so is one without --resume
    with pytest.raises(UsageError, match="different run"):
        run_sweep(small_genome, [parse_vary(v) for v in VARY], out=out, repeats=REPEATS + 1,
                  task="walk", seconds=SECONDS, client=client, progress=False, resume=True)
    with pytest.raises(UsageError, match="add --resume"):
        run_sweep(small_genome, [parse_vary(v) for v in VARY], out=out, repeats=REPEATS,
                  task="walk", seconds=SECONDS, client=client, progress=False)


def test_a_partial_last_line_from_a_kill_is_dropped_on_resume(tmp_path):
    from morphogen.search.table import ResultsTable

    t = ResultsTable(tmp_path, ["key", "status", "fitness"])
    t.open(resume=False)
    t.append({"key": "0", "status": "ok", "fitness": 0.1 + 0.2})
    with open(t.path, "a") as f:
        f.write("1,ok,0.12")   # killed mid-write: no newline
    again = ResultsTable(tmp_path, ["key", "status", "fitness"])
    again.open(resume=True)
    assert list(again.rows) == ["0"] and float(again.rows["0"]["fitness"]) == 0.1 + 0.2
    assert t.path.read_text().endswith("0.30000000000000004\n")


def test_killing_one_dask_worker_mid_sweep_still_completes_it(reference, small_genome,
                                                              client, tmp_path):
    from morphogen.search.sweep import run_sweep

    ref_out, _ = reference
    out = tmp_path / "worker_killed"
    pids = client.run(os.getpid)
    victim = sorted(pids.values())[0]
    killed: list[int] = []

    def kill_when_midway() -> None:
        deadline = time.monotonic() + 60
        results = out / "results.csv"
        while time.monotonic() < deadline:
            if results.exists() and len(results.read_bytes().splitlines()) > 3:
                busy = {a for a, tasks in client.processing().items() if tasks}
                addr = next(a for a, p in pids.items() if p == victim)
                if addr in busy:
                    os.kill(victim, signal.SIGKILL)
                    killed.append(victim)
                    return
            time.sleep(0.01)

    killer = threading.Thread(target=kill_when_midway, daemon=True)
    killer.start()
    outcome = run_sweep(small_genome, [parse_vary(v) for v in VARY], out=out,
                        repeats=REPEATS, task="walk", seconds=SECONDS, client=client,
                        progress=False, plots=False)
    killer.join(timeout=5)
    assert killed == [victim], "a worker was killed while it was evaluating"
    assert outcome.evaluated == TOTAL
    assert (out / "results.csv").read_bytes() == (ref_out / "results.csv").read_bytes()
    client.wait_for_workers(2, timeout=60)   # the nanny restarted it
    assert victim not in client.run(os.getpid).values()


# --- the command line ---------------------------------------------------------

def test_cli_sweep_on_an_existing_cluster_and_bad_input(small_genome, client, tmp_path,
                                                        capsys, monkeypatch):
    from morphogen.cli import main
    from morphogen.search import runner

    monkeypatch.setattr(runner, "CONNECT_TIMEOUT", "1s")
    out = tmp_path / "cli"
    address = client.scheduler.address   # an existing cluster, as --scheduler tcp://HOST:PORT
    assert address.startswith("tcp://127.0.0.1:")
    assert main(["sweep", str(small_genome), "--vary", f"{BODY}=2", "--repeats", "2",
                 "--task", "floor", "--seconds", "0.3", "--out", str(out), "--scheduler",
                 address, "--quiet", "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "body.g_max=2" in text and "(2/2 ok)" in text
    assert len(_rows(out / "results.csv")) == 2
    cases = [
        (["--vary", f"{BODY[:-5]}gmax=2"], "did you mean 'g_max'"),
        (["--vary", "development.modules.bdy.sa.p=0.1"], "modules has no key 'bdy'"),
        (["--vary", f"{BODY}=2", "--task", "swim"], "not a task"),
        (["--vary", f"{BODY}=2", "--fitness", "speed"], "not a fitness function"),
        (["--vary", f"{BODY}=2", "--scheduler", "nowhere"], "tcp://HOST:PORT"),
        (["--vary", f"{BODY}=2", "--scheduler", "tcp://127.0.0.1:9"], "cannot connect"),
        ([], "at least one --vary"),
    ]
    for extra, message in cases:
        try:
            code = main(["sweep", str(small_genome), "--out", str(tmp_path / "bad"), *extra])
        except SystemExit as exc:   # argparse's own errors
            code = exc.code
        assert code == 2, extra
        assert message in capsys.readouterr().err, extra
    assert main(["sweep", str(small_genome), "--vary", f"{BODY}=2", "--repeats", "2",
                 "--out", str(out)]) == 2
    assert "add --resume" in capsys.readouterr().err


def test_upright_distance_counts_a_walk_in_full_and_a_fall_less():
    from morphogen.search.tasks import SearchRegistry

    upright = SearchRegistry().fitness["upright_distance"].function
    walk = {"distance": 0.9, "com_start": [0.0, 0.0, 0.5], "com_min_height": 0.4}
    fall = {**walk, "com_min_height": 0.175}   # half of 70% of its start height
    assert upright(walk, None) == pytest.approx(0.9)
    assert upright(fall, None) == pytest.approx(0.45)
    assert upright({**walk, "com_min_height": -0.1}, None) == 0.0
