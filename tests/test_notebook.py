"""``morphogen.show(x)``: what Rerun's notebook viewer is sent, replayed into a file.

The widget queues every message until a notebook front end says it is ready;
here none does, so the queued ``.rrd`` messages are exactly what it would be
sent. They are replayed into one recording file and read back.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import morphogen

rr = pytest.importorskip("rerun", reason="needs rerun-sdk (pip install 'morphogen[notebook]')")
pytest.importorskip("rerun_notebook", reason="needs rerun-notebook "
                    "(pip install 'morphogen[notebook]')")

from rerun.chunk import RrdReader  # noqa: E402

from morphogen.record import Recorder  # noqa: E402
from morphogen.record.convert import column_values  # noqa: E402
from morphogen.record.notebook import viewer  # noqa: E402
from morphogen.record.readback import Recording, read_recording, same_content  # noqa: E402

GENOMES = Path(__file__).resolve().parents[1] / "genomes"


def _sent(widget, tmp: Path) -> tuple[Recording, list[tuple[str, str]]]:
    """The recording the widget was sent (replayed into tmp/shown.rrd) and the views
    of the blueprints it was sent."""
    messages = tmp / "messages"
    messages.mkdir()
    out = rr.RecordingStream("morphogen", recording_id="shown", send_properties=False)
    out.save(tmp / "shown.rrd")
    views: list[tuple[str, str]] = []
    for i, (content, buffers) in enumerate(widget._viewer._event_queue):
        assert content == {"type": "rrd"}
        file = messages / f"{i}.rrd"
        file.write_bytes(bytes(buffers[0]))
        reader = RrdReader(file)
        for store in reader.recordings():
            rr.send_chunks(reader.stream(store=store), recording=out)
        views += Recording._views(reader)
    out.flush()
    out.disconnect()
    return read_recording(tmp / "shown.rrd"), views


@pytest.fixture(scope="module")
def regions():
    return morphogen.develop(GENOMES / "disc2d_regions.yaml", seed=0, steps=60)


def test_an_embryo_is_logged_with_every_column(tmp_path, regions):
    rec, views = _sent(viewer(regions), tmp_path)
    assert ("2D", "/") in views
    n = regions.n_cells
    assert np.array_equal(rec.latest("/cells", "Points2D:positions"),
                          regions.positions.astype(np.float32))
    assert np.array_equal(rec.latest("/cells", "Points2D:class_ids"), regions.cell_type)
    assert rec.steps("/cells", "Points2D:positions") == [regions.step]
    for name, column in regions.columns.items():
        if name == "cell_type":
            continue
        for component, values in column_values(name, column):
            got = rec.latest("/cells", component)
            assert len(got) == n and np.array_equal(got, values), component
    assert len(rec.latest("/links", "LineStrips2D:strips")) == len(regions.links)
    labels = [e["class_description"]["info"]["label"]
              for e in rec.latest("/cells", "AnnotationContext:context")[0]]
    assert labels == list(regions.type_names)
    assert "disc2d_regions" in rec.latest("/genome", "TextDocument:text")[0]


def test_a_recording_is_sent_whole_with_its_physics(tmp_path):
    from morphogen.record.physics import PoseRecorder, companion_path

    path = tmp_path / "run" / "blob.rrd"
    embryo = morphogen.develop(GENOMES / "blob.yaml", seed=0, steps=40,
                               recorder=(recorder := Recorder(path)))
    poses = PoseRecorder(companion_path(path), recording_id=recorder.id,
                         tissue=np.zeros(embryo.n_cells, np.int8), radius=0.05)
    for t in (0.0, 0.5):
        poses(t, embryo.positions + t)
    poses.close()
    for shown_from in (path, path.parent):   # the file, or the run's folder
        sent = tmp_path / f"sent-{shown_from.name}"
        sent.mkdir()
        rec, views = _sent(viewer(shown_from), sent)
        assert ("3D", "/") in views
        assert same_content(read_recording(path), rec,
                            skip=("/physics", "/__properties")) == ["blueprint: different views"]
        physics = {k: v for k, v in read_recording(companion_path(path)).content().items()
                   if k[0].startswith("/physics")}
        shown = {k: v for k, v in rec.content().items() if k[0].startswith("/physics")}
        assert physics.keys() == shown.keys() and physics
        for key, (steps, lengths, values) in physics.items():
            assert shown[key][:2] == (steps, lengths) and shown[key][2].equals(values), key
        assert len(rec.series[("/physics/cells", "Points3D:positions")].values) == 2


def test_a_run_folder_without_recording_shows_its_embryo(tmp_path, regions):
    regions.save(tmp_path / "run")
    rec, _ = _sent(viewer(tmp_path / "run"), tmp_path)
    assert np.array_equal(rec.latest("/cells", "Points2D:positions"),
                          regions.positions.astype(np.float32))
    assert np.array_equal(rec.latest("/cells", "W"), regions.columns["W"])


def test_show_displays_the_viewer(monkeypatch, regions):
    from rerun.notebook import Viewer

    shown = []
    monkeypatch.setattr(Viewer, "display", lambda self, **kw: shown.append(self))
    assert morphogen.show(regions) is None
    assert len(shown) == 1 and isinstance(shown[0], Viewer)


def test_what_cannot_be_shown_is_named(tmp_path):
    with pytest.raises(ValueError, match="expected an Embryo"):
        viewer(42)
    with pytest.raises(FileNotFoundError, match="nowhere: no such file"):
        viewer(tmp_path / "nowhere")
    with pytest.raises(FileNotFoundError, match="neither a recording"):
        viewer(tmp_path)
    (tmp_path / "a.txt").write_text("")
    with pytest.raises(ValueError, match=r"a run folder or an \.rrd file"):
        viewer(tmp_path / "a.txt")
    for name in ("a.rrd", "b.rrd"):
        (tmp_path / name).write_bytes(b"RRF2")
    with pytest.raises(ValueError, match="2 recordings"):
        viewer(tmp_path)


def test_without_rerun_notebook_the_error_names_the_extra(monkeypatch, regions):
    monkeypatch.setitem(sys.modules, "rerun_notebook", None)   # an import of it fails
    with pytest.raises(ImportError, match=r"pip install 'morphogen\[notebook\]'"):
        morphogen.show(regions)
