"""The physical phase: unit checks, then the grown quadruped in the world.

The quadruped (``genomes/quadruped.yaml``, seed 0) is grown once per module.
Standing, walking and the ball are measured by ``tools/bench_physics.py``,
which prints every acceptance check of the physical phase with its value.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pybullet")

import morphogen
from morphogen.errors import GenomeError
from morphogen.physics import MuscleSchedule, PhysicalBody, PhysicsSettings, load_scene
from morphogen.physics.body import BONE, FLESH, HOOF, JOINT, MUSCLE
from morphogen.physics.compile import compile_body
from morphogen.physics.placement import rest_face, stable_rotation
from morphogen.physics.testing import quadruped

GENOME = str(Path(__file__).resolve().parents[1] / "genomes" / "quadruped.yaml")


@pytest.fixture(scope="module")
def embryo(quadruped0):
    return quadruped0


@pytest.fixture(scope="module")
def standing(embryo):
    return morphogen.behave(embryo, "floor", seconds=2.0, muscles=False)


def test_link_kinds():
    tissue = np.array([BONE, BONE, MUSCLE, MUSCLE, JOINT, HOOF, HOOF, MUSCLE, BONE], np.int8)
    links = [[0, 1], [2, 3], [4, 0], [5, 6], [0, 2], [2, 7], [4, 5], [1, 8]]
    b = PhysicalBody(np.zeros((9, 3)), links, tissue, [-1, -1, 0, 0, -1, -1, -1, 1, -1],
                     (MuscleSchedule(1.0), MuscleSchedule(1.0)),
                     module=[0, 0, 0, 0, 0, 0, 0, 0, 1]).validate()
    # bone-bone and joint-bone within a part are rigid, across parts a joint;
    # a muscle pulls on the bone it touches
    assert b.link_kind().tolist() == [BONE, MUSCLE, BONE, HOOF, MUSCLE, FLESH, FLESH, JOINT]
    assert b.link_group().tolist() == [-1, 0, -1, -1, 0, 1, -1, -1]


def test_bad_body_fields():
    with pytest.raises(ValueError, match="positions"):
        PhysicalBody(np.zeros((3, 2)), [], np.zeros(3, np.int8)).validate()
    with pytest.raises(ValueError, match="tissue"):
        PhysicalBody(np.zeros((2, 3)), [[0, 1]], [0, 7]).validate()
    with pytest.raises(ValueError, match="muscle_group"):
        PhysicalBody(np.zeros((2, 3)), [[0, 1]], [MUSCLE, MUSCLE], [0, 3],
                     (MuscleSchedule(1.0),)).validate()
    with pytest.raises(ValueError, match="module"):
        PhysicalBody(np.zeros((2, 3)), [[0, 1]], [0, 0], module=[0]).validate()
    with pytest.raises(ValueError, match="duty"):
        MuscleSchedule(1.0, duty=0.0)


def test_activation_is_smooth():
    s = MuscleSchedule(period=1.0, phase=0.25, amplitude=0.3, duty=0.5)
    t = np.linspace(0, 2, 4001)
    a = np.array([s.activation(v) for v in t])
    assert a.min() == 0.0 and a.max() == 1.0
    assert np.max(np.abs(np.diff(a))) < 0.02  # no jumps
    assert s.activation(0.5) == 1.0 and s.activation(0.1) == 0.0


def test_bad_scene_files(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("floor:\n  friction: -1\nball:\n  radius: 0.1\n  colour: red\n")
    with pytest.raises(GenomeError) as err:
        load_scene(bad)
    text = str(err.value)
    assert "bad.yaml:2: floor.friction" in text and "ball.colour: unknown key" in text
    (tmp_path / "tabs.yaml").write_text("floor: [1, 2\n")
    with pytest.raises(GenomeError, match=r"tabs\.yaml: line"):
        load_scene(tmp_path / "tabs.yaml")
    (tmp_path / "evil.yaml").write_text("!!python/object/apply:os.system ['true']\n")
    with pytest.raises(GenomeError):
        load_scene(tmp_path / "evil.yaml")
    with pytest.raises(GenomeError, match="no such scene file"):
        load_scene("nowhere")
    assert load_scene("stairs").stairs is not None and load_scene("ball").ball is not None


def test_stable_placement():
    # a tetrahedron with a long spike: it must rest on a face, COM inside it
    x = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [3, 3, 3.0]])
    y = x @ stable_rotation(x, "tall").T
    assert np.isclose(np.linalg.det(stable_rotation(x)), 1.0)
    low = np.isclose(y[:, 2], y[:, 2].min(), atol=1e-9)
    assert low.sum() >= 3


def test_rest_face_names_its_corners_and_its_tilt_from_upright():
    # a squat pyramid on a triangle: it rests on the triangle, whatever way it is turned
    base = np.array([[0.0, 0, 0], [2, 0, 0], [1, 2, 0]])
    x = np.vstack([base, [[1.0, 0.7, 0.6]]])
    face = rest_face(x)
    assert face.found and sorted(face.vertices.tolist()) == [0, 1, 2]
    assert face.tilt_deg == pytest.approx(0.0, abs=1e-9)
    a = np.radians(30.0)
    tilted = x @ np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]]).T
    face = rest_face(tilted)
    assert sorted(face.vertices.tolist()) == [0, 1, 2]
    assert face.tilt_deg == pytest.approx(30.0)
    y = tilted @ face.rotation.T
    assert np.allclose(y[:3, 2], y[:3, 2].min()) and y[3, 2] > y[0, 2]
    assert not rest_face(x[:3]).found


def test_skeleton_is_one_piece(embryo):
    """The structural fields make bone + joint one connected skeleton."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    body = compile_body(embryo)
    sk = (body.tissue == BONE) | (body.tissue == JOINT)
    i, j = body.links[:, 0], body.links[:, 1]
    inside = sk[i] & sk[j]
    adj = coo_matrix((np.ones(inside.sum()), (i[inside], j[inside])), shape=(body.n,) * 2)
    label = connected_components(adj, directed=False)[1]
    assert len(np.unique(label[sk])) == 1
    kind = body.link_kind()
    assert (kind == JOINT).sum() >= 4  # the hips: links between body and leg skeletons


