"""I/O faults: a full disk, no permission or no folder under ``run --out``,
``--rerun``, ``--checkpoint-every``, ``sweep`` and ``evolve`` give one line naming
the file and the cause and exit 1, leave nothing half-written under a final
name, and a resume after the disk is freed completes.

A full disk is simulated in-process (:class:`FullDisk`: the k-th write under
a folder runs out of space), a failing Rerun writer by a file-size limit
(``RLIMIT_FSIZE``, no root needed), and a real full disk by a 300 kB tmpfs where
mounting one is permitted (root).
"""

from __future__ import annotations

import builtins
import csv
import errno
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from morphogen.cli import main
from morphogen.errors import OutputError

ROOT = Path(__file__).resolve().parents[1]
BLOB = str(ROOT / "genomes" / "blob.yaml")
RUN = ["run", BLOB, "--steps", "30", "--quiet"]
NO_SPACE = os.strerror(errno.ENOSPC)


class FullDisk:
    """The disk of ``folder``: writes of files under it are counted (``writes``: the
    final names, in order), and from the ``fail_at``-th (0-based) on it is full: that
    write puts half its bytes, then it and every later one raise ENOSPC, until
    :meth:`free`. Writes go through ``os.fdopen`` (``morphogen.atomic``) or ``open``
    for writing (appended tables)."""

    def __init__(self, folder: Path, monkeypatch: pytest.MonkeyPatch) -> None:
        self.folder = folder.resolve()
        self.writes: list[Path] = []
        self.fail_at: int | None = None
        self.full = False
        fdopen, real_open = os.fdopen, builtins.open

        def disk_fdopen(fd: int, *args: Any, **kwargs: Any) -> Any:
            f = fdopen(fd, *args, **kwargs)
            path = Path(os.readlink(f"/proc/self/fd/{fd}"))
            return _File(self, f, path) if self._under(path) else f

        def disk_open(file: Any, mode: str = "r", *args: Any, **kwargs: Any) -> Any:
            f = real_open(file, mode, *args, **kwargs)
            writing = isinstance(file, (str, os.PathLike)) and set(mode) & set("wax")
            path = Path(os.path.abspath(file)) if writing else None
            return _File(self, f, path) if path is not None and self._under(path) else f

        monkeypatch.setattr(os, "fdopen", disk_fdopen)
        monkeypatch.setattr(builtins, "open", disk_open)

    def fill_at(self, k: int) -> None:
        """A fresh count; the k-th write from now finds the disk full."""
        self.writes, self.fail_at, self.full = [], k, False

    def free(self) -> None:
        self.fail_at, self.full = None, False

    def _under(self, path: Path) -> bool:
        return path.is_relative_to(self.folder)

    def write(self, f: Any, data: bytes, path: Path) -> int:
        name = path.name
        if name.startswith("."):  # an atomic write's temporary file: .NAME.XXXXXXXX
            name = name[1:].rsplit(".", 1)[0]
        self.writes.append(path.with_name(name))
        if self.full or (self.fail_at is not None and len(self.writes) > self.fail_at):
            if not self.full:
                f.write(data[: len(data) // 2])  # what fits
            self.full = True
            raise OSError(errno.ENOSPC, NO_SPACE)
        return f.write(data)


class _File:
    def __init__(self, disk: FullDisk, f: Any, path: Path) -> None:
        self._disk, self._f, self._path = disk, f, path

    def write(self, data: Any) -> int:
        return self._disk.write(self._f, data, self._path)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._f, name)

    def __enter__(self) -> _File:
        return self

    def __exit__(self, *exc: object) -> None:
        self._f.close()


def assert_whole(folder: Path) -> None:
    """Every file under ``folder`` reads whole, and no temporary file is left."""
    if not folder.exists():
        return
    for path in folder.rglob("*"):
        assert not path.name.startswith("."), f"{path} left behind"
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                for name in data.files:
                    data[name]
        elif path.suffix == ".json":
            json.loads(path.read_text())
        elif path.suffix == ".yaml":
            yaml.safe_load(path.read_text())
        elif path.suffix == ".csv":
            text = path.read_text()
            assert text.endswith("\n"), f"{path} ends in a cut row"
            rows = list(csv.reader(text.splitlines()))
            assert len({len(r) for r in rows}) == 1, f"{path} has a cut row"
        elif path.suffix == ".rrd":
            from morphogen.record.viewer import recording_problem

            assert recording_problem(path) is None
        elif path.suffix == ".png":
            assert path.read_bytes().endswith(b"IEND\xaeB`\x82"), f"{path} cut short"


def _same_embryo(a: Path, b: Path) -> None:
    with np.load(a / "embryo.npz") as x, np.load(b / "embryo.npz") as y:
        assert sorted(x.files) == sorted(y.files)
        for name in x.files:
            np.testing.assert_array_equal(x[name], y[name], err_msg=name)


# --- run: --out and --checkpoint-every ---------------------------------------

def test_a_full_disk_at_each_write_of_a_run_is_one_line_and_a_resume_completes(
        tmp_path, monkeypatch, capsys):
    args = [*RUN, "--checkpoint-every", "10"]
    disk = FullDisk(tmp_path, monkeypatch)
    whole = tmp_path / "whole"
    assert main([*args, "--out", str(whole)]) == 0
    writes = [p.relative_to(whole.resolve()) for p in disk.writes]
    assert {"checkpoint.npz", "embryo.npz", "summary.json"} <= {str(p) for p in writes}
    for k, name in enumerate(writes):
        out = tmp_path / f"full{k}"
        disk.fill_at(k)
        capsys.readouterr()
        assert main([*args, "--out", str(out)]) == 1, name
        err = capsys.readouterr().err
        assert err == f"morphogen run: cannot write {out / name}: {NO_SPACE}\n"
        assert_whole(out)
        disk.free()  # the disk is freed: the run goes on from its last checkpoint
        if (out / "checkpoint.npz").exists():
            assert main([*RUN, "--resume", str(out)]) == 0, name
        else:
            assert k == 0 and main([*args, "--out", str(out)]) == 0
        _same_embryo(out, whole)


def test_no_permission_to_write_into_out_is_one_line(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    mkstemp = tempfile.mkstemp

    def refused(*args: Any, dir: Any = None, **kwargs: Any) -> Any:
        if dir is not None and Path(dir).resolve().is_relative_to(out.resolve()):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))
        return mkstemp(*args, dir=dir, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", refused)
    assert main([*RUN, "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err == f"morphogen run: cannot write {out / 'embryo.npz'}: Permission denied\n"
    assert not (out / "embryo.npz").exists()


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root writes into a read-only folder; "
                    "test_no_permission_to_write_into_out_is_one_line covers EACCES")
def test_a_read_only_out_folder_is_refused_before_the_run(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir(mode=0o500)
    try:
        assert main([*RUN, "--out", str(out)]) == 1
    finally:
        out.chmod(0o700)
    assert capsys.readouterr().err == f"morphogen run: cannot write {out}: Permission denied\n"
    assert not list(out.iterdir())


@pytest.mark.parametrize("command, target", [
    (["run", BLOB, "--steps", "5", "--quiet", "--out", "{bad}"], "{bad}"),
    (["run", BLOB, "--steps", "5", "--quiet", "--checkpoint-every", "2", "--out", "{bad}"],
     "{bad}"),
    (["run", BLOB, "--steps", "5", "--quiet", "--out", "{ok}", "--rerun", "{bad}/r.rrd"],
     "{bad}/r.rrd"),
    (["sweep", BLOB, "--vary", "development.modules.body.sa.p=0.1", "--quiet", "--out",
      "{bad}"], "{bad}"),
    (["evolve", BLOB, "--budget", "4", "--quiet", "--out", "{bad}"], "{bad}"),
], ids=["run-out", "run-checkpoint", "run-rerun", "sweep-out", "evolve-out"])
def test_an_out_path_through_a_file_is_one_line_exit_1(tmp_path, capsys, command, target):
    (tmp_path / "file").write_text("not a folder\n")
    paths = {"bad": str(tmp_path / "file" / "sub"), "ok": str(tmp_path / "ok")}
    assert main([part.format(**paths) for part in command]) == 1
    err = capsys.readouterr().err
    assert err == (f"morphogen {command[0]}: cannot write {target.format(**paths)}: "
                   "Not a directory\n")


# --- sweep and evolve ----------------------------------------------------------

@pytest.mark.parametrize("kind, extra", [
    ("sweep", ["--vary", "development.modules.body.sa.p=0.1"]),
    ("evolve", ["--budget", "4", "--param", "development.modules.body.sa.p=0.01:0.1"]),
])
def test_a_full_disk_at_the_first_write_of_a_search_is_one_line(tmp_path, monkeypatch,
                                                                capsys, kind, extra):
    disk = FullDisk(tmp_path, monkeypatch)
    disk.fill_at(0)
    out = tmp_path / "out"
    assert main([kind, BLOB, *extra, "--quiet", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err == f"morphogen {kind}: cannot write {out / f'{kind}.json'}: {NO_SPACE}\n"
    assert_whole(out)


def test_a_sweep_whose_disk_fills_mid_way_resumes_when_it_is_freed(tmp_path, monkeypatch,
                                                                   capsys, client):
    pytest.importorskip("pybullet")
    genome = yaml.safe_load((ROOT / "genomes" / "quadruped.yaml").read_text())
    body = genome["development"]["modules"]["body"]
    body["behaviours"]["gradients"]["g_max"] = 2  # a few dozen cells
    small = tmp_path / "small.yaml"
    small.write_text(yaml.safe_dump(genome, sort_keys=False))
    out = tmp_path / "out"
    args = ["sweep", str(small), "--vary", "development.modules.body.behaviours.gradients.g_max=2",
            "--repeats", "2", "--task", "floor", "--seconds", "0.3",
            "--scheduler", client.scheduler.address,
            "--quiet", "--no-plots", "--out", str(out)]
    disk = FullDisk(tmp_path, monkeypatch)
    disk.fill_at(3)  # sweep.json, the two tables' headers, then the first result row
    assert main(args) == 1
    err = capsys.readouterr().err
    assert err == f"morphogen sweep: cannot write {out / 'results.csv'}: {NO_SPACE}\n"
    assert [p.name for p in disk.writes[:4]] == ["sweep.json", "results.csv", "timings.csv",
                                                 "results.csv"]
    assert_whole(out)
    assert (out / "results.csv").read_text().count("\n") == 1, "the cut row is taken back"
    disk.free()
    assert main([*args, "--resume"]) == 0
    assert_whole(out)
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert sorted(r["status"] for r in rows) == ["ok", "ok"]


@pytest.mark.parametrize("table", ["sweep summary.csv", "evolve generations.csv"])
def test_a_search_table_is_written_whole_or_not_at_all(tmp_path, monkeypatch, table):
    from morphogen.search import evolve, sweep
    from morphogen.search.paths import parse_vary

    path = tmp_path / "table.csv"
    path.write_text("the previous table\n")
    if table.startswith("sweep"):
        vary = parse_vary("development.modules.body.sa.p=0.1,0.2")
        rows = [{vary.label: v, "n": 2, "n_ok": 2, "mean": 0.5, "std": 0.1, "min": 0.4,
                 "max": 0.6} for v in vary.texts]
        write = lambda: sweep.write_summary(rows, [vary], path)  # noqa: E731
    else:
        history = [{"generation": g, "evaluations": 4 * g, "best": 1.0, "mean": 0.5,
                    "failed": 0, "best_so_far": 1.0, "sigma": 0.2, "plan": "as grown"}
                   for g in range(3)]
        write = lambda: evolve._write_history(history, path)  # noqa: E731
    FullDisk(tmp_path, monkeypatch).fill_at(0)
    with pytest.raises(OutputError, match=f"cannot write {path}: {NO_SPACE}"):
        write()
    assert path.read_text() == "the previous table\n"
    assert_whole(tmp_path)


def test_an_os_error_that_no_writer_names_is_still_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    (out / "results.csv").mkdir(parents=True)  # where the table is read back from
    assert main(["sweep", BLOB, "--vary", "development.modules.body.sa.p=0.1", "--resume",
                 "--quiet",
                 "--out", str(out)]) == 1
    assert capsys.readouterr().err == (f"morphogen sweep: {out / 'results.csv'}: "
                                       f"{os.strerror(errno.EISDIR)}\n")


# --- the Rerun recording -------------------------------------------------------

LIMITED = """
import faulthandler, resource, signal, sys
faulthandler.dump_traceback_later(120, exit=True)  # a hang fails, with the stack, after 120 s
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # a write past the limit fails with EFBIG
resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[1]), int(sys.argv[1])))
from morphogen.cli import main
from morphogen.errors import OutputError
sys.exit(main(sys.argv[2:]))
"""


# slow: rerun-sdk 0.41's save and disconnect can block for good when its file writer fails
# (always when the failure is inside save, i.e. a limit below the 34 kB it writes; here, at
# disconnect, in 2 of 20 runs on a loaded 2-core machine: docs/reliability.md)
@pytest.mark.slow
def test_a_recording_whose_writer_fails_leaves_no_rrd(tmp_path):
    pytest.importorskip("rerun")
    out = tmp_path / "out"
    rrd = out / "blob.rrd"
    limit = 64_000  # the recording of 30 steps is about 150 kB, every other file < 10 kB
    done = subprocess.run([sys.executable, "-c", LIMITED, str(limit), *RUN,
                           "--out", str(out), "--rerun", str(rrd)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 1, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"morphogen run: cannot write {rrd}: "), \
        done.stderr
    assert not rrd.exists()
    assert_whole(out)


def test_a_full_tmpfs_under_out_and_rerun(tmp_path):
    """The real thing, where mounting a tmpfs is permitted (root): a 300 kB disk."""
    pytest.importorskip("rerun")
    disk = tmp_path / "disk"
    disk.mkdir()
    mount = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(disk)],
                           capture_output=True, text=True)
    if mount.returncode != 0:
        pytest.skip(f"mounting a tmpfs is not permitted here ({mount.stderr.strip()}); "
                    "the in-process tests above cover the behaviour")
    try:
        (disk / "ballast").write_bytes(bytes(200_000))
        out = disk / "q"
        cli = [sys.executable, "-m", "morphogen.cli", *RUN, "--checkpoint-every", "10"]
        full = subprocess.run([*cli, "--out", str(out), "--rerun", str(out / "blob.rrd")],
                              capture_output=True, text=True, timeout=600)
        assert full.returncode == 1, full.stderr
        lines = full.stderr.splitlines()
        assert len(lines) == 1, full.stderr
        assert lines[0].startswith(f"morphogen run: cannot write {out}/"), full.stderr
        assert lines[0].endswith(f": {NO_SPACE}"), full.stderr
        assert_whole(out)
        (disk / "ballast").unlink()  # the disk is freed
        again = [*RUN, "--resume", str(out)] if (out / "checkpoint.npz").exists() else \
            [*RUN, "--checkpoint-every", "10", "--out", str(out)]
        done = subprocess.run([sys.executable, "-m", "morphogen.cli", *again],
                              capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
        whole = tmp_path / "whole"
        subprocess.run([*cli, "--out", str(whole)], check=True, capture_output=True)
        _same_embryo(out, whole)
    finally:
        subprocess.run(["umount", str(disk)], check=True)
        shutil.rmtree(disk, ignore_errors=True)
