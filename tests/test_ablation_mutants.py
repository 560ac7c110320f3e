"""morphogen.ablation on cells placed by hand and on a development that only counts
its steps: what each selector takes, the body frame's axes, every refusal of
``--ablate``/``--at``, and the order of the runs and records of a cut
(``make mutants``, docs/reliability.md)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from morphogen.ablation import Cut, body_frame, develop_with_cuts, parse_cuts, select
from morphogen.errors import GenomeError
from morphogen.frames import body_axes

OFFSET = np.array([10.0, 10.0, 10.0])
#: cells at the centre ± each lab axis: +x, -x, +y, -y, +z, -z
STAR = OFFSET + np.array([(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1),
                          (0, 0, -1)], dtype=np.float64)


class State:
    def __init__(self, positions, columns):
        self.positions = np.asarray(positions, dtype=np.float64)
        self.columns = dict(columns)

    def column(self, name):
        return self.columns[name]


def sim_of(positions, module=None, cell_type=None, sources=None, module_names=("body",),
           type_names=("body.W",), max_steps=100):
    """What select and body_frame read of a run: positions, columns, genome, type names."""
    x = np.asarray(positions, dtype=np.float64)
    n = len(x)
    columns = {"module": np.zeros(n, np.int64) if module is None else np.asarray(module),
               "cell_type": np.zeros(n, np.int64) if cell_type is None
               else np.asarray(cell_type)}
    for letter, cells in (sources or {}).items():
        flags = np.zeros(n, bool)
        flags[list(cells)] = True
        columns[f"source:{letter}"] = flags
    genome = SimpleNamespace(dimensions=x.shape[1], module_names=list(module_names),
                             development=SimpleNamespace(
                                 limits=SimpleNamespace(max_steps=max_steps)))
    return SimpleNamespace(state=State(x, columns), genome=genome, type_names=list(type_names))


# the body faces lab +y (B at -y, F at +y) and stands up along lab +z
FACING_Y = {"F": [2], "B": [3], "N": [4], "S": [5]}


def test_the_body_frame_turns_the_lab_into_ahead_side_and_up():
    frame = body_frame(sim_of(STAR, sources=FACING_Y))
    # ahead = +y, up = +z, side = up x ahead = -x
    np.testing.assert_allclose(frame, [(0, -1, 0), (0, 1, 0), (1, 0, 0), (-1, 0, 0),
                                       (0, 0, 1), (0, 0, -1)], atol=1e-12)


def test_the_body_frame_averages_a_source_of_several_cells():
    sim = sim_of(STAR, sources={**FACING_Y, "F": [0, 2]})
    axes = body_axes(STAR[5], STAR[4], (STAR[0] + STAR[2]) / 2, STAR[3])
    np.testing.assert_allclose(body_frame(sim), (STAR - STAR.mean(axis=0)) @ axes, atol=1e-12)


def test_without_the_sources_the_frame_is_the_lab_centred():
    centred = STAR - OFFSET
    np.testing.assert_allclose(body_frame(sim_of(STAR)), centred)
    missing_b = {k: v for k, v in FACING_Y.items() if k != "B"}
    np.testing.assert_allclose(body_frame(sim_of(STAR, sources=missing_b)), centred)
    empty_b = {**FACING_Y, "B": []}
    np.testing.assert_allclose(body_frame(sim_of(STAR, sources=empty_b)), centred)
    flat = np.array([(3.0, 1.0), (5.0, 1.0), (4.0, 4.0)])
    np.testing.assert_allclose(body_frame(sim_of(flat, sources={"F": [0], "B": [1]})),
                               flat - [4.0, 2.0])


def test_half_spaces_are_strict_and_in_the_body_frame():
    sim = sim_of(STAR, sources=FACING_Y)
    assert np.flatnonzero(select(sim, "x>0.5")).tolist() == [2]  # ahead: lab +y
    assert np.flatnonzero(select(sim, "x<-0.5")).tolist() == [3]
    assert np.flatnonzero(select(sim, "y<-0.5")).tolist() == [0]  # side: lab -x
    assert np.flatnonzero(select(sim, " z > 0 ")).tolist() == [4]
    assert np.flatnonzero(select(sim, "z<-1e-1")).tolist() == [5]
    assert not select(sim, "x>1").any() and not select(sim, "x<-1").any()
    lab = sim_of(STAR)
    assert np.flatnonzero(select(lab, "x>0.5")).tolist() == [0]
    assert np.flatnonzero(select(lab, "y>0.5")).tolist() == [2]


def test_a_flat_genome_has_no_z():
    flat = sim_of(np.array([(0.0, 0.0), (2.0, 0.0), (1.0, 3.0)]))
    assert np.flatnonzero(select(flat, "y>0")).tolist() == [2]
    assert np.flatnonzero(select(flat, "x<0")).tolist() == [0]
    with pytest.raises(GenomeError, match=r"^--ablate 'z>0': the genome is 2D$"):
        select(flat, "z>0")


def test_modules_and_cell_types_by_name_or_pattern():
    sim = sim_of(STAR, module=[0, 0, 1, 1, 1, 0], cell_type=[0, 1, 2, 2, 0, 3],
                 module_names=("body", "limb"), type_names=("body.W", "body.S", "limb.X",
                                                            "limb.Y"))
    assert np.flatnonzero(select(sim, "limb")).tolist() == [2, 3, 4]
    assert np.flatnonzero(select(sim, "body")).tolist() == [0, 1, 5]
    assert np.flatnonzero(select(sim, "body.S")).tolist() == [1]
    assert np.flatnonzero(select(sim, "limb.*")).tolist() == [2, 3, 5]
    assert np.flatnonzero(select(sim, "*.W")).tolist() == [0, 4]
    with pytest.raises(GenomeError, match=r"^--ablate 'LIMB\.\*': not a module \(body, limb\), "
                       r"a cell type \(e\.g\. body\.W, body\.S, limb\.X\) or a half-space "
                       r"such as x>0$"):
        select(sim, "LIMB.*")


def test_cuts_pair_selectors_with_steps_in_order():
    assert parse_cuts(["body", "x>0"], ["5", "5"], 100) == [Cut("body", 5), Cut("x>0", 5)]
    assert parse_cuts(["a", "b"], ["1", "end"], 100) == [Cut("a", 1), Cut("b", None)]
    assert parse_cuts(["a"], ["99"], 100) == [Cut("a", 99)]
    assert parse_cuts([" z < -1.5 "], ["end"], 100) == [Cut(" z < -1.5 ", None)]
    assert parse_cuts(["x>2E3", "xylem"], ["3", "4"], 100)[1] == Cut("xylem", 4)
    assert parse_cuts([], [], 100) == []


@pytest.mark.parametrize("selectors, ats, message", [
    (["a", "b"], ["1"], r"^--ablate and --at come in pairs: got 2 --ablate and 1 --at$"),
    (["  "], ["1"], r"^--ablate: an empty selector$"),
    (["x>"], ["1"], r"^--ablate 'x>': a half-space is AXIS<VALUE or AXIS>VALUE, e\.g\. x>0 "
                    r"or z<-1\.5$"),
    (["y<1.2.3"], ["1"], "a half-space is"),
    (["a"], ["100"], r"^--at '100': expected a step in \[1, 100\) "
                     r"\(development\.limits\.max_steps\) or 'end'$"),
    (["a"], ["0"], r"^--at '0':"),
    (["a"], ["-1"], r"^--at '-1':"),
    (["a"], ["2.5"], r"^--at '2\.5':"),
    (["a"], [" 3"], r"^--at ' 3':"),
    (["a", "b"], ["6", "5"], r"^--at: the cuts' steps must come in order, got \[6, 5\]$"),
    (["a", "b", "c"], ["4", "end", "5"], "must come in order|only the last"),
    (["a", "b"], ["end", "end"], r"^--at end: only the last cut can wait for the end of "
                                 r"development$"),
])
def test_bad_cuts_say_which_flag_and_why(selectors, ats, message):
    with pytest.raises(GenomeError, match=message):
        parse_cuts(selectors, ats, 100)


class Counting:
    """A development that counts steps: it stops at the steps asked, or by itself
    (``quiescent``) at ``stops_at``; a cut takes the cells of module 0."""

    def __init__(self, cells=10, stops_at=None, max_steps=100):
        sim = sim_of(np.zeros((cells, 2)))
        self.state, self.genome, self.type_names = sim.state, sim.genome, sim.type_names
        self.genome.development.limits.max_steps = max_steps
        self.stops_at, self.step, self.stop_reason = stops_at, 0, ""
        self.calls: list[tuple[int, bool, object]] = []
        self.removed: list[tuple[str, int]] = []

    def run(self, steps, progress=None, finish=True):
        self.calls.append((steps, finish, progress))
        if self.step < steps and not self.stop_reason:
            end = steps if self.stops_at is None else min(steps, max(self.stops_at,
                                                                     self.step))
            self.step = end
            self.stop_reason = "max_steps" if end == steps else "quiescent"
        return SimpleNamespace(n_cells=len(self.state.positions), stop_reason=self.stop_reason)

    def remove_cells(self, mask, reason="ablation"):
        count = int(mask.sum())
        self.removed.append((reason, count))
        self.state.positions = self.state.positions[~mask]
        for name, column in list(self.state.columns.items()):
            self.state.columns[name] = column[~mask]
        self.stop_reason = ""
        return count


def test_a_cut_at_a_step_then_development_to_its_limit():
    sim = Counting(cells=10)
    tick = print
    embryo, records = develop_with_cuts(sim, [Cut("body", 5)], progress=tick)
    assert sim.calls == [(5, False, tick), (100, True, tick)]
    assert sim.removed == [("body", 10)]
    assert records == [{"step": 5, "selector": "body", "cells_removed": 10, "cells_at_end": 0,
                        "steps_after": 95, "stop_reason": "max_steps"}]
    assert embryo.n_cells == 0


def test_two_cuts_record_the_recovery_after_the_last():
    sim = Counting(cells=4, max_steps=50)
    _, records = develop_with_cuts(sim, [Cut("body", 3), Cut("body", 9)], steps=20)
    assert [c[:2] for c in sim.calls] == [(3, False), (9, False), (20, True)]
    assert records[0] == {"step": 3, "selector": "body", "cells_removed": 4}
    assert records[1] == {"step": 9, "selector": "body", "cells_removed": 0, "cells_at_end": 0,
                          "steps_after": 11, "stop_reason": "max_steps"}


def test_two_cuts_at_one_step_run_development_once():
    sim = Counting(cells=6)
    _, records = develop_with_cuts(sim, [Cut("body", 5), Cut("body", 5)], steps=8)
    assert [c[:2] for c in sim.calls] == [(5, False), (8, True)]
    assert [r["step"] for r in records] == [5, 5]
    assert [r["cells_removed"] for r in records] == [6, 0]


def test_a_cut_at_a_step_already_passed_is_made_now():
    sim = Counting()
    sim.step = 7
    _, records = develop_with_cuts(sim, [Cut("body", 5)], steps=30)
    assert [c[:2] for c in sim.calls] == [(30, True)]
    assert records[0]["step"] == 7 and records[0]["steps_after"] == 23


def test_a_cut_after_development_stopped_by_itself_is_refused():
    sim = Counting(stops_at=3)
    with pytest.raises(GenomeError, match=r"^--at 5: development stopped at step 3 "
                       r"\(quiescent\); cut with --at end instead$"):
        develop_with_cuts(sim, [Cut("body", 5)])
    at_3 = Counting(stops_at=3)
    _, records = develop_with_cuts(at_3, [Cut("body", 3)], steps=10)
    assert records[0]["step"] == 3


def test_a_cut_at_the_end_gives_development_its_steps_again():
    sim = Counting(stops_at=30, max_steps=100)
    _, records = develop_with_cuts(sim, [Cut("body", None)], steps=40)
    assert [c[:2] for c in sim.calls] == [(40, False), (70, True)]
    # development, stopped at step 30, may go on to 30 + 40; this one stops at once
    assert records[0]["step"] == 30 and records[0]["steps_after"] == 0
    assert records[0]["stop_reason"] == "quiescent"
    plain = Counting(max_steps=25)
    _, records = develop_with_cuts(plain, [Cut("body", None)], progress=print)
    assert plain.calls == [(25, False, print), (50, True, print)]
    assert records[0]["steps_after"] == 25


def test_no_cuts_is_a_plain_development():
    sim = Counting(max_steps=60)
    embryo, records = develop_with_cuts(sim, [], steps="12")
    assert [c[:2] for c in sim.calls] == [(12, True)] and records == []
    assert embryo.n_cells == 10
