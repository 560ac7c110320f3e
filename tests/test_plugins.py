"""The plugin system: passing plugins, entry points, loud failures, skipped stages."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path
from typing import Literal

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict, Field

import morphogen
from morphogen import hookspecs
from morphogen.cli import main
from morphogen.genome import genome_schema
from morphogen.registry import PluginRegistry
from morphogen.scheduler import Simulation
from morphogen.testing import check_cell_forces, check_determinism, check_plugin, small_genome

ROOT = Path(__file__).resolve().parents[1]


class PushParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    strength: float = Field(default=0.05, description="Force along +x on every cell.")


class Push:
    """A constant force along +x on every cell."""

    @morphogen.hookimpl
    def declare_behaviour(self):
        return morphogen.Behaviour(name="push", params=PushParams, scope="genome",
                                   description="constant force along +x")

    @morphogen.hookimpl
    def cell_forces(self, ctx):
        f = np.zeros_like(ctx.positions)
        f[:, 0] = ctx.params.strength
        return f


def test_plugin_passed_to_develop_changes_the_result():
    genome = small_genome(3)
    plain = morphogen.develop(genome, seed=0, steps=20)
    pushed = morphogen.develop(genome, seed=0, steps=20, plugins=[Push()])
    shift = pushed.positions.mean(axis=0) - plain.positions.mean(axis=0)
    # overdamped drift: dx/dt = F / γ, so 20 steps of dt 0.1 move the centroid by 0.1
    assert shift[0] == pytest.approx(0.05 * 20 * 0.1, rel=1e-6)
    assert np.abs(shift[1:]).max() < 1e-9


def test_plugin_parameters_come_from_the_genome():
    genome = small_genome(3, plugins={"push": {"strength": 0.2}})
    pushed = morphogen.develop(genome, seed=0, steps=10, plugins=[Push()])
    plain = morphogen.develop(small_genome(3), seed=0, steps=10)
    shift = pushed.positions.mean(axis=0) - plain.positions.mean(axis=0)
    assert shift[0] == pytest.approx(0.2 * 10 * 0.1, rel=1e-6)


def test_plugin_parameters_are_validated_with_the_genome():
    genome = small_genome(3, plugins={"push": {"strenght": 0.2}})
    with pytest.raises(morphogen.GenomeError, match=r"development\.behaviours\.push\.strenght"):
        morphogen.develop(genome, plugins=[Push()])
    with pytest.raises(morphogen.GenomeError, match=r"development\.behaviours\.push"):
        morphogen.load_genome(genome)  # not installed: an unknown plugin


@pytest.fixture
def installed_plugin(tmp_path, monkeypatch):
    """A distribution on sys.path that registers a plugin by entry point."""
    (tmp_path / "tilt_plugin.py").write_text(textwrap.dedent('''
        import numpy as np
        from pydantic import BaseModel, ConfigDict, Field
        import morphogen

        class TiltParams(BaseModel):
            model_config = ConfigDict(extra="forbid")
            strength: float = Field(default=0.1, description="Force along +y.")

        @morphogen.hookimpl
        def declare_behaviour():
            return morphogen.Behaviour(name="tilt", params=TiltParams, scope="genome",
                                       description="constant force along +y")

        @morphogen.hookimpl
        def cell_forces(ctx):
            f = np.zeros_like(ctx.positions)
            f[:, 1] = ctx.params.strength
            return f
    '''))
    dist = tmp_path / "tilt_plugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: tilt-plugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[morphogen.plugins]\ntilt = tilt_plugin\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "tilt"
    sys.modules.pop("tilt_plugin", None)


def test_entry_point_plugin_is_found_and_changes_the_result(installed_plugin, capsys):
    plain = morphogen.develop(small_genome(3), seed=0, steps=10)
    genome = small_genome(3, plugins={"tilt": {"strength": 0.3}})
    tilted = morphogen.develop(genome, seed=0, steps=10)
    shift = tilted.positions.mean(axis=0) - plain.positions.mean(axis=0)
    assert shift[1] == pytest.approx(0.3 * 10 * 0.1, rel=1e-6)
    # installed but not named in the genome: not enabled
    quiet = morphogen.develop(small_genome(3), seed=0, steps=10)
    assert np.array_equal(quiet.positions, plain.positions)
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    assert "tilt  [entry point tilt (tilt-plugin)" in out
    assert "param strength = 0.1" in out


def test_a_typo_in_a_hook_name_fails_loudly():
    class Typo:
        @morphogen.hookimpl
        def cell_force(self, ctx):  # should be cell_forces
            return None

    with pytest.raises(morphogen.PluginError, match="cell_force"):
        morphogen.develop(small_genome(3), plugins=[Typo()], steps=1)


def test_a_bad_return_value_names_the_plugin():
    class Wrong:
        @morphogen.hookimpl
        def declare_behaviour(self):
            return morphogen.Behaviour(name="wrong", scope="genome")

        @morphogen.hookimpl
        def cell_forces(self, ctx):
            return np.zeros((ctx.n_cells, ctx.dim + 1))

    with pytest.raises(morphogen.PluginError, match=r"'wrong'.*cell_forces.*shape"):
        morphogen.develop(small_genome(3), plugins=[Wrong()], steps=1)


def test_two_plugins_with_one_name_are_refused():
    with pytest.raises(morphogen.PluginError, match="push"):
        morphogen.develop(small_genome(3), plugins=[Push(), Push()], steps=1)


class Counter:
    """Counts how often each stage hook is called."""

    def __init__(self):
        self.calls = {"compute_signals": 0, "on_step_end": 0}

    @morphogen.hookimpl
    def declare_behaviour(self):
        return morphogen.Behaviour(name="counter", scope="genome")

    @morphogen.hookimpl
    def compute_signals(self, ctx):
        self.calls["compute_signals"] += 1

    @morphogen.hookimpl
    def on_step_end(self, ctx):
        self.calls["on_step_end"] += 1


def test_stages_nobody_implements_are_not_called():
    sim = Simulation(small_genome(3), seed=0)
    for hook in ("compute_signals", "express_genes", "compute_fields", "on_step_end"):
        assert not sim.implemented(hook)
    embryo = sim.run(5)
    for stage in ("signals", "expression", "fields"):
        assert embryo.timings[stage] == 0.0
    counter = Counter()
    sim = Simulation(small_genome(3), seed=0, plugins=[counter])
    sim.run(7)
    assert counter.calls == {"compute_signals": 7, "on_step_end": 7}
    assert sim.timings["signals"] > 0.0


def test_conformance_checks_pass_for_builtins_and_catch_bad_plugins():
    from morphogen.plugins import adhesion

    check_plugin(adhesion)
    check_cell_forces(adhesion)
    check_cell_forces(Push())
    check_determinism(Push())

    class LooseParams(BaseModel):
        strength: float = 1.0

    class Loose:
        @morphogen.hookimpl
        def declare_behaviour(self):
            return morphogen.Behaviour(name="loose", params=LooseParams, scope="genome")

    with pytest.raises(AssertionError, match="extra='forbid'"):
        check_plugin(Loose())

    class Noisy:
        @morphogen.hookimpl
        def declare_behaviour(self):
            return morphogen.Behaviour(name="noisy", scope="genome")

        @morphogen.hookimpl
        def cell_forces(self, ctx):
            return np.random.default_rng().normal(size=ctx.positions.shape)

    with pytest.raises(AssertionError, match="differs"):
        check_cell_forces(Noisy())


def _readme_example() -> str:
    text = (ROOT / "README.md").read_text()
    start = text.index("<!-- example: own-behaviour -->")
    block = text[start:].split("```python", 1)[1].split("```", 1)[0]
    return block


def test_readme_write_your_own_behaviour_example_runs():
    namespace: dict = {"__name__": "readme_example"}
    exec(compile(_readme_example(), "README.md", "exec"), namespace)
    embryo = namespace["embryo"]
    baseline = namespace["baseline"]
    assert embryo.n_cells == baseline.n_cells
    assert embryo.positions[:, 2].mean() < baseline.positions[:, 2].mean() - 0.1


def test_every_hook_is_documented_and_exercised():
    tests = "\n".join(p.read_text() for p in (ROOT / "tests").glob("test_*.py"))
    plugins = "\n".join(p.read_text() for p in (ROOT / "plugins").glob("*.py"))
    for name in hookspecs.ALL_HOOKS:
        spec = getattr(hookspecs, name)
        doc = spec.__doc__ or ""
        assert "When:" in doc and "Returns:" in doc, f"hook {name}: docstring needs When/Returns"
        assert f"def {name}(" in tests + plugins, f"hook {name} is implemented nowhere in tests"
    staged = {h for _, hooks in hookspecs.STAGES for h in hooks}
    assert staged <= set(hookspecs.ALL_HOOKS)


class Lifecycle:
    """Records the order of the hooks around the step protocol."""

    def __init__(self, stop_at=3):
        self.log = []
        self.stop_at = stop_at
        self.finished = None

    @morphogen.hookimpl
    def declare_behaviour(self):
        return morphogen.Behaviour(name="lifecycle", scope="genome",
                                   columns=(morphogen.Column("age", np.int64, 0, "fill"),))

    @morphogen.hookimpl
    def on_start(self, ctx):
        self.log.append(("on_start", ctx.step, ctx.n_cells))

    @morphogen.hookimpl
    def express_genes(self, ctx):
        self.log.append(("express_genes", ctx.step))

    @morphogen.hookimpl
    def compute_fields(self, ctx):
        ctx.column("age")[:] += 1
        self.log.append(("compute_fields", ctx.step))

    @morphogen.hookimpl
    def potential_energy(self, ctx):
        return 0.0

    @morphogen.hookimpl
    def constrain_positions(self, ctx):
        self.log.append(("constrain_positions", ctx.step))
        return None

    @morphogen.hookimpl
    def should_stop(self, ctx):
        return "enough" if ctx.step + 1 >= self.stop_at else None

    @morphogen.hookimpl
    def on_finish(self, ctx, embryo):
        self.finished = embryo


def test_hooks_run_in_the_documented_order_and_can_stop_the_run():
    life = Lifecycle(stop_at=3)
    genome = small_genome(3, n_cells=8)
    genome["development"]["modules"]["tissue"]["sa"]["p"] = 0.5
    genome["development"].setdefault("limits", {})["max_cells"] = 100
    embryo = morphogen.develop(genome, seed=0, plugins=[life], steps=50)
    assert embryo.step == 3
    assert embryo.stop_reason == "lifecycle: enough"
    assert life.finished is embryo
    assert life.log[0] == ("on_start", 0, 8)
    assert life.log[1:4] == [("express_genes", 0), ("compute_fields", 0),
                             ("constrain_positions", 0)]
    age = embryo.columns["age"]
    assert embryo.n_cells > 8
    assert age[:8].tolist() == [3] * 8, "founders counted every step"
    assert age[8:].max() < 3, "daughters take the fill value (inherit='fill')"


class HelixDivision(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: Literal["helix"]
    axis: list[float] = Field(description="Every daughter is placed along this vector.")


class Helix:
    """A division kind of its own: the cells of a ``helix`` module all divide along one
    axis every step; the built-in division plugin leaves them alone."""

    def __init__(self):
        self.calls = 0

    @morphogen.hookimpl
    def declare_behaviour(self):
        return morphogen.Behaviour(name="helix", scope="genome")

    @morphogen.hookimpl
    def division_kinds(self):
        return [HelixDivision]

    @morphogen.hookimpl
    def plan_divisions(self, ctx):
        field = next(iter(ctx.genome.modules.values())).division
        if not isinstance(field, HelixDivision) or ctx.capacity_left == 0:
            return None
        self.calls += 1
        mothers = np.arange(min(ctx.n_cells, ctx.capacity_left))
        return morphogen.DivisionPlan(
            mothers=mothers, directions=np.tile(field.axis, (len(mothers), 1)),
            spacing=np.full(len(mothers), 0.5))


def helix_genome(division):
    genome = small_genome(3, n_cells=1)
    genome["development"]["modules"]["tissue"]["sa"]["p"] = 1.0
    genome["development"]["modules"]["tissue"]["division"] = division
    genome["development"]["limits"] = {"max_steps": 3, "max_cells": 8, "settle_speed": None}
    return genome


def test_a_plugin_contributes_a_division_kind_and_divides_its_cells():
    helix = Helix()
    embryo = morphogen.develop(helix_genome({"kind": "helix", "axis": [0, 0, 1]}), seed=0,
                               plugins=[helix])
    # only the helix plugin planned: 1 -> 2 -> 4 -> 8 cells, all on the z axis
    assert helix.calls == 3 and embryo.n_cells == 8
    assert np.ptp(embryo.positions[:, :2], axis=0).max() < 1e-9
    schema = genome_schema(PluginRegistry([Helix()]))
    assert "HelixDivision" in schema["$defs"]
    with pytest.raises(morphogen.GenomeError,
                       match=r"modules\.tissue\.division\.pitch: unknown key"):
        morphogen.load_genome(helix_genome({"kind": "helix", "axis": [0, 0, 1], "pitch": 2}),
                              plugins=[Helix()])
    with pytest.raises(morphogen.GenomeError, match=r"modules\.tissue\.division.*'helix'"):
        morphogen.load_genome(helix_genome({"kind": "helix", "axis": [0, 0, 1]}))


def test_a_division_kind_without_a_kind_name_is_refused():
    class Nameless(BaseModel):
        axis: list[float]

    class Bad(Helix):
        @morphogen.hookimpl
        def division_kinds(self):
            return [Nameless]

    with pytest.raises(morphogen.PluginError, match=r"division_kinds returned.*Nameless"):
        morphogen.load_genome(small_genome(3), plugins=[Bad()])


def test_a_plugin_installed_into_a_folder_already_on_the_path_is_found(tmp_path, monkeypatch):
    """The entry-point scan is kept per process, keyed on the path's folders and their
    times: a distribution added to a folder that was scanned before is seen."""
    from morphogen.registry import load_entry_points

    monkeypatch.syspath_prepend(str(tmp_path))
    before = [origin for _, origin in load_entry_points("morphogen.plugins")]
    assert not any("late-plugin" in origin for origin in before)
    (tmp_path / "late_plugin.py").write_text("import morphogen\n")
    dist = tmp_path / "late_plugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: late-plugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[morphogen.plugins]\nlate = late_plugin\n")
    try:
        after = [origin for _, origin in load_entry_points("morphogen.plugins")]
    finally:
        sys.modules.pop("late_plugin", None)
    assert "entry point late (late-plugin)" in after
    assert len(after) == len(before) + 1


def test_an_installed_plugin_is_declared_afresh_by_each_registry():
    """The built-ins' hooks are checked once per process, but their declarations are read
    by every registry: a declaration may depend on what is installed."""
    from morphogen import registry

    calls = []

    class Counting:
        __name__ = "counting"

        @morphogen.hookimpl
        def declare_behaviour(self):
            calls.append(1)
            return morphogen.Behaviour(name="counting", scope="genome")

    plugin = Counting()
    first = registry.installed_behaviour(plugin, "counting")
    assert registry.installed_behaviour(plugin, "counting") == first
    assert len(calls) == 2