def test_starfish(embryo, standing):
    m = standing.metrics
    s = morphogen.behave(embryo, "floor", seconds=2.0, bone=False, muscles=False).metrics
    assert not m["nan_or_explosion"] and not s["nan_or_explosion"]
    assert s["com_final_height"] <= 0.5 * m["com_final_height"]
    # it flattens at least over the splayed stance of its four hooves
    spread = s["footprint_area"] / m["footprint_area"]
    assert spread >= 1.0, f"starfish footprint only {spread:.2f}x the standing one"


def test_energy_decays_without_muscles(embryo):
    """Set down with its muscles relaxed, the body settles: its kinetic energy
    keeps falling second after second once gravity is in (ramped over 0.5 s;
    the body stands on hinged hips, so there is no landing: measured means per
    second on seed 0, 0.61, 0.59, 0.48, 0.39 mJ, and 0.19 mJ in the 8th)."""
    r = morphogen.behave(embryo, "floor", seconds=4.0, muscles=False)
    ke, t = r.kinetic_energy, r.times
    per_second = [ke[(t > k) & (t <= k + 1)].mean() for k in range(4)]
    assert per_second[3] < per_second[2] < per_second[1] <= per_second[0]
    assert per_second[3] < 0.75 * per_second[1]


def test_deterministic(embryo):
    a = morphogen.behave(embryo, "floor", seconds=1.0, seed=3)
    b = morphogen.behave(embryo, "floor", seconds=1.0, seed=3)
    assert np.array_equal(a.com, b.com)
    assert np.array_equal(a.final_positions, b.final_positions, equal_nan=True)
    c = morphogen.behave(embryo, "floor", seconds=1.0, seed=4)
    assert not np.array_equal(a.com, c.com)


def test_long_run_is_sane(embryo):
    """10 s of the gait without NaN or explosion (60 s in tools/bench_physics.py) on the
    first body of seeds 0-15, the seeds the gait was chosen on (docs/physics.md: all
    16 stay up, 13 walk a body length): seed 0, the module's embryo. The trot carries
    it over three quarters of a body length (1.73 m of 0.91 m) and it stays up."""
    m = morphogen.behave(embryo, "floor", seconds=10.0).metrics
    assert not m["nan_or_explosion"]
    assert m["distance"] >= 0.75 * m["body_length"], f"walked {m['distance']:.3f} m"
    assert m["com_final_height"] >= 0.8 * m["com_start"][2]


def test_softbody_backend_runs(embryo):
    m = morphogen.behave(embryo, "floor", seconds=0.5, muscles=False,
                         settings=PhysicsSettings(backend="softbody", solver_iterations=50,
                                                  placement="tall")).metrics
    assert m["backend"] == "softbody" and not m["nan_or_explosion"]
    # FIXED constraints give a little: 0.11 at most on seed 0 (0.07 before hinged hips)
    assert 0 < m["bone_max_strain"] < 0.15


