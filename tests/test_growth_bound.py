"""tools/growth_bound.py: a growth's wall time split into links, settling and the rest,
and the bound on the speed-up that faster links and settling alone can give."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from tool_module import load_tool

ROOT = Path(__file__).resolve().parents[1]
growth_bound = load_tool("growth_bound")


@pytest.fixture(scope="module")
def small_blob(tmp_path_factory) -> Path:
    data = yaml.safe_load((ROOT / "genomes" / "blob.yaml").read_text())
    data["development"].setdefault("limits", {})["max_cells"] = 40
    path = tmp_path_factory.mktemp("growth_bound") / "blob40.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_the_split_adds_up_finds_the_last_birth_and_bounds_the_revision(small_blob, tmp_path,
                                                                       capsys):
    import morphogen

    assert growth_bound.main(["--against", "HEAD", "--genome", str(small_blob), "--time", "1",
                              "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "growth_bound.json").read_text())
    for split in report["split"].values():
        parts = split["neighbours"] + split["settling_other"] + split["rest"]
        assert split["wall"] == pytest.approx(parts, rel=1e-9)
        assert min(split["neighbours"], split["settling_other"], split["rest"]) > 0
        assert split["cells"] == 40
        assert 0 < split["last_birth_step"] < split["steps"], "it settles after its last birth"
    rev = report["split"]["revision"]
    assert report["bound"] == pytest.approx(rev["wall"] / rev["rest"]) and report["bound"] > 1
    assert "at most" in capsys.readouterr().out
    data = yaml.safe_load(small_blob.read_text())
    data.pop("expect")
    last = rev["last_birth_step"]
    assert len(morphogen.develop(data, seed=0, steps=last).positions) == 40
    assert len(morphogen.develop(data, seed=0, steps=last - 1).positions) < 40


def test_bad_arguments_exit_2_naming_them(small_blob, tmp_path, capsys):
    for bad, named in ((["--time", "0"], "--time"),
                       (["--genome", str(tmp_path / "none.yaml")], "none.yaml"),
                       (["--against", "no-such-revision"], "no-such-revision")):
        args = ["--against", "HEAD", "--genome", str(small_blob), *bad]
        with pytest.raises(SystemExit) as exit_info:
            growth_bound.main(args)
        assert exit_info.value.code == 2
        assert named in capsys.readouterr().err
