"""morphogen export RUN_DIR --mjcf | --urdf: the run's body as MuJoCo and PyBullet load it."""

from __future__ import annotations

import numpy as np
import pytest

import morphogen
from morphogen.cli import main
from morphogen.embryo import Embryo
from morphogen.pipeline import snapshot
from morphogen.snapshot import record

mujoco = pytest.importorskip("mujoco", reason="needs mujoco (pip install 'morphogen[mujoco]')")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "q"
    assert main(["run", "quadruped", "--out", str(out), "--quiet"]) == 0
    return out


def test_a_run_keeps_the_genome_it_grew_and_it_grows_the_same_embryo(run_dir):
    again = morphogen.develop(run_dir / "genome.yaml", seed=0)
    assert snapshot(again)["digest"] == record(Embryo.load(run_dir))["digest"]


def test_the_mjcf_of_a_run_loads_in_mujoco_with_its_bodies_and_muscles(run_dir, capsys):
    path = run_dir / "q.xml"
    assert main(["export", str(run_dir), "--mjcf", str(path)]) == 0
    assert str(path) in capsys.readouterr().out
    m = mujoco.MjModel.from_xml_path(str(path))
    tissue = np.load(run_dir / "embryo.npz")["column_tissue"]
    assert m.ngeom == 1 + len(tissue)        # the floor and every cell
    assert m.neq == 8 and m.nu > 0 and m.ntendon > m.nu
    assert np.isclose(m.body_mass.sum(), 0.03 * len(tissue))  # physics.cell_mass of each


def test_the_urdf_of_a_run_loads_in_pybullet(run_dir):
    from morphogen.physics.quiet import import_pybullet

    p = import_pybullet()
    path = run_dir / "q.urdf"
    assert main(["export", str(run_dir), "--urdf", str(path)]) == 0
    cid = p.connect(p.DIRECT)
    try:
        bid = p.loadURDF(str(path), flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        assert p.getNumJoints(bid, physicsClientId=cid) == 4
    finally:
        p.disconnect(physicsClientId=cid)


@pytest.mark.parametrize(("extra", "says"), [
    (["--mjcf", "x.xml", "--every", "2"], "--every and --recording go with --vtk"),
    (["--urdf", "x.urdf", "--vtk", "x.vtu"], "not allowed with argument"),
])
def test_bad_export_arguments_exit_2(run_dir, capsys, extra, says):
    try:
        code = main(["export", str(run_dir), *extra])
    except SystemExit as exc:
        code = exc.code
    assert code == 2 and says in capsys.readouterr().err


def test_a_folder_without_a_run_exits_2(tmp_path, capsys):
    assert main(["export", str(tmp_path), "--mjcf", str(tmp_path / "x.xml")]) == 2
    assert "no embryo.npz" in capsys.readouterr().err
