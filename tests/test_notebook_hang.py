"""A notebook with the toolbox's widgets, executed 20 times: none hangs.

ipykernel 7 now and then leaves a shell request unread while it sends a
reply (ipykernel issue 1554, pull request 1529): the kernel is idle, the
client waits, and a cell never finishes.  The test and notebooks extras
pin ipykernel below 7; this test runs a widget notebook 20 times in a
row, each in a fresh kernel as `test_notebooks` runs the teaching
notebooks, with a 30 s cell timeout (after a first run that fills the
compiled cache where it is empty).  The kernels are read with
`kernel_client.PolledChannel` (`conftest.notebook_client`): nbclient's
own read can miss a reply and wait out the whole timeout without a word,
which cost this test up to 600 s and hid what it is here to catch.  A
kernel that leaves a request unread still fails its cell at the timeout.

The notebook run is tests/data/widget_notebook.ipynb, not a teaching
notebook: even the cheapest of those runs too long to be run 20 times in
CI (``python -m pytest tests/test_notebooks.py --durations=4`` prints
their times).  It uses `systems.widgets` as the teaching notebooks do
(an explorer shown by `widgets.interact`, a name check below) and moves
the slider, so that its cells send widget messages.
"""

import re
from pathlib import Path

import nbformat
import pytest

from .conftest import execute
from .test_notebooks import NOTEBOOKS, sources

NOTEBOOK = Path(__file__).parent / 'data' / 'widget_notebook.ipynb'
RUNS, CELL_TIMEOUT = 20, 30
#: A `systems.widgets` name as a notebook calls it.
WIDGET_CALL = re.compile(r'\bwidgets\.(\w+)\(')


def _widget_calls(path):
    return {match.group(1) for source in sources(path, 'code')
            for match in WIDGET_CALL.finditer(source)}


def test_the_widget_notebook_calls_only_what_the_notebooks_call():
    calls = _widget_calls(NOTEBOOK)
    assert 'interact' in calls and len(calls) > 1
    assert calls <= set().union(*map(_widget_calls, NOTEBOOKS))


def test_the_widget_notebook_is_stored_without_outputs():
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    assert all(not cell.outputs for cell in notebook.cells
               if cell.cell_type == 'code')


@pytest.mark.slow
def test_a_widget_notebook_finishes_twenty_times_in_a_row():
    # A first run with the teaching notebooks' timeout compiles the
    # explorer's loops where the cache is empty (seconds, once).
    execute(NOTEBOOK)
    for run in range(RUNS):
        print(f'run {run + 1} of {RUNS}')    # shown if a run fails
        execute(NOTEBOOK, timeout=CELL_TIMEOUT)
