"""tools/rebuild_locality.py: which tetrahedra stop being Delaunay when cells move, and
how much of a lattice and of a growth a rebuild would have to redo."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from tool_module import load_tool

ROOT = Path(__file__).resolve().parents[1]
rebuild_locality = load_tool("rebuild_locality")


def _points(seed: int, n: int = 300) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, 6.0, size=(n, 3))


def _sign(points, tets) -> float:
    a, b, c, d = (points[tets[0, k]] for k in range(4))
    return 1.0 if np.dot(b - a, np.cross(c - a, d - a)) > 0 else -1.0


@pytest.mark.parametrize("seed", range(3))
def test_a_fresh_triangulation_is_delaunay_and_a_moved_point_breaks_it_near_itself(seed):
    x = _points(seed)
    tets, neighbours = rebuild_locality.triangulation(x)
    sign = _sign(x, tets)
    assert not rebuild_locality.not_delaunay(x, tets, neighbours, sign).any()
    centre = int(np.argmin(np.linalg.norm(x - x.mean(axis=0), axis=1)))
    moved = x.copy()
    moved[centre] += 0.6
    bad = rebuild_locality.not_delaunay(moved, tets, neighbours, sign)
    assert bad.any()
    near = np.linalg.norm(moved - moved[centre], axis=1) < 4.0
    assert near[tets[bad]].any(axis=1).all(), "only tetrahedra near the moved point break"


def test_a_uniform_drift_counts_as_no_move():
    x = _points(0, 50)
    moves = rebuild_locality.relative_moves(x, x + np.array([0.3, -0.2, 0.1]))
    np.testing.assert_allclose(moves, 0.0, atol=1e-12)
    moves = rebuild_locality.relative_moves(x, np.where(np.arange(50)[:, None] == 7, x + 1, x))
    assert np.argmax(moves) == 7


def test_the_lattice_scene_reports_its_rebuilds(tmp_path, capsys):
    out = tmp_path / "locality"
    assert rebuild_locality.main(["--scene", "cubic", "--cells", "400", "--steps", "60",
                                  "--out", str(out)]) == 0
    rows = json.loads((out / "rebuild_locality.json").read_text())["cubic 400, 0"]
    assert rows, "the relaxing lattice rebuilds its links"
    for row in rows:
        assert row["born"] == 0 and row["cells"] == 400
        assert 0 <= row["moved_3q"] <= row["moved_half"] <= 1
        assert 0 < row["not_delaunay"] <= 1 and 0 < row["touched"] <= 1
    assert "| cubic 400, 0 |" in capsys.readouterr().out


def test_a_bad_scene_is_refused():
    with pytest.raises(SystemExit):
        rebuild_locality.main(["--scene", "no_such_file.yaml"])


def test_a_flat_genome_is_refused(capsys):
    with pytest.raises(SystemExit):
        rebuild_locality.main(["--scene", str(ROOT / "genomes" / "disc2d.yaml")])
    assert "need 3D" in capsys.readouterr().err
