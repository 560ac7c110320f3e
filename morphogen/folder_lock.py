"""One command at a time in an output folder: a lock on ``FOLDER/.morphogen.lock``.

The lock is ``fcntl.flock`` on that file, so the kernel lets it go when the
process holding it ends, however it ends: a run killed with SIGKILL leaves
no lock held (at most the file, which the next run takes). A second command
asking for a held folder is refused at once with :class:`FolderBusy`,
naming the holder's process id and command line. A released lock's file is
removed, and so is the folder when the lock made it and nothing else was
written there (a refused genome leaves no empty folder behind). Where
``fcntl`` is missing (Windows) folders are not locked.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path

from morphogen.atomic import writing
from morphogen.errors import UsageError

try:
    import fcntl
except ImportError:  # Windows: no flock
    fcntl = None  # type: ignore[assignment]

LOCK_NAME = ".morphogen.lock"


class FolderBusy(UsageError):
    """Another live process holds the output folder's lock."""


def holder(folder: str | os.PathLike[str]) -> str:
    """What the lock file of ``folder`` says of its holder: ``pid N: COMMAND`` (or '')."""
    try:
        pid, _, command = (Path(folder) / LOCK_NAME).read_text().partition("\n")
    except (OSError, UnicodeDecodeError):
        return ""
    return f"pid {pid.strip()}: {command.strip()}" if pid.strip() else ""


@contextlib.contextmanager
def hold(folder: str | os.PathLike[str], flag: str = "--out", *,
         create: bool = True) -> Iterator[Path]:
    """Hold ``folder``'s lock for the block (the folder is made if missing).

    Args:
        folder: the output folder.
        flag: the option that named it, for the message (``--out``, ``--resume``).
        create: False: a folder that is not there is not made, and not locked
            (``--resume`` of a run that never was: the command says so).

    Raises:
        FolderBusy: a live process holds the lock (exit 2 from the command).
        OutputError: the folder cannot be made or the lock file written.
    """
    folder = Path(folder)
    if fcntl is None or not (create or folder.is_dir()):
        yield folder
        return
    made = not folder.exists()
    path = folder / LOCK_NAME
    fd = _take(folder, path, flag)
    try:
        with writing(folder):
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n{' '.join(sys.argv)}\n".encode())
        yield folder
    finally:
        with contextlib.suppress(OSError):
            path.unlink()
        os.close(fd)  # the lock goes with the descriptor
        if made:
            with contextlib.suppress(OSError):
                folder.rmdir()  # only if empty


def _take(folder: Path, path: Path, flag: str) -> int:
    """Open and lock ``path``; its descriptor. Retried when the file was replaced
    between the open and the lock (a holder removing it as it let go)."""
    while True:
        with writing(folder):  # the folder is named: the lock file is ours, not the user's
            folder.mkdir(parents=True, exist_ok=True)
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            who = holder(folder)
            raise FolderBusy(f"{flag} {folder}: another morphogen command "
                             f"({who or 'a live process'}) is writing there; wait for it "
                             "to end or choose another folder") from None
        except BaseException:
            os.close(fd)
            raise
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)
