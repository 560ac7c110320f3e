"""docs/tutorial.ipynb runs from a fresh kernel, every cell, without a warning.

The notebook is stored without outputs; nbclient executes it in a new
ipykernel process of this interpreter with docs/ as the working folder, as
Jupyter opens it. A cell that raises fails this test, naming the cell.
"""

from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="needs the dev extra (nbformat, nbclient)")
nbclient = pytest.importorskip("nbclient", reason="needs the dev extra (nbformat, nbclient)")

DOCS = Path(__file__).resolve().parents[1] / "docs"
NOTEBOOK = DOCS / "tutorial.ipynb"

#: Put first: every warning is shown, so that the check below sees it.
SHOW_WARNINGS = "import warnings\nwarnings.simplefilter('always')"


def _text(output) -> str:
    if output.output_type == "stream":
        return output.text
    if output.output_type == "error":
        return "\n".join(output.traceback)
    return "\n".join(str(v) for k, v in output.get("data", {}).items() if k.startswith("text/"))


def test_the_notebook_is_stored_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code
    for cell in code:
        assert cell.outputs == [] and cell.execution_count is None, cell.source[:60]


def test_the_tutorial_runs_from_a_fresh_kernel_without_warnings():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nb.cells.insert(0, nbformat.v4.new_code_cell(SHOW_WARNINGS))
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import KernelManager

    # no kernel folder searched: ipykernel's own spec, this interpreter, not a "python3"
    # kernel the user may have registered for another one
    kernel = KernelManager(kernel_name="python3",
                           kernel_spec_manager=KernelSpecManager(kernel_dirs=[]))
    client = nbclient.NotebookClient(nb, km=kernel, timeout=300,
                                     resources={"metadata": {"path": str(DOCS)}})
    try:
        client.execute()
    except nbclient.exceptions.CellExecutionError as exc:
        pytest.fail(f"{NOTEBOOK.name}: a cell failed:\n{exc}")
    cells = [c for c in nb.cells[1:] if c.cell_type == "code"]
    warned = [(c.source.splitlines()[0], _text(o)) for c in cells for o in c.outputs
              if o.output_type == "stream" and o.name == "stderr" and "Warning" in o.text]
    assert warned == [], warned
    shows = [c for c in cells if c.source.startswith("morphogen.show(")]
    assert len(shows) == 2
    for cell in shows:   # the viewer widget is what the cell shows
        views = [o for o in cell.outputs if o.output_type == "display_data"
                 and "application/vnd.jupyter.widget-view+json" in o.data]
        assert views, cell.source
    texts = "\n".join(_text(o) for c in cells for o in c.outputs)
    assert "cells, " in texts and "distance" in texts and "point arrays" in texts
