"""VTK export of a run: ``morphogen export RUN_DIR --vtk FILE.vtu [--every N]``.

Each state of a run becomes one VTK unstructured grid (``.vtu``, through meshio):

- every cell a point, in 3D (a 2D embryo gets z = 0), in the genome's length unit;
- every per-cell column as point data, under the column's name (``id``,
  ``parent``, ``birth_step``, ``module``, ``cell_type``, ``can_divide``, every
  gradient counter and plugin column); a vector column is one array of k
  components, a boolean one uint8;
- every cell also a ``vertex`` cell (VTK draws only what cells use: without
  them a cell without links would not be seen), every link a ``line`` cell
  between its two cells;
- field data ``step`` ([step]), ``links_step`` ([the step the links were
  logged at]; absent without links) and the names of the values of
  ``cell_type`` and ``module``: one entry ``cell_type:NAME`` (``module:NAME``)
  -> [value] per name.

From the run's ``embryo.npz`` (:meth:`morphogen.embryo.Embryo.save`) one file.
With ``every``, from the run's recording (``morphogen run --rerun``): the steps
0, N, 2N, ... and the last one, as ``FILE_0000.vtu``, ``FILE_0001.vtu``, ...,
indexed by ``FILE.pvd`` (a ParaView collection whose timestep is the step).
What a recording holds per step differs from an embryo in three ways:

- positions are float32 (an embryo's are float64);
- links are logged every ``links_every`` steps (default 10), as line strips: a
  frame between two logs carries the last logged links, mapped onto its cells
  by cell id (a link to a cell born since is not there; ``links_step`` says
  which step they are from), and a frame whose links cannot be matched to the
  cells' positions has none;
- a column is the value logged last at or before the step; one whose length
  is not the frame's cell count (a recording cut short) is left out of that
  frame, and the export says so. Columns written once development is over
  (the structure plugin's ``tissue`` and ``muscle_group``, at birth) are not
  in a recording: the frame of the saved embryo's step (the last) takes them
  from ``embryo.npz``, the frames before it have none.
"""

from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

from morphogen.errors import UsageError

#: VTK's data array types (meshio's); other numeric kinds are converted.
_VTK_KINDS = "iuf"


@dataclass
class Frame:
    """One state of a run, as written to one ``.vtu`` file.

    Attributes:
        positions: (N, 3) float cell positions (length units; z = 0 in 2D).
        links: (E, 2) int64 indices into ``positions``.
        point_data: column name -> (N,) or (N, k) numeric array.
        type_names: the name of each ``cell_type`` value.
        module_names: the name of each ``module`` value.
        step: the step of the state.
        links_step: the step the links are from (None: no links known).
    """

    positions: np.ndarray
    links: np.ndarray
    point_data: dict[str, np.ndarray]
    type_names: tuple[str, ...]
    module_names: tuple[str, ...]
    step: int
    links_step: int | None = None


@dataclass
class Export:
    """What :func:`export_vtk` wrote.

    Attributes:
        files: the ``.vtu`` files, in step order.
        steps: the step of each file.
        pvd: the ``.pvd`` index of a series (None for one file).
        notes: one line per thing left out (columns of a frame, links).
    """

    files: list[Path]
    steps: list[int]
    pvd: Path | None = None
    notes: list[str] = field(default_factory=list)


def _vtk_array(values: np.ndarray) -> np.ndarray | None:
    """``values`` as a VTK point array: (N,) or (N, k); booleans as uint8; None if
    not numeric."""
    values = np.asarray(values)
    if values.dtype.kind == "b":
        values = values.astype(np.uint8)
    elif values.dtype.kind == "f" and values.dtype.itemsize not in (4, 8):
        values = values.astype(np.float64)
    elif values.dtype.kind not in _VTK_KINDS:
        return None
    if values.ndim > 2:
        values = values.reshape(len(values), -1)
    return np.ascontiguousarray(values)


def _points3d(positions: np.ndarray) -> np.ndarray:
    """(N, 2 or 3) positions as (N, 3)."""
    positions = np.asarray(positions)
    if positions.shape[1] == 3:
        return positions
    return np.column_stack([positions, np.zeros(len(positions), dtype=positions.dtype)])


def embryo_frame(embryo: Any) -> Frame:
    """An :class:`morphogen.embryo.Embryo` as a frame.

    Point data: every column, and ``cell_type``, ``module`` and each gradient
    not among them (in a grown embryo every gradient is a column).
    """
    point_data = dict(embryo.columns)
    point_data.setdefault("cell_type", embryo.cell_type)
    point_data.setdefault("module", embryo.module)
    for name, values in embryo.gradients.items():
        point_data.setdefault(name, values)
    return Frame(positions=embryo.positions, links=np.asarray(embryo.links, dtype=np.int64),
                 point_data=point_data, type_names=tuple(embryo.type_names),
                 module_names=tuple(embryo.module_names), step=int(embryo.step),
                 links_step=None)


