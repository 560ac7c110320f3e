"""The morphogen command and the cost of importing morphogen."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from morphogen.cli import main
from morphogen.genome import genome_schema

QUADRUPED = Path(__file__).resolve().parents[1] / "genomes" / "quadruped.yaml"

ROOT = Path(__file__).resolve().parents[1]


def test_run_writes_the_embryo_and_prints_a_summary(tmp_path, disc_path, capsys):
    out = tmp_path / "disc"
    assert main(["run", str(disc_path), "--seed", "2", "--steps", "60", "--out", str(out),
                 "--profile"]) == 0
    printed = capsys.readouterr().out
    assert "cells" in printed and "profile" in printed and "mechanics" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 2 and summary["steps"] == 60 and summary["dimensions"] == 2
    data = np.load(out / "embryo.npz")
    assert data["positions"].shape == (summary["n_cells"], 2)
    assert data["links"].shape == (summary["n_links"], 2)
    assert "column_parent" in data.files and "column_birth_step" in data.files


def test_bad_arguments_exit_2(disc_path, capsys):
    for argv in (["run", str(disc_path), "--seed", "-1"], ["run", str(disc_path), "--steps", "0"],
                 ["run", str(disc_path), "--steps", "many"], ["frobnicate"], []):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
        assert code == 2, argv
        assert "Traceback" not in capsys.readouterr().err


def test_schema_matches_the_shipped_file_and_covers_plugins(capsys):
    assert main(["schema"]) == 0
    printed = json.loads(capsys.readouterr().out)
    shipped = json.loads((ROOT / "genomes" / "genome.schema.json").read_text())
    assert printed == shipped, "regenerate with: morphogen schema --out genomes/genome.schema.json"
    assert printed == genome_schema()
    text = json.dumps(printed)
    for key in ("r_c", "ModuleBehaviours", "adhesion", "division", "links"):
        assert key in text


def test_every_field_of_the_schema_has_a_description():
    def walk(node, path):
        if isinstance(node, dict):
            for name, prop in node.get("properties", {}).items():
                assert "description" in prop, f"{path}.{name} has no description"
            for key, value in node.items():
                walk(value, f"{path}.{key}")
        elif isinstance(node, list):
            for i, value in enumerate(node):
                walk(value, f"{path}[{i}]")

    walk(genome_schema(), "schema")


def test_plugins_lists_builtins_with_hooks(capsys):
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    assert "adhesion  [builtin" in out and "cell_forces" in out and "update_links" in out


def test_growing_blob_imports_no_heavy_dependency(blob_path):
    code = (
        "import sys, morphogen\n"
        f"morphogen.develop({str(blob_path)!r}, seed=0, steps=30)\n"
        "heavy = [m for m in ('pybullet', 'rerun', 'dask', 'matplotlib', 'numba') "
        "if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip() == ""


def test_console_script_is_installed(disc_path):
    script = Path(sys.executable).parent / "morphogen"
    result = subprocess.run([str(script), "validate", str(disc_path)], capture_output=True,
                            text=True)
    assert result.returncode == 0 and "ok" in result.stdout


def test_the_physical_phase_is_skipped_without_physics(tmp_path):
    """A run that asks for no physical phase loads no physics engine, even for a
    genome with structural fields and a physics block, and writes no physics."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from morphogen.cli import main\n"
        f"assert main(['run', {str(QUADRUPED)!r}, '--out', {str(tmp_path)!r}, '--quiet']) == 0\n"
        "print([m for m in ('pybullet', 'morphogen.physics.bullet', 'morphogen.physics.simulate')"
        " if m in sys.modules])\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip().splitlines()[-1] == "[]"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert "physics" not in summary and "structure" in summary
    # the compiled body's columns are written beside the embryo's, from the same tissues
    with np.load(tmp_path / "embryo.npz") as saved:
        tissue, group = saved["column_tissue"], saved["column_muscle_group"]
    counts = np.bincount(tissue, minlength=5).tolist()
    assert counts == list(summary["structure"]["tissues"].values())
    assert group.max() + 1 == len(summary["structure"]["muscle_groups"])


def test_a_reader_that_goes_away_stops_the_listing_quietly(monkeypatch, capsys):
    """``morphogen plugins | head``: once the reader has gone, writing to the pipe fails
    (EPIPE); the command ends there without a word on stderr and exits 0."""
    import io

    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader went away
    pipe = io.TextIOWrapper(io.FileIO(write_end, "w"), write_through=True)
    monkeypatch.setattr(sys, "stdout", pipe)
    try:
        assert main(["plugins"]) == 0
    finally:
        monkeypatch.undo()
        pipe.close()
    assert capsys.readouterr().err == ""
