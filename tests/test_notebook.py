"""``experiments/quickstart.ipynb`` runs as it is, in a fresh kernel, in well under a minute."""

from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="nbformat is not installed (the test extra)")
nbclient = pytest.importorskip("nbclient", reason="nbclient is not installed (the test extra)")
pytest.importorskip("ipykernel", reason="ipykernel (the notebook's kernel) is not installed")

NOTEBOOK = Path(__file__).resolve().parents[1] / "experiments" / "quickstart.ipynb"
CELL_TIMEOUT_S = 60


def _text(cell: dict) -> str:
    return "".join(
        output.get("text", "")
        for output in cell.get("outputs", [])
        if output["output_type"] == "stream"
    )


def test_the_quickstart_notebook_runs_and_shows_its_results(tmp_path: Path) -> None:
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        notebook,
        timeout=CELL_TIMEOUT_S,
        kernel_name="python3",
        resources={"metadata": {"path": str(tmp_path)}},
    )
    client.execute()  # raises CellExecutionError, with the cell and its traceback, on an error
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    printed = "\n".join(_text(cell) for cell in code)
    assert "normal_force_ratio" in printed and "peak_force_n" in printed
    assert "door opened" in printed
    images = [
        output
        for cell in code
        for output in cell.get("outputs", [])
        if "image/png" in output.get("data", {})
    ]
    assert len(images) == 1  # the force plot
    assert not list(tmp_path.iterdir())  # the notebook writes no files
