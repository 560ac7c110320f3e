"""Screenshots of the Rerun web viewer in headless Chromium (tests, README image).

The machinery of ``tests/test_viewer_browser.py``: serve a recording with
``morphogen view --web`` (:class:`ServedRecording`), open the printed
address in Debian's ``chromium`` driven by playwright (``executable_path`` set,
no browser download), wait for the first frame and screenshot it
(:func:`screenshot_viewer`), then count coloured pixels in the embryo view
(:func:`coloured_fraction`): the viewer's chrome is grey, cells are coloured
by type, so an empty recording scores about 0.

What it takes (rerun 0.41, Chromium 156): the web viewer renders headless only
on WebGL2 through SwiftShader (:data:`CHROMIUM_FLAGS`, and ``&renderer=webgl``
in the address: the WebGPU path crashes on a 32 MiB buffer); the first frame
comes after about 20 s on 2 cores, and the first screenshot call blocks until
one is painted. Requests to anything but loopback are refused (fonts and
telemetry fail harmlessly).

Make the README picture with::

    .venv/bin/python -m morphogen.record.browser genomes/blob.yaml docs/viewer.png
"""

from __future__ import annotations

import argparse
import io
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any
from urllib.parse import urlparse

import numpy as np

from morphogen.record.viewer import stop_process

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run",
)
VIEWPORT = (1280, 800)
LOOPBACK = {"127.0.0.1", "localhost", "::1", "[::1]"}


def chromium_path() -> str | None:
    """The system Chromium (``MORPHOGEN_CHROMIUM`` overrides), or None if absent."""
    path = os.environ.get("MORPHOGEN_CHROMIUM", CHROMIUM)
    return path if Path(path).is_file() else None


def morphogen_command() -> list[str]:
    """The ``morphogen`` console script of this Python (``-m morphogen.cli`` if absent)."""
    script = Path(sys.executable).parent / "morphogen"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "morphogen.cli"]


class ServedRecording:
    """``morphogen view --web FILE`` on free ports, for the life of a ``with`` block.

    Attributes:
        address: the printed address of the web viewer (127.0.0.1).
    """

    def __init__(self, path: str | os.PathLike[str], ready_timeout: float = 60.0) -> None:
        self.path = Path(path)
        self.ready_timeout = ready_timeout
        self.address = ""
        self._proc: subprocess.Popen[str] | None = None

    def __enter__(self) -> ServedRecording:
        cmd = [*morphogen_command(), "view", str(self.path), "--web", "--web-port", "0",
               "--grpc-port", "0"]
        self._proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                      stderr=subprocess.DEVNULL, text=True)
        assert self._proc.stdout is not None
        line = self._proc.stdout.readline().strip()  # printed once both ports answer
        if not line.startswith("http://127.0.0.1:"):
            self.__exit__(None, None, None)
            raise RuntimeError(f"morphogen view --web printed {line!r}, expected an address "
                               "on 127.0.0.1")
        self.address = line
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        proc, self._proc = self._proc, None
        if proc is not None:
            stop_process(proc, timeout=15)


def viewer_url(address: str) -> str:
    """The address with the WebGL renderer forced (WebGPU crashes under SwiftShader)."""
    return address + ("&" if "?" in address else "?") + "renderer=webgl"


def view_region(width: int, height: int) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) of the inside of the embryo view in the default layout.

    The embryo view takes the left 3/5 of the window below the top bar and
    above the time panel (blueprint and selection panels collapsed); this is
    its middle, clear of the view's title bar and borders.
    """
    return int(0.04 * width), int(0.14 * height), int(0.56 * width), int(0.62 * height)


def coloured_fraction(png: bytes, region: tuple[int, int, int, int] | None = None) -> float:
    """Share of the pixels of ``region`` that are coloured (saturation > 0.35,
    brightness > 60/255): cells, not the viewer's grey background and chrome."""
    from PIL import Image

    image = Image.open(io.BytesIO(png)).convert("RGB")
    if region is None:
        region = view_region(*image.size)
    rgb = np.asarray(image.crop(region), dtype=np.float64)
    top, low = rgb.max(axis=2), rgb.min(axis=2)
    saturation = (top - low) / np.maximum(top, 1.0)
    coloured = (saturation > 0.35) & (top > 60.0)
    return float(coloured.mean())


