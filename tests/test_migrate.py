"""Version-1 genomes migrate to version 2 and grow, and behave, as they did.

``tests/data/v1`` holds every shipped genome of commits a47c1cc and a7c946b, as
they were; ``tests/golden/v1_genomes.json`` their embryos' cell counts, types and
digests (seed 0) and, for the quadrupeds, their 2 s floor walks, computed by the
code of the commit before version 2 (fdacf7d) from the version-1 files themselves.

The commit that fixed the order of the kernels' sums (morphogen/ordered.py)
moved the cells by roundings: every migrated genome still grows fdacf7d's cell
counts and types, checked here; its digest and walk since then are each entry's
``now`` (``tools/golden.py --v1 --update``).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
import yaml

import morphogen
from morphogen.cli import main
from morphogen.errors import GenomeError
from morphogen.genome import load_genome
from morphogen.golden import behaviour_entry, embryo_entry
from morphogen.migrate import is_v1, migrate, migrate_path, migrated_text

HERE = Path(__file__).parent
V1 = sorted((HERE / "data" / "v1").glob("*.yaml"))
STORED = json.loads((HERE / "golden" / "v1_genomes.json").read_text())


def test_every_stored_genome_has_its_reference():
    assert len(V1) == 14 and sorted(STORED) == [p.stem for p in V1]


def _grown_by(v2: dict) -> str:
    """What development reads of a migrated genome (two files that agree on it grow one
    embryo: grown once here, checked against both files' references)."""
    return json.dumps([v2["dimensions"], v2["development"], v2.get("body")], sort_keys=True)


MIGRATED = {p.stem: migrate(yaml.safe_load(p.read_text()), where=str(p)) for p in V1}
FAMILIES: dict[str, list[str]] = {}
for _stem, _v2 in MIGRATED.items():
    FAMILIES.setdefault(_grown_by(_v2), []).append(_stem)


@pytest.mark.parametrize("stems", list(FAMILIES.values()),
                         ids=["+".join(s) for s in FAMILIES.values()])
def test_a_migrated_genome_grows_the_embryo_its_version_1_grew(stems):
    embryo = None
    for stem in stems:
        v2 = MIGRATED[stem]
        assert is_v1(yaml.safe_load((HERE / "data" / "v1" / f"{stem}.yaml").read_text()))
        assert not is_v1(v2) and v2["schema_version"] == 2
        genome = load_genome(v2)
        embryo = morphogen.develop(genome, seed=0) if embryo is None else \
            dataclasses.replace(embryo, genome=genome)
        entry = embryo_entry(embryo)
        stored = STORED[stem]["0"]
        assert {k: entry[k] for k in ("cells", "types")} == \
            {k: stored[k] for k in ("cells", "types")}, stem
        assert entry["digest"] == stored["now"]["digest"], stem
        if "behaviour" in stored:
            assert behaviour_entry(embryo) == stored["now"]["behaviour"], stem


def test_the_migrated_text_validates_and_says_where_it_came_from(tmp_path):
    path = HERE / "data" / "v1" / "quadruped_a7c946b.yaml"
    text = migrated_text(path)
    assert text is not None and "version 2 of quadruped_a7c946b.yaml" in text
    data = yaml.safe_load(text)
    assert data == migrate(yaml.safe_load(path.read_text()))
    assert migrated_text(HERE.parent / "genomes" / "quadruped.yaml") is None  # v2 already


def test_migrate_in_place_keeps_the_version_1_file(tmp_path, capsys):
    source = HERE / "data" / "v1" / "regions_a47c1cc.yaml"
    path = tmp_path / "regions.yaml"
    path.write_text(source.read_text())
    assert main(["migrate", str(path), "--in-place"]) == 0
    assert (tmp_path / "regions.v1.yaml").read_text() == source.read_text()
    assert load_genome(path).schema_version == 2 and not is_v1(yaml.safe_load(path.read_text()))
    assert main(["migrate", str(path)]) == 0  # version 2 already: said, nothing written
    assert "version 2 already" in capsys.readouterr().err
    path.write_text(source.read_text())
    assert main(["migrate", str(path), "--in-place"]) == 2  # the .v1 file would be lost
    assert "exist already" in capsys.readouterr().err
    assert is_v1(yaml.safe_load(path.read_text()))


def test_migrate_prints_one_file_and_refuses_several_without_in_place(tmp_path, capsys):
    source = HERE / "data" / "v1" / "blob_a47c1cc.yaml"
    assert main(["migrate", str(source)]) == 0
    out = capsys.readouterr().out
    assert yaml.safe_load(out)["development"]["limits"]["max_cells"] == 600
    assert main(["migrate", str(source), str(source)]) == 2
    assert "--in-place" in capsys.readouterr().err


def test_a_version_1_file_loads_with_a_one_line_notice(tmp_path, capsys):
    path = tmp_path / "old.yaml"
    path.write_text((HERE / "data" / "v1" / "blob_a47c1cc.yaml").read_text())
    genome = load_genome(path)
    assert genome.development.limits.max_cells == 600
    notice = capsys.readouterr().err.strip().splitlines()
    assert len(notice) == 1 and "version-1 genome" in notice[0] and "migrate" in notice[0]


def test_version_1_defaults_that_changed_are_written_out():
    v2 = migrate({"dimensions": 3, "modules": {"body": {"sa": {
        "d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15, "p": 0.1, "delta": 0.5}}}})
    assert v2["development"]["limits"] == {"max_steps": 1000, "max_cells": 1000,
                                           "settle_speed": None}
    assert v2["physics"]["substeps"] == 2 and v2["physics"]["joints"] == "spring"
    genome = load_genome(v2)
    assert genome.physics.cell_mass == 0.1 and genome.development.limits.max_steps == 1000


def test_the_controllers_settings_leave_the_physics():
    structure = {"muscle": [{"weights": {"S": 1}, "max": 2}], "gait": {"period": 0.5}}
    v1 = {"dimensions": 3,
          "modules": {"body": {"sa": {"d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15, "p": 0.1,
                                      "delta": 0.5},
                               "behaviours": {"structure": structure}}},
          "physics": {"load_feedback": 0.5, "hoof_grip": 2.0, "muscle_ramp": 0.2,
                      "horseshoe": 2.0}}
    v2 = migrate(v1)
    assert v2["controller"] == {
        "gait": {"period": 0.5, "phase": 0.0, "amplitude": 0.3, "duty": 0.5, "ramp": 0.2},
        "legs": {"kind": "load_feedback", "gain": 0.5},
        "hooves": {"kind": "ratchet", "grip": 2.0, "glide": 1.0}}
    assert v2["body"] == {"body": {"muscle": [{"weights": {"S": 1}, "max": 2}]}}
    assert not {"load_feedback", "hoof_grip", "muscle_ramp"} & set(v2["physics"])


def test_an_option_version_2_removed_migrates_only_when_off():
    base = {"dimensions": 3, "modules": {"body": {"sa": {
        "d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15, "p": 0.1, "delta": 0.5},
        "behaviours": {"gradients": {"stop_hops": 0}}}}}
    assert "stop_hops" not in migrate(base)["development"]["modules"]["body"]["behaviours"][
        "gradients"]
    base["modules"]["body"]["behaviours"]["gradients"]["stop_hops"] = 2
    base["physics"] = {"muscle_start": 1.0}
    with pytest.raises(GenomeError) as err:
        migrate(base, where="old.yaml")
    message = str(err.value)
    assert "old.yaml: 2 problems" in message
    assert "modules.body.behaviours.gradients.stop_hops: 2: removed in version 2" in message
    assert "physics.muscle_start: 1.0: removed in version 2" in message


def test_a_module_cells_check_is_a_cells_check_of_its_module():
    v1 = {"dimensions": 3, "modules": {"body": {"sa": {
        "d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15, "p": 0.1, "delta": 0.5}}},
        "expect": {"checks": [{"kind": "module_cells", "module": "body", "min": 5},
                              {"kind": "cells", "max": 9}]}}
    checks = load_genome(migrate(v1)).expect.checks
    assert [(c.kind, c.module) for c in checks] == [("cells", "body"), ("cells", None)]


def test_gaits_that_differ_between_muscled_modules_do_not_migrate():
    sa = {"d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15, "p": 0.1, "delta": 0.5}
    muscle = [{"weights": {"S": 1}, "max": 2}]
    v1 = {"dimensions": 3, "modules": {
        "a": {"sa": sa, "behaviours": {"structure": {"muscle": muscle, "gait": {"period": 1}}}},
        "b": {"sa": sa, "behaviours": {"structure": {"muscle": muscle, "gait": {"period": 2}}}},
        "c": {"sa": sa, "behaviours": {"structure": {"gait": {"period": 3}}}}}}  # no muscle
    with pytest.raises(GenomeError, match="gaits differ \\(a, b\\)"):
        migrate(v1)
    v1["modules"]["b"]["behaviours"]["structure"]["gait"]["period"] = 1
    assert migrate(v1)["controller"]["gait"]["period"] == 1


@pytest.mark.parametrize(("old", "new"), [
    ("modules.body.sa.p", "development.modules.body.sa.p"),
    ("run.max_cells", "development.limits.max_cells"),
    ("initial_cells.positions", "development.start.positions"),
    ("plugins.recorder.path", "development.behaviours.recorder.path"),
    ("modules.short_limb.behaviours.structure.gait.groups[WSF.F].phase",
     "controller.gait.groups[WSF.F].phase"),
    ("modules.short_limb.behaviours.structure.muscle_cells",
     "body.short_limb.matched_muscle.cells"),
    ("modules.short_limb.behaviours.structure.bone", "body.short_limb.bone"),
    ("physics.load_feedback", "controller.legs.gain"),
    ("physics.hoof_glide", "controller.hooves.glide"),
    ("physics.muscle_stiffness", None),
    ("development.modules.body.sa.p", None),
])
def test_a_version_1_path_has_its_version_2_place(old, new):
    assert migrate_path(old) == new


@pytest.mark.parametrize(("old", "new"), [
    ("modules.short_limb.division.heading_frame", "development.modules.short_limb.division."
     "polarity.frame"),
    ("modules.short_limb.division.splay.W-E", "development.modules.short_limb.division."
     "polarity.splay.W-E"),
    ("modules.short_limb.division.persistence", "development.modules.short_limb.division."
     "persistence"),
    ("modules.short_limb.behaviours.structure.reach", None),
    ("physics.muscle_start", None),
])
def test_a_polarity_key_moves_into_its_block_and_a_removed_option_has_no_place(old, new):
    assert migrate_path(old) == new