def test_synthetic_body_builds():
    body = quadruped()
    assert (body.link_kind() == JOINT).sum() > 0
    m = morphogen.behave(body, "floor", seconds=0.3, muscles=False).metrics
    assert not m["nan_or_explosion"]


def test_bone_stays_rigid_when_the_flesh_dissolves(embryo):
    r = morphogen.behave(embryo, "floor", seconds=2.0, dissolve_flesh=True, muscles=False)
    m = r.metrics
    assert not m["nan_or_explosion"]
    assert m["bone_max_strain"] <= 0.01
    assert np.isnan(r.final_positions[compile_body(embryo).tissue == FLESH]).all()
    # the naked skeleton stands (acceptance: final COM height >= 80% of the start)
    assert m["com_final_height"] >= 0.8 * m["com_start"][2]


def test_long_bone_bodies_collide_at_every_end():
    """PyBullet keeps only 16 children of a compound shape: a rod of 30 bone cells
    (more than 16) must still rest on its ends, not sink through the floor."""
    from morphogen.physics.compound import MAX_COMPOUND_CHILDREN, collision_cells

    rod = np.zeros((30, 3))
    rod[:, 0] = np.arange(30.0)
    hit = collision_cells(rod)
    assert len(hit) == MAX_COMPOUND_CHILDREN and {0, 29} <= set(hit.tolist())
    tilted = rod @ np.array([[0.8, 0, -0.6], [0, 1, 0], [0.6, 0, 0.8]]).T
    body = PhysicalBody(positions=tilted, links=np.array([[k, k + 1] for k in range(29)]),
                        tissue=np.full(30, BONE, np.int8))
    r = morphogen.behave(body, "floor", seconds=1.5, muscles=False,
                         settings=PhysicsSettings(placement="upright"))
    radius = 0.5 * 0.05
    assert np.nanmin(r.final_positions[:, 2]) >= radius - 0.01


def test_cli_physics_writes_its_summary_and_pictures(tmp_path, capsys):
    from morphogen.cli import main

    out = tmp_path / "walk"
    assert main(["run", GENOME, "--physics", "floor", "--seconds", "0.5", "--out", str(out),
                 "--quiet"]) == 0
    physics = json.loads((out / "summary.json").read_text())["physics"]
    for key in ("scene", "sim_seconds", "wall_seconds", "body_length", "com_start",
                "com_end", "distance", "path_length", "straightness", "com_min_height",
                "com_final_height", "footprint_area", "bone_max_strain", "ball_displacement"):
        assert key in physics, key
    assert physics["scene"] == "floor" and physics["sim_seconds"] == 0.5
    assert (out / "track.png").stat().st_size > 0 and (out / "pose.png").stat().st_size > 0
    # the seed-0 quadruped stands on three hooves, tilted by its uneven legs
    placement = physics["placement"]
    assert placement["mode"] == "stable" and placement["stable_face"] is True
    assert placement["face_tissues"] == ["hoof"] * 3 and 0 < placement["tilt_deg"] < 45
    printed = capsys.readouterr().out
    assert "physics     floor" in printed and "placement   stable: rests on three hooves" in printed


