"""Recording runs for the Rerun viewer, reading recordings back, viewing them.

- :class:`Recorder` (``recorder.py``): the plugin that logs every stage of a
  run to an ``.rrd`` file; :class:`RecorderParams` its parameters, also the
  genome block ``development.behaviours.recorder`` (``plugins/recorder.py``).
- ``layout.py``: the default blueprint shipped in the file.
- ``readback.py``: :func:`read_recording`, what a file holds, without a GUI.
- ``viewer.py``: ``morphogen view FILE.rrd [--web]``.
- ``browser.py``: screenshots of the web viewer in headless Chromium.

Importing this package does not import rerun: the recorder imports it when a
run starts, the reader when a file is read.
"""

from morphogen.record.params import RecorderParams
from morphogen.record.recorder import Recorder

__all__ = ["Recorder", "RecorderParams", "read_recording"]


def __getattr__(name: str):
    if name == "read_recording":
        from morphogen.record.readback import read_recording
        return read_recording
    raise AttributeError(f"module 'morphogen.record' has no attribute {name!r}")
