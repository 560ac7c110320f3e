"""tools/same_embryos.py: which genome file a revision's code grows for a shipped one."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml
from tool_module import load_tool

from morphogen.genome import load_genome

ROOT = Path(__file__).resolve().parents[1]
V1 = ROOT / "tests" / "data" / "v1"
#: the evolved quadruped shipped until its legs grew longer (commit 1195de0), version 2
EVOLVED_V2 = ROOT / "tests" / "data" / "v2" / "quadruped_evolved_1195de0.yaml"
same_embryos = load_tool("same_embryos")


def _v1(name: str):
    return load_genome(V1 / f"{name}.yaml")


@pytest.mark.parametrize("name", ["blob", "disc2d", "gradients", "regions", "phototropic"])
def test_the_version_1_files_of_a7c946b_are_the_shipped_genomes(name):
    # they differ in words, in the v1 physics defaults of a genome with no body, and
    # in gaits written per group rather than once: none of which grows or walks
    assert same_embryos.same_genome(_v1(f"{name}_a7c946b"),
                                    load_genome(ROOT / "genomes" / f"{name}.yaml"))


def test_the_evolved_quadruped_of_a7c946b_differs_only_by_its_hooves_gripping_at_rest():
    shipped = yaml.safe_load(EVOLVED_V2.read_text())
    old = _v1("quadruped_evolved_a7c946b")
    assert not same_embryos.same_genome(old, load_genome(shipped))
    assert shipped["controller"]["hooves"].pop("glide_above") == 0.02
    assert same_embryos.same_genome(old, load_genome(shipped))


def test_the_quadruped_of_a7c946b_differs_by_its_trot_hooves_compass_and_raked_legs():
    shipped = yaml.safe_load((ROOT / "genomes" / "quadruped.yaml").read_text())
    old = _v1("quadruped_a7c946b")
    assert not same_embryos.same_genome(old, load_genome(shipped))
    gait = shipped["controller"]["gait"]
    assert (gait.pop("period"), gait.pop("amplitude")) != (0.25, 0.8)
    assert shipped["controller"].pop("hooves")["kind"] == "ratchet"
    assert shipped["controller"].pop("legs")["kind"] == "compass"
    assert not same_embryos.same_genome(old, load_genome(shipped), grown_only=True)
    for limb in ("short_limb", "long_limb"):
        polarity = shipped["development"]["modules"][limb]["division"]["polarity"]
        assert polarity["heading"].pop("F") == 1   # the rake, the one change of growth
    assert same_embryos.same_genome(old, load_genome(shipped))


def test_an_older_quadruped_or_a_changed_gait_is_another_genome():
    shipped = ROOT / "genomes" / "quadruped.yaml"
    assert not same_embryos.same_genome(_v1("quadruped_a47c1cc"), load_genome(shipped))
    data = yaml.safe_load(shipped.read_text())
    data["controller"]["gait"]["groups"]["WSF.B"]["phase"] = 0.3
    assert not same_embryos.same_genome(_v1("quadruped_a7c946b"), load_genome(data))
    data = yaml.safe_load((ROOT / "genomes" / "blob.yaml").read_text())
    data["development"]["modules"]["body"]["sa"]["p"] = 0.06
    assert not same_embryos.same_genome(_v1("blob_a7c946b"), load_genome(data))


@pytest.mark.parametrize("name, copy, picked", [("blob", "blob_a7c946b", "copy"),
                                                ("quadruped", "quadruped_a7c946b", "own"),
                                                ("quadruped", "quadruped_a47c1cc", "own")])
def test_a_revision_grows_its_own_version_1_copy_only_when_it_is_the_same(
        tmp_path, name, copy, picked):
    (tmp_path / "genomes").mkdir()
    shutil.copy(V1 / f"{copy}.yaml", tmp_path / "genomes" / f"{name}.yaml")
    genome = str(ROOT / "genomes" / f"{name}.yaml")
    chosen = same_embryos.for_revision(genome, tmp_path)
    assert chosen == (str(tmp_path / "genomes" / f"{name}.yaml") if picked == "copy"
                      else genome)


def test_a_file_outside_the_repository_or_without_a_copy_is_grown_as_it_is(tmp_path):
    outside = tmp_path / "mine.yaml"
    shutil.copy(ROOT / "genomes" / "blob.yaml", outside)
    assert same_embryos.for_revision(str(outside), tmp_path) == str(outside)
    blob = str(ROOT / "genomes" / "blob.yaml")
    assert same_embryos.for_revision(blob, tmp_path) == blob


def test_a_growth_takes_the_copy_that_grows_alike_whatever_its_gait(tmp_path):
    # the evolved quadruped of a7c946b differs from the one of 1195de0 only in its hooves
    place = EVOLVED_V2.relative_to(ROOT)
    copy = tmp_path / place
    copy.parent.mkdir(parents=True)
    shutil.copy(V1 / "quadruped_evolved_a7c946b.yaml", copy)
    genome = str(EVOLVED_V2)
    assert same_embryos.for_revision(genome, tmp_path) == genome   # it walks otherwise
    assert same_embryos.for_revision(genome, tmp_path, grown_only=True) == str(copy)
    shutil.copy(V1 / "quadruped_a47c1cc.yaml", copy)
    assert same_embryos.for_revision(genome, tmp_path, grown_only=True) == genome
    (tmp_path / "genomes").mkdir()
    shipped = str(ROOT / "genomes" / "quadruped.yaml")   # raked legs: another embryo
    shutil.copy(V1 / "quadruped_a7c946b.yaml", tmp_path / "genomes" / "quadruped.yaml")
    assert same_embryos.for_revision(shipped, tmp_path, grown_only=True) == shipped
