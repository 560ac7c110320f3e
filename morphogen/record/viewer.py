"""``morphogen view FILE.rrd [--web]``: the Rerun viewer on a recording.

Without ``--web`` the native viewer opens the file (it needs a display).
With ``--web`` the ``rerun`` command (from rerun-sdk) serves the web viewer
over HTTP and the recording over gRPC, both bound to 127.0.0.1 only, and the
address to open is printed on stdout once both ports answer; Ctrl-C (or
SIGTERM) stops the server.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import IO, Any
from urllib.parse import quote

HOST = "127.0.0.1"
DEFAULT_WEB_PORT = 9090
DEFAULT_GRPC_PORT = 9876


def recording_problem(path: Path) -> str | None:
    """Why ``path`` cannot be viewed (missing, a folder, not an .rrd, damaged), or None."""
    if not path.exists():
        return f"{path}: no such file"
    if not path.is_file():
        return f"{path}: not a file"
    with path.open("rb") as f:
        magic = f.read(4)
    if not magic.startswith(b"RRF"):
        return f"{path}: not a Rerun recording (.rrd files start with 'RRF')"
    return _damage(path)


def _damage(path: Path) -> str | None:
    """Why the recording's frames cannot be read (a file cut short, garbled), or None."""
    import warnings

    try:
        from rerun.chunk import RrdReader
    except ImportError:
        return None  # reported as rerun missing
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a file without its footer is still readable
            reader = RrdReader(str(path))
            if not reader.recordings():
                return f"{path}: holds no recording"
    except (RuntimeError, OSError, ValueError) as exc:
        return f"{path}: a damaged or truncated Rerun recording ({exc})"
    return None


def rerun_missing() -> str | None:
    """A message if rerun-sdk is not installed, else None."""
    import importlib.util

    if importlib.util.find_spec("rerun") is None:
        return "needs rerun-sdk: pip install 'morphogen[record]'"
    return None


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((HOST, 0))
        return int(s.getsockname()[1])


def port_in_use(port: int) -> bool:
    """Whether something already listens on (or holds) 127.0.0.1:``port``."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((HOST, port))
        except OSError:
            return True
    return False


def web_address(web_port: int, grpc_port: int) -> str:
    """The web viewer's address, connected to the recording's gRPC server."""
    proxy = quote(f"rerun+http://{HOST}:{grpc_port}/proxy", safe="")
    return f"http://{HOST}:{web_port}/?url={proxy}"


def rerun_binary() -> list[str]:
    """The ``rerun`` executable shipped in rerun-sdk (``RERUN_CLI_PATH`` overrides it).

    Run directly, not through ``python -m rerun``, whose Python wrapper would
    leave the server running when it is stopped.
    """
    import importlib.util

    if "RERUN_CLI_PATH" in os.environ:
        return [os.environ["RERUN_CLI_PATH"]]
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.submodule_search_locations:
        folder = Path(next(iter(spec.submodule_search_locations)))
        for exe in (folder / "Rerun.app" / "Contents" / "MacOS" / "Rerun", folder / "rerun",
                    folder / "rerun.exe"):
            if exe.is_file():
                return [str(exe)]
    return [sys.executable, "-m", "rerun_cli"]


def rerun_command(path: Path, *, web: bool, web_port: int = DEFAULT_WEB_PORT,
                  grpc_port: int = DEFAULT_GRPC_PORT) -> list[str]:
    """The ``rerun`` command line that shows ``path``."""
    cmd = rerun_binary()
    if web:
        cmd += ["--serve-web", "--bind", HOST, "--port", str(grpc_port),
                "--web-viewer-port", str(web_port)]
    return [*cmd, str(path)]


def _die_with_parent() -> None:  # pragma: no cover - runs in the child
    """Linux: the server gets SIGTERM when morphogen dies, even by SIGKILL."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _listening(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(0.5)
        return s.connect_ex((HOST, port)) == 0


def serve_web(path: Path, *, web_port: int, grpc_port: int, out: IO[str] | None = None,
              ready_timeout: float = 60.0) -> int:
    """Serve ``path`` in the web viewer until interrupted; print the address on ``out``.

    Ports 0 pick free ones. Returns the exit status (0 when stopped by Ctrl-C
    or SIGTERM, 1 when the server failed to start or died).
    """
    out = out or sys.stdout
    web_port = web_port or free_port()
    grpc_port = grpc_port or free_port()
    preexec = _die_with_parent if sys.platform.startswith("linux") else None
    proc = subprocess.Popen(rerun_command(path, web=True, web_port=web_port,
                                          grpc_port=grpc_port),
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            preexec_fn=preexec)  # only sets the death signal

    def stop(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        deadline = time.monotonic() + ready_timeout
        while not (_listening(web_port) and _listening(grpc_port)):
            if proc.poll() is not None:
                print(f"morphogen view: the rerun server exited ({proc.returncode}) before "
                      "serving", file=sys.stderr)
                return 1
            if time.monotonic() > deadline:
                print(f"morphogen view: the rerun server did not answer in {ready_timeout:g} s",
                      file=sys.stderr)
                return 1
            time.sleep(0.1)
        print(web_address(web_port, grpc_port), file=out, flush=True)
        print("serving on 127.0.0.1 only; Ctrl-C stops", file=sys.stderr, flush=True)
        return 0 if proc.wait() == 0 else 1
    except KeyboardInterrupt:
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)
        stop_process(proc, timeout=10)


def stop_process(proc: subprocess.Popen, timeout: float) -> None:
    """Terminate ``proc`` if it still runs; kill it if it outlives ``timeout`` seconds."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def open_native(path: Path) -> int:
    """Open ``path`` in the native viewer; its exit status."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        print("morphogen view: no display for the native viewer (DISPLAY is unset); "
              "use --web", file=sys.stderr)
        return 2
    return subprocess.call(rerun_command(path, web=False))
