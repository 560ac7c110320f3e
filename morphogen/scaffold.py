"""``morphogen plugin new NAME``: an installable plugin package whose tests pass as written.

The package (``morphogen-NAME``) holds a behaviour module with one hook
(``cell_forces``: a constant drift along an axis) and its pydantic parameter
model, registered under the entry-point group ``morphogen.plugins``; a
genome using it with an ``expect:`` block; tests using
:mod:`morphogen.testing` and the pytest plugin (the genome's expectations are
test items); and a README. ``pip install -e DIR && pytest DIR`` passes.
"""

from __future__ import annotations

import re
from pathlib import Path

from morphogen.errors import MorphogenError

NAME = re.compile(r"^[a-z][a-z0-9_]{0,39}$")

PYPROJECT = '''\
[build-system]
requires = ["setuptools>=77"]
build-backend = "setuptools.build_meta"

[project]
name = "morphogen-{dash}"
version = "0.1.0"
description = "The {name} behaviour for morphogen"
readme = "README.md"
requires-python = ">=3.11"
dependencies = ["morphogen"]

[project.optional-dependencies]
test = ["pytest>=8"]

# morphogen finds the behaviour through this entry point: a genome naming
# `{name}` in a module's behaviours enables it
[project.entry-points."morphogen.plugins"]
{name} = "morphogen_{name}.behaviour"

[tool.setuptools.packages.find]
where = ["src"]

[tool.pytest.ini_options]
testpaths = ["tests", "genomes"]
'''

BEHAVIOUR = '''\
"""The {name} behaviour: every cell of a module that enables it drifts along an axis.

A plugin is a module (or class, or instance) whose functions carry
``@morphogen.hookimpl`` and are named after the hooks of
``morphogen/hookspecs.py``. This one declares itself and its parameters
(``declare_behaviour``) and adds a force to the mechanics (``cell_forces``).
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

import morphogen


class Params(BaseModel):
    """The behaviour's genome parameters (they appear in the genome schema)."""

    model_config = ConfigDict(extra="forbid")
    force: float = Field(default=0.05, ge=0, description="Strength of the drift, k · length.")
    axis: int = Field(default=0, ge=0, le=2, description="The axis the cells drift along "
                      "(0: x, 1: y, 2: z; below the genome's dimensions).")


@morphogen.hookimpl
def declare_behaviour() -> morphogen.Behaviour:
    return morphogen.Behaviour(name="{name}", params=Params, scope="module",
                               description="every cell drifts along an axis")


@morphogen.hookimpl
def cell_forces(ctx) -> np.ndarray:
    """(N, dim) force on every cell: ``force`` along ``axis`` in the modules that
    enable the behaviour, zero elsewhere."""
    f = np.zeros_like(ctx.positions)
    for index, params in enumerate(ctx.module_params):
        if params is not None and params.axis < ctx.dim:
            f[ctx.module == index, params.axis] = params.force
    return f
'''

GENOME = '''\
# A small blob whose cells drift along x: the {name} behaviour at work.
# `pytest genomes/` (or `morphogen test genomes/{name}_demo.yaml`) checks what it grows.
schema_version: 2
name: {name}_demo
description: A blob of 60 cells growing from one, drifting along x.
dimensions: 3
development:
  limits: {{max_steps: 400, max_cells: 60, settle_speed: 0.001}}
  modules:
    body:
      sa: {{p: 0.05}}
      behaviours:
        {name}: {{force: 0.05, axis: 0}}
expect:
  seeds: 2
  checks:
    - {{name: grows to 60 cells, kind: cells, min: 60, max: 60}}
'''

TESTS = '''\
"""The {name} behaviour against morphogen's conformance checks, and its effect."""

from __future__ import annotations

from pathlib import Path

import morphogen
from morphogen.testing import check_cell_forces, check_determinism, check_plugin, small_genome

from morphogen_{name} import behaviour

GENOME = Path(__file__).resolve().parents[1] / "genomes" / "{name}_demo.yaml"


def test_the_plugin_declares_itself_and_its_forces_are_sane():
    declared = check_plugin(behaviour)
    assert declared.name == "{name}"
    check_cell_forces(behaviour, genome=small_genome(behaviours={{"{name}": {{"force": 0.1}}}}))


def test_runs_are_deterministic():
    check_determinism(behaviour, genome=small_genome(behaviours={{"{name}": {{}}}}))


def test_the_installed_entry_point_enables_it_from_a_genome():
    embryo = morphogen.develop(GENOME, seed=0, steps=150)
    plain = morphogen.load_genome(GENOME).model_dump(exclude_unset=True)
    plain["development"]["modules"]["body"]["behaviours"].pop("{name}")
    plain.pop("expect")
    baseline = morphogen.develop(plain, seed=0, steps=150)
    drift = embryo.positions[:, 0].mean() - baseline.positions[:, 0].mean()
    assert drift > 0.5, f"the cells should drift along +x, moved {{drift:.3f}}"
'''

README = '''\
# morphogen-{dash}

The `{name}` behaviour for [morphogen](https://pypi.org/project/morphogen/):
every cell of a module that enables it drifts along an axis.

```sh
pip install -e .
pytest                       # the tests and the genome's expectations
morphogen test genomes/{name}_demo.yaml
```

Enable it in a genome module:

```yaml
behaviours:
  {name}: {{force: 0.05, axis: 0}}
```

- `src/morphogen_{name}/behaviour.py`: the hooks and the parameter model;
- `genomes/{name}_demo.yaml`: a genome using it, with an `expect:` block
  (run as test items by `pytest genomes/`);
- `tests/`: morphogen's conformance checks (`morphogen.testing`) and a test
  of the behaviour's effect.
'''


def new_plugin(name: str, directory: str | Path = ".") -> Path:
    """Write the package of a new plugin ``name`` under ``directory``.

    Returns:
        The package folder, ``directory/morphogen-NAME`` (NAME with ``-``).

    Raises:
        MorphogenError: a name that is not lower-case letters, digits and
            ``_`` (starting with a letter), or a folder that exists already.
    """
    if not NAME.match(name):
        raise MorphogenError(f"plugin name {name!r}: use lower-case letters, digits and _, "
                             "starting with a letter (at most 40), e.g. drift")
    dash = name.replace("_", "-")
    root = Path(directory) / f"morphogen-{dash}"
    if root.exists():
        raise MorphogenError(f"{root} exists already: choose another --dir or name")
    files = {
        "pyproject.toml": PYPROJECT,
        f"src/morphogen_{name}/__init__.py": f'"""The {name} behaviour for morphogen."""\n',
        f"src/morphogen_{name}/behaviour.py": BEHAVIOUR,
        f"genomes/{name}_demo.yaml": GENOME,
        "tests/test_behaviour.py": TESTS,
        "README.md": README,
    }
    for relative, template in files.items():
        path = root / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(template.format(name=name, dash=dash))
    return root
