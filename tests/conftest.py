"""Shared fixtures and helpers for the test suite."""

import functools
import importlib.metadata
import os
import re
from pathlib import Path

import nbformat
import numpy as np
import pytest

from systems import NOMINAL_PLANT

#: Set by CI (.ci/run) for its passes after the first, which run the
#: suite again with the compiled path or SUNDIALS hidden, so that the
#: default route is another one: a case that names its route (a
#: parameter with the route's name as its id) runs that route whatever
#: is hidden, as in the first pass, or skips, so those passes leave it out
#: (deselected: pytest counts them).
REPEAT_PASS = 'INTERLACED_REPEAT_PASS'

#: A parameter id that names a route (or the numpy and python-control
#: paths, which have one route each): ``[CVODE]``, ``[adaptive_loop-numpy]``.
PINNED_ROUTE = re.compile(
    r'(^|-)(CVODE|odeint|numpy|python-control|solve_ivp)(-|$)')


def pins_a_route(item):
    """Whether a collected case names the route it runs on."""
    callspec = getattr(item, 'callspec', None)
    return callspec is not None and PINNED_ROUTE.search(callspec.id) \
        is not None


def pytest_collection_modifyitems(config, items):
    """The longest cases (marker slow) first, the rest in their order;
    in CI's later passes (`REPEAT_PASS`), no case that names its route.

    pytest-xdist hands tests out in collection order: a long case (20
    notebook runs, a browser, minutes of simulated time) handed out last
    keeps one worker busy while the other has nothing left to do.
    """
    items.sort(key=lambda item: item.get_closest_marker('slow') is None)
    if os.environ.get(REPEAT_PASS):
        pinned = [item for item in items if pins_a_route(item)]
        if pinned:
            config.hook.pytest_deselected(items=pinned)
            items[:] = [item for item in items if not pins_a_route(item)]


#: Runs `counted` measured in this process (a list: named by its type in
#: a record's key, so that counting changes no key).
CALLS = []


def counted(resp):
    """A sweep's measure that counts its calls in this process (`CALLS`):
    the final angle."""
    CALLS.append(1)
    return {'final_theta': float(resp.outputs['theta'][-1])}


@pytest.fixture(autouse=True)
def _no_calls_yet():
    """Every test starts with no run counted."""
    CALLS.clear()


@pytest.fixture
def half_estimates():
    """Initial estimates at half the nominal plant's true values."""
    return {key: NOMINAL_PLANT[key] / 2 for key in ('a1', 'a2', 'b0')}


def tracking_error(resp):
    """theta - yr of a response, as a plain array."""
    return np.asarray(resp.outputs['theta'] - resp.outputs['yr'])


def scaled_difference(a, b):
    """Largest |a - b| over rows, each scaled by max(1, max |a|)."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    scale = np.maximum(1.0, np.max(np.abs(a), axis=1, keepdims=True))
    return float(np.max(np.abs(a - b) / scale))


#: Seconds a notebook cell may take before its test fails (the slowest
#: cell takes a fraction of it; a hang is what this catches).
CELL_TIMEOUT = 60


def timeout_cause():
    """The likely cause of a cell that did not finish, given ipykernel."""
    version = importlib.metadata.version('ipykernel')
    if int(version.split('.')[0]) >= 7:
        return (f"most likely the ipykernel 7 hang (ipykernel {version} is "
                "installed; it can leave a request unread, ipykernel issue "
                "1554: pip install 'ipykernel<7', as the test extra pins), "
                "else a cell that became that slow")
    return (f"a cell that became that slow (ipykernel {version} does not "
            "have the ipykernel 7 hang): time the notebook's cells by hand")


def notebook_client(notebook, folder, timeout=CELL_TIMEOUT):
    """An nbclient client that runs `notebook` in a fresh kernel whose
    working folder is `folder`, each cell for at most `timeout` seconds.

    Its kernel client reads with `kernel_client.PolledChannel`: nbclient's
    own can miss a reply and wait out the timeout without a word.
    """
    from nbclient import NotebookClient

    from .kernel_client import KernelManager
    return NotebookClient(notebook, timeout=timeout, kernel_name='python3',
                          kernel_manager_class=KernelManager,
                          resources={'metadata': {'path': str(folder)}})


def execute(path, timeout=CELL_TIMEOUT):
    """Run a notebook top to bottom in a fresh kernel, headless.

    A cell error raises nbclient's CellExecutionError, naming the cell
    and the traceback; a cell that runs longer than `timeout` seconds
    fails the test, naming the likely cause.  Returns the notebook with
    its outputs.
    """
    from nbclient.exceptions import CellTimeoutError
    path = Path(path)
    notebook = nbformat.read(path, as_version=4)
    client = notebook_client(notebook, path.parent, timeout)
    try:
        client.execute()
    except CellTimeoutError as error:
        pytest.fail(f"{path.name}: a cell ran longer than {timeout} s: "
                    f"{timeout_cause()} ({error})")
    return notebook


def notebook_params(paths):
    """`paths` as parameters of a test, each in the pytest-xdist group of
    its notebook, so that one worker executes a notebook once for every
    test that reads its outputs (`executed_notebook`)."""
    return [pytest.param(path, id=path.name,
                         marks=pytest.mark.xdist_group(path.name))
            for path in paths]


@functools.cache
def _sources_digest():
    from .site_notebooks import sources_digest
    return sources_digest()


@functools.cache
def executed_notebook(path):
    """The notebook at `path` executed (`execute`), once a session.

    Where the documentation site's build executed it on the sources as
    they are now (`tests.site_notebooks.site_copy`: CI builds the site
    just before the suite), its copy is taken instead of a second run.
    The execution test and the claims test share it.  Callers must not
    modify the notebook returned (it is shared).
    """
    from .site_notebooks import site_copy
    copy = site_copy(path, _sources_digest())
    return copy if copy is not None else execute(Path(path))
