"""demos/tutorial.ipynb runs top to bottom with a kernel of this environment (its outputs are not committed)."""

from __future__ import annotations

import pytest

from .conftest import ROOT

pytestmark = pytest.mark.slow


def test_the_tutorial_runs_and_shows_the_viewer_and_the_plots():
    import nbclient
    import nbformat

    path = ROOT / "demos" / "tutorial.ipynb"
    notebook = nbformat.read(path, as_version=4)
    assert all(not cell.get("outputs") for cell in notebook.cells if cell.cell_type == "code")  # none committed
    client = nbclient.NotebookClient(notebook, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(path.parent)}})
    client.execute()  # raises CellExecutionError naming the cell if one fails
    outputs = [output for cell in notebook.cells if cell.cell_type == "code" for output in cell.outputs]
    shown = {kind for output in outputs for kind in output.get("data", {})}
    assert "text/html" in shown and "image/png" in shown  # the meshcat viewer and the matplotlib figure
    text = "".join(output.get("text", "") for output in outputs)
    assert "tracking RMS over the last second" in text and "Γ =   100 1/s" in text
