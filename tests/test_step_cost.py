"""tools/step_cost.py: the milliseconds of a step at a fixed size, against a revision."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from tool_module import load_tool

ROOT = Path(__file__).resolve().parents[1]
step_cost = load_tool("step_cost")


def test_a_step_at_a_fixed_size_is_timed_per_stage_for_both_versions(tmp_path, capsys):
    data = yaml.safe_load((ROOT / "genomes" / "blob.yaml").read_text())
    data["development"].setdefault("limits", {})["max_cells"] = 12  # a short warm-up growth
    genome = tmp_path / "blob12.yaml"
    genome.write_text(yaml.safe_dump(data, sort_keys=False))
    assert step_cost.main(["--against", "HEAD", "--genome", str(genome), "--cells", "12",
                           "--steps", "5", "--repeats", "1", "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "step_cost.json").read_text())
    assert report["cells"] == 12 and report["steps"] == 5
    for times in report["ms_per_step"].values():
        stages = sum(v for k, v in times.items() if k != "step")
        assert 0 < stages <= times["step"]
        assert times["division"] > 0 and times["mechanics"] > 0
    assert "| step |" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["--cells", "1"], "--cells"),
    (["--genome", "no/such.yaml"], "no genome file"),
    (["--against", "no-such-revision"], "no-such-revision"),
])
def test_bad_arguments_exit_2_naming_them(args, message, tmp_path, capsys):
    argv = ["--against", "HEAD", "--out", str(tmp_path), *args]
    if args[0] == "--against":
        argv = ["--out", str(tmp_path), *args]
    with pytest.raises(SystemExit) as exc:
        step_cost.main(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
