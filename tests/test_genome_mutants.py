"""The genome schema's helpers (morphogen/genome.py) on cases small enough to state whole:
which paths name a block, where pydantic's locations point in the file, what an unknown
key's message says. Each value below is read off the shipped schema, so a changed
comparison, key or argument in these helpers fails one of them (``make mutants``,
docs/reliability.md)."""

from __future__ import annotations

from typing import Annotated, Optional

import pytest

import morphogen
from morphogen import genome
from morphogen.genome import is_block_path
from morphogen.strict import StrictModel


@pytest.mark.parametrize(("keys", "block"), [
    (("physics",), True), (("controller",), True), (("controller", "gait"), True),
    (("development", "limits"), True),
    (("development", "modules", "body", "behaviours"), True),  # any module name
    (("development", "modules", "body", "behaviours", "gradients"), True),
    (("development",), False),  # its modules are required
    (("development", "modules"), False), (("development", "modules", "body"), False),
    (("development", "nope"), False), (("physics", "gravity"), False), ((), False),
    (("development", "modules", "body", "sa", "d"), False),  # a module's value
])
def test_a_block_path_names_a_block_whose_fields_all_have_defaults(keys, block):
    assert is_block_path(keys) is block


def test_strip_removes_annotated_and_optional_only():
    assert genome._strip(Annotated[Optional[int], "x"]) is int  # noqa: UP045 (the typing spelling)
    assert genome._strip(int | None) is int and genome._strip(Optional[Annotated[int, 1]]) is int  # noqa: UP045
    assert genome._strip(int | str | None) == int | str | None
    assert genome._strip(list[int]) == list[int]


def test_pydantic_locations_lose_the_discriminator_tags_of_the_file():
    data = {"division": {"kind": "fixed", "vector": [1, 2]}, "a": [{"kind": "b"}]}
    assert genome._data_loc(data, ("division", "fixed", "vector", 0)) == ("division", "vector", 0)
    assert genome._data_loc(data, ("a", 0, "b", "c")) == ("a", 0, "c")
    assert genome._data_loc(data, ("a", 5, "b")) == ("a", 5, "b")  # past the list: no data below
    assert genome._data_loc(data, ("a", 1, "b")) == ("a", 1, "b")  # just past it
    assert genome._data_loc(data, ("kind",)) == ("kind",)
    assert genome._data_loc({"fixed": 1, "kind": "fixed"}, ("fixed",)) == ("fixed",)  # a real key


def test_the_block_at_a_location_is_found_through_mappings_and_tags():
    model = genome.genome_model()
    assert genome._model_at(model, ("development", "modules", "body", "division", "fixed")
                     ).__name__ == "FixedDivision"
    assert genome._model_at(model, ("development", "modules", "body", "behaviours")
                     ).__name__ == "ModuleBehaviours"
    assert genome._model_at(model, ("development", "modules", "body", "division", "nope")) is None
    assert genome._model_at(model, ("development", "limits", "max_steps")) is None  # a value
    assert genome._model_at(model, ("development", "nope")) is None
    assert genome._model_at(model, ("development", "start", "positions", 0)) is None  # a list
    assert genome._model_at(model, ()) is model


def test_an_unknown_key_is_told_with_its_block_fields_or_plugins():
    model = genome.genome_model()
    plugins = ("development", "modules", "body", "behaviours", "gradiens")
    assert genome._unknown_key(model, plugins) == (
        "not a known plugin, did you mean 'gradients'? (plugins here: adhesion, "
        "division, gradients, grn; `morphogen plugins` lists them)")
    assert genome._unknown_key(model, ("development", "limitz")) == (
        "unknown key, did you mean 'limits'? (fields here: start, limits, numerics, "
        "modules, behaviours)")
    assert genome._unknown_key(model, ("development", "zzzz")).startswith("unknown key (fields")
    assert genome._unknown_key(model, ("development", "modules", "body", "x", "y")) == (
        "unknown key (not a field of this block, nor a known plugin)")
    from pydantic import create_model

    empty = create_model("Empty", __base__=genome.BehaviourBlock)
    outer = create_model("Outer", plugins=(empty, ...))
    assert genome._unknown_key(outer, ("plugins", "zz")) == (
        "not a known plugin (plugins here: none; `morphogen plugins` lists them)")


class Extra(StrictModel):
    size: int = 1


class Section:
    """A plugin with a top-level section of its own, every field defaulted."""

    @morphogen.hookimpl
    def declare_behaviour(self):
        return morphogen.Behaviour(name="extra", scope="section", params=Extra)


def test_a_block_path_is_read_in_the_registry_given():
    from morphogen.registry import PluginRegistry

    assert is_block_path(("extra",), PluginRegistry([Section()]))
    assert not is_block_path(("extra",))


