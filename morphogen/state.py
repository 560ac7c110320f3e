"""Struct-of-arrays cell state with capacity buffers.

Every per-cell quantity is one numpy array of ``capacity`` rows, of which the
first ``n`` are live; properties return views of the live part, so plugins
write in place. Arrays grow geometrically when cells are born, never per step.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from morphogen.behaviour import Column

#: Columns every run has. ``module`` and ``cell_type`` are written by plugins.
CORE_COLUMNS: tuple[Column, ...] = (
    Column("id", np.int64, -1, "fill"),
    Column("parent", np.int64, -1, "fill"),
    Column("birth_step", np.int64, 0, "fill"),
    Column("module", np.int16, 0, "copy"),
    Column("cell_type", np.int32, 0, "copy"),
    Column("can_divide", np.bool_, True, "copy"),
)


class CellState:
    """Positions and columns of a population of cells.

    Args:
        dim: 2 or 3.
        columns: plugin columns beside :data:`CORE_COLUMNS`.
        capacity: initial number of rows.
    """

    def __init__(self, dim: int, columns: Iterable[Column] = (), capacity: int = 64) -> None:
        self.dim = dim
        self._views: dict[str, np.ndarray] = {}  # the live views, while n and the arrays hold
        self.n = 0
        self.next_id = 0
        self._capacity = max(int(capacity), 1)
        self._pos = np.zeros((self._capacity, dim), dtype=np.float64)
        self.columns: dict[str, Column] = {}
        self._data: dict[str, np.ndarray] = {}
        for col in (*CORE_COLUMNS, *columns):
            if col.name in self.columns or col.name == "positions":
                raise ValueError(f"column {col.name!r} declared twice")
            self.columns[col.name] = col
            self._data[col.name] = np.full((self._capacity, *col.shape), col.fill, dtype=col.dtype)

    @property
    def capacity(self) -> int:
        return self._capacity

    @property
    def positions(self) -> np.ndarray:
        """(n, dim) float64 view of the live positions."""
        return self._pos[: self.n]

    @positions.setter
    def positions(self, value: np.ndarray) -> None:
        self._pos[: self.n] = value

    def __getstate__(self) -> dict:
        """Copies and pickles leave the views out (a copy's views are of its own arrays)."""
        return {**self.__dict__, "_views": {}}

    @property
    def n(self) -> int:
        """The number of live cells."""
        return self._n

    @n.setter
    def n(self, value: int) -> None:
        self._n = value
        self._views.clear()

    def column(self, name: str) -> np.ndarray:
        """(n, *shape) view of one column (the same view until the cells change)."""
        view = self._views.get(name)
        if view is None:
            try:
                view = self._views[name] = self._data[name][: self._n]
            except KeyError:
                raise KeyError(f"no cell column {name!r}; columns: "
                               f"{', '.join(self._data)}") from None
        return view

    def reserve(self, n_total: int) -> None:
        """Room for ``n_total`` cells in every array (capacity grows by 1.5x and more)."""
        if n_total <= self._capacity:
            return
        new_cap = max(n_total, int(self._capacity * 1.5) + 16)
        pos = np.zeros((new_cap, self.dim), dtype=np.float64)
        pos[: self.n] = self._pos[: self.n]
        self._pos = pos
        for name, col in self.columns.items():
            arr = np.full((new_cap, *col.shape), col.fill, dtype=col.dtype)
            arr[: self.n] = self._data[name][: self.n]
            self._data[name] = arr
        self._views.clear()
        self._capacity = new_cap

    def add_cells(self, positions: np.ndarray, *, mothers: np.ndarray | None = None,
                  step: int = 0, module: int = 0) -> np.ndarray:
        """Append cells; daughters inherit their mothers' columns as declared.

        Args:
            positions: (M, dim) positions of the new cells.
            mothers: (M,) indices of their mothers, or None for founder cells
                (which take every column's fill value and ``module``).
            step: birth step.
            module: module index of founder cells.

        Returns:
            (M,) indices of the new cells.
        """
        positions = np.asarray(positions, dtype=np.float64).reshape(-1, self.dim)
        m = positions.shape[0]
        self.reserve(self.n + m)
        new = np.arange(self.n, self.n + m)
        self._pos[new] = positions
        for name, col in self.columns.items():
            arr = self._data[name]
            if mothers is not None and col.inherit == "copy":
                arr[new] = arr[mothers]
            else:
                arr[new] = col.fill
        ids = self._data["id"]
        ids[new] = np.arange(self.next_id, self.next_id + m)
        self.next_id += m
        self._data["birth_step"][new] = step
        if mothers is not None:
            self._data["parent"][new] = ids[mothers]
        else:
            self._data["module"][new] = module
        self.n += m
        return new

    def remove(self, mask: np.ndarray) -> None:
        """Remove the cells where ``mask`` (n,) is True, keeping the others' order."""
        keep = ~np.asarray(mask, dtype=bool)
        k = int(keep.sum())
        self._pos[:k] = self._pos[: self.n][keep]
        for name in self.columns:
            self._data[name][:k] = self._data[name][: self.n][keep]
        self.n = k

    def snapshot(self) -> dict[str, np.ndarray]:
        """Copies of the live positions and every column."""
        out = {"positions": self.positions.copy()}
        out.update({name: self.column(name).copy() for name in self.columns})
        return out
