"""``morphogen export RUN_DIR --vtk FILE.vtu [--every N]``: VTU files read back with meshio.

A run of a 2D genome (a vector column: GRN expression; several cell types) and
of a 3D one (gradients) is exported and read back; a recorded run is exported
as a series and its frames checked against the run grown to the same steps.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pytest

import morphogen
from morphogen.cli import main

ROOT = Path(__file__).resolve().parents[1]
GENOMES = ROOT / "genomes"
STEPS = 60


def _exit_code(argv: list[str]) -> int:
    """``morphogen ARGV``'s exit status (argparse exits through SystemExit)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


def _run(tmp_path: Path, name: str, record: bool = False) -> tuple[Path, morphogen.Embryo]:
    """Grow genomes/NAME.yaml for STEPS steps into tmp_path/NAME (recorded to
    NAME/rec.rrd, links every 10 steps, when asked)."""
    run_dir = tmp_path / name
    recorder = None
    if record:
        from morphogen.record import Recorder

        recorder = Recorder(run_dir / "rec.rrd", links_every=10)
    embryo = morphogen.develop(GENOMES / f"{name}.yaml", seed=0, steps=STEPS, recorder=recorder)
    if record:  # a column written after development, as the structure plugin's at birth
        embryo.columns["at_birth"] = np.arange(embryo.n_cells, dtype=np.int8) % 3
    embryo.save(run_dir)
    return run_dir, embryo


def _lines(mesh: meshio.Mesh) -> np.ndarray:
    """The mesh's line cells as sorted (E, 2) pairs, each pair sorted."""
    lines = mesh.cells_dict.get("line", np.empty((0, 2), np.int64))
    return np.unique(np.sort(np.asarray(lines), axis=1), axis=0)


def _assert_same_cells(mesh: meshio.Mesh, embryo: morphogen.Embryo, atol: float) -> None:
    n, dim = embryo.positions.shape
    assert mesh.points.shape == (n, 3)
    np.testing.assert_allclose(mesh.points[:, :dim], embryo.positions, rtol=0, atol=atol)
    if dim == 2:
        assert np.all(mesh.points[:, 2] == 0)
    assert set(mesh.point_data) == set(embryo.columns)
    for name, values in embryo.columns.items():
        got = mesh.point_data[name]
        assert got.shape == (n, *values.shape[1:]), name
        assert np.array_equal(got, values.astype(got.dtype)), name


@pytest.mark.parametrize("name", ["disc2d_regions", "gradients"])
def test_vtu_holds_every_cell_column_and_link(tmp_path, capsys, name):
    run_dir, embryo = _run(tmp_path, name)
    assert main(["export", str(run_dir), "--vtk", str(tmp_path / "e.vtu")]) == 0
    assert "e.vtu" in capsys.readouterr().out
    mesh = meshio.read(tmp_path / "e.vtu")
    _assert_same_cells(mesh, embryo, atol=0)
    assert set(embryo.gradients) <= set(mesh.point_data)
    vectors = [k for k, v in embryo.columns.items() if v.ndim > 1]
    assert vectors == (["expression:disc"] if name == "disc2d_regions" else [])
    for k in vectors:
        assert mesh.point_data[k].shape == embryo.columns[k].shape
    expected = np.unique(np.sort(embryo.links, axis=1), axis=0)
    assert len(expected) > 0
    assert np.array_equal(_lines(mesh), expected)
    assert list(mesh.cells_dict) == ["vertex", "line"]
    assert np.array_equal(mesh.cells_dict["vertex"].ravel(), np.arange(embryo.n_cells))
    names = {k.split(":", 1)[1]: int(v[0]) for k, v in mesh.field_data.items()
             if k.startswith("cell_type:")}
    assert names == {t: i for i, t in enumerate(embryo.type_names)}
    modules = {k.split(":", 1)[1] for k in mesh.field_data if k.startswith("module:")}
    assert modules == set(embryo.module_names)
    assert int(mesh.field_data["step"][0]) == STEPS