def test_a_version_1_notice_is_printed_once_per_file_and_never_for_data(monkeypatch,
                                                                        capsys):
    monkeypatch.setattr(genome, "_NOTICED", set())
    genome._notice_v1("old.yaml")
    genome._notice_v1("old.yaml")
    genome._notice_v1("<mapping>")
    assert capsys.readouterr().err == (
        "old.yaml: a version-1 genome, read as version 2 (`morphogen migrate old.yaml` "
        "rewrites it)\n")


def test_the_radius_order_names_each_broken_comparison():
    from morphogen.genome import radius_problems

    assert radius_problems(0.6, 1.0, 1.15, 1.4) == []
    assert radius_problems(1.0, 1.0, 1.0, 1.0) == [
        ("r_c", "must be less than r_e = 1.0"), ("r_e", "must be less than r_0 = 1.0")]
    assert radius_problems(0.5, 1.0, 1.0, 0.9, pair=True) == [
        ("r_0", "must be at most d = 0.9")]  # r_0 = r_e is allowed for a pair
    assert radius_problems(0.5, 1.2, 1.0, pair=True) == [("r_e", "must be at most r_0 = 1.0")]
    assert radius_problems(0.5, 1.0, 1.4, 1.4) == []  # r_0 = d is allowed
    assert radius_problems(None, 1.0, None, None) == []
    assert radius_problems(2.0, None, 1.0, 0.5) == [("r_0", "must be at most d = 0.5")]
    assert radius_problems(2.0, 1.0, None) == [("r_c", "must be less than r_e = 1.0")]


def _message(data):
    from morphogen.errors import GenomeError

    with pytest.raises(GenomeError) as caught:
        morphogen.load_genome(data)
    return str(caught.value)


def test_problems_are_counted_one_a_line_with_what_was_given():
    from morphogen.testing import small_genome

    good = small_genome(3)
    where = "<genome mapping>"
    assert _message({"dimensions": 3}) == (  # a missing field: nothing was given
        f"{where}: 1 problem in genome\n  {where}: development: Field required")
    bad = small_genome(3)
    bad["development"]["modules"]["tissue"]["sa"] = {"r_c": 2.0}
    bad["development"]["modules"]["tissue"]["behaviours"] = {"zzz": {}}
    assert _message(bad) == (  # a validator's problems, then the next error
        f"{where}: 2 problems in genome\n"
        f"  {where}: development.modules.tissue.sa.r_c: must be less than r_e = 1.0; radii "
        "must satisfy 0 < r_c < r_e < r_0 <= d (got 2.0)\n"
        f"  {where}: development.modules.tissue.behaviours.zzz: not a known plugin (plugins "
        "here: adhesion, division, gradients, grn; `morphogen plugins` lists them) (got {})")
    whole, cut = "y" * 58, "y" * 59  # their reprs: 60 characters (shown whole) and 61
    assert _message({**good, "dimensions": whole}).endswith(f"(got {whole!r})")
    assert _message({**good, "dimensions": cut}).endswith(f"(got {cut!r}"[:62] + "...)")


def test_a_block_error_without_its_model_or_a_location_is_still_named():
    from pydantic import ValidationError

    from morphogen.genome import SelfAssembly

    with pytest.raises(ValidationError) as caught:
        SelfAssembly.model_validate({"zz": 1})
    assert str(genome._format(caught.value, "f.yaml", None)) == (
        "f.yaml: 1 problem in genome\n  f.yaml: zz: unknown key (not a field of this block, "
        "nor a known plugin) (got 1)")
    with pytest.raises(ValidationError) as caught:
        SelfAssembly.model_validate(5)
    assert str(genome._format(caught.value, "f.yaml", None)) == (
        "f.yaml: 1 problem in genome\n  f.yaml: (top level): Input should be a valid "
        "dictionary or instance of SelfAssembly (got 5)")


def test_the_schema_names_its_draft_and_title():
    schema = genome.genome_schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert schema["title"] == "morphogen genome"


def test_a_behaviour_block_has_a_field_per_behaviour_on_or_off():
    from types import SimpleNamespace

    from morphogen.strict import NoParams

    on = SimpleNamespace(name="on", params=None, description="", default=True)
    off = SimpleNamespace(name="off", params=None, description="Off things.", default=False)
    block = genome._behaviour_block("Block", [on, off], "The block.")
    assert issubclass(block, genome.BehaviourBlock) and block.__doc__ == "The block."
    fields = block.model_fields
    assert fields["on"].description == "Parameters of the on behaviour. (always on)"
    assert isinstance(block().on, NoParams) and block().off is None
    assert fields["off"].description == "Off things. Absent: disabled."


