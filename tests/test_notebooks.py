"""Every notebook runs top to bottom with the small budget (HEXDRAKE_NOTEBOOK_BUDGET=small), Meshcat on localhost."""

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))


def test_the_notebooks_are_numbered_and_committed_without_outputs():
    assert [p.name[:2] for p in NOTEBOOKS] == [f"{k:02d}" for k in range(1, 10)]
    for path in NOTEBOOKS:
        cells = json.loads(path.read_text())["cells"]
        assert cells[0]["cell_type"] == "markdown" and "Time at full budget" in "".join(cells[0]["source"])
        for cell in cells:
            if cell["cell_type"] == "code":
                assert cell["outputs"] == [] and cell["execution_count"] is None, f"{path.name}: outputs committed"


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_with_the_small_budget(path, monkeypatch, tmp_path):
    import nbformat
    from nbclient import NotebookClient

    monkeypatch.setenv("HEXDRAKE_NOTEBOOK_BUDGET", "small")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("HEXDRAKE_NOTEBOOK_SCRATCH", str(tmp_path))  # its scratch runs go where pytest cleans up
    notebook = nbformat.read(path, as_version=4)
    for module in notebook.metadata.get("hexdrake", {}).get("requires", []):
        pytest.importorskip(module, reason=f"{path.name} needs {module} (an optional extra)")
    # The kernel inherits this process's environment, the budget switch included. Every cell runs (errors are
    # kept in the outputs instead of stopping the run), so the assertion names each cell that failed.
    NotebookClient(
        notebook,
        timeout=600,
        kernel_name="python3",
        allow_errors=True,
        resources={"metadata": {"path": str(path.parent)}},
    ).execute()
    errors = [
        f"cell {k}: {o.ename}: {o.evalue}"
        for k, c in enumerate(notebook.cells)
        if c.cell_type == "code"
        for o in c.outputs
        if o.output_type == "error"
    ]
    assert not errors, errors