def test_series_every_n_steps_with_pvd_index(tmp_path, capsys):
    pytest.importorskip("rerun", reason="a series reads the recording: needs rerun-sdk "
                        "(pip install 'morphogen[record]')")
    run_dir, embryo = _run(tmp_path, "disc2d_regions", record=True)
    out = tmp_path / "series" / "disc.vtu"
    assert main(["export", str(run_dir), "--vtk", str(out), "--every", "25"]) == 0
    assert "disc.pvd" in capsys.readouterr().out
    pvd = ET.parse(out.with_suffix(".pvd")).getroot()
    assert pvd.get("type") == "Collection"
    sets = pvd.find("Collection").findall("DataSet")
    steps = [int(d.get("timestep")) for d in sets]
    files = [d.get("file") for d in sets]
    assert steps == [0, 25, 50, STEPS]
    assert files == [f"disc_{i:04d}.vtu" for i in range(4)]
    assert sorted(p.name for p in out.parent.iterdir()) == sorted([*files, "disc.pvd"])
    meshes = [meshio.read(out.parent / f) for f in files]
    for mesh, step in zip(meshes, steps, strict=True):
        assert int(mesh.field_data["step"][0]) == step
    # the last frame is the saved embryo (positions as recorded: float32), with the
    # column the recording lacks; the frames before it lack it
    _assert_same_cells(meshes[-1], embryo, atol=1e-5)
    assert "at_birth" not in meshes[-2].point_data
    assert np.array_equal(_lines(meshes[-1]), np.unique(np.sort(embryo.links, 1), axis=0))
    assert int(meshes[-1].field_data["links_step"][0]) == STEPS
    # step 25 is the run grown 25 steps; its links are those logged at step 20
    at25 = morphogen.develop(GENOMES / "disc2d_regions.yaml", seed=0, steps=25)
    assert meshes[0].points.shape[0] < at25.n_cells
    _assert_same_cells(meshes[1], at25, atol=1e-5)
    assert int(meshes[1].field_data["links_step"][0]) == 20
    at20 = morphogen.develop(GENOMES / "disc2d_regions.yaml", seed=0, steps=20)
    ids20, ids25 = at20.columns["id"], at25.columns["id"]
    expected = {tuple(sorted(p)) for p in ids20[at20.links].tolist()}
    got = {tuple(sorted(p)) for p in ids25[_lines(meshes[1])].tolist()}
    assert got == expected


def test_series_picks_the_named_recording(tmp_path):
    pytest.importorskip("rerun", reason="needs rerun-sdk (pip install 'morphogen[record]')")
    run_dir, _ = _run(tmp_path, "gradients", record=True)
    (run_dir / "rec.rrd").rename(tmp_path / "elsewhere.rrd")
    out = tmp_path / "g.vtu"
    assert main(["export", str(run_dir), "--vtk", str(out), "--every", "30"]) == 2
    assert main(["export", str(run_dir), "--vtk", str(out), "--every", "30",
                 "--recording", str(tmp_path / "elsewhere.rrd")]) == 0
    steps = [int(d.get("timestep")) for d in ET.parse(tmp_path / "g.pvd").iter("DataSet")]
    assert steps == [0, 30, 60]


@pytest.fixture(scope="module")
def small_run(tmp_path_factory) -> Path:
    run_dir = tmp_path_factory.mktemp("run") / "blob"
    morphogen.develop(GENOMES / "blob.yaml", seed=0, steps=20).save(run_dir)
    return run_dir


