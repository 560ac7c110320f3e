"""Nothing silent: explosions, lost links, disconnected embryos and exploding bodies are errors."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import morphogen
from morphogen import Behaviour, hookimpl
from morphogen.cli import main
from morphogen.neighbors import LinkGraph
from morphogen.testing import small_genome

SA = {"d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15, "p": 0.05, "delta": 0.5, "k": 1.0,
      "gamma": 1.0}


def _blob(**sa) -> dict:
    return {"dimensions": 3, "development": {
        "limits": {"max_steps": 3000, "max_cells": 600, "settle_speed": 1e-3},
        "modules": {"body": {"sa": {**SA, **sa}}}}}


def test_the_stiff_euler_blob_exits_2_naming_the_step_and_a_dt(tmp_path, capsys):
    path = tmp_path / "stiff.yaml"
    path.write_text(yaml.safe_dump(_blob(k=1e4)))
    code = main(["run", str(path), "--seed", "0", "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert "step " in err and "explosion" in err and "try dt" in err
    assert (tmp_path / "out" / "last_good.npz").exists()


def test_a_cell_moving_farther_than_r_e_in_one_step_is_an_explosion():
    with pytest.raises(morphogen.SimulationError, match=r"moved .* in one mechanics step") as e:
        morphogen.develop(_blob(k=1e4), seed=1)
    assert e.value.cells and e.value.suggested_dt < 0.1
    assert e.value.last_good is not None


class _LinkThief:
    """Returns a graph without links at step 3 (a plugin that loses the tissue)."""

    @hookimpl
    def declare_behaviour(self) -> Behaviour:
        return Behaviour(name="link_thief", scope="genome")

    @hookimpl
    def update_links(self, ctx) -> LinkGraph | None:
        if ctx.step != 3:
            return None
        return LinkGraph(links=np.empty((0, 2), np.int64), n_cells=ctx.n_cells,
                         reference=ctx.positions.copy(), built_step=ctx.step)


def test_a_rebuild_that_loses_most_links_stops_the_run():
    genome = small_genome(n_cells=60)
    genome["development"].setdefault("limits", {})["max_steps"] = 10
    with pytest.raises(morphogen.SimulationError, match="lost 100% of its links") as e:
        morphogen.develop(genome, seed=0, plugins=[_LinkThief()])
    assert e.value.step == 3 and len(e.value.cells) == 10


def _apart(expect: bool) -> dict:
    genome = _blob()
    genome["development"]["start"] = {"positions": [[0, 0, 0], [5, 0, 0]]}
    genome["development"]["modules"]["body"]["sa"]["p"] = 0.0
    genome["development"].setdefault("limits", {})["expect_disconnected"] = expect
    return genome


def test_an_embryo_without_links_stops_as_disconnected_not_settled():
    embryo = morphogen.develop(_apart(False), seed=0)
    assert embryo.stop_reason == "disconnected"
    settling = small_genome(n_cells=30)
    settling["development"]["limits"] = {"max_steps": 400, "max_cells": 30, "settle_speed": 1e-3}
    assert morphogen.develop(settling).stop_reason == "settled"


@pytest.mark.parametrize("expect, code", [(False, 2), (True, 0)])
def test_the_cli_fails_a_disconnected_run_unless_the_genome_expects_it(tmp_path, capsys,
                                                                        expect, code):
    path = tmp_path / "apart.yaml"
    path.write_text(yaml.safe_dump(_apart(expect)))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == code
    assert (out / "summary.json").exists(), "outputs are written either way"
    if not expect:
        assert "disconnected" in capsys.readouterr().err


def test_an_exploding_body_is_flagged_with_its_fastest_cells():
    pytest.importorskip("pybullet")
    from morphogen.physics.testing import materials, quadruped

    settings = materials(explosion_speed=1e-3)
    m = morphogen.behave(quadruped(), "floor", seconds=0.5, settings=settings).metrics
    assert m["nan_or_explosion"] and m["sim_seconds"] < 0.5
    assert len(m["exploded_cells"]) == 10
    assert np.isfinite(m["com_final_height"])
    # refined twice (2 -> 4 -> 8 substeps), and still an explosion: that is the result
    assert [r["substeps"] for r in m["refined"]] == [2, 4] and m["substeps"] == 8


# --- genomes are data: no paths out of the run's folder, no alias bombs ------------------

RECORDER_LEAVES = r"development\.behaviours\.recorder\.path.*leaves"


def _recording(path: str) -> dict:
    genome = small_genome(n_cells=10)
    genome["development"]["behaviours"] = {"recorder": {"path": path}}
    return genome


@pytest.mark.parametrize("path", ["../x.rrd", "/tmp/x.rrd", "a/../../x.rrd"])
def test_a_genome_naming_an_output_outside_its_run_is_refused(path, monkeypatch):
    from morphogen.genome import load_genome

    with pytest.raises(morphogen.GenomeError, match=RECORDER_LEAVES):
        load_genome(_recording(path))
    monkeypatch.setenv("MORPHOGEN_ALLOW_OUTSIDE_PATHS", "1")  # no permission from outside
    with pytest.raises(morphogen.GenomeError, match=RECORDER_LEAVES):
        load_genome(_recording(path))
    load_genome(_recording(path), allow_outside_paths=True)


def test_the_cli_refuses_an_outside_path_and_writes_an_inside_one_under_out(tmp_path, capsys):
    pytest.importorskip("rerun")
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_recording("../escape.rrd")))
    assert main(["run", str(bad), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "development.behaviours.recorder.path" in capsys.readouterr().err
    assert not (tmp_path / "escape.rrd").exists()
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump(_recording("rec/run.rrd")))
    assert main(["run", str(good), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    assert (tmp_path / "o" / "rec" / "run.rrd").exists()
    assert main(["run", str(bad), "--out", str(tmp_path / "o"), "--quiet",
                 "--allow-outside-paths"]) == 0  # permitted by the flag, for this run only
    assert (tmp_path / "escape.rrd").exists()


class _TooMuchWork(BaseException):
    """Raised by :func:`_python_calls` past its budget (no ``except Exception`` stops it)."""


def _python_calls(call, budget: int) -> int:
    """How many Python functions ``call()`` calls (nested calls included); a call
    past ``budget`` raises :class:`_TooMuchWork` at once."""
    import sys

    calls = 0

    def count(frame, event, arg):
        nonlocal calls
        if event == "call":
            calls += 1
            if calls > budget:
                raise _TooMuchWork(f"over {budget:,} Python calls")

    sys.setprofile(count)
    try:
        call()
    finally:
        sys.setprofile(None)
    return calls


def test_a_billion_laughs_genome_is_refused_without_walking_its_expansion(tmp_path):
    """Nine levels of nine aliases stand for 9^9 (387 million) values. The file is
    refused after a number of Python calls that does not grow with that expansion
    (about 2.4e5, most of them parsing its ten lines): a million is the budget,
    where a walk of the expansion would make one or more per value."""
    from morphogen.genome import load_genome

    lines = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for prev, name in zip("abcdefgh", "bcdefghi", strict=True):
        lines.append(f"{name}: &{name} [{', '.join([f'*{prev}'] * 9)}]")
    lines += ["dimensions: 3", "modules: {body: {sa: {d: 1.4, r_c: 0.6, r_e: 1.0, "
              "r_0: 1.15, p: 0.05, delta: 0.5}}}"]
    path = tmp_path / "lol.yaml"
    path.write_text("\n".join(lines) + "\n")

    def refuse() -> None:
        with pytest.raises(morphogen.GenomeError, match="aliases"):
            load_genome(path)

    assert _python_calls(refuse, budget=1_000_000) > 0


class _NaNForce:
    @hookimpl
    def declare_behaviour(self) -> Behaviour:
        return Behaviour(name="nan_force", scope="genome")

    @hookimpl
    def cell_forces(self, ctx) -> np.ndarray:
        f = np.zeros_like(ctx.positions)
        if ctx.step == 4:
            f[7] = np.nan
        return f


def test_a_plugin_returning_nan_forces_is_blamed_by_name_and_step():
    with pytest.raises(morphogen.PluginError, match=r"'nan_force': cell_forces at step 4 "
                       r"returned non-finite forces for 1 cells \(first: \[7\]\)"):
        morphogen.develop(small_genome(n_cells=20), seed=0, plugins=[_NaNForce()])


# --- plugins that misbehave are blamed by name, stage and step, the state kept ------------

class _Misbehaving:
    """A plugin that misbehaves at step 3 in one of several ways."""

    def __init__(self, how: str) -> None:
        self.how = how

    @hookimpl
    def declare_behaviour(self) -> Behaviour:
        return Behaviour(name="misbehaving", scope="genome")

    @hookimpl
    def compute_signals(self, ctx) -> None:
        if ctx.step != 3:
            return
        if self.how == "raise":
            raise ZeroDivisionError("1/0 in my model")
        if self.how == "slow":
            import time

            time.sleep(5.0)

    @hookimpl
    def cell_forces(self, ctx) -> np.ndarray | None:
        if ctx.step == 3 and self.how == "shape":
            return np.zeros((ctx.n_cells + 1, ctx.dim))
        return None


@pytest.mark.parametrize("how, message", [
    ("raise", r"'misbehaving' raised ZeroDivisionError in compute_signals at step 3"),
    ("slow", r"'misbehaving' (still ran|took [\d.]+ s) in compute_signals at step 3"),
    ("shape", r"'misbehaving': cell_forces at step 3 returned shape"),
])
def test_a_misbehaving_plugin_is_blamed_by_name_and_step(how, message):
    genome = small_genome(n_cells=20)
    genome["development"].setdefault("limits", {})["max_steps"] = 6
    genome["development"].setdefault("limits", {})["plugin_time_limit"] = 0.5
    with pytest.raises(morphogen.PluginError, match=message) as e:
        morphogen.develop(genome, seed=0, plugins=[_Misbehaving(how)])
    if how != "shape":
        assert e.value.step == 3 and e.value.plugin == "misbehaving"
        assert e.value.last_good["positions"].shape == (20, 3)


def test_the_cli_saves_the_last_good_state_when_a_plugin_raises(tmp_path, capsys, monkeypatch):
    import morphogen.scheduler as scheduler

    genome = small_genome(n_cells=20)
    genome["development"].setdefault("limits", {})["max_steps"] = 6
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(genome))
    real = scheduler.Simulation.__init__

    def with_plugin(self, *args, **kwargs):
        real(self, *args, **{**kwargs, "plugins": [_Misbehaving("raise")]})

    monkeypatch.setattr(scheduler.Simulation, "__init__", with_plugin)
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "ZeroDivisionError" in err and "last_good.npz" in err
    with np.load(tmp_path / "o" / "last_good.npz") as saved:
        assert int(saved["step"]) == 3 and saved["positions"].shape == (20, 3)


@pytest.mark.parametrize("compiled", [False, True])
def test_all_finite_is_the_entrywise_test(compiled, monkeypatch):
    from morphogen import kernels
    from morphogen.scheduler import all_finite

    if compiled and not kernels.available():
        pytest.skip("numba is not installed")
    monkeypatch.setattr(kernels, "loaded", lambda: compiled)
    big = np.zeros((5000, 3))
    for a in ([], [1.0, 2.0], [1.0, np.nan], [np.inf, 1.0], [-np.inf], [np.inf, -np.inf],
              [1e308, 1e308, -1e308], [np.nan, 1e308, 1e308], [-0.0, 5e-324]):
        x = np.array(a, dtype=np.float64)
        assert all_finite(x) == bool(np.isfinite(x).all()), a
    for where, value in ((0, np.nan), (7777, np.inf), (14999, -np.inf), (3, 1e308)):
        x = big.copy()
        x.reshape(-1)[where] = value
        assert all_finite(x) == bool(np.isfinite(x).all()), (where, value)
        assert all_finite(x[::2]) == bool(np.isfinite(x[::2]).all())  # a strided view
