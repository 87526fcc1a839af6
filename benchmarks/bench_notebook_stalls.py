"""How often a headless notebook cell waits out its timeout, by client.

Runs tests/data/widget_notebook.ipynb `--runs` times with nbclient's own
kernel client and as often with the tests' polled one
(`tests/kernel_client.py`), alternately, while a child process keeps one
core busy (as the other pytest-xdist worker does in CI).  A run
*stalled* if it took at least `--timeout` - 1 seconds longer than the
polled client's median run: somewhere (a cell's reply, its output, the
kernel's start) the client missed a message and went on only at a
timeout, without a word.

    python benchmarks/bench_notebook_stalls.py --runs 20 --timeout 10

Prints each client's stalls and its median run time as a ratio to the
polled client's in the same process.
"""

import argparse
import multiprocessing
import statistics
import sys
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / 'tests' / 'data' / 'widget_notebook.ipynb'
sys.path.insert(0, str(ROOT))
from tests.kernel_client import KernelManager  # noqa: E402


def _busy(seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pass


def _run(manager_class, timeout):
    """Seconds of one run of the notebook."""
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    options = {} if manager_class is None else \
        {'kernel_manager_class': manager_class}
    client = NotebookClient(notebook, timeout=timeout, kernel_name='python3',
                            resources={'metadata': {'path': str(ROOT)}},
                            **options)
    start = time.perf_counter()
    client.execute()
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=20)
    parser.add_argument('--timeout', type=int, default=10)
    args = parser.parse_args()
    clients = {"nbclient's own": None, 'polled (tests)': KernelManager}
    results = {name: [] for name in clients}
    burner = multiprocessing.Process(target=_busy, args=(3600,), daemon=True)
    burner.start()
    try:
        for run in range(args.runs):
            for name, manager_class in clients.items():
                results[name].append(_run(manager_class, args.timeout))
                print(f'run {run + 1:2d} {name:15s} '
                      f'{results[name][-1]:6.1f} s', flush=True)
    finally:
        burner.terminate()
    base = statistics.median(results['polled (tests)'])
    for name, seconds in results.items():
        stalled = sum(s - base >= args.timeout - 1 for s in seconds)
        print(f'{name:15s}: {stalled} of {len(seconds)} runs stalled, '
              f'median run {statistics.median(seconds) / base:.2f}x '
              "the polled client's")

if __name__ == '__main__':
    main()