def _only_loopback(route: Any) -> None:
    host = urlparse(route.request.url).hostname or ""
    if host in LOOPBACK:
        route.continue_()
    else:
        route.abort()


def screenshot_viewer(address: str, *, min_fraction: float | None = None,
                      timeout: float = 75.0, poll: float = 2.0, extra_shots: int = 0,
                      settle: float = 0.0,
                      viewport: tuple[int, int] = VIEWPORT) -> tuple[bytes, float, float]:
    """Open the web viewer at ``address`` in headless Chromium and screenshot it.

    Waits for the first painted frame, then screenshots every ``poll``
    seconds until the embryo view's coloured fraction reaches
    ``min_fraction`` (None: after ``extra_shots`` more shots) or ``timeout``
    seconds have passed since launch; then, if ``settle`` > 0, waits that
    long (the rest of the file streams in) and takes the last screenshot.

    Returns:
        ``(png bytes, coloured fraction of the embryo view, seconds to the
        first frame)`` of the last screenshot.

    Raises:
        RuntimeError: no system Chromium.
    """
    from playwright.sync_api import sync_playwright

    exe = chromium_path()
    if exe is None:
        raise RuntimeError(f"no Chromium at {CHROMIUM}: apt-get install chromium")
    t0 = time.monotonic()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, headless=True,
                                    args=list(CHROMIUM_FLAGS))
        try:
            page = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]})
            page.route("**/*", _only_loopback)
            page.goto(viewer_url(address))
            left_ms = max(timeout - (time.monotonic() - t0), 1.0) * 1e3
            png = page.screenshot(timeout=left_ms)  # blocks until a frame is painted
            first_frame = time.monotonic() - t0
            fraction = coloured_fraction(png)
            shots = 0
            while time.monotonic() - t0 + poll < timeout:
                if min_fraction is not None and fraction >= min_fraction:
                    break
                if min_fraction is None and shots >= extra_shots:
                    break
                page.wait_for_timeout(poll * 1e3)
                png = page.screenshot(timeout=left_ms)
                fraction = coloured_fraction(png)
                shots += 1
            if settle > 0:
                page.wait_for_timeout(settle * 1e3)
                png = page.screenshot(timeout=left_ms)
                fraction = coloured_fraction(png)
        finally:
            browser.close()
    return png, fraction, first_frame


def record(genome: str, path: Path, *, seed: int = 0, steps: int | None = None) -> Any:
    """Grow ``genome`` recording it to ``path``; the embryo."""
    from morphogen.record.recorder import Recorder
    from morphogen.scheduler import develop

    return develop(genome, seed=seed, steps=steps, recorder=Recorder(path))


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m morphogen.record.browser GENOME OUT.png``: a screenshot of the viewer."""
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("genome")
    parser.add_argument("out", type=Path)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--min-fraction", type=float, default=0.02,
                        help="wait until this share of the embryo view is coloured")
    parser.add_argument("--settle", type=float, default=20.0,
                        help="then wait this many seconds for the whole file to load")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "recording.rrd"
        embryo = record(args.genome, rrd, seed=args.seed, steps=args.steps)
        with ServedRecording(rrd) as served:
            png, fraction, first = screenshot_viewer(
                served.address, min_fraction=args.min_fraction, settle=args.settle,
                timeout=75.0 + args.settle)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_bytes(png)
    print(f"{args.out}: {embryo.n_cells} cells at step {embryo.step}; first frame after "
          f"{first:.1f} s; {100 * fraction:.1f}% of the embryo view coloured")
    return 0


if __name__ == "__main__":
    sys.exit(main())
