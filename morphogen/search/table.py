"""The results table: one CSV row per evaluation, appended as each finishes.

``results.csv`` holds only what an evaluation determines (keys, varied
values, seed, status, fitness, metrics, error), so a resumed run's table,
once sorted (:meth:`ResultsTable.finish`), is byte for byte an uninterrupted
run's. Wall times and the worker of each evaluation go to ``timings.csv``
beside it. Each row is written and flushed with ``os.fsync`` before the next
result is taken; a run killed mid-write leaves at most one partial last
line, which :meth:`ResultsTable.open` drops.

Floats are written with ``repr`` (shortest round-trip text), so a value read
back is the value computed, bit for bit; that is what lets a resumed search
replay its past generations exactly.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from morphogen.atomic import atomic_write_text, writing

TIMING_COLUMNS = ("key", "worker", "develop_s", "behave_s")


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def parse_float(text: str) -> float:
    """A CSV cell as float: '' -> NaN."""
    return float(text) if text != "" else math.nan


class ResultsTable:
    """``DIR/results.csv`` (and ``DIR/timings.csv``) of a sweep or search.

    Attributes:
        path: the results file.
        columns: its header, in order.
        rows: the complete rows read back or appended, by key (as text cells).
    """

    def __init__(self, folder: Path, columns: Sequence[str], order_key: str = "index") -> None:
        self.folder = Path(folder)
        self.path = self.folder / "results.csv"
        self.timings = self.folder / "timings.csv"
        self.columns = list(columns)
        self.order_key = order_key
        self.rows: dict[str, dict[str, str]] = {}

    # -- reading back ------------------------------------------------------
    def open(self, *, resume: bool) -> None:
        """Create the files, or read back a previous run's rows (``resume``).

        Raises:
            FileExistsError: ``results.csv`` exists and ``resume`` is False.
            ValueError: the existing file's header is not :attr:`columns`.
        """
        self.folder.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and not resume:
            raise FileExistsError(str(self.path))
        if resume and self.path.exists():
            self._read_back()
        else:
            self._write_all([], self.path, self.columns)
            self._write_all([], self.timings, TIMING_COLUMNS)
        if not self.timings.exists():
            self._write_all([], self.timings, TIMING_COLUMNS)

    def _read_back(self) -> None:
        raw = self.path.read_bytes()
        complete = raw[: raw.rfind(b"\n") + 1]      # drop a partial last line (killed mid-write)
        if len(complete) != len(raw):
            with open(self.path, "r+b") as f:
                f.truncate(len(complete))
        try:
            lines = list(csv.reader(io.StringIO(complete.decode("utf-8"))))
        except (UnicodeDecodeError, csv.Error) as exc:
            raise ValueError(f"{self.path}: not a results table this run can resume "
                             f"({exc})") from None
        if not lines or lines[0] != self.columns:
            raise ValueError(f"{self.path}: its columns are not those of this run "
                             f"(found {lines[0] if lines else 'nothing'}; expected "
                             f"{self.columns}): another sweep's folder?")
        for cells in lines[1:]:
            if len(cells) != len(self.columns):
                continue
            row = dict(zip(self.columns, cells, strict=True))
            self.rows.setdefault(row["key"], row)   # a key twice: keep the first
        if self.timings.exists():
            raw = self.timings.read_bytes()
            complete = raw[: raw.rfind(b"\n") + 1]
            if len(complete) != len(raw):
                with open(self.timings, "r+b") as f:
                    f.truncate(len(complete))

    def done(self, key: str) -> bool:
        return key in self.rows

    # -- writing -----------------------------------------------------------
    def append(self, row: Mapping[str, Any]) -> dict[str, str]:
        """Append one evaluation (durably: flushed and fsynced); its text cells."""
        cells = {c: _cell(row.get(c)) for c in self.columns}
        self._append_line(self.path, [cells[c] for c in self.columns])
        self._append_line(self.timings, [_cell(row.get(c)) for c in TIMING_COLUMNS])
        self.rows[cells["key"]] = cells
        return cells

    @staticmethod
    def _append_line(path: Path, cells: list[str]) -> None:
        """Append one row, durably; a failed write (a full disk) is cut off again, so
        the file never ends in a part of a row (OutputError names ``path``)."""
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(cells)
        data = memoryview(buf.getvalue().encode("utf-8"))
        with writing(path), open(path, "ab", buffering=0) as f:
            end = f.seek(0, os.SEEK_END)
            try:
                while data:
                    data = data[f.write(data):]
                os.fsync(f.fileno())
            except BaseException:
                f.truncate(end)
                raise

    @staticmethod
    def _write_all(rows: Iterable[Sequence[str]], path: Path, columns: Sequence[str]) -> None:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(columns)
        w.writerows(rows)
        atomic_write_text(path, buf.getvalue())

    def finish(self) -> None:
        """Rewrite ``results.csv`` sorted by :attr:`order_key` (atomically)."""
        ordered = sorted(self.rows.values(), key=lambda r: int(r[self.order_key]))
        self._write_all(([r[c] for c in self.columns] for r in ordered), self.path,
                        self.columns)
