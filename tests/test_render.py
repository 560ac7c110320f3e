"""Pictures and the shipped patterned genomes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import morphogen
from morphogen.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_every_shipped_genome_validates(capsys):
    files = sorted(str(p) for p in (ROOT / "genomes").glob("*.yaml"))
    assert len(files) >= 6
    assert main(["validate", *files]) == 0


def test_png_by_type_and_by_gradient(tmp_path, capsys):
    genome = str(ROOT / "genomes" / "disc2d_regions.yaml")
    by_type, by_gradient = tmp_path / "type.png", tmp_path / "g.png"
    assert main(["run", genome, "--steps", "150", "--quiet", "--png", str(by_type)]) == 0
    assert main(["run", genome, "--steps", "150", "--quiet", "--png", str(by_gradient),
                 "--color-by", "g_W"]) == 0
    import matplotlib.image as mpimg

    for path in (by_type, by_gradient):
        img = mpimg.imread(path)
        coloured = (np.ptp(img[..., :3], axis=2) > 0.2).mean()
        assert coloured > 0.01, f"{path.name} shows no coloured cells"
    assert main(["run", genome, "--steps", "5", "--quiet", "--png", str(by_type),
                 "--color-by", "g_Q"]) == 2
    assert "no such gradient" in capsys.readouterr().err


def test_patterned_disc_has_four_quadrants_and_an_equator():
    embryo = morphogen.develop(ROOT / "genomes" / "disc2d_regions.yaml", seed=1)
    assert embryo.dim == 2
    counts = dict(zip(embryo.type_names, np.bincount(embryo.cell_type,
                                                      minlength=len(embryo.type_names)),
                      strict=True))
    for region in ("NW", "SW", "NE", "SE"):
        assert counts[f"disc.{region}"] > 0.1 * 300
    assert 0 < counts["disc.equator"] < 0.3 * 300


@pytest.mark.parametrize("name", ["gradients", "regions"])
def test_patterning_genomes_grow_to_size(name):
    embryo = morphogen.develop(ROOT / "genomes" / f"{name}.yaml", seed=0)
    assert embryo.n_cells == 600 and len(embryo.gradients) == 6
