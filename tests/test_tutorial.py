"""docs/tutorial.ipynb runs from top to bottom (nbclient, a local ipykernel), so it cannot rot."""

from __future__ import annotations

from pathlib import Path

import nbclient
import nbformat
from jupyter_client.manager import KernelManager

NOTEBOOK = Path(__file__).resolve().parents[1] / "docs" / "tutorial.ipynb"


def test_tutorial_notebook_runs(tmp_path):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), "commit the notebook without outputs"
    km = KernelManager(kernel_name="python3", ip="127.0.0.1")  # the kernel's sockets stay on this machine
    client = nbclient.NotebookClient(nb, km=km, timeout=120, resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError (with the cell and traceback) when a cell fails
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    images = sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "ready: True" in text and "30 runs; 0 collisions" in text
    assert images == 5  # robot shape, estimation, navigation series, snapshots, gain sweep
