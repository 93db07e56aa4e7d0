"""examples/tour.ipynb: committed without outputs, and run top to bottom (nbclient) so it never goes stale."""

from __future__ import annotations

from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parent.parent / "examples" / "tour.ipynb"


def test_tour_is_committed_without_outputs():
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code
    dirty = [i for i, c in enumerate(code) if c.outputs or c.execution_count is not None]
    assert not dirty, f"code cells {dirty} keep outputs: run `python scripts/strip_notebook.py {NOTEBOOK}`"
    assert "widgets" not in nb.metadata


@pytest.mark.slow
def test_tour_runs_top_to_bottom(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()  # raises CellExecutionError with the cell and traceback on any error
    code = [c for c in nb.cells if c.cell_type == "code"]
    errors = [o for c in code for o in c.outputs if o.output_type == "error"]
    assert not errors
    figures = [
        c.source.splitlines()[0] for c in code if any("image/png" in o.get("data", {}) for o in c.outputs)
    ]
    # every .plot() cell shows its figure inline: the throw, its panels, the plan, the box, the measurement
    assert len(figures) == 5, figures
    text = "".join(o.get("text", "") for c in code for o in c.outputs if o.output_type == "stream")
    assert "released-fingertip" in text and "ok" in text
    assert "v     1.239" in text  # the measured speed of the rendered base throw
    assert "plan.json" in text and "throw.avi" in text  # written, then removed with its folder
    assert list(tmp_path.iterdir()) == []  # nothing left in the working folder
