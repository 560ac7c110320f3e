"""The compiled loops on several threads: the same embryos as on one thread (the
golden digests), and how the count is given (``--threads``, ``MORPHOGEN_THREADS``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import morphogen
from morphogen import cli, golden, kernels, threads
from morphogen.errors import UsageError
from morphogen.shipped import genome_path

GOLDEN = Path(__file__).resolve().parent / "golden"


@pytest.fixture
def no_count(monkeypatch):
    """No MORPHOGEN_THREADS and no count set, put back afterwards."""
    monkeypatch.delenv(threads.ENV, raising=False)
    threads.set_count(None)
    yield monkeypatch
    threads.set_count(None)


@pytest.fixture
def on_threads(no_count):
    """Develop on a given count with the parallel loops at every size; returns the
    grower and the list of loop calls that ran on several threads."""
    if not kernels.available():
        pytest.skip("numba is not installed: there are no compiled loops to thread")
    no_count.setattr(kernels, "PARALLEL_MIN_CELLS", 0)
    threaded: list[int] = []
    inner = kernels._threaded

    def spy(n_cells: int):
        mod = inner(n_cells)
        if mod is not None:
            threaded.append(kernels.par_threads())
        return mod

    no_count.setattr(kernels, "_threaded", spy)

    def grow(genome, seed: int, n: int):
        threads.set_count(n)
        return morphogen.develop(genome, seed=seed)

    return grow, threaded


def _need_two_threads() -> None:
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba's pool has one thread here (NUMBA_NUM_THREADS=1)")


def test_the_quadruped_on_two_threads_is_the_golden_one_thread_embryo(on_threads):
    grow, threaded = on_threads
    _need_two_threads()
    embryo = grow(genome_path("quadruped"), 0, 2)
    assert threaded and set(threaded) == {2}
    stored = golden.read(GOLDEN, golden.EMBRYOS_FILE)["quadruped"]["0"]
    assert golden.embryo_difference(stored, golden.embryo_entry(embryo)) is None


def test_a_blob_grows_the_same_bits_on_one_and_two_threads(on_threads):
    grow, threaded = on_threads
    _need_two_threads()
    one = grow(genome_path("blob"), 1, 1)
    assert not threaded  # one thread: the one-thread loops
    two = grow(genome_path("blob"), 1, 2)
    assert len(threaded) > 1000 and set(threaded) == {2}
    assert len(one.positions) == len(two.positions) == 600
    assert one.positions.tobytes() == two.positions.tobytes()
    assert golden.embryo_entry(one) == golden.embryo_entry(two)
    stored = golden.read(GOLDEN, golden.EMBRYOS_FILE)["blob"]["1"]
    assert golden.embryo_difference(stored, golden.embryo_entry(two)) is None


def test_the_threaded_loops_give_the_one_thread_bits_on_a_random_graph(on_threads):
    _need_two_threads()
    from morphogen.neighbors import build_graph

    rng = np.random.default_rng(3)
    x = rng.uniform(0.0, 12.0, (2000, 3))
    links = build_graph(x, 1.6, np.zeros(len(x), dtype=np.int16), 0).links
    k = rng.uniform(0.5, 2.0, len(links))
    mobility = rng.uniform(0.5, 1.5, len(x))

    def loops() -> list[np.ndarray]:
        vec, r = kernels.link_vectors(x, links)
        force = kernels.spring_forces(vec, r, links, len(x), k, 1.0, 1.15)
        moved = kernels.euler_update(x, 0.01, mobility, force)
        return [vec, r, force, moved, np.array(kernels.relative_max_move(moved, x)),
                kernels.contacts(x, links, 1.2)]

    runs = {}
    for n in (1, 2, 3):
        threads.set_count(n)
        runs[n] = loops()
    assert any(np.any(f != 0) for f in runs[1][2])
    for n in (2, 3):
        for a, b in zip(runs[1], runs[n], strict=True):
            assert a.tobytes() == b.tobytes()


def test_the_count_is_set_then_the_environment_then_every_core(no_count):
    assert threads.count() == threads.cores() >= 1
    no_count.setenv(threads.ENV, " 3 ")
    assert threads.count() == 3
    threads.set_count(1)
    assert threads.count() == 1
    threads.set_count(None)
    assert threads.count() == 3


@pytest.mark.parametrize("text", ["0", "-2", "two", "1.5"])
def test_a_bad_count_in_the_environment_is_refused_by_name(no_count, text):
    no_count.setenv(threads.ENV, text)
    with pytest.raises(UsageError, match=f"{threads.ENV}.*integer >= 1"):
        threads.count()


@pytest.mark.parametrize("value", [0, -1, 2.0, True])
def test_set_count_takes_only_a_positive_integer(no_count, value):
    with pytest.raises(UsageError):
        threads.set_count(value)


def test_run_takes_threads_and_gives_it_to_the_loops(no_count, tmp_path, capsys):
    assert cli.main(["run", "blob", "--steps", "5", "--quiet", "--threads", "3",
                     "--out", str(tmp_path / "run")]) == 0
    assert threads.count() == 3
    import os

    assert os.environ[threads.ENV] == "3"


@pytest.mark.parametrize("argv", [["run", "blob", "--threads", "0"],
                                  ["test", "genomes/blob.yaml", "--threads", "x"],
                                  ["sweep", "blob", "--out", "o", "--threads", "-1"]])
def test_a_bad_threads_option_exits_2(no_count, argv, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    assert "--threads" in capsys.readouterr().err


def test_a_bad_environment_count_exits_2_naming_it(no_count, tmp_path, capsys):
    no_count.setenv(threads.ENV, "many")
    assert cli.main(["run", "blob", "--steps", "5", "--quiet",
                     "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert threads.ENV in err and "'many'" in err and "Traceback" not in err
    assert not (tmp_path / "run" / "embryo.npz").exists()


def test_the_workers_of_a_sweep_get_one_thread_unless_told(no_count):
    import os

    args = cli.build_parser().parse_args(["sweep", "blob", "--out", "o"])
    cli._apply_threads(args)
    assert os.environ[threads.ENV] == "1"
    no_count.setenv(threads.ENV, "2")
    cli._apply_threads(args)
    assert os.environ[threads.ENV] == "2"
    args = cli.build_parser().parse_args(["evolve", "blob", "--out", "o", "--budget", "4",
                                          "--threads", "2"])
    no_count.delenv(threads.ENV)
    cli._apply_threads(args)
    assert os.environ[threads.ENV] == "2" and threads.count() == 2
