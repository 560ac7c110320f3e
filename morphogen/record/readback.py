"""Read a recording back without a viewer: what tests (and users) check.

``read_recording(path)`` loads every chunk of the file's recording store with
``rerun.chunk.RrdReader`` and regroups the rows per entity and component, in
the order they were logged (by row id), so that chunk boundaries, which
depend on the SDK's batching, do not matter::

    rec = read_recording("out/blob.rrd")
    rec.entities                                   # ['/cells', '/genome', '/links', ...]
    rec.latest("/cells", "Points3D:positions", 100)  # (N, 3) float32 at step 100
    rec.latest("/cells", "cell_id", 100)           # (N,) uint32
    rec.blueprint_views                            # [('3D', '/'), ('TimeSeries', ...), ...]
    same_content(rec, read_recording("again.rrd"))  # [] when identical
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

ROW_ID = "rerun.controls.RowId"


@dataclass
class Series:
    """The rows of one component of one entity, in logging order.

    Attributes:
        steps: ``step`` of each row, None for static rows.
        values: one Arrow array per row (the component's instances).
        row_ids: 16-byte row ids (TUIDs, in logging order within one run).
    """

    steps: list[int | None] = field(default_factory=list)
    values: list[Any] = field(default_factory=list)
    row_ids: list[bytes] = field(default_factory=list)

    def _sort(self) -> None:
        order = sorted(range(len(self.row_ids)), key=self.row_ids.__getitem__)
        self.steps = [self.steps[i] for i in order]
        self.values = [self.values[i] for i in order]
        self.row_ids = [self.row_ids[i] for i in order]


def to_numpy(values: Any) -> Any:
    """An Arrow array of instances as numpy: (n, k) for fixed-size lists (positions),
    (n,) for scalars, a list of (m, k) arrays for lists of lists (line strips),
    a list of str for text."""
    import pyarrow as pa

    t = values.type
    if pa.types.is_fixed_size_list(t):
        return np.asarray(values.flatten().to_numpy(zero_copy_only=False)).reshape(
            -1, t.list_size)
    if pa.types.is_list(t) or pa.types.is_large_list(t):
        return [to_numpy(v.values) for v in values]
    if pa.types.is_string(t) or pa.types.is_large_string(t):
        return values.to_pylist()
    return values.to_numpy(zero_copy_only=False)


class Recording:
    """The recording store of one ``.rrd`` file, regrouped per entity and component.

    Attributes:
        path: the file.
        recording_id, application_id: of the recording store.
        series: ``(entity, component) -> Series``.
        blueprint_views: ``(class identifier, origin)`` of each view of the
            file's default blueprint ([] when the file has none).
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        from rerun.chunk import RrdReader

        self.path = os.fspath(path)
        reader = RrdReader(self.path)
        recordings = reader.recordings()
        if not recordings:
            raise ValueError(f"{self.path}: no recording in this file")
        store = recordings[0]
        self.recording_id = store.recording_id
        self.application_id = store.application_id
        self.series: dict[tuple[str, str], Series] = {}
        for chunk in reader.stream(store=store):
            self._add(chunk)
        for s in self.series.values():
            s._sort()
        self.blueprint_views = self._views(reader)

    def _add(self, chunk: Any) -> None:
        batch = chunk.to_record_batch()
        names = batch.schema.names
        timelines = set(chunk.timeline_names)
        row_ids = [bytes(r) for r in batch.column(ROW_ID).to_pylist()]
        steps: list[int | None] = (batch.column("step").cast("int64").to_pylist()
                                   if "step" in timelines else [None] * batch.num_rows)
        for name in names:
            if name == ROW_ID or name in timelines:
                continue
            column = batch.column(name)
            s = self.series.setdefault((chunk.entity_path, name), Series())
            for i in range(batch.num_rows):
                if column[i].is_valid:
                    s.steps.append(steps[i])
                    s.values.append(column[i].values)
                    s.row_ids.append(row_ids[i])

    @staticmethod
    def _views(reader: Any) -> list[tuple[str, str]]:
        views: dict[str, list[str]] = {}
        for bp in reader.blueprints():
            for chunk in reader.stream(store=bp):
                batch = chunk.to_record_batch()
                for key in ("ViewBlueprint:class_identifier", "ViewBlueprint:space_origin"):
                    if key in batch.schema.names:
                        for value in batch.column(key).to_pylist():
                            if value:
                                views.setdefault(chunk.entity_path, []).append(value[0])
        return sorted((v[0], v[1] if len(v) > 1 else "") for v in views.values())

    # --- queries -----------------------------------------------------------------

    @property
    def entities(self) -> list[str]:
        """Every entity path with data, sorted."""
        return sorted({e for e, _ in self.series})

    def components(self, entity: str) -> list[str]:
        """The components logged on ``entity``, sorted."""
        return sorted(c for e, c in self.series if e == entity)

    def steps(self, entity: str, component: str) -> list[int]:
        """The steps at which ``component`` of ``entity`` was logged (sorted, unique)."""
        return sorted({s for s in self.series[(entity, component)].steps if s is not None})

    def latest(self, entity: str, component: str, step: int | None = None) -> Any:
        """The value in force at ``step`` (the last row logged at or before it; the
        static value if any; None if nothing yet), as numpy (see :func:`to_numpy`).
        ``step`` None: the last row."""
        s = self.series.get((entity, component))
        if s is None:
            return None
        found = None
        for st, value in zip(s.steps, s.values, strict=True):
            if st is None:
                return to_numpy(value)
            if step is None or st <= step:
                found = value
        return None if found is None else to_numpy(found)

    def content(self, skip: Iterable[str] = ()) -> dict[tuple[str, str], tuple[Any, ...]]:
        """Per (entity, component): the steps, row lengths and all values
        concatenated, leaving out entities starting with any prefix in ``skip``."""
        import pyarrow as pa

        skip = tuple(skip)
        out: dict[tuple[str, str], tuple[Any, ...]] = {}
        for key, s in sorted(self.series.items()):
            if skip and key[0].startswith(skip):
                continue
            out[key] = (tuple(s.steps), tuple(len(v) for v in s.values),
                        pa.concat_arrays(s.values) if s.values else None)
        return out


def read_recording(path: str | os.PathLike[str]) -> Recording:
    """Read the recording store of an ``.rrd`` file (see :class:`Recording`)."""
    return Recording(path)


def same_content(a: Recording, b: Recording, skip: Iterable[str] = ()) -> list[str]:
    """Where two recordings differ: ``"entity:component: why"`` lines ([] if none).

    Compares every logged value and its step, in logging order; row ids,
    chunk boundaries and the blueprint's random view ids are not content.
    """
    ca, cb = a.content(skip), b.content(skip)
    problems = [f"{e}:{c}: only in {a.path}" for e, c in ca.keys() - cb.keys()]
    problems += [f"{e}:{c}: only in {b.path}" for e, c in cb.keys() - ca.keys()]
    for key in sorted(ca.keys() & cb.keys()):
        (sa, la, va), (sb, lb, vb) = ca[key], cb[key]
        if sa != sb:
            problems.append(f"{key[0]}:{key[1]}: logged at different steps")
        elif la != lb:
            problems.append(f"{key[0]}:{key[1]}: different instance counts")
        elif (va is None) != (vb is None) or (va is not None and not va.equals(vb)):
            problems.append(f"{key[0]}:{key[1]}: different values")
    if a.blueprint_views != b.blueprint_views:
        problems.append("blueprint: different views")
    return sorted(problems)
