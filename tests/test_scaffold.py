"""morphogen plugin new: the package installs into a fresh virtual environment and its
tests pass as written."""

from __future__ import annotations

import site
import subprocess
import sys
import venv

from morphogen.cli import main


def test_bad_names_and_existing_folders_exit_2(tmp_path, capsys):
    assert main(["plugin", "new", "Drift", "--dir", str(tmp_path)]) == 2
    assert "lower-case" in capsys.readouterr().err
    assert main(["plugin", "new", "drift", "--dir", str(tmp_path)]) == 0
    assert main(["plugin", "new", "drift", "--dir", str(tmp_path)]) == 2
    assert "exists already" in capsys.readouterr().err


def test_the_scaffold_installs_and_its_tests_pass(tmp_path, capsys):
    assert main(["plugin", "new", "tidal_drift", "--dir", str(tmp_path)]) == 0
    package = tmp_path / "morphogen-tidal-drift"
    assert {p.name for p in package.iterdir()} >= {"pyproject.toml", "README.md", "src",
                                                   "tests", "genomes"}
    # a fresh environment that sees this one's packages (morphogen, pytest) but not
    # its installs: the plugin is installed there only
    env = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env)
    inner = next(env.glob("lib/python*/site-packages"))
    (inner / "outer.pth").write_text("".join(f"import site; site.addsitedir({d!r})\n"
                                             for d in site.getsitepackages()))
    python = str(env / "bin" / "python")
    install = subprocess.run([python, "-m", "pip", "install", "--quiet", "--no-deps",
                              "--no-build-isolation", "-e", str(package)],
                             capture_output=True, text=True, timeout=300)
    assert install.returncode == 0, install.stderr
    run = subprocess.run([python, "-m", "pytest", "-q", "-p", "no:cacheprovider"],
                         cwd=package, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "4 passed" in run.stdout, run.stdout   # 3 tests + the genome's expectation
    listed = subprocess.run([python, "-c", "from morphogen.cli import main; main(['plugins'])"],
                            capture_output=True, text=True, timeout=120)
    assert listed.returncode == 0 and "tidal_drift" in listed.stdout, listed.stdout
    mine = subprocess.run([sys.executable, "-c", "import morphogen_tidal_drift"],
                          capture_output=True)
    assert mine.returncode != 0, "the plugin must not leak into this environment"
