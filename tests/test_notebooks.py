"""Every teaching notebook runs top to bottom, headless, without error."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).parents[1] / 'notebooks').glob('*.ipynb'))


@pytest.mark.parametrize('path', NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_stored_without_outputs(path):
    notebook = nbformat.read(path, as_version=4)
    for cell in notebook.cells:
        if cell.cell_type == 'code':
            assert not cell.outputs and cell.execution_count is None, (
                f"{path.name}: outputs are stored; clear them before "
                "committing")


@pytest.mark.parametrize('path', NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_executes(path):
    notebook = nbformat.read(path, as_version=4)
    # A cell error raises CellExecutionError, naming the cell and the
    # traceback; 300 s per cell is a hang guard, not the budget (each
    # notebook is meant to run in well under two minutes).
    NotebookClient(notebook, timeout=300, kernel_name='python3',
                   resources={'metadata': {'path': str(path.parent)}}
                   ).execute()


def test_there_are_four_notebooks():
    assert [p.name for p in NOTEBOOKS] == [
        '01_paper_reproduction.ipynb', '02_adaptive_vs_pid.ipynb',
        '03_inside_the_design.ipynb', '04_robustness.ipynb']