def write_vtu(frame: Frame, path: str | os.PathLike[str]) -> tuple[Path, list[str]]:
    """Write ``frame`` to ``path`` (zlib-compressed binary VTU), whole or not at all.

    Returns:
        ``(path, the names of the columns left out as not numeric)``.
    """
    import meshio

    from morphogen.atomic import atomic_write_text

    point_data: dict[str, np.ndarray] = {}
    skipped: list[str] = []
    for name, values in frame.point_data.items():
        array = _vtk_array(values)
        if array is None:
            skipped.append(name)
        else:
            point_data[name] = array
    field_data: dict[str, np.ndarray] = {"step": np.array([frame.step], dtype=np.int64)}
    if frame.links_step is not None:
        field_data["links_step"] = np.array([frame.links_step], dtype=np.int64)
    for what, names in (("cell_type", frame.type_names), ("module", frame.module_names)):
        for i, name in enumerate(names):
            field_data[f"{what}:{name}"] = np.array([i], dtype=np.int64)
    n = len(frame.positions)
    cells = [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))]
    links = np.asarray(frame.links, dtype=np.int64).reshape(-1, 2)
    if len(links):  # an empty block is valid VTK, but meshio cannot read it back
        cells.append(("line", links))
    mesh = meshio.Mesh(_points3d(frame.positions), cells, point_data=point_data)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    try:  # meshio's VTU writer takes a file name only, and writes no field data
        meshio.write(tmp, mesh, file_format="vtu")
        text = _with_field_data(Path(tmp).read_text(encoding="utf-8"), field_data)
    finally:
        Path(tmp).unlink(missing_ok=True)
    return atomic_write_text(path, text), skipped


def _with_field_data(vtu: str, field_data: dict[str, np.ndarray]) -> str:
    """The VTU text ``vtu`` with a ``<FieldData>`` block of int64 ``field_data``
    (ASCII arrays: VTK lets each array choose its format) before its ``<Piece>``."""
    lines = ["<FieldData>"]
    for name, values in field_data.items():
        numbers = " ".join(str(int(v)) for v in np.ravel(values))
        lines.append(f'<DataArray type="Int64" Name={quoteattr(name)} '
                     f'NumberOfTuples="{np.size(values)}" format="ascii">{numbers}</DataArray>')
    lines.append("</FieldData>")
    tag = "<UnstructuredGrid>"
    head, found, tail = vtu.partition(tag)
    if not found:
        raise ValueError("meshio wrote no <UnstructuredGrid> element")
    return head + tag + "\n" + "\n".join(lines) + tail


def write_pvd(files: Sequence[Path], steps: Sequence[int], path: str | os.PathLike[str]
              ) -> Path:
    """A ParaView collection (``.pvd``) of ``files``, timestep = step; file names
    relative to the ``.pvd``'s folder."""
    from morphogen.atomic import atomic_write_text

    path = Path(path)
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    collection = ET.SubElement(root, "Collection")
    for file, step in zip(files, steps, strict=True):
        ET.SubElement(collection, "DataSet", timestep=str(step), group="", part="0",
                      file=os.path.relpath(file, path.parent))
    ET.indent(root)
    text = '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    return atomic_write_text(path, text)


# --- a recording, step by step -----------------------------------------------------

#: The components of ``/cells`` that hold ``cell_type`` and the positions (3D, 2D).
_CELL_TYPE = ("Points3D:class_ids", "Points2D:class_ids")
_POSITIONS = ("Points3D:positions", "Points2D:positions")
#: The archetypes logged on ``/cells``; its other components are columns (AnyValues).
_ARCHETYPES = ("Points3D:", "Points2D:", "AnnotationContext:")


def _type_names(rec: Any, step: int) -> tuple[str, ...] | None:
    """The labels of the AnnotationContext of ``/cells`` in force at ``step``."""
    context = rec.latest("/cells", "AnnotationContext:context", step)
    if context is None or not len(context):
        return None
    labels: dict[int, str] = {}
    for entries in context:  # one list of class descriptions per instance
        for entry in entries:
            info = entry["class_description"]["info"]
            labels[int(info["id"])] = str(info["label"])
    return tuple(labels.get(i, str(i)) for i in range(max(labels) + 1))


