"""Development among obstacles (plugins/environment.py): distances, forces, no cell inside."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from morphogen.plugins.environment import Environment, signed_distance

import morphogen
from morphogen.cli import main
from morphogen.scheduler import Simulation

ROOT = Path(__file__).resolve().parents[1]
WORLD = {"obstacles": [{"kind": "plane", "point": [0, 0, -2.0], "normal": [0, 0, 1]},
                       {"kind": "sphere", "centre": [3.5, 0, 0], "radius": 2.0},
                       {"kind": "box", "centre": [0, 4.0, 0], "size": [6, 1, 6]},
                       {"kind": "capsule", "a": [-4, -3, -2], "b": [-4, -3, 3],
                        "radius": 1.0}]}


def obstacles(world=WORLD):
    return Environment.model_validate(world).obstacles


def blob(cells: int = 150, world=WORLD, method: str = "euler") -> dict:
    genome = yaml.safe_load((ROOT / "genomes" / "blob.yaml").read_text())
    genome.pop("expect")
    genome["development"].setdefault("limits", {}).update(max_cells=cells, max_steps=700)
    genome["development"].setdefault("numerics", {})["method"] = method
    genome["development"]["behaviours"] = {"environment": world}
    return genome


def test_signed_distances_and_normals_of_every_kind():
    plane, sphere, box, capsule = obstacles()
    x = np.array([[0.0, 0.0, -3.0], [0.0, 0.0, 1.0]])
    d, n = signed_distance(plane, x)
    np.testing.assert_allclose(d, [-1.0, 3.0])
    np.testing.assert_allclose(n, [[0, 0, 1], [0, 0, 1]])
    d, n = signed_distance(sphere, np.array([[3.5, 0, 0.5], [3.5, 0, 5.0]]))
    np.testing.assert_allclose(d, [-1.5, 3.0])
    np.testing.assert_allclose(n[1], [0, 0, 1])
    d, n = signed_distance(box, np.array([[0, 4.2, 0], [0, 6.5, 0], [4, 6.5, 0]]))
    np.testing.assert_allclose(d, [-0.3, 2.0, np.hypot(1.0, 2.0)])
    np.testing.assert_allclose(n[0], [0, 1, 0])
    np.testing.assert_allclose(n[2], np.array([1.0, 2.0, 0]) / np.hypot(1.0, 2.0))
    d, n = signed_distance(capsule, np.array([[-4, -3, 0], [-4, -1, 1], [-4, -3, 5]]))
    np.testing.assert_allclose(d, [-1.0, 1.0, 1.0])
    np.testing.assert_allclose(n[2], [0, 0, 1])


def test_no_cell_centre_is_ever_inside_an_obstacle_and_the_blob_takes_their_shape():
    sim = Simulation(blob(), seed=2)
    worst = []

    def check(s):
        x = s.state.positions
        worst.append(min(float(signed_distance(o, x)[0].min()) for o in obstacles()))

    embryo = sim.run(progress=check)
    assert embryo.n_cells == 150
    assert min(worst) >= 0.0, f"a centre went {min(worst)} inside an obstacle"
    free = morphogen.develop(blob(world={"obstacles": []}), seed=2)
    # the floor flattens it: nothing below the plane's margin, lower than it grows free
    assert embryo.positions[:, 2].min() >= -2.0
    assert free.positions[:, 2].min() < embryo.positions[:, 2].min()


def test_the_jacobian_is_the_derivative_of_the_contact_force():
    from types import SimpleNamespace

    from morphogen.plugins import environment

    rng = np.random.default_rng(0)
    x = rng.uniform(-1.0, 1.0, (30, 3)) * [1, 1, 0.4] + [3.5, 0, 2.1]  # near the sphere's top
    env = Environment.model_validate({"obstacles": [WORLD["obstacles"][1]], "margin": 0.6})
    ctx = SimpleNamespace(params=env, positions=x)
    jac = environment.force_jacobian(ctx).toarray()
    f0 = environment.cell_forces(ctx).ravel()
    h = 1e-6
    numeric = np.zeros_like(jac)
    for k in range(x.size):
        moved = x.copy().ravel()
        moved[k] += h
        ctx.positions = moved.reshape(x.shape)
        numeric[:, k] = (environment.cell_forces(ctx).ravel() - f0) / h
    ctx.positions = x
    # Gauss-Newton: exact along the normal, the surface's curvature term dropped
    normal_part = np.allclose(np.diag(jac), np.diag(jac).clip(max=0))
    assert normal_part and np.allclose(jac, jac.T)
    assert np.all(np.linalg.eigvalsh(jac) <= 1e-9)
    touching = np.flatnonzero(np.abs(f0) > 0)
    assert len(touching) > 10
    radial = np.abs(jac - numeric)[np.ix_(touching, touching)].max()
    assert radial < 0.5 * env.stiffness


def test_the_implicit_method_runs_among_obstacles():
    embryo = morphogen.develop(blob(cells=60, method="implicit"), seed=0, steps=80)
    assert min(float(signed_distance(o, embryo.positions)[0].min())
               for o in obstacles()) >= 0.0


@pytest.mark.parametrize("world, field", [
    ({"obstacles": [{"kind": "sphere", "centre": [0, 0, 0], "radius": -1}]}, "radius"),
    ({"obstacles": [{"kind": "box", "centre": [0, 0, 0], "size": [1, 0, 1]}]}, "size"),
    ({"obstacles": [{"kind": "sphere", "centre": [0, 0], "radius": 1}]},
     "obstacles.0.centre: has 2 numbers, expected 3"),
    ({"obstacles": [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 0]}]},
     "obstacles.0.normal: must not be zero"),
    ({"obstacles": [{"kind": "cone", "centre": [0, 0, 0]}]}, "cone"),
])
def test_a_bad_environment_exits_2_naming_the_field(tmp_path, capsys, world, field):
    path = tmp_path / "world.yaml"
    path.write_text(yaml.safe_dump(world))
    code = main(["run", str(ROOT / "genomes" / "blob.yaml"), "--environment", str(path),
                 "--steps", "2", "--quiet", "--out", str(tmp_path / "out")])
    assert code == 2
    assert field in capsys.readouterr().err


def test_one_genome_grows_in_two_worlds_from_the_command_line(tmp_path, capsys):
    world = tmp_path / "floor.yaml"
    world.write_text(yaml.safe_dump({"obstacles": [WORLD["obstacles"][0]]}))
    genome = tmp_path / "g.yaml"
    genome.write_text(yaml.safe_dump(blob(cells=80, world={"obstacles": []})))
    for name, extra in (("free", []), ("floor", ["--environment", str(world)])):
        assert main(["run", str(genome), "--steps", "400", "--quiet",
                     "--out", str(tmp_path / name), *extra]) == 0
    free = np.load(tmp_path / "free" / "embryo.npz")["positions"]
    floor = np.load(tmp_path / "floor" / "embryo.npz")["positions"]
    assert free[:, 2].min() < -2.0 <= floor[:, 2].min()


def test_cells_sense_a_signal_and_legs_grow_toward_it(monkeypatch):
    from tool_module import load_tool

    tool = load_tool("polyphenism")
    below, ahead = (str(ROOT / w) for w in tool.WORLDS)
    monkeypatch.setattr(tool, "WORLDS", (below, ahead))
    row = tool.one(str(ROOT / "genomes" / "phototropic.yaml"), ahead, 0)
    assert row["legs"] == 4
    assert row["angle_to"][ahead] < 20 < 60 < row["angle_to"][below]


def test_a_heading_may_read_only_signals_the_environment_has(tmp_path):
    genome = yaml.safe_load((ROOT / "genomes" / "quadruped.yaml").read_text())
    polarity = genome["development"]["modules"]["long_limb"]["division"]["polarity"]
    polarity["heading"]["env:heat"] = -1.0
    polarity["frame"] = "gradient"  # reads signals
    signals = [{"name": "light", "at": [0, 0, 9]}]
    genome["development"]["behaviours"] = {"environment": {"signals": signals}}
    with pytest.raises(morphogen.GenomeError,
                       match=r"long_limb\.division\.polarity\.heading: 'env:heat'"):
        morphogen.load_genome(genome)
    signals.append({"name": "light", "at": [1, 0]})
    with pytest.raises(morphogen.GenomeError, match=r"signals\.1\.at: has 2 numbers"):
        morphogen.load_genome(genome)


def test_the_signal_column_is_each_cells_distance_to_it():
    genome = blob(cells=30, world={"signals": [{"name": "light", "at": [5.0, 0, 0]}]})
    embryo = morphogen.develop(genome, seed=0, steps=60)
    np.testing.assert_allclose(embryo.columns["env:light"],
                               np.linalg.norm(embryo.positions - [5.0, 0, 0], axis=1),
                               rtol=0, atol=0.5)


def test_the_grn_reads_a_signal_as_an_input():
    world = {"signals": [{"name": "light", "at": [30.0, 0, 0]}]}
    genome = blob(cells=150, world=world)
    genome["development"]["modules"]["body"]["behaviours"] = {"grn": {
        "segmentation": [{"name": "lit", "weights": {"env:light": -1.0}, "threshold": -30.0}],
        "identity": [{"name": "near", "all_of": ["lit"]}, {"name": "far", "all_of": ["!lit"]}]}}
    embryo = morphogen.develop(genome, seed=0, steps=300)
    near = np.array([embryo.type_names[t] == "body.near" for t in embryo.cell_type])
    distance = np.linalg.norm(embryo.positions - [30.0, 0, 0], axis=1)
    # cells move a little after the last expression stage of the run
    assert 0.2 < near.mean() < 0.8
    assert distance[near].max() < 30.5 and distance[~near].min() > 29.5
    genome["development"]["modules"]["body"]["behaviours"]["grn"]["segmentation"][0]["weights"] = {
        "env:heat": 1.0}
    with pytest.raises(morphogen.GenomeError,
                       match=r"segmentation\.0\.weights: 'env:heat' is not a signal"):
        morphogen.load_genome(genome)


def test_the_toward_check_measures_the_angle_of_each_limb_to_the_source():
    from types import SimpleNamespace

    from morphogen.plugins.environment import TowardCheck, toward_outcome

    # a body of 4 cells at the origin and one straight limb of 6 cells along +z
    body = [[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    limb = [[0.5, 0.5, 1.0 + k] for k in range(6)]
    links = [[4 + k, 5 + k] for k in range(5)]
    genome = morphogen.load_genome(blob(world={"signals": [
        {"name": "up", "at": [0.5, 0.5, 40.0]}, {"name": "side", "at": [40.0, 0.5, 2.0]}]}))
    embryo = SimpleNamespace(positions=np.array(body + limb), module=np.array([0] * 4 + [1] * 6),
                             module_names=("body", "limb"), links=np.array(links),
                             n_cells=10, genome=genome)
    up = toward_outcome(embryo, TowardCheck(kind="toward", modules=["limb"], signal="up",
                                            within=20))
    side = toward_outcome(embryo, TowardCheck(kind="toward", modules=["limb"], signal="side",
                                              within=20))
    assert up.passed and up.value == pytest.approx(0.0, abs=1e-6)
    assert not side.passed and 80 < side.value < 95
    assert not toward_outcome(embryo, TowardCheck(kind="toward", modules=["limb"], signal="heat",
                                           within=20)).passed
