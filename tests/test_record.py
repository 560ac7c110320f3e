"""The Rerun recorder: what a recording holds, read back without a GUI; the CLI.

Recordings of blob (and of the quadruped when genomes/quadruped.yaml exists)
are read back with ``morphogen.record.readback`` and checked against the run
itself, observed by a probe plugin on the same hooks.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import morphogen
from morphogen.cli import main

rr = pytest.importorskip("rerun", reason="needs rerun-sdk (pip install 'morphogen[record]')")

from morphogen.record import Recorder  # noqa: E402
from morphogen.record.readback import read_recording, same_content  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
GENOMES = ROOT / "genomes"

#: Genomes recorded in full (quadruped only when it exists), steps capped.
CASES = [("blob", None)] + ([("quadruped", 400)] if (GENOMES / "quadruped.yaml").exists()
                            else [])


class StageProbe:
    """Watches a run through ``on_stage_end``: stage order, cells per finished step."""

    def __init__(self) -> None:
        self.calls: list[tuple[int, str]] = []
        self.cells: dict[int, int] = {}
        self.ids: dict[int, np.ndarray] = {}

    @morphogen.hookimpl
    def declare_behaviour(self):
        return morphogen.Behaviour(name="stage_probe", scope="genome")

    @morphogen.hookimpl
    def on_start(self, ctx):
        self.cells[0] = ctx.n_cells

    @morphogen.hookimpl
    def on_stage_end(self, ctx, stage):
        self.calls.append((ctx.step, stage))
        if stage == "step_end":
            self.cells[ctx.step + 1] = ctx.n_cells
            if ctx.step + 1 in (1, 60):
                self.ids[ctx.step + 1] = ctx.column("id").copy()

    @property
    def stages(self) -> list[str]:
        return list(dict.fromkeys(stage for _, stage in self.calls))


class ProbeColumns:
    """A gradient column and a vector column written by ``compute_signals``."""

    @morphogen.hookimpl
    def declare_behaviour(self):
        return morphogen.Behaviour(
            name="probe_columns", scope="genome",
            columns=(morphogen.Column("g_probe", np.int32, -1, "copy", gradient=True),
                     morphogen.Column("expr", np.float64, 0.0, "copy", shape=(2,))))

    @morphogen.hookimpl
    def compute_signals(self, ctx):
        n = ctx.n_cells
        ctx.column("g_probe")[:] = np.arange(n) % 5
        ctx.column("expr")[:, 0] = ctx.positions[:, 0]
        ctx.column("expr")[:, 1] = 1.0


def _record(tmp: Path, genome, name: str, *, seed: int = 0, steps: int | None = None,
            plugins=(), **params):
    path = tmp / f"{name}.rrd"
    embryo = morphogen.develop(genome, seed=seed, steps=steps, plugins=plugins,
                               recorder=Recorder(path, **params))
    return path, embryo


@pytest.fixture(scope="module", params=CASES, ids=[c[0] for c in CASES])
def recorded(request, tmp_path_factory):
    """(recording, embryo, probe) of one shipped genome, seed 0."""
    name, steps = request.param
    probe = StageProbe()
    path, embryo = _record(tmp_path_factory.mktemp(name), GENOMES / f"{name}.yaml", name,
                           steps=steps, plugins=[probe])
    return read_recording(path), embryo, probe


# --- what a recording holds ------------------------------------------------------

def test_every_stage_has_its_entities(recorded):
    rec, embryo, probe = recorded
    assert {"neighbours", "mechanics", "step_end"} <= set(probe.stages)
    entities = set(rec.entities)
    for stage in probe.stages:
        assert f"/log/{stage}" in entities, stage
        assert f"/metrics/stage_ms/{stage}" in entities, stage
    for entity in ("/cells", "/links", "/genome", "/log/run", "/metrics/cells",
                   "/metrics/links", "/metrics/divisions", "/metrics/energy"):
        assert entity in entities, entity
    if embryo.n_cells > probe.cells[0]:
        assert "/divisions" in entities
        assert {"mother_id", "daughter_id", "Arrows3D:vectors"} <= set(rec.components(
            "/divisions"))
    assert "TextDocument:text" in rec.components("/genome")
    assert rec.latest("/genome", "TextDocument:text")[0].count("\n  modules:") == 1
    assert rec.latest("/cells", "AnnotationContext:context") is not None
    last = rec.latest("/log/run", "TextLog:text")[0]
    assert embryo.stop_reason in last and f"{embryo.n_cells} cells" in last


def test_cells_have_the_right_number_of_points_at_given_steps(recorded):
    rec, embryo, probe = recorded
    final = embryo.step
    for step in sorted({0, 1, 10, 40, 80, 120, final // 2, final - 1, final}):
        points = rec.latest("/cells", "Points3D:positions", step)
        assert points.shape == (probe.cells[step], 3), step
        assert points.dtype == np.float32
        assert len(rec.latest("/cells", "Points3D:class_ids", step)) == probe.cells[step]
    assert np.array_equal(rec.latest("/cells", "Points3D:positions"),
                          embryo.positions.astype(np.float32))
    assert len(rec.latest("/links", "LineStrips3D:strips")) == len(embryo.links)
    counts = rec.series[("/metrics/cells", "Scalars:scalars")]
    assert counts.steps == list(range(final + 1))
    assert [int(v[0].as_py()) for v in counts.values] == [probe.cells[s] for s in counts.steps]


def test_state_at_step_s_is_develop_with_steps_s(recorded):
    rec, embryo, _ = recorded
    name = embryo.genome.name
    steps = 60 if embryo.step >= 60 else embryo.step
    grown = morphogen.develop(GENOMES / f"{name}.yaml", seed=0, steps=steps)
    assert np.array_equal(rec.latest("/cells", "Points3D:positions", steps),
                          grown.positions.astype(np.float32))
    assert np.array_equal(rec.latest("/cells", "cell_id", steps), grown.columns["id"])


def test_cell_id_and_per_cell_columns_have_the_right_lengths(recorded):
    rec, embryo, probe = recorded
    per_cell = {"cell_id", "module", "parent", "birth_step", "can_divide",
                *embryo.gradients}
    assert per_cell <= set(rec.components("/cells"))
    for step in (0, 1, 60, embryo.step):
        if step > embryo.step:
            continue
        for name in per_cell:
            assert len(rec.latest("/cells", name, step)) == probe.cells[step], (name, step)
    ids = rec.latest("/cells", "cell_id")
    assert ids.dtype == np.uint32 and np.array_equal(ids, embryo.columns["id"])
    assert np.array_equal(rec.latest("/cells", "cell_id", 1), probe.ids[1])
    for axis, counters in embryo.gradients.items():
        assert np.array_equal(rec.latest("/cells", axis), counters), axis


def test_the_default_blueprint_is_in_the_file(recorded):
    rec, _, _ = recorded
    views = set(rec.blueprint_views)
    assert ("3D", "/") in views
    assert ("TextLog", "/log") in views and ("TextDocument", "/genome") in views
    assert any(kind == "TimeSeries" and origin.startswith("/metrics") for kind, origin in views)


def test_gradient_and_vector_columns_in_2d(tmp_path, disc_path):
    probe = StageProbe()
    path, embryo = _record(tmp_path, disc_path, "disc", steps=50,
                           plugins=[ProbeColumns(), probe])
    rec = read_recording(path)
    assert "signals" in probe.stages and "/log/signals" in rec.entities
    assert ("2D", "/") in set(rec.blueprint_views)
    assert rec.latest("/cells", "Points2D:positions").shape == (embryo.n_cells, 2)
    assert len(rec.latest("/links", "LineStrips2D:strips")) == len(embryo.links)
    assert np.array_equal(rec.latest("/cells", "g_probe"), embryo.gradients["g_probe"])
    assert np.array_equal(rec.latest("/cells", "expr[0]"), embryo.columns["expr"][:, 0])
    assert np.array_equal(rec.latest("/cells", "expr[1]"), np.ones(embryo.n_cells))
    for step in (0, 10, 50):
        assert len(rec.latest("/cells", "g_probe", step)) == probe.cells[step]
    assert rec.latest("/log/signals", "TextLog:text", 1)[0] == "changed g_probe, expr"


class ColumnProbe:
    """Copies every per-cell column at the end of each step."""

    def __init__(self) -> None:
        self.columns: dict[int, dict[str, np.ndarray]] = {}

    @morphogen.hookimpl
    def declare_behaviour(self):
        return morphogen.Behaviour(name="column_probe", scope="genome")

    @morphogen.hookimpl
    def on_step_end(self, ctx):
        self.columns[ctx.step + 1] = {name: ctx.column(name).copy() for name in ctx.columns}


def test_columns_changed_in_place_are_logged_as_they_were_then(tmp_path):
    # the gradients and the GRN of disc2d_regions rewrite their columns in place every
    # step: each logged value is the column at its step, not a later state of it
    probe = ColumnProbe()
    path, _ = _record(tmp_path, GENOMES / "disc2d_regions.yaml", "regions", steps=40,
                      plugins=[probe])
    rec = read_recording(path)
    for step, columns in probe.columns.items():
        for name in ("W", "E", "N", "S", "source:W", "stopped"):
            assert np.array_equal(rec.latest("/cells", name, step), columns[name]), (name, step)
        assert np.array_equal(rec.latest("/cells", "expression:disc[0]", step),
                              columns["expression:disc"][:, 0]), step


# --- reproducible ---------------------------------------------------------------

def test_two_recordings_of_one_seed_are_identical_in_content(tmp_path, blob_path):
    a, _ = _record(tmp_path, blob_path, "a", steps=200)
    b, _ = _record(tmp_path, blob_path, "b", steps=200)
    c, _ = _record(tmp_path, blob_path, "c", seed=1, steps=200)
    ra, rb, rc = read_recording(a), read_recording(b), read_recording(c)
    assert ra.recording_id == rb.recording_id != rc.recording_id
    # per-stage milliseconds are measurements: the only thing allowed to differ
    assert same_content(ra, rb, skip=("/metrics/stage_ms",)) == []
    assert same_content(ra, rc, skip=("/metrics/stage_ms",)) != []
    assert not any(t in ("log_time", "log_tick") for key in ra.series for t in key)


def test_without_timings_every_logged_value_is_identical(tmp_path, disc_path):
    a, _ = _record(tmp_path, disc_path, "a", steps=80, timings=False, links_every=3)
    b, _ = _record(tmp_path, disc_path, "b", steps=80, timings=False, links_every=3)
    ra, rb = read_recording(a), read_recording(b)
    assert not any(e.startswith("/metrics/stage_ms") for e in ra.entities)
    assert same_content(ra, rb) == []


# --- switches, parameters, the hook -----------------------------------------------

def test_genome_switch_and_links_every(tmp_path, blob_path, monkeypatch):
    import yaml

    genome = yaml.safe_load(blob_path.read_text())
    monkeypatch.chdir(tmp_path)  # a genome's path is relative (tests/test_guard.py)
    path = tmp_path / "sub" / "switch.rrd"
    genome["development"]["behaviours"] = {"recorder": {"path": "sub/switch.rrd", "links_every": 5,
                                      "energy_every": 0}}
    embryo = morphogen.develop(genome, seed=0, steps=42)
    rec = read_recording(path)
    assert rec.steps("/links", "LineStrips3D:strips") == [*range(0, 41, 5), 42]
    assert rec.steps("/cells", "Points3D:positions") == list(range(43))
    assert "/metrics/energy" in rec.entities  # the final energy only
    assert rec.steps("/metrics/energy", "Scalars:scalars") == [42]
    assert len(rec.latest("/links", "LineStrips3D:strips", 42)) == len(embryo.links)


def test_bad_recorder_parameters_are_genome_errors(blob_path):
    import yaml

    genome = yaml.safe_load(blob_path.read_text())
    for bad in ({"path": "out.txt"}, {"links_every": -1}, {"colour": "red"}):
        genome["development"]["behaviours"] = {"recorder": bad}
        with pytest.raises(morphogen.GenomeError, match="recorder"):
            morphogen.load_genome(genome)


def test_on_stage_end_follows_the_stage_order(blob_path):
    probe = StageProbe()
    morphogen.develop(blob_path, seed=0, steps=5, plugins=[probe, ProbeColumns()])
    order = ["neighbours", "signals", "division", "mechanics", "step_end"]
    assert probe.calls == [(step, stage) for step in range(5) for stage in order]


def test_not_recording_calls_no_stage_hook_and_imports_no_rerun(blob_path):
    sim = morphogen.Simulation(blob_path, seed=0)
    assert not sim.implemented("on_stage_end")
    code = ("import sys, morphogen, morphogen.record\n"
            f"morphogen.develop({str(blob_path)!r}, seed=0, steps=20)\n"
            "print('rerun' in sys.modules, 'pyarrow' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "False"]


def test_rerun_off_converts_and_writes_nothing(tmp_path, blob_path):
    path = tmp_path / "off.rrd"
    code = ("import morphogen\nfrom morphogen.record import Recorder\n"
            f"r = Recorder({str(path)!r})\n"
            f"morphogen.develop({str(blob_path)!r}, seed=0, steps=20, recorder=r)\n"
            "print(r._on, r._last == {} if hasattr(r, '_last') else True)\n")
    env = {**os.environ, "RERUN": "off"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=env).stdout.split()
    assert out == ["False", "True"]
    assert not path.exists()


def test_a_recorder_records_one_run(tmp_path, disc_path):
    recorder = Recorder(tmp_path / "once.rrd")
    morphogen.develop(disc_path, seed=0, steps=3, recorder=recorder)
    with pytest.raises(morphogen.PluginError, match="one run") as e:  # blamed on the recorder
        morphogen.develop(disc_path, seed=0, steps=3, recorder=recorder)
    assert isinstance(e.value.__cause__, RuntimeError)


# --- command line -------------------------------------------------------------------

def test_run_with_rerun_records_and_the_cli_path_wins(tmp_path, disc_path, capsys):
    import yaml

    genome = yaml.safe_load(disc_path.read_text())
    genome["development"]["behaviours"] = {"recorder": {"path": "genome.rrd", "links_every": 4}}
    gpath = tmp_path / "disc.yaml"
    gpath.write_text(yaml.safe_dump(genome))
    out = tmp_path / "deep" / "cli.rrd"
    assert main(["run", str(gpath), "--steps", "30", "--quiet", "--rerun", str(out)]) == 0
    assert f"recording   {out}" in capsys.readouterr().out
    assert out.exists() and not (tmp_path / "genome.rrd").exists()
    rec = read_recording(out)
    assert rec.steps("/links", "LineStrips2D:strips") == [0, 4, 8, 12, 16, 20, 24, 28, 30]
    assert "recorder" not in rec.latest("/genome", "TextDocument:text")[0]


def test_bad_recording_arguments_exit_2(tmp_path, disc_path, capsys):
    (tmp_path / "folder.rrd").mkdir()
    text = tmp_path / "notes.rrd"
    text.write_text("not a recording")
    bad = (["run", str(disc_path), "--rerun", str(tmp_path / "x.txt")],
           ["run", str(disc_path), "--rerun", str(tmp_path / "folder.rrd")],
           ["view", str(tmp_path / "missing.rrd")],
           ["view", str(tmp_path / "folder.rrd")],
           ["view", str(text)],
           ["view", str(text), "--web", "--web-port", "70000"],
           ["view", str(text), "--web", "--grpc-port", "-3"],
           ["view"])
    for argv in bad:
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
        err = capsys.readouterr().err
        assert code == 2, argv
        assert "Traceback" not in err and err.strip(), argv


def test_view_refuses_a_port_in_use(tmp_path, disc_path, capsys):
    path, _ = _record(tmp_path, disc_path, "disc", steps=3)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main(["view", str(path), "--web", "--web-port", str(port)]) == 2
    assert f"port {port} is in use" in capsys.readouterr().err


def _listening_addresses(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp) listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, hexport = local.split(":")
            if state == "0A" and int(hexport, 16) == port:  # 0A: LISTEN
                found.add(addr)
    return found


def test_view_web_serves_on_loopback_and_prints_the_address(tmp_path, disc_path):
    from morphogen.record.browser import ServedRecording

    path, _ = _record(tmp_path, disc_path, "disc", steps=20)
    with ServedRecording(path) as served:
        assert served.address.startswith("http://127.0.0.1:")
        assert "url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A" in served.address
        with urllib.request.urlopen(served.address, timeout=10) as page:
            assert page.status == 200 and b"<html" in page.read(2000).lower()
        web_port = int(served.address.split(":")[2].split("/")[0])
        grpc_port = int(served.address.rsplit("%3A", 1)[1].split("%2F")[0])
        if Path("/proc/net/tcp").exists():
            for port in (web_port, grpc_port):
                assert _listening_addresses(port) == {"0100007F"}, port  # 127.0.0.1 only
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", web_port)) != 0, "the server outlived view --web"
