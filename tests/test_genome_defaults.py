"""The shipped genomes read as the model: no field set to its default, short files.

A field a file sets to the value its schema would give it anyway is noise in the
file a user reads first; the defaults are the shipped model's choices.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from pydantic import BaseModel, RootModel

from morphogen.genome import load_genome

GENOMES = Path(__file__).resolve().parents[1] / "genomes"
SHIPPED = sorted(p for p in GENOMES.glob("*.yaml"))


def _plain(value: Any) -> Any:
    if isinstance(value, BaseModel):
        value = value.model_dump(mode="json")
    return json.loads(json.dumps(value, default=list))


def set_to_default(model: Any, raw: Any, path: tuple = ()) -> list[str]:
    """Dotted paths of the fields ``raw`` (a file's data) sets to the default of the
    field in the validated ``model``; a block's own fields are walked too."""
    found: list[str] = []
    if isinstance(model, RootModel):
        model = model.root
    if isinstance(model, BaseModel) and isinstance(raw, dict):
        for name, value in raw.items():
            field = type(model).model_fields.get(name)
            if field is None:
                continue
            if not field.is_required() and name not in ("kind", "schema_version") and \
                    _plain(value) == _plain(field.get_default(call_default_factory=True)):
                found.append(".".join(map(str, (*path, name))))
            found += set_to_default(getattr(model, name), value, (*path, name))
    elif isinstance(model, dict) and isinstance(raw, dict):
        for key, value in raw.items():
            if key in model:
                found += set_to_default(model[key], value, (*path, key))
    elif isinstance(model, list | tuple) and isinstance(raw, list):
        for k, (item, value) in enumerate(zip(model, raw, strict=False)):
            found += set_to_default(item, value, (*path, k))
    return found


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_a_shipped_genome_sets_no_field_to_its_default(path):
    assert set_to_default(load_genome(path), yaml.safe_load(path.read_text())) == []


def test_the_walk_finds_a_field_set_to_its_default():
    data = yaml.safe_load((GENOMES / "quadruped.yaml").read_text())
    data["physics"] = {"substeps": 4, "cell_mass": 0.05}
    data["development"]["modules"]["short_limb"]["division"]["polarity"]["frame"] = "axes"
    assert set_to_default(load_genome(data), data) == [
        "development.modules.short_limb.division.polarity.frame", "physics.substeps"]


def test_the_quadruped_and_the_blob_are_short_files():
    assert len((GENOMES / "quadruped.yaml").read_text().splitlines()) <= 110
    assert len((GENOMES / "blob.yaml").read_text().splitlines()) <= 15