@pytest.mark.parametrize(("args", "says"), [
    (["{tmp}/nowhere", "--vtk", "{tmp}/a.vtu"], "nowhere: no such folder"),
    (["{tmp}/empty", "--vtk", "{tmp}/a.vtu"], "no embryo.npz"),
    (["{tmp}/bad", "--vtk", "{tmp}/a.vtu"], "not a saved embryo"),
    (["{run}/summary.json", "--vtk", "{tmp}/a.vtu"], "not a folder"),
    (["{run}", "--vtk", "{tmp}/a.txt"], "ending in .vtu"),
    (["{run}"], "one of the arguments --vtk --mjcf --urdf is required"),
    (["{run}", "--vtk", "{tmp}/a.vtu", "--every", "0"], "--every: expected an integer >= 1"),
    (["{run}", "--vtk", "{tmp}/a.vtu", "--every", "x"], "--every: expected an integer"),
    (["{run}", "--vtk", "{tmp}/a.vtu", "--recording", "{tmp}/r.rrd"], "add --every"),
    (["{run}", "--vtk", "{tmp}/a.vtu", "--every", "5"], "holds no recording"),
    (["{run}", "--vtk", "{tmp}/a.vtu", "--every", "5", "--recording", "{tmp}/r.rrd"],
     "r.rrd: no such file"),
    (["{run}", "--vtk", "{run}/embryo.npz/a.vtu"], "--vtk"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, small_run, args, says):
    (tmp_path / "empty").mkdir()
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "embryo.npz").write_text("not an archive")
    argv = [a.format(tmp=tmp_path, run=small_run) for a in args]
    assert _exit_code(["export", *argv]) == 2
    err = capsys.readouterr().err
    assert says in err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("morphogen")
    assert not (tmp_path / "a.vtu").exists()


def test_series_without_rerun_names_the_extra(tmp_path, capsys, small_run, monkeypatch):
    from morphogen.record import viewer

    monkeypatch.setattr(viewer, "rerun_missing",
                        lambda: "needs rerun-sdk: pip install 'morphogen[record]'")
    (small_run / "rec.rrd").write_bytes(b"RRF2")
    try:
        assert main(["export", str(small_run), "--vtk", str(tmp_path / "a.vtu"),
                     "--every", "5"]) == 2
    finally:
        (small_run / "rec.rrd").unlink()
    assert "morphogen[record]" in capsys.readouterr().err


def test_two_recordings_are_named(tmp_path, capsys, small_run):
    for name in ("a.rrd", "sub/b.rrd"):
        (small_run / name).parent.mkdir(exist_ok=True)
        (small_run / name).write_bytes(b"RRF2")
    (small_run / "a.physics.rrd").write_bytes(b"RRF2")   # poses: not a development recording
    try:
        assert main(["export", str(small_run), "--vtk", str(tmp_path / "a.vtu"),
                     "--every", "5"]) == 2
    finally:
        for name in ("a.rrd", "sub/b.rrd", "a.physics.rrd"):
            (small_run / name).unlink()
    err = capsys.readouterr().err
    assert "2 recordings" in err and "a.rrd" in err and "b.rrd" in err


def test_embryo_load_is_what_save_wrote(tmp_path):
    run_dir, embryo = _run(tmp_path, "disc2d_regions")
    loaded = morphogen.Embryo.load(run_dir)
    for name in ("positions", "links", "cell_type", "module"):
        assert np.array_equal(getattr(loaded, name), getattr(embryo, name)), name
    assert (loaded.type_names, loaded.module_names) == (embryo.type_names, embryo.module_names)
    assert set(loaded.columns) == set(embryo.columns)
    for name, values in embryo.columns.items():
        assert loaded.columns[name].dtype == values.dtype
        assert np.array_equal(loaded.columns[name], values), name
    assert set(loaded.gradients) == set(embryo.gradients)
    assert (loaded.step, loaded.seed, loaded.stop_reason) == (STEPS, 0, embryo.stop_reason)
    assert loaded.summary()["n_links"] == embryo.summary()["n_links"]
    with pytest.raises(FileNotFoundError):
        morphogen.Embryo.load(tmp_path)
