"""Struct-of-arrays state: capacity growth, inheritance, removal."""

from __future__ import annotations

import numpy as np

from morphogen.behaviour import Column
from morphogen.state import CellState


def test_capacity_grows_geometrically_and_keeps_values():
    state = CellState(3, [Column("energy", np.float64, 1.5, "copy"),
                          Column("flag", np.int8, 7, "fill")], capacity=4)
    state.add_cells(np.zeros((3, 3)))
    state.column("energy")[:] = [1.0, 2.0, 3.0]
    state.column("flag")[:] = 0
    caps = set()
    for _ in range(200):
        state.add_cells(np.ones((1, 3)), mothers=np.array([1]), step=5)
        caps.add(state.capacity)
    assert state.n == 203
    assert len(caps) < 15, "capacity should grow geometrically, not per cell"
    assert state.column("energy")[:3].tolist() == [1.0, 2.0, 3.0]
    assert np.all(state.column("energy")[3:] == 2.0), "copy: daughters take the mother's value"
    assert np.all(state.column("flag")[3:] == 7), "fill: daughters take the fill value"
    assert np.all(state.column("parent")[3:] == state.column("id")[1])
    assert np.all(state.column("birth_step")[3:] == 5)
    assert len(np.unique(state.column("id"))) == 203


def test_remove_keeps_order_and_views_are_live():
    state = CellState(2, capacity=2)
    state.add_cells(np.arange(10, dtype=float).reshape(5, 2))
    state.remove(np.array([False, True, False, True, False]))
    assert state.n == 3
    assert state.positions[:, 0].tolist() == [0.0, 4.0, 8.0]
    state.positions[0] = [-1.0, -1.0]
    assert state.snapshot()["positions"][0].tolist() == [-1.0, -1.0]
    assert state.column("id").tolist() == [0, 2, 4]


def test_a_column_view_follows_births_removals_and_copies():
    import copy

    state = CellState(3, capacity=2)
    state.add_cells(np.zeros((2, 3)))
    before = state.column("cell_type")
    assert state.column("cell_type") is before  # kept while the cells are the same
    state.add_cells(np.ones((3, 3)), mothers=np.array([0, 1, 1]))  # grows the arrays
    after = state.column("cell_type")
    assert len(after) == 5 and after is not before
    after[:] = [1, 2, 3, 4, 5]
    state.remove(np.array([False, True, False, False, False]))
    assert state.column("cell_type").tolist() == [1, 3, 4, 5]
    twin = copy.deepcopy(state)
    twin.column("cell_type")[0] = 9
    assert state.column("cell_type")[0] == 1 and twin.column("cell_type").tolist()[0] == 9
    state.n = 2  # set from outside (a checkpoint's restore)
    assert len(state.column("cell_type")) == 2