def _columns(rec: Any, step: int, n: int, dtypes: dict[str, np.dtype]
             ) -> tuple[dict[str, np.ndarray], list[str]]:
    """The per-cell columns of ``/cells`` in force at ``step``: vector columns
    (``name[i]`` components) joined, ``cell_id`` as ``id``, class ids as
    ``cell_type``, each cast to the embryo's dtype; and those left out (length
    not ``n``)."""
    parts: dict[str, dict[int, np.ndarray]] = {}
    for component in rec.components("/cells"):
        if component in _CELL_TYPE:
            name, index = "cell_type", None
        elif component.startswith(_ARCHETYPES):  # positions, radii, labels, ...
            continue
        elif component.endswith("]") and "[" in component:
            name, _, rest = component.partition("[")
            index = int(rest[:-1])
        else:
            name, index = ("id" if component == "cell_id" else component), None
        values = rec.latest("/cells", component, step)
        if values is not None:
            parts.setdefault(name, {})[-1 if index is None else index] = np.asarray(values)
    columns: dict[str, np.ndarray] = {}
    left_out: list[str] = []
    for name, by_index in parts.items():
        arrays = [by_index[i] for i in sorted(by_index)]
        if any(len(a) != n for a in arrays):
            left_out.append(name)
            continue
        values = arrays[0] if -1 in by_index else np.column_stack(arrays)
        columns[name] = values.astype(dtypes[name]) if name in dtypes else values
    return columns, left_out


def _link_ids(rec: Any, step: int) -> tuple[int, np.ndarray | None] | None:
    """The last links logged at or before ``step``: (the step they were logged at,
    (E, 2) cell id pairs, or None when their ends are not the cells' positions then);
    None when no links were logged by ``step``."""
    key = ("/links", next((c for c in rec.components("/links") if c.endswith(":strips")), ""))
    if key not in rec.series:
        return None
    logged = [s for s in rec.steps(*key) if s <= step]
    if not logged:
        return None
    at = logged[-1]
    strips = rec.latest(*key, at)
    positions = next((p for c in _POSITIONS
                      if (p := rec.latest("/cells", c, at)) is not None), None)
    ids = rec.latest("/cells", "cell_id", at)
    if positions is None or ids is None or len(ids) != len(positions):
        return at, None
    index = {row.tobytes(): i for i, row in enumerate(np.asarray(positions))}
    pairs = np.empty((len(strips), 2), dtype=np.int64)
    for k, strip in enumerate(strips):
        ends = np.asarray(strip, dtype=positions.dtype)
        a, b = index.get(ends[0].tobytes()), index.get(ends[-1].tobytes())
        if a is None or b is None:
            return at, None
        pairs[k] = (ids[a], ids[b])
    return at, pairs


def recording_frames(rec: Any, every: int, reference: Frame
                     ) -> Iterator[tuple[Frame, list[str]]]:
    """The states of a recording at steps 0, ``every``, 2·``every``, ... and its last.

    Args:
        rec: a :class:`morphogen.record.readback.Recording`.
        every: steps between frames (>= 1).
        reference: the run's embryo: its module names, its type names (when the
            recording has none) and the dtypes of its columns.

    Yields:
        ``(frame, notes)``: notes name what the frame lacks.

    Raises:
        UsageError: the recording has no cell positions.
    """
    component = next((c for c in _POSITIONS if ("/cells", c) in rec.series), None)
    if component is None:
        raise UsageError(f"{rec.path}: the recording has no cell positions (/cells)")
    logged = rec.steps("/cells", component)
    if not logged:
        raise UsageError(f"{rec.path}: the recording's cell positions have no step")
    last = logged[-1]
    steps = list(range(0, last + 1, every))
    if steps[-1] != last:
        steps.append(last)
    dtypes = {name: np.asarray(v).dtype for name, v in reference.point_data.items()}
    for step in steps:
        positions = rec.latest("/cells", component, step)
        if positions is None:
            continue
        n = len(positions)
        columns, left_out = _columns(rec, step, n, dtypes)
        notes = [f"step {step}: {name} left out (not one value per cell)" for name in left_out]
        links = np.empty((0, 2), dtype=np.int64)
        links_step = None
        found = _link_ids(rec, step)
        if found is not None:
            at, pairs = found
            if pairs is None or "id" not in columns:
                notes.append(f"step {step}: links left out (those logged at step {at} "
                             "cannot be matched to the cells)")
            else:
                where = {int(cell): i for i, cell in enumerate(columns["id"])}
                mapped = [(where[a], where[b]) for a, b in pairs.tolist()
                          if a in where and b in where]
                links = np.array(mapped, dtype=np.int64).reshape(-1, 2)
                links_step = at
        yield Frame(positions=positions, links=links, point_data=columns,
                    type_names=_type_names(rec, step) or reference.type_names,
                    module_names=reference.module_names, step=step,
                    links_step=links_step), notes


