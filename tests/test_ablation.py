"""Ablation (morphogen/ablation.py, run --ablate) and regeneration (reversible quorum,
limbs regrown from their sockets)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import morphogen
from morphogen.ablation import develop_with_cuts, parse_cuts, select
from morphogen.cli import main
from morphogen.errors import GenomeError
from morphogen.expect import module_pieces
from morphogen.scheduler import Simulation

ROOT = Path(__file__).resolve().parents[1]
REGIONS = ROOT / "genomes" / "regions.yaml"
QUADRUPED = ROOT / "genomes" / "quadruped.yaml"


@pytest.mark.parametrize("selectors, ats, message", [
    (["body"], [], "in pairs"),
    (["body"], ["0"], r"a step in \[1, 3000\)"),
    (["body"], ["later"], "a step in"),
    (["body", "x>0"], ["end", "40"], "only the last cut"),
    (["body", "x>0"], ["50", "40"], "in order"),
    (["x>>0"], ["end"], "a half-space is"),
])
def test_bad_cuts_are_refused_naming_the_flag(selectors, ats, message):
    with pytest.raises(GenomeError, match=message):
        parse_cuts(selectors, ats, 3000)


def test_bad_cuts_exit_2(tmp_path, capsys):
    assert main(["run", str(REGIONS), "--ablate", "tail", "--at", "5", "--quiet"]) == 2
    assert "not a module (body), a cell type" in capsys.readouterr().err
    assert main(["run", str(REGIONS), "--ablate", "x>0", "--at", "9999", "--quiet"]) == 2
    assert "--at '9999'" in capsys.readouterr().err


def test_selectors_name_modules_types_and_half_spaces_of_the_body():
    sim = Simulation(QUADRUPED, seed=0)
    sim.run(400)
    n = sim.state.n
    assert select(sim, "body").sum() == np.sum(sim.state.column("module") == 0)
    assert select(sim, "body.WN*").sum() > 0
    ahead, behind = select(sim, "x>0"), select(sim, "x<0")
    assert not np.any(ahead & behind) and 0.3 * n < ahead.sum() < 0.7 * n
    # the body's own frame: the front half holds the F source, the back half the B source
    assert sim.state.column("source:F")[ahead].any()
    assert sim.state.column("source:B")[behind].any()


def test_a_cut_mid_development_is_deterministic_and_recorded(tmp_path, capsys):
    from morphogen.record.readback import read_recording

    runs = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        rerun = ["--rerun", str(out / "cut.rrd")] if k == 0 else []
        assert main(["run", str(REGIONS), "--ablate", "x>1", "--at", "150", "--out", str(out),
                     "--quiet", *rerun]) == 0
        runs.append(out)
    a, b = (np.load(r / "embryo.npz")["positions"] for r in runs)
    np.testing.assert_array_equal(a, b)
    summary = json.loads((runs[0] / "summary.json").read_text())
    record = summary["ablation"][0]
    assert record["step"] == 150 and record["selector"] == "x>1"
    assert record["cells_removed"] > 0 and record["cells_at_end"] == 600
    assert "ablation    step 150: x>1 cut" in capsys.readouterr().out
    # the recording: the cut and the regrowth as events, the removed cells' last
    # positions, and the whole run (one end, after the regrowth)
    rec = read_recording(runs[0] / "cut.rrd")
    events = rec.series[("/events", "TextLog:text")]
    end = summary["steps"]
    assert events.steps == [150, end]
    cut, regrown = (v.to_pylist()[0] for v in events.values)
    assert cut.startswith(f"step 150: x>1 cut {record['cells_removed']} cells, ")
    assert regrown.startswith(f"step {end}: regrown to 600 cells, {end - 150} steps after")
    removed = rec.latest("/events/removed", "Points3D:positions")
    assert removed.shape == (record["cells_removed"], 3)
    assert len(rec.latest("/cells", "Points3D:positions")) == 600
    assert rec.latest("/log/run", "TextLog:text") == [
        f"finished after {end} steps ({summary['stop_reason']}): 600 cells, "
        f"{summary['n_links']} links"]


def test_a_body_cut_in_half_grows_back_with_all_its_regions():
    whole = morphogen.develop(REGIONS, seed=1)
    sim = Simulation(REGIONS, seed=1)
    after, records = develop_with_cuts(sim, parse_cuts(["x>0"], ["end"], 3000))
    assert 0.4 * whole.n_cells < records[0]["cells_removed"] < 0.6 * whole.n_cells
    assert after.n_cells == whole.n_cells
    types = set(np.unique(whole.cell_type))
    assert types <= set(np.unique(after.cell_type))
    f0 = np.bincount(whole.cell_type, minlength=len(whole.type_names)) / whole.n_cells
    f1 = np.bincount(after.cell_type, minlength=len(after.type_names)) / after.n_cells
    assert np.median(np.abs(f0 - f1)[sorted(types)]) < 0.06


def test_reversible_quorum_lets_stopped_cells_divide_again():
    from morphogen.plugins.gradients import GradientParams, quorum_stop

    g = np.array([[2], [5], [6]])
    stopped = np.array([True, False, True])
    once = GradientParams(g_max=5)
    again = GradientParams(g_max=5, quorum="reversible")
    assert quorum_stop(g, stopped, once).tolist() == [True, True, True]
    assert quorum_stop(g, stopped, again).tolist() == [False, True, True]


def test_an_ablated_limb_regrows_from_its_socket():
    # the shipped quadruped regrows its legs (grn.retrigger), with its body's quorum
    # irreversible as shipped
    sim = Simulation(QUADRUPED, seed=0)
    whole = sim.run()
    assert len(module_pieces(whole, ["short_limb", "long_limb"], 5)) == 4
    long_before = [len(p) for p in module_pieces(whole, ["long_limb"], 5)]
    removed = sim.remove_cells(select(sim, "long_limb"))
    assert removed == sum(long_before)
    assert len(module_pieces(sim.embryo(), ["long_limb"], 5)) == 0
    after = sim.run(sim.step + 4000)
    regrown = [len(p) for p in module_pieces(after, ["long_limb"], 5)]
    assert len(regrown) == 2, regrown
    for cells in regrown:
        assert 0.75 * min(long_before) <= cells <= 1.25 * max(long_before), (regrown,
                                                                             long_before)
