"""tools/fig6_report.py on the Fig. 6 sweep's results (docs/fig6_results.csv): the
tables, statistics and pictures it writes agree with the rows."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest
from tool_module import load_tool

ROOT = Path(__file__).resolve().parents[1]
fig6_report = load_tool("fig6_report")


def test_the_report_of_the_shipped_sweep_agrees_with_its_rows(tmp_path, capsys):
    # the sweep of the shipped quadruped (version 2: its columns name version-2 paths)
    shutil.copy(ROOT / "docs" / "fig6_results.csv", tmp_path / "results.csv")
    assert fig6_report.main([str(tmp_path)]) == 0
    for name in ("fig6_heatmaps.png", "fig6_lines.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = (tmp_path / "fig6_report.md").read_text()
    assert text.strip() == capsys.readouterr().out.strip()
    with open(tmp_path / "results.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["status"] == "ok"]
    assert text.startswith(f"{len(rows)} successful evaluations")
    mine = [float(r["fitness"]) for r in rows
            if r[fig6_report.BODY] == "8" and r[fig6_report.LIMB] == "14"]
    line = next(x for x in text.splitlines() if x.startswith("| 8 |"))
    assert line.split(" | ")[5].startswith(f"{sum(mine) / len(mine):.2f} ± ")

    from scipy import stats

    rho, p = stats.spearmanr([int(r[fig6_report.BODY]) for r in rows],
                             [float(r["fitness"]) for r in rows])
    assert f"Spearman rho = {rho:+.2f}, p = {p:.2g} (n = {len(rows)})" in text


def test_a_folder_that_is_not_a_body_by_limb_sweep_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as empty:
        fig6_report.main([str(tmp_path)])
    assert empty.value.code == 2 and "no results.csv" in capsys.readouterr().err
    (tmp_path / "results.csv").write_text("key,status,fitness\n0,ok,1.0\n")
    with pytest.raises(SystemExit, match="not a body x limb sweep"):
        fig6_report.main([str(tmp_path)])


def test_a_sweep_of_a_version_1_genome_names_version_1_paths_and_reports_alike(
        tmp_path, capsys):
    text = (ROOT / "docs" / "fig6_results.csv").read_text()
    header, rest = text.split("\n", 1)
    v1 = header.replace(fig6_report.BODY, fig6_report.BODY_V1).replace(
        "development.modules.", "modules.")
    assert fig6_report.BODY_V1 in v1.split(",") and fig6_report.LIMB_V1 in v1.split(",")
    for folder, head in (("v2", header), ("v1", v1)):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "results.csv").write_text(head + "\n" + rest)
        assert fig6_report.main([str(tmp_path / folder)]) == 0
    capsys.readouterr()
    assert ((tmp_path / "v1" / "fig6_report.md").read_text()
            == (tmp_path / "v2" / "fig6_report.md").read_text())