def test_cli_physics_bad_input_exits_2_before_developing(tmp_path, capsys):
    from morphogen.cli import main

    bad = tmp_path / "scene.yaml"
    bad.write_text("floor: {friction: -1}\n")
    assert main(["run", GENOME, "--physics", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "floor.friction" in capsys.readouterr().err
    assert main(["run", GENOME, "--no-bone"]) == 2
    assert "need --physics" in capsys.readouterr().err
    assert main(["run", GENOME, "--physics", "floor"]) == 2
    assert "needs --out" in capsys.readouterr().err
    assert main(["run", GENOME.replace("quadruped", "blob"), "--physics", "floor", "--out",
                 str(tmp_path / "b")]) == 2
    assert "structural fields" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()



def test_walks_into_the_ball_and_moves_it(embryo):
    """The ball preset (radius 0.2 m, 2 kg, just ahead) is pushed along by the
    walking creature, which stays on its legs (measured: 0.70 m, COM 0.48 m)."""
    r = morphogen.behave(embryo, "ball", seconds=10.0)
    m = r.metrics
    assert m["ball_displacement"] >= 2 * load_scene("ball").ball.radius
    assert m["com_final_height"] >= 0.8 * m["com_start"][2]


def test_cli_rerun_records_the_behaviour_pose_by_pose(tmp_path, capsys):
    """``--rerun FILE --physics``: the poses go to FILE's ``.physics.rrd`` companion,
    in the development recording, one Points3D of every cell per frame."""
    pytest.importorskip("rerun")
    from morphogen.cli import main
    from morphogen.record.physics import companion_path
    from morphogen.record.readback import read_recording

    rrd = tmp_path / "q.rrd"
    # 300 steps: a young body, without legs yet, is enough to record its poses
    assert main(["run", GENOME, "--out", str(tmp_path), "--steps", "300", "--physics", "floor",
                 "--seconds", "0.5", "--rerun", str(rrd), "--quiet"]) == 0
    dev, phys = read_recording(rrd), read_recording(companion_path(rrd))
    assert phys.recording_id == dev.recording_id
    cells = phys.series[("/physics/cells", "Points3D:positions")].values
    assert len(cells) == 121  # 0.5 s at 240 frames a second, both ends included
    n = json.loads((tmp_path / "summary.json").read_text())["physics"]["cells"]
    assert {len(v) for v in cells} == {n}
    final = np.load(tmp_path / "physics.npz")["final_positions"]
    assert np.allclose(np.asarray(cells[-1].to_numpy(zero_copy_only=False).tolist()),
                       final[np.all(np.isfinite(final), axis=1)])


def test_horseshoes_widen_the_hooves_the_floor_carries(embryo):
    """horseshoe 2: hoof cells collide as spheres of twice the cell radius, the body
    is set down on them, and after a second on the floor the hooves rest at that
    radius (PyBullet holds the wider sphere up), the body still upright."""
    from morphogen.physics.plan import make_plan

    settings = embryo.genome.physics.model_copy(update={"horseshoe": 2.0})
    body = compile_body(embryo)
    plan = make_plan(body, settings, dissolve_flesh=False, rng=np.random.default_rng(0))
    hoof = plan.tissue == HOOF
    assert np.allclose(plan.radii[hoof], 2 * plan.radius)
    assert np.allclose(plan.radii[~hoof], plan.radius)
    assert np.min(plan.x0[:, 2] - plan.radii) == pytest.approx(0.0, abs=1e-12)
    result = morphogen.behave(embryo, "floor", seconds=1.0, muscles=False, settings=settings)
    assert not result.metrics["nan_or_explosion"]
    feet = result.final_positions[body.tissue == HOOF, 2]
    assert np.nanmin(feet) == pytest.approx(2 * plan.radius, rel=0.15)
    assert result.metrics["com_final_height"] > 0.8 * result.metrics["com_start"][2]


def test_a_run_that_blows_up_is_run_again_with_twice_the_substeps():
    # a Fig. 6 body (body g_max 7, legs 6, seed 15) of the genome before hinged hips
    # (legs headed straight down by the hop counters, muscle from the leg, the trot of
    # 0.3 s at 35% duty on the clock, spring hips) whose trot blows up at 0.13 s with 4
    # substeps and not with 8
    import yaml

    genome = yaml.safe_load(Path(GENOME).read_text())
    modules = genome["development"]["modules"]
    modules["body"]["behaviours"]["gradients"]["g_max"] = 7
    for limb in ("short_limb", "long_limb"):
        modules[limb]["behaviours"]["gradients"] = {
            **modules[limb]["behaviours"]["gradients"], "g_max": 6}
        division = modules[limb]["division"] = dict(modules[limb]["division"])
        division["polarity"] = dict(division["polarity"], outward=1.0, frame="gradient",
                                    heading={"N": 1, "S": -1})
        genome["body"][limb] = dict(genome["body"][limb], matched_muscle={"take": "muscle"})
    genome["controller"]["gait"].update(period=0.3, duty=0.35)
    genome["controller"].pop("legs")   # the clock
    genome["physics"] = {"joints": "spring"}
    embryo = morphogen.develop(genome, seed=15)
    settings = embryo.genome.physics
    once = morphogen.behave(embryo, "stairs", seconds=0.3,
                            settings=settings.model_copy(update={"refine": 0})).metrics
    assert once["nan_or_explosion"] and once["substeps"] == 4 and once["refined"] == []
    refined = morphogen.behave(embryo, "stairs", seconds=0.3).metrics
    assert not refined["nan_or_explosion"] and refined["sim_seconds"] == pytest.approx(0.3)
    assert refined["substeps"] == 8
    assert [r["substeps"] for r in refined["refined"]] == [4]
    assert refined["refined"][0]["stopped_at"] == once["sim_seconds"]
    assert refined["refined"][0]["exploded_cells"] == once["exploded_cells"]
