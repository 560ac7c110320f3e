"""compile_body: the one step from a born embryo to its PhysicalBody; no hook changes an Embryo."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

import morphogen
from morphogen.errors import MorphogenError
from morphogen.genome import load_genome
from morphogen.physics.body import BONE, FLESH, JOINT, MUSCLE, MuscleSchedule
from morphogen.physics.compile import Tissues, body_columns, compile_body, compile_tissues
from morphogen.snapshot import record
from morphogen.testing import small_genome

ROOT = Path(__file__).resolve().parents[1]
QUADRUPED = ROOT / "genomes" / "quadruped.yaml"
#: Hooks that get the born embryo.
EMBRYO_HOOKS = ("on_finish", "body_tissues")


def _muscle_blob() -> dict:
    """A small 3D genome whose body section makes every linked cell muscle."""
    return {**small_genome(3, n_cells=27),
            "body": {"tissue": {"muscle": [{"borders": ["tissue"]}]}},
            "controller": {"gait": {"period": 0.7}}}


def test_compiling_leaves_the_developed_embryo_as_it_was(quadruped0):
    before = record(quadruped0)
    columns = dict(quadruped0.columns)
    body = compile_body(quadruped0)
    again = compile_body(quadruped0, bone=False)
    assert record(quadruped0)["digest"] == before["digest"]
    assert quadruped0.columns.keys() == columns.keys()
    assert "tissue" not in quadruped0.columns  # what the body makes of it is not kept there
    assert (body.tissue == MUSCLE).any() and (body.muscle_group >= 0).any()
    assert len(body.group_names) == len(body.schedules) > 0
    assert not np.isin(again.tissue, (BONE, JOINT)).any()
    assert np.array_equal(again.tissue[body.tissue == MUSCLE],
                          body.tissue[body.tissue == MUSCLE])


def test_the_compiled_columns_are_those_of_the_body(quadruped0):
    body = compile_body(quadruped0)
    columns = body_columns(quadruped0)
    assert columns["tissue"].dtype == np.int8 and columns["muscle_group"].dtype == np.int64
    assert np.array_equal(columns["tissue"], body.tissue)
    assert np.array_equal(columns["muscle_group"], body.muscle_group)
    digest = record(quadruped0, columns)["digest"]
    assert digest != record(quadruped0)["digest"]   # the body's columns count in a digest
    assert body_columns(morphogen.develop(small_genome(3), seed=0)) == {}


def test_a_body_compiled_under_another_gait_takes_its_schedules(quadruped0):
    data = yaml.safe_load(QUADRUPED.read_text())
    data["controller"]["gait"]["period"] = 0.37
    slower = compile_body(quadruped0, load_genome(data))
    own = compile_body(quadruped0)
    assert np.array_equal(slower.tissue, own.tissue)
    assert np.array_equal(slower.muscle_group, own.muscle_group)
    assert {s.period for s in slower.schedules} == {0.37}
    assert {s.period for s in own.schedules} != {0.37}


def test_a_small_genome_s_tissues_and_gait_come_from_its_body_and_controller():
    embryo = morphogen.develop(_muscle_blob(), seed=0)
    found = compile_tissues(embryo)
    assert isinstance(found, Tissues)
    assert (found.tissue == MUSCLE).all() and found.group_names == ("tissue.F",)
    assert found.schedules[0].period == 0.7
    assert found.report["tissues"]["muscle"] == embryo.n_cells
    body = compile_body(embryo)
    assert (body.muscle_group == 0).all() and body.schedules == found.schedules


def test_an_embryo_without_tissues_is_refused_by_name():
    embryo = morphogen.develop(small_genome(3), seed=0)
    assert compile_tissues(embryo) is None
    with pytest.raises(MorphogenError, match="body section"):
        compile_body(embryo)
    with pytest.raises(MorphogenError, match="3D"):
        compile_body(morphogen.develop(small_genome(2), seed=0))


class AllBone:
    """A physics plugin that makes every cell bone (and passes before the built-ins)."""

    @morphogen.hookimpl
    def body_tissues(self, embryo, genome):
        n = embryo.n_cells
        return Tissues(tissue=np.full(n, BONE, np.int8), muscle_group=np.full(n, -1),
                       group_names=(), schedules=(), report={"all": "bone"})


def test_a_plugin_passed_in_compiles_the_body_its_way():
    muscled = morphogen.develop(_muscle_blob(), seed=0)
    plain = morphogen.develop(small_genome(3), seed=0)
    for embryo in (muscled, plain):
        body = compile_body(embryo, plugins=[AllBone()])
        assert (body.tissue == BONE).all() and len(body.schedules) == 0
    assert (compile_body(muscled).tissue == MUSCLE).all()  # the built-in, without it


def test_a_plugin_with_a_hook_that_is_not_a_physics_hook_is_refused():
    class Typo:
        @morphogen.hookimpl
        def body_tissue(self, embryo, genome):
            return None

    with pytest.raises(morphogen.PluginError, match="body_tissue"):
        compile_tissues(morphogen.develop(small_genome(3), seed=0), plugins=[Typo()])


def test_the_group_names_match_the_schedules():
    body = compile_body(morphogen.develop(_muscle_blob(), seed=0))
    with pytest.raises(ValueError, match="group_names"):
        dataclasses.replace(body, group_names=("a", "b")).validate()
    with pytest.raises(ValueError, match="group_names"):
        dataclasses.replace(body, schedules=(MuscleSchedule(1.0),) * 2).validate()
    assert dataclasses.replace(body, group_names=()).validate().group_names == ()
    assert (body.tissue != FLESH).all()


# --- no hook changes an embryo ------------------------------------------------------

def _rooted_at(node: ast.AST, name: str) -> bool:
    """Whether an attribute or item expression starts at the variable ``name``."""
    while isinstance(node, ast.Attribute | ast.Subscript):
        node = node.value
    return isinstance(node, ast.Name) and node.id == name


#: Methods that change a dict or list in place.
MUTATING = frozenset({"update", "pop", "popitem", "setdefault", "clear", "append", "extend",
                      "insert", "remove", "sort", "fill", "resize", "put", "itemset"})


def embryo_writes(source: str) -> list[str]:
    """``line: what`` for every write through a hook's ``embryo`` argument in ``source``:
    an assignment (``embryo.x = ...``, ``embryo.columns["t"] = ...``, ``+=``, ``del``) or a
    mutating call (``embryo.columns.update(...)``) in a function named like a hook that
    gets the born embryo."""
    found = []
    for fn in ast.walk(ast.parse(source)):
        if not isinstance(fn, ast.FunctionDef) or fn.name not in EMBRYO_HOOKS:
            continue
        for node in ast.walk(fn):
            targets: list[ast.AST] = []
            if isinstance(node, ast.Assign):
                targets = node.targets
            elif isinstance(node, ast.AugAssign | ast.AnnAssign):
                targets = [node.target]
            elif isinstance(node, ast.Delete):
                targets = node.targets
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                  and node.func.attr in MUTATING and _rooted_at(node.func.value, "embryo")):
                found.append(f"line {node.lineno}: {ast.unparse(node.func)}(...)")
            found += [f"line {node.lineno}: {ast.unparse(t)} =" for t in targets
                      if isinstance(t, ast.Attribute | ast.Subscript)
                      and _rooted_at(t, "embryo")]
    return found


@pytest.mark.parametrize("path", sorted((ROOT / "plugins").glob("*.py")),
                         ids=lambda p: p.name)
def test_no_built_in_hook_writes_to_the_embryo(path):
    assert not embryo_writes(path.read_text()), f"{path.name}: {embryo_writes(path.read_text())}"


def test_the_embryo_write_check_sees_one():
    sample = ("@hookimpl\n"
              "def on_finish(ctx, embryo):\n"
              "    embryo.columns['tissue'] = 1\n"
              "    embryo.structure = {}\n"
              "    embryo.columns.update(x=1)\n"
              "    seen = embryo.columns['tissue']\n")
    assert len(embryo_writes(sample)) == 3
