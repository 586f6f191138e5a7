"""docs/tutorial.ipynb runs from top to bottom (nbclient), every cell without an error."""

import time
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOK = Path(__file__).resolve().parents[1] / "docs" / "tutorial.ipynb"


@pytest.mark.slow
def test_the_tutorial_notebook_executes(tmp_path):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    start = time.perf_counter()
    NotebookClient(nb, timeout=240, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()  # fmt: skip
    seconds = time.perf_counter() - start
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    # no warning (IProgress not found, ...) and nothing written beside the notebook (issue 23 §10)
    stderr = [o.text for o in outputs if o.output_type == "stream" and o.name == "stderr"]
    assert not stderr, stderr
    assert not list(tmp_path.iterdir()), sorted(p.name for p in tmp_path.iterdir())
    text = "".join(str(o.get("data", {}).get("text/plain", "")) for o in outputs)
    assert "adaptive" in text and "horizon" in text
    assert seconds < 120, f"the tutorial took {seconds:.0f} s"
