"""The notebooks of ``examples/`` run, top to bottom, on a fresh kernel (issue 29 item 3), in a folder of their own
outside the clone (they read the built-in files by name), and the first shows an ``Evaluation`` as an HTML table and
its ``.plot()`` as a figure. They are stored without outputs (checked: a notebook with outputs is refused)."""

from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))


def test_there_are_the_notebooks_the_issue_names():
    assert [path.name[:2] for path in NOTEBOOKS] == ["01", "02", "03", "04", "05"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[path.stem for path in NOTEBOOKS])
def test_a_notebook_is_stored_without_outputs_and_runs(path, tmp_path):
    book = nbformat.read(path, as_version=4)
    code = [cell for cell in book.cells if cell.cell_type == "code"]
    assert code and all(not cell.outputs and cell.execution_count is None for cell in code), \
        f"{path.name}: stored with outputs (clear them)"
    nbclient.NotebookClient(book, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    errors = [output for cell in code for output in cell.outputs if output.output_type == "error"]
    assert not errors
    if path.name.startswith("01"):
        shown = [output.get("data", {}) for cell in code for output in cell.outputs]
        assert any("<table" in data.get("text/html", "") for data in shown), "no Evaluation shown as an HTML table"
        assert any("image/png" in data for data in shown), "no .plot() figure shown"
