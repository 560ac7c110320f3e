"""``--set`` of tools/walk_seeds.py and tools/regeneration.py: a copy of the genome
with one field set, like ``morphogen sweep``'s overrides (a YAML anchor's block stays
with the other module that reuses it)."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml
from tool_module import load_tool

ROOT = Path(__file__).resolve().parents[1]
walk_seeds = load_tool("walk_seeds")

SIZE = "development.modules.short_limb.behaviours.gradients.g_max"


def test_set_changes_one_module_and_leaves_the_file_data_alone():
    genome = yaml.safe_load((ROOT / "genomes" / "quadruped.yaml").read_text())
    before = copy.deepcopy(genome)
    changed = walk_seeds.apply_override(genome, f"{SIZE}=9")
    limbs = changed["development"]["modules"]
    assert limbs["short_limb"]["behaviours"]["gradients"]["g_max"] == 9
    # the long limb reuses the short limb's gradients block through an anchor
    assert limbs["long_limb"]["behaviours"]["gradients"]["g_max"] == 12
    assert genome == before
    # a block the file leaves at its defaults is written where it is set
    assert walk_seeds.apply_override(genome, "physics.substeps=8")["physics"] == {"substeps": 8}


def test_set_reads_a_yaml_value_and_names_a_bad_path():
    genome = yaml.safe_load((ROOT / "genomes" / "quadruped.yaml").read_text())
    splay = "development.modules.long_limb.division.polarity.splay"
    changed = walk_seeds.apply_override(genome, f"{splay}={{W-E: 0.2, F-B: 0.7}}")
    division = changed["development"]["modules"]["long_limb"]["division"]
    assert division["polarity"]["splay"] == {"W-E": 0.2, "F-B": 0.7}
    with pytest.raises(ValueError, match=r"modules\.wing"):
        walk_seeds.apply_override(genome, "development.modules.wing.division.kind=tip")
    with pytest.raises(ValueError, match="expected KEY=VALUE"):
        walk_seeds.apply_override(genome, "physics.horseshoe")
