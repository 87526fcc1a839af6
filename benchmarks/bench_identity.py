"""Benchmark: what hashing kernels' and measures' identities costs.

Run from the repository root::

    python benchmarks/bench_identity.py                # about 20 s
    python benchmarks/bench_identity.py --from-cache   # and a compile
                                                       # from the cache,
                                                       # in fresh processes

Scenario: `bench_simulate.scenario` (the full adaptive loop, 10 s, 2001
points).  In this process, each the best of ``--repeat`` interleaved
timings, as a ratio to one compiled `systems.simulate` of the loop:

* the check `compile_kernels` makes on every call (the kernels'
  identity re-read: `blocks.identity.kernel_identity`, remembered tokens
  re-validated), and the whole cached `compile_kernels` call;
* the kernels' identity from nothing (what planning a new module adds:
  every code object hashed) and the toolbox's compiled sources
  (`systems.simulation.compiled.kernels.toolbox_digest`, once a process);
* a sweep's keys: the loop's fingerprint and the measure's (`metrics`),
  once per sweep.

With ``--from-cache``: `compile_kernels` in a fresh process whose cache
holds the module (the budget is 0.5 s), numba's import apart.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))

from bench_simulate import scenario  # noqa: E402

import systems  # noqa: E402
from blocks import bytecode, identity  # noqa: E402
from systems.simulation import compiled  # noqa: E402
from systems.simulation.compiled import kernels  # noqa: E402
from systems.sweeps.fingerprint import canonical, loop_fingerprint  # noqa: E402


def best(function, repeat, number):
    """Best time of one call [s], over `repeat` batches of `number`."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            function()
        times.append((time.perf_counter() - start) / number)
    return min(times)


def from_nothing(functions):
    bytecode._CODES.clear()
    identity._REMEMBERED.clear()
    identity.kernel_identity(functions)


def toolbox():
    kernels.toolbox_digest.cache_clear()
    kernels.toolbox_digest()


_PROBE = r'''
import json, time
start = time.perf_counter()
import numba
numba_import = time.perf_counter() - start
import systems
from systems.simulation import compiled
from bench_simulate import scenario
loop = scenario()[0]
start = time.perf_counter()
compiled.compile_kernels(loop)
print(json.dumps([numba_import, time.perf_counter() - start]))
'''


def from_cache():
    with tempfile.TemporaryDirectory() as folder:
        environment = {**os.environ, 'INTERLACED_CACHE': folder,
                       'PYTHONPATH': os.pathsep.join([str(HERE),
                                                      str(HERE.parent)])}
        runs = [json.loads(subprocess.run(
            [sys.executable, '-c', _PROBE], env=environment, check=True,
            capture_output=True, text=True).stdout) for _ in range(2)]
    (_, cold), (numba_import, cached) = runs
    print(f"compile_kernels, fresh process: cold {cold:.2f} s, from the "
          f"cache {cached:.3f} s (budget 0.5 s; numba's import "
          f"{numba_import:.2f} s apart)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeat', type=int, default=5)
    parser.add_argument('--from-cache', action='store_true')
    args = parser.parse_args()
    loop, timepts, v, estimates = scenario()
    kernel_loop = compiled.compile_kernels(loop)
    functions = [f for _, f in kernel_loop.plan.kernels]

    def run():
        systems.simulate(loop, timepts, v, estimates=estimates)

    run()
    cases = {
        'identity check per simulate (kernel_identity)':
            (lambda: identity.kernel_identity(functions), 200),
        'cached compile_kernels call':
            (lambda: compiled.compile_kernels(loop), 200),
        'kernels\' identity from nothing (a new plan)':
            (lambda: from_nothing(functions), 5),
        'toolbox compiled sources (once a process)': (toolbox, 5),
        'loop fingerprint (once per sweep)':
            (lambda: loop_fingerprint(loop), 3),
        'measure key, metrics (once per sweep)':
            (lambda: canonical(systems.metrics, 'the measure'), 3),
    }
    times = {name: [] for name in cases}
    simulate = []
    for _ in range(args.repeat):          # interleaved with the runs
        simulate.append(best(run, 1, 3))
        for name, (function, number) in cases.items():
            times[name].append(best(function, 1, number))
    one = min(simulate)
    print(f"one compiled simulate: {1e3 * one:.2f} ms "
          f"({len(functions)} kernel functions)")
    for name, measured in times.items():
        seconds = min(measured)
        print(f"{name}: {1e6 * seconds:.0f} us = {seconds / one:.3f} x "
              "one compiled simulate")
    if args.from_cache:
        from_cache()


if __name__ == '__main__':
    main()
