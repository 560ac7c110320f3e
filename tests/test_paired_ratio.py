"""tools/paired_ratio.py: two genomes' mean distances on the same bodies, with a paired
bootstrap interval."""

from __future__ import annotations

import json

import numpy as np
import pytest
from tool_module import load_tool

paired_ratio = load_tool("paired_ratio")


def _file(tmp_path, name: str, distances, walks=None) -> object:
    rows = [{"seed": 48 + k, "distance_m": float(d),
             "walks": bool(walks[k]) if walks else bool(d > 1),
             "com_start": 0.5, "com_min": 0.3 if d < 0.2 else 0.45}
            for k, d in enumerate(distances)]
    path = tmp_path / name / "walk_seeds.json"
    path.parent.mkdir()
    path.write_text(json.dumps({"rows": rows}))
    return path


def test_twice_as_far_on_every_body_is_2x_with_a_tight_interval(tmp_path, capsys):
    rng = np.random.default_rng(0)
    a = rng.uniform(0.5, 2.0, 32)
    first, second = _file(tmp_path, "a", a), _file(tmp_path, "b", 2 * a)
    out = paired_ratio.compare(paired_ratio.load_rows(first), paired_ratio.load_rows(second))
    assert out["ratio"] == pytest.approx(2.0)
    assert out["interval"][0] == pytest.approx(2.0) and out["interval"][1] == pytest.approx(2.0)
    assert out["farther"] == 32 and len(out["blocks"]) == 2
    assert paired_ratio.main([str(first), str(second)]) == 0
    assert "2.00×" in capsys.readouterr().out


def test_noise_without_a_gain_gives_an_interval_around_one(tmp_path):
    rng = np.random.default_rng(1)
    a, b = rng.uniform(0.0, 2.0, 64), rng.uniform(0.0, 2.0, 64)
    out = paired_ratio.compare(paired_ratio.load_rows(_file(tmp_path, "a", a)),
                               paired_ratio.load_rows(_file(tmp_path, "b", b)))
    low, high = out["interval"]
    assert low < out["ratio"] < high and low < 1.0 < high
    assert out["walks"] == [int((a > 1).sum()), int((b > 1).sum())]
    assert out["falls"] == [int((a < 0.2).sum()), int((b < 0.2).sum())]


def test_files_without_shared_seeds_or_rows_are_refused(tmp_path):
    first = _file(tmp_path, "a", [1.0, 2.0])
    other = tmp_path / "c" / "walk_seeds.json"
    other.parent.mkdir()
    other.write_text(json.dumps({"rows": [{"seed": 7, "distance_m": 1.0, "walks": True,
                                           "com_start": 0.5, "com_min": 0.5}]}))
    with pytest.raises(SystemExit, match="share no development seed"):
        paired_ratio.compare(paired_ratio.load_rows(first), paired_ratio.load_rows(other))
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    with pytest.raises(SystemExit, match=r"not a walk_seeds\.json"):
        paired_ratio.load_rows(broken)
    partial = tmp_path / "partial.json"
    partial.write_text(json.dumps({"rows": [{"seed": 1, "walks": True}]}))
    with pytest.raises(SystemExit, match="row 0 has no distance_m"):
        paired_ratio.load_rows(partial)
