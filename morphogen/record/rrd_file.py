"""An ``.rrd`` file that appears under its name only when it is whole.

Rerun's file sink writes from a thread of its own: a write that fails (a
full disk, a folder gone) stops it, is said in Rerun's log and is not raised
to Python. So a recording is streamed to a temporary file next to its final
name (``.NAME.XXXXXXXX.part``), and when the stream is closed it is checked
(the footer Rerun writes at the end of a finished stream is there and reads)
and renamed to its name, or removed and reported as an
:class:`morphogen.errors.OutputError` naming the file. A run killed while
recording leaves only the hidden temporary file.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
import warnings
from pathlib import Path
from types import ModuleType
from typing import Any

from morphogen.atomic import writing
from morphogen.errors import OutputError

#: Rerun's log filter while its bindings load: the file sink's own lines on a
#: failed write are left out, as :meth:`RrdFile.finish` reports the failure
#: (an explicit ``RUST_LOG`` is kept).
SINK_LOG_FILTER = "warn,re_log_encoding=off,re_sdk::recording_stream=off"

#: Free bytes below which a stream that stopped short is put down to a full disk.
FULL_DISK_BYTES = 1 << 20


def import_rerun() -> ModuleType:
    """``import rerun``, with :data:`SINK_LOG_FILTER` as its log filter if it loads now."""
    if "RUST_LOG" in os.environ:
        import rerun
        return rerun
    os.environ["RUST_LOG"] = SINK_LOG_FILTER  # read once, when the bindings load
    try:
        import rerun
    finally:
        del os.environ["RUST_LOG"]
    return rerun


class RrdFile:
    """Where one ``rerun.RecordingStream`` is saved: ``path``, once finished whole.

    Args:
        path: the final ``.rrd`` file; its folder is created.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.partial: Path | None = None

    def save(self, rec: Any, **kwargs: Any) -> None:
        """Start ``rec.save`` (with ``kwargs``) to a temporary file beside :attr:`path`.

        Raises:
            OutputError: the folder cannot be made or written.
        """
        with writing(self.path):
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".part",
                                        dir=self.path.parent)
        os.close(fd)
        self.partial = Path(name)
        try:
            rec.save(self.partial, **kwargs)
        except BaseException:
            self.discard()
            raise

    def finish(self, rec: Any) -> None:
        """Disconnect ``rec`` (Rerun writes the footer) and rename the file to :attr:`path`.

        Idempotent. Raises:
            OutputError: the stream stopped short (the temporary file is removed,
                nothing is left under :attr:`path`), or the rename failed.
        """
        rec.disconnect()
        partial, self.partial = self.partial, None
        if partial is None:
            return
        if not _whole(partial):
            cause = _cause(partial.parent)
            partial.unlink(missing_ok=True)
            raise OutputError.of(self.path, cause)
        try:
            with writing(self.path):
                os.replace(partial, self.path)
        finally:
            partial.unlink(missing_ok=True)

    def discard(self) -> None:
        """Remove the temporary file, if any (the recording is given up)."""
        if self.partial is not None:
            self.partial.unlink(missing_ok=True)
            self.partial = None


def _whole(path: Path) -> bool:
    """Whether the ``.rrd`` at ``path`` reads and ends with its footer."""
    from rerun.chunk import RrdReader

    try:
        with warnings.catch_warnings(record=True) as said:
            warnings.simplefilter("always")  # "no footer": a stream that stopped short
            recordings = RrdReader(str(path)).recordings()
    except (RuntimeError, OSError, ValueError):
        return False
    return bool(recordings) and not said


def _cause(folder: Path) -> OSError:
    """What most likely stopped Rerun's writer in ``folder`` (it does not say)."""
    with contextlib.suppress(OSError):
        disk = os.statvfs(folder)
        if disk.f_bavail * disk.f_frsize < FULL_DISK_BYTES:
            return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    if not folder.is_dir():
        return OSError(errno.ENOENT, "its folder was removed while recording")
    return OSError(errno.EIO, "Rerun's writer stopped before the end of the recording "
                   "(a write failed)")
