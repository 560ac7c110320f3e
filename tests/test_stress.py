"""The stability stress scenes that fit CI time (tools/stress.py runs them at full size).

Each scene, with each integrator, either stays stable (finite, no linked pair closer
than r_c/2, the energy of a relaxation never rising within a step) or stops with a
SimulationError that names the step, the worst cells and a suggested dt and carries
the last good state; some scenes require one of the two (explicit Euler must stop on
stiff springs, the implicit method must not).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from tool_module import load_tool

ROOT = Path(__file__).resolve().parents[1]
stress = load_tool("stress")

SCENES = {scene.name: scene for scene in stress.scenes("ci")}
CASES = [(name, method) for name, scene in SCENES.items() for method in scene.methods]


@pytest.mark.parametrize(("name", "method"), CASES, ids=[f"{n}-{m}" for n, m in CASES])
def test_stress_scene_is_stable_or_stops_with_a_clear_error(name, method):
    row = stress.check(SCENES[name], method)
    assert row["outcome"] in ("stable", "stopped"), row["problems"]
    if row["outcome"] == "stopped":
        assert "worst cells" in row["error"] and "try dt" in row["error"]


def test_the_suite_covers_what_the_issue_asks():
    names = set(SCENES)
    for required in ("stiff_x1000", "dt_x10", "rc_near_re_relax", "tiny_delta", "steps_1e4"):
        assert required in names
    assert sum(name.startswith("extreme_") for name in names) >= 5
    assert SCENES["stiff_x1000"].expect["euler"] == "stopped"
    assert SCENES["dt_x10"].expect["implicit"] == "stable"


def test_the_stress_tool_runs_from_its_main_and_writes_json(tmp_path, capsys):
    import json

    assert stress.main(["--size", "ci", "--scenes", "tiny_delta", "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "stress.json").read_text())["rows"]
    assert {r["method"] for r in rows} == set(stress.METHODS)
    assert all(r["outcome"] == "stable" for r in rows)
    assert "| tiny_delta |" in capsys.readouterr().out