def development_recordings(run_dir: Path) -> list[Path]:
    """The development recordings (``.rrd``, not ``.physics.rrd``) under ``run_dir``
    (a genome's ``development.behaviours.recorder.path`` may be in a subfolder), sorted."""
    return sorted(p for p in run_dir.rglob("*.rrd") if not p.name.endswith(".physics.rrd"))


def find_recording(run_dir: Path) -> Path:
    """The one development recording under ``run_dir``.

    Raises:
        UsageError: none, or more than one (the message lists them).
    """
    found = development_recordings(run_dir)
    if not found:
        raise UsageError(f"--every: {run_dir} holds no recording (.rrd); record the run with "
                         "morphogen run --rerun FILE.rrd, or name one with --recording")
    if len(found) > 1:
        raise UsageError(f"--every: {run_dir} holds {len(found)} recordings "
                         f"({', '.join(str(p) for p in found)}); name one with --recording")
    return found[0]


def series_path(vtu: Path, index: int) -> Path:
    """``FILE_0000.vtu`` ... for frame ``index`` of ``FILE.vtu``."""
    return vtu.with_name(f"{vtu.stem}_{index:04d}{vtu.suffix}")


def export_vtk(run_dir: str | os.PathLike[str], vtu: str | os.PathLike[str], *,
               every: int | None = None,
               recording: str | os.PathLike[str] | None = None) -> Export:
    """Write a run as VTK: its embryo to ``vtu``, or with ``every`` its recording's
    states every ``every`` steps to ``FILE_0000.vtu`` ... and ``FILE.pvd``.

    Args:
        run_dir: the run's ``--out`` folder (it holds ``embryo.npz``).
        vtu: the ``.vtu`` file (with ``every``: the pattern of the series).
        every: steps between the frames of a series (>= 1), or None.
        recording: the ``.rrd`` file of the series (default: the one under ``run_dir``).

    Raises:
        UsageError: no such folder, no embryo in it, a bad ``every``, no (or no
            single) recording, a damaged one, or rerun-sdk missing for a series.
    """
    run_dir, vtu = Path(run_dir), Path(vtu)
    if not run_dir.exists():
        raise UsageError(f"{run_dir}: no such folder")
    if not run_dir.is_dir():
        raise UsageError(f"{run_dir}: not a folder (expected a run's --out folder)")
    if vtu.suffix != ".vtu" or vtu.is_dir():
        raise UsageError(f"--vtk {vtu}: expected a file name ending in .vtu")
    from morphogen.embryo import Embryo

    try:
        embryo = embryo_frame(Embryo.load(run_dir))
    except FileNotFoundError:
        raise UsageError(f"{run_dir}: no embryo.npz in it (expected the --out folder of "
                         "morphogen run)") from None
    except (OSError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    if every is None:
        if recording is not None:
            raise UsageError("--recording names the recording of a series: add --every N")
        path, skipped = write_vtu(embryo, vtu)
        return Export([path], [embryo.step],
                      notes=[f"{name} left out (not numeric)" for name in skipped])
    if every < 1:
        raise UsageError(f"--every must be >= 1, got {every}")
    rec = _read(Path(recording) if recording is not None else find_recording(run_dir))
    result = Export([], [])
    for frame, notes in recording_frames(rec, every, embryo):
        _complete(frame, embryo)
        path, skipped = write_vtu(frame, series_path(vtu, len(result.files)))
        result.files.append(path)
        result.steps.append(frame.step)
        result.notes += notes + [f"step {frame.step}: {name} left out (not numeric)"
                                 for name in skipped]
    result.pvd = write_pvd(result.files, result.steps, vtu.with_suffix(".pvd"))
    return result


def _complete(frame: Frame, embryo: Frame) -> None:
    """Add to the recording's frame of the embryo's own state (same step, same cell
    ids) the columns the recording lacks, such as those written at birth."""
    ids, own = frame.point_data.get("id"), embryo.point_data.get("id")
    if frame.step != embryo.step or ids is None or own is None or not np.array_equal(ids, own):
        return
    for name, values in embryo.point_data.items():
        frame.point_data.setdefault(name, values)


def _read(path: Path) -> Any:
    """The recording in ``path``, or a UsageError saying why it cannot be read."""
    from morphogen.record.viewer import recording_problem, rerun_missing

    problem = rerun_missing() or recording_problem(path)
    if problem is not None:
        raise UsageError(f"--every: {problem}")
    from morphogen.record.readback import read_recording

    return read_recording(path)
