"""The web viewer in a real browser: a recording of blob shows its cells.

``morphogen view --web`` serves the recording; headless Debian ``chromium``
(``/usr/bin/chromium``; ``make chromium`` installs it as root, and ``.ci/run`` does),
driven by playwright with ``executable_path`` set, opens the printed address
and screenshots the first frame; the embryo view must be coloured by cells.
The control, a recording with the same layout and no cells, must not be: the
pixel count tells a drawn embryo from an empty view.

Marked ``browser``: ``make test-browser`` runs it, ``make test`` leaves it out. Skipped
where Chromium or playwright is missing, except under CI (``CI`` set), where that is a
failure.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

import morphogen

pytest.importorskip("rerun", reason="needs rerun-sdk (pip install 'morphogen[record]')")

from morphogen.record import Recorder
from morphogen.record.browser import (
    ServedRecording,
    chromium_path,
    coloured_fraction,
    screenshot_viewer,
    view_region,
)

#: Share of the embryo view that must be coloured: blob fills about 60% of it.
MIN_COLOURED = 0.02
#: An empty view scores 0; chrome that ever strays into the region stays far below this.
MAX_COLOURED_EMPTY = 0.002


def _need_browser() -> None:
    missing = []
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing.append("the playwright package (pip install 'morphogen[browser]')")
    if chromium_path() is None:
        missing.append("/usr/bin/chromium (`make chromium` as root installs it)")
    if missing:
        message = "needs " + " and ".join(missing)
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)


@pytest.fixture()
def browser_ready():
    _need_browser()


@pytest.fixture()
def blob_recording(tmp_path, blob_path):
    path = tmp_path / "blob.rrd"
    morphogen.develop(blob_path, seed=0, recorder=Recorder(path))
    return path


def _empty_recording(path: Path) -> Path:
    """The recorder's layout and genome document, but no cells."""
    import rerun as rr

    from morphogen.record.layout import default_blueprint

    rec = rr.RecordingStream("morphogen", recording_id="empty", send_properties=False)
    rec.save(path, default_blueprint=default_blueprint(3))
    rec.log("/genome", rr.TextDocument("(no cells)"), static=True)
    rec.set_time("step", sequence=0)
    rec.log("/metrics/cells", rr.Scalars(0.0))
    rec.disconnect()
    return path


@pytest.mark.browser
def test_the_web_viewer_shows_the_cells_of_blob_and_none_of_an_empty_recording(
        browser_ready, blob_recording, tmp_path):
    t0 = time.monotonic()
    with ServedRecording(blob_recording) as served:
        assert served.address.startswith("http://127.0.0.1:")
        png, fraction, first = screenshot_viewer(served.address, min_fraction=MIN_COLOURED,
                                                 timeout=75.0)
    shot = tmp_path / "blob.png"
    shot.write_bytes(png)
    assert fraction >= MIN_COLOURED, (
        f"only {100 * fraction:.2f}% of the embryo view {view_region(1280, 800)} is coloured "
        f"(first frame after {first:.1f} s, {time.monotonic() - t0:.1f} s in all); see {shot}")

    path = _empty_recording(tmp_path / "empty.rrd")  # the control: the same layout, no cells
    with ServedRecording(path) as served:
        png, fraction, _ = screenshot_viewer(served.address, extra_shots=1, timeout=60.0)
    (tmp_path / "empty.png").write_bytes(png)
    assert fraction <= MAX_COLOURED_EMPTY, f"{100 * fraction:.2f}% coloured in an empty view"
    assert coloured_fraction(png, (0, 0, 1280, 800)) < 0.05  # the whole window is mostly grey
