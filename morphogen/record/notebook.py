"""Rerun's viewer inline in a notebook: ``morphogen.show(x)``.

::

    morphogen.show(embryo)               # an Embryo: logged to a recording in memory
    morphogen.show("out/blob")           # a run's --out folder: its recording, else its embryo
    morphogen.show("out/blob/blob.rrd")  # a recording file (with its .physics.rrd, if any)

The viewer is rerun-notebook's widget (extra ``notebook``: rerun-sdk and
rerun-notebook 0.41); it shows the recording with the default blueprint of
:mod:`morphogen.record.layout`. An embryo is logged as the recorder logs a
run's state, at ``step`` = ``embryo.step``: ``/cells`` (points, class id =
cell type, every column as AnyValues), ``/links`` and ``/genome``.
:func:`viewer` builds the widget without displaying it.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

#: What to install for :func:`show`.
EXTRA = "pip install 'morphogen[notebook]'"


def _rerun() -> Any:
    """The ``rerun`` module, or an ImportError naming the extra to install."""
    try:
        import rerun as rr
        import rerun_notebook  # noqa: F401
    except ImportError as exc:
        raise ImportError(f"morphogen.show needs rerun-sdk and rerun-notebook "
                          f"(missing: {exc.name}): {EXTRA}") from None
    return rr


def log_embryo(rec: Any, embryo: Any) -> None:
    """Log ``embryo`` (an :class:`morphogen.embryo.Embryo`) to the recording
    stream ``rec`` at ``step`` = ``embryo.step``, with the recorder's entities."""
    import rerun as rr

    from morphogen.record.convert import LINK_COLOUR, column_values, strips, type_colour

    dim = embryo.dim
    rec.set_time("step", sequence=int(embryo.step))
    if dim == 3:
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("/cells", rr.AnnotationContext(
        [(i, name, type_colour(i)) for i, name in enumerate(embryo.type_names)]), static=True)
    x = np.asarray(embryo.positions, dtype=np.float32)
    points = rr.Points3D if dim == 3 else rr.Points2D
    rec.log("/cells", points(x, radii=_radii(embryo),
                             class_ids=np.asarray(embryo.cell_type, dtype=np.uint16),
                             show_labels=False))
    values: dict[str, Any] = {}
    for name, column in embryo.columns.items():
        if name != "cell_type":
            values.update(column_values(name, np.asarray(column)))
    if values:
        rec.log("/cells", rr.AnyValues(**values))
    lines = rr.LineStrips3D if dim == 3 else rr.LineStrips2D
    rec.log("/links", lines(strips(x, embryo.links), radii=0.03, colors=[LINK_COLOUR]))
    if embryo.genome is not None:
        import yaml

        text = yaml.safe_dump(embryo.genome.model_dump(mode="json", exclude_unset=True),
                              sort_keys=False)
        rec.log("/genome", rr.TextDocument(f"```yaml\n{text}```\n",
                                           media_type=rr.MediaType.MARKDOWN), static=True)


def _radii(embryo: Any) -> np.ndarray:
    """(N,) float32 point radii: r_e / 2 of each cell's module, as the recorder draws
    them; without the genome, half the mean link length."""
    genome = embryo.genome
    if genome is not None:
        r_e = np.array([genome.modules[m].sa.r_e for m in embryo.module_names])
        return (0.5 * r_e[np.asarray(embryo.module)]).astype(np.float32)
    lengths = embryo.link_lengths()
    radius = 0.5 * float(lengths.mean()) if len(lengths) else 0.5
    return np.full(embryo.n_cells, radius, dtype=np.float32)


def _recording_files(path: Path) -> list[Path]:
    """A recording and its physical phase's companion file, when there is one."""
    from morphogen.record.physics import companion_path

    companion = companion_path(path)
    return [path, companion] if companion.is_file() else [path]


def _chunks(files: list[Path], dims: set[int]) -> Iterator[Any]:
    """Every chunk of the first recording in each file; the dimension of ``/cells``
    (2 or 3) is added to ``dims`` on the way."""
    from rerun.chunk import RrdReader

    for file in files:
        reader = RrdReader(file)
        stores = reader.recordings()
        if not stores:
            raise ValueError(f"{file}: holds no recording")
        for chunk in reader.stream(store=stores[0]):
            if chunk.entity_path == "/cells" and not dims:
                names = chunk.to_record_batch().schema.names
                dims.update(2 if n.startswith("Points2D:") else 3 for n in names
                            if n.endswith(":positions"))
            yield chunk


def viewer(x: Any, *, width: int | None = None, height: int | None = None) -> Any:
    """A ``rerun.notebook.Viewer`` holding ``x``, not displayed yet.

    Args:
        x: an :class:`morphogen.embryo.Embryo`, a run's ``--out`` folder (its one
            ``.rrd`` recording, else its ``embryo.npz``), or an ``.rrd`` file.
        width, height: of the viewer, pixels (None: Rerun's defaults).

    Raises:
        ImportError: rerun-sdk or rerun-notebook is not installed (names the extra).
        FileNotFoundError: ``x`` names no such file or folder, or a folder with
            neither a recording nor an embryo.
        ValueError: ``x`` is neither an embryo, a folder nor an ``.rrd`` file, or
            the folder holds several recordings.
    """
    rr = _rerun()
    from rerun.notebook import Viewer

    from morphogen.embryo import Embryo
    from morphogen.record.layout import default_blueprint

    files: list[Path] = []
    embryo = x if isinstance(x, Embryo) else None
    if embryo is None:
        if not isinstance(x, (str, os.PathLike)):
            raise ValueError(f"morphogen.show: expected an Embryo, a run folder or an .rrd "
                             f"file, got {type(x).__name__}")
        path = Path(x)
        if not path.exists():
            raise FileNotFoundError(f"morphogen.show: {path}: no such file or folder")
        if path.is_dir():
            from morphogen.export.vtk import development_recordings

            found = development_recordings(path)
            if len(found) > 1:
                raise ValueError(f"morphogen.show: {path} holds {len(found)} recordings "
                                 f"({', '.join(map(str, found))}); show one of them")
            if found:
                files = _recording_files(found[0])
            elif (path / "embryo.npz").is_file():
                embryo = Embryo.load(path)
            else:
                raise FileNotFoundError(f"morphogen.show: {path} holds neither a recording "
                                        "(.rrd) nor an embryo.npz")
        elif path.suffix == ".rrd":
            files = _recording_files(path)
        else:
            raise ValueError(f"morphogen.show: {path}: expected a run folder or an .rrd file")
    name = "embryo" if embryo is None else (getattr(embryo.genome, "name", "") or "embryo")
    rec = rr.RecordingStream("morphogen", send_properties=False)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    widget = Viewer(recording=rec, width=width, height=height)
    if embryo is not None:
        rec.send_recording_name(f"{name} seed {embryo.seed} step {embryo.step}")
        log_embryo(rec, embryo)
        dim = embryo.dim
    else:
        dims: set[int] = set()
        rr.send_chunks(_chunks(files, dims), recording=rec)
        dim = min(dims) if dims else 3
    rec.send_blueprint(default_blueprint(dim))
    rec.flush()
    return widget


def show(x: Any, *, width: int | None = None, height: int | None = None) -> None:
    """Show an embryo, a run folder or an ``.rrd`` recording inline in a notebook
    (see :func:`viewer` for what ``x`` may be and what it raises)."""
    viewer(x, width=width, height=height).display()