def test_the_division_field_is_one_kind_or_a_union_told_apart_by_kind():
    import typing

    from morphogen.registry import PluginRegistry

    kinds = PluginRegistry().division_kinds()
    assert genome._division_field([]) == {}
    one, field = genome._division_field(kinds[:1])["division"]
    assert one is kinds[0] and field.default_factory().kind == "random"
    assert field.description == "Division field: where S comes from."
    union, field = genome._division_field(kinds)["division"]
    members, info = typing.get_args(union)
    assert typing.get_args(members) == tuple(kinds) and info.discriminator == "kind"


def test_only_model_classes_are_models():
    assert genome._is_model(genome.SelfAssembly)
    assert not genome._is_model(int) and not genome._is_model(5)


def test_the_registries_behind_the_cached_models_are_bounded(monkeypatch):
    genome.genome_model()
    key = list(genome._REGISTRIES)[-1]
    registry = genome._REGISTRIES[key]
    monkeypatch.setattr(genome, "_REGISTRIES", {key: registry, "other": None})
    genome.genome_model()
    assert list(genome._REGISTRIES) == ["other", key]  # seen again: the newest
    monkeypatch.setattr(genome, "_REGISTRIES", {k: None for k in range(40)})
    genome.genome_model()
    assert len(genome._REGISTRIES) == 32 and next(iter(genome._REGISTRIES)) == 9


def test_a_validated_genome_loads_as_itself():
    from morphogen.testing import small_genome

    first = morphogen.load_genome(small_genome(3))
    again = morphogen.load_genome(first)
    assert again.model_dump(exclude_unset=True) == first.model_dump(exclude_unset=True)


def test_a_source_that_is_not_a_mapping_is_named_with_its_type():
    assert _message([1, 2]) == ("<genome mapping>: a genome must be a mapping of keys to "
                                "values, got list")


def test_outside_paths_are_refused_by_default_also_for_a_loaded_genome():
    from morphogen.testing import small_genome

    data = small_genome(3)
    data["development"]["behaviours"] = {"recorder": {"path": "/abs/x.rrd"}}
    assert "leaves the run's folder" in _message(data)
    allowed = morphogen.load_genome(data, allow_outside_paths=True)
    with pytest.raises(morphogen.GenomeError) as caught:
        morphogen.load_genome(allowed)
    assert str(caught.value).startswith(
        "<genome>: 1 problem in genome\n  <genome>: development.behaviours.recorder.path: "
        "'/abs/x.rrd' leaves the run's folder")


def test_a_plugin_problem_in_a_file_gives_the_line_of_its_field(tmp_path):
    import re

    import yaml

    from morphogen.testing import small_genome

    data = small_genome(3, behaviours={"gradients": {"axes": [
        {"source": "A", "seek": {"far_from": ["Z"]}}]}})
    two = small_genome(3, behaviours={"gradients": {"axes": [
        {"source": "A", "seek": {"far_from": ["Z", "Y"]}}]}})
    with pytest.raises(morphogen.GenomeError) as caught:  # two problems: counted in the head
        morphogen.load_genome(two)
    assert str(caught.value).startswith("<genome mapping>: 2 problems in genome\n")
    assert caught.value.source == "<genome mapping>" and len(caught.value.problems) == 2
    assert str(caught.value).split("\n  ")[1:] == caught.value.problems  # one a line
    assert caught.value.problems[1] == (
        "<genome mapping>: development.modules.tissue.behaviours.gradients.axes.0.seek: 'Y' "
        "is not an axis of module tissue (axes: A)")
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(morphogen.GenomeError) as caught:
        morphogen.load_genome(path)
    problem = str(caught.value).splitlines()[1]
    field = "development.modules.tissue.behaviours.gradients.axes.0.seek"
    # the line where the seek block's value starts
    block = next(n for n, line in enumerate(path.read_text().splitlines(), 1)
                 if "far_from:" in line)
    assert re.fullmatch(rf"  {re.escape(str(path))}:{block}: {field}: 'Z' is not an axis of "
                        r"module tissue \(axes: A\)", problem), problem


def test_a_version_1_mapping_is_migrated_and_noticed_under_its_name(monkeypatch, capsys):

    monkeypatch.setattr(genome, "_NOTICED", set())
    v1 = {"schema_version": 1, "dimensions": 3, "modules": {"body": {"sa": {"p": 0.1}}}}
    loaded = morphogen.load_genome(v1, name="old.yaml")
    assert loaded.development.modules["body"].sa.p == 0.1
    assert capsys.readouterr().err.startswith("old.yaml: a version-1 genome, read as version 2")


def test_a_version_1_problem_names_the_file_it_was_read_from():
    v1 = {"schema_version": 1, "dimensions": 3,
          "modules": {"body": {"behaviours": {"gradients": {"stop_hops": 3}}}}}
    with pytest.raises(morphogen.GenomeError) as caught:
        morphogen.load_genome(v1, name="old.yaml")
    assert str(caught.value).startswith("old.yaml: 1 problem migrating a version-1 genome\n")
