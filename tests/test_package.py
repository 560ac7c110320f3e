"""What a pip user gets: shipped genomes by name, --version, --set, runs without extras.

The wheel itself is built, installed and run from outside the repository by
``.ci/wheel_test`` (in ``.ci/run``); these tests check the same behaviour in-process.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import morphogen
from morphogen import extras
from morphogen.cli import main
from morphogen.errors import GenomeError
from morphogen.shipped import resolve, shipped_genomes

ROOT = Path(__file__).resolve().parents[1]


def test_every_file_of_genomes_is_a_shipped_genome_by_name():
    files = sorted(p.stem for p in (ROOT / "genomes").glob("*.yaml"))
    assert [g.name for g in shipped_genomes()] == files
    for name in files:
        shipped = morphogen.genome_path(name)
        assert shipped.name == f"{name}.yaml"
        assert shipped.read_bytes() == (ROOT / "genomes" / f"{name}.yaml").read_bytes()
    assert morphogen.genome_path("worlds/light_ahead").name == "light_ahead.yaml"


def test_a_name_that_is_no_shipped_genome_says_which_are():
    with pytest.raises(GenomeError, match=r"no shipped genome of that name \(shipped: blob, "):
        morphogen.genome_path("blobby")
    with pytest.raises(GenomeError):
        morphogen.genome_path("../pyproject")  # only files of the package folder


def test_a_file_of_that_name_wins_over_a_shipped_genome(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert resolve("blob") == morphogen.genome_path("blob")
    Path("blob").write_text("dimensions: 3\n")
    assert resolve("blob") == Path("blob")
    assert resolve("sub/blob") == Path("sub/blob")  # a path is never a name


def test_genomes_lists_each_with_its_cells(capsys):
    assert main(["genomes"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line for line in out.splitlines()[1:] if line.strip()}
    blob = yaml.safe_load((ROOT / "genomes" / "blob.yaml").read_text())
    assert "600" in rows["blob"] and blob["expect"]["checks"][0]["max"] == 600
    assert "2D" in rows["disc2d"] and "3D" in rows["quadruped"]
    assert set(g.name for g in shipped_genomes()) <= set(rows)


def test_run_grows_a_shipped_genome_by_name_from_any_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "disc2d", "--steps", "30", "--out", "d", "--quiet"]) == 0
    summary = json.loads((tmp_path / "d" / "summary.json").read_text())
    assert summary["dimensions"] == 2 and summary["steps"] == 30


def test_version_is_the_package_version(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"morphogen {version('morphogen')}"


def test_set_overrides_a_field_for_one_run(tmp_path, disc_path, capsys):
    out = tmp_path / "d"
    assert main(["run", str(disc_path), "--out", str(out), "--quiet",
                 "--set", "development.limits.max_cells=40",
                 "--set", "development.limits.max_steps=400"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_cells"] == 40
    limits = yaml.safe_load(disc_path.read_text())["development"]["limits"]
    assert limits["max_cells"] != 40  # the file unchanged


@pytest.mark.parametrize(("assignment", "says"), [
    ("development.limits.max_cellz=40", "did you mean 'max_cells'"),
    ("development.limits.max_cells", "expected KEY=VALUE"),
    ("development.modules.wing.sa.d=1", "modules has no key 'wing'"),
    ("development.limits.max_cells=[1", "the value is not YAML"),
])
def test_a_bad_set_exits_2_naming_it(disc_path, capsys, assignment, says):
    assert main(["run", str(disc_path), "--steps", "5", "--set", assignment]) == 2
    err = capsys.readouterr().err
    assert says in err and "--set" in err and "Traceback" not in err


def test_without_matplotlib_a_run_writes_everything_but_pictures(tmp_path, disc_path,
                                                                  monkeypatch, capsys):
    monkeypatch.setattr(extras, "has", lambda extra: extra != "plot")
    out = tmp_path / "d"
    png = tmp_path / "d.png"
    assert main(["run", str(disc_path), "--steps", "20", "--out", str(out), "--quiet",
                 "--png", str(png)]) == 0
    printed = capsys.readouterr().out
    assert f"picture {png} skipped: needs matplotlib (pip install 'morphogen[plot]')" in printed
    assert not png.exists() and (out / "embryo.npz").exists() and (out / "summary.json").exists()


def test_without_rerun_a_run_skips_its_recording(tmp_path, disc_path, monkeypatch, capsys):
    monkeypatch.setattr(extras, "has", lambda extra: extra != "record")
    rrd = tmp_path / "d.rrd"
    assert main(["run", str(disc_path), "--steps", "20", "--out", str(tmp_path / "d"),
                 "--quiet", "--rerun", str(rrd)]) == 0
    assert "recording skipped: needs rerun" in capsys.readouterr().out
    assert not rrd.exists() and (tmp_path / "d" / "embryo.npz").exists()


def test_a_genomes_own_recorder_block_is_skipped_without_rerun(tmp_path, disc_path,
                                                               monkeypatch, capsys):
    data = yaml.safe_load(disc_path.read_text())
    data["development"]["behaviours"] = {"recorder": {"path": "disc.rrd"}}
    genome = tmp_path / "disc.yaml"
    genome.write_text(yaml.safe_dump(data))
    monkeypatch.setattr(extras, "has", lambda extra: extra != "record")
    assert main(["run", str(genome), "--steps", "20", "--out", str(tmp_path / "d"),
                 "--quiet"]) == 0
    assert "recording skipped" in capsys.readouterr().out
    assert not (tmp_path / "d" / "disc.rrd").exists()
    assert np.load(tmp_path / "d" / "embryo.npz")["positions"].shape[1] == 2


def test_the_physical_phase_prints_no_pybullet_banner():
    done = subprocess.run([sys.executable, "-c", "import morphogen.physics.bullet; "
                           "print('imported')"], capture_output=True, text=True, check=True)
    assert done.stdout == "imported\n"
    assert "pybullet build time" not in done.stderr


def test_without_matplotlib_sweeps_and_searches_write_no_pictures(monkeypatch, capsys):
    from argparse import Namespace

    from morphogen.cli import plots_wanted

    assert plots_wanted(Namespace(no_plots=False)) is True
    assert plots_wanted(Namespace(no_plots=True)) is False
    monkeypatch.setattr(extras, "has", lambda extra: extra != "plot")
    assert plots_wanted(Namespace(no_plots=False)) is False
    assert "pictures skipped: needs matplotlib" in capsys.readouterr().out
