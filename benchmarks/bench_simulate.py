"""Benchmark: python-control, hand-fused numpy, the fast path, compiled.

Run from the repository root::

    python benchmarks/bench_simulate.py             # about 3 minutes
    python benchmarks/bench_simulate.py --quick     # fewer repeats, a
                                                    # study of 1,000

Scenario: the full adaptive loop (`systems.adaptive_loop()`, motor, PI
current loop and monitor), set-points 1 rad then 2.5 rad for 5 s each
(10 s, 2001 output points), initial estimates at half the true values,
rtol 1e-8, atol 1e-10.  Side by side, in this process (a single run's
agreement with python-control on the set-point's samples, which
python-control ramps over one sample; `systems.simulate` is timed on the
steps themselves, as it is called):

1. one run: ``ct.input_output_response`` (LSODA); the hand-fused numpy
   right-hand side of `benchmarks/fused.py` with ``solve_ivp`` (LSODA,
   states only: the yardstick, ratio 1); `systems.simulate` on the numpy
   fast path (LSODA) and on the compiled path: CVODE (the default) and
   LSODA through `scipy.integrate.odeint` (``solve_ivp_method='odeint'``,
   the route taken where SUNDIALS is missing or hidden by
   ``INTERLACED_SUNDIALS=0``);
2. 64 plant variants (payload x0-3, friction x0.5-3, resistance
   x0.8-1.3) through `systems.sweep`: compiled in this process, compiled
   on a pool of warm worker processes (started and warmed before the
   timing: a fresh worker pays numba's import and the cache load once),
   and the numpy fast path's batches;
3. a study of 10,000 variants through `systems.sweep` into a record
   store (metrics only), on the warm pool;
4. compile times of the compiled path, in fresh processes: cold (empty
   caches) and from the cache, numba's own import reported beside.

Each time is the best of ``--repeat`` interleaved runs (the machine is
shared: read the ratios, which are taken between runs of this process).
Agreement is the largest difference over all outputs, each divided by
max(1, its largest magnitude); sweep metrics are compared with separate
runs of `systems.simulate`.
"""

import argparse
import functools
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

import control as ct
import numpy as np
import scipy
import scipy.integrate
from fused import HOLD, SETPOINTS, SOLVER, STATES, TOLERANCES, fused_rhs

import blocks
import systems

#: Goals of issues 10 and 12.
GOALS = {'numpy simulate / fused': 1.2, 'compiled simulate / fused': 0.05,
         'compiled odeint simulate / fused': 0.06,
         '64 variants / fused run': 2.0, 'study of 10,000 [s]': 60.0,
         'compile cold [s]': 5.0, 'compile cached [s]': 0.5}


def best_of(repeat, run):
    """Smallest wall time of `repeat` calls of `run`, and its last result."""
    best, result = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        result = run()
        best = min(best, time.perf_counter() - start)
    return best, result


def disagreement(a, b):
    """Largest |a - b| over rows, each scaled by max(1, max |a|)."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    scale = np.maximum(1.0, np.max(np.abs(a), axis=1, keepdims=True))
    return float(np.max(np.abs(a - b) / scale))


def metric_disagreement(records, separate):
    """Largest relative difference of sweep metrics from separate runs."""
    worst = 0.0
    for record, values in zip(records, separate, strict=True):
        for key, value in values.items():
            other = record['metrics'][key]
            if np.isfinite(value) or np.isfinite(other):
                worst = max(worst, abs(value - other) / max(1.0, abs(value)))
    return worst


def scenario():
    loop = systems.adaptive_loop()
    assert list(loop.state_labels) == STATES, loop.state_labels
    timepts, v = systems.setpoint_steps(SETPOINTS, HOLD)
    estimates = {k: systems.NOMINAL_PLANT[k] / 2 for k in ('a1', 'a2', 'b0')}
    estimates['p'] = 1 / estimates['b0']
    return loop, timepts, v, estimates


def variants_of(count, seed=1):
    return systems.random_variants(
        count, seed=seed, payload=(0.0, 3.0), friction=(0.5, 3.0),
        resistance=(0.8, 1.3))


def _warm(_):
    """A worker's first job: import the toolbox, load the compiled loop."""
    loop, timepts, v, estimates = scenario()
    systems.simulate(loop, timepts, v, estimates=estimates)
    return os.getpid()


def single_runs(repeat):
    loop, timepts, steps, estimates = scenario()
    # python-control and the fused run read the set-point as its samples
    # (each step a ramp one sample long); systems.simulate is timed on
    # the steps themselves, as it is called, and its agreement taken from
    # a run on the samples (another input: steps exactly at their
    # instants), so that it compares one problem.
    v = np.asarray(steps)
    x0 = systems.initial_state(loop, estimates)
    rhs = fused_rhs({key: value for sys in blocks.leaf_blocks(loop.syslist)
                     for key, value in sys.params.items()}, timepts, v)
    runs = {
        'python-control': lambda: ct.input_output_response(
            loop, timepts, v, x0, t_eval=timepts, solve_ivp_method=SOLVER,
            solve_ivp_kwargs=TOLERANCES),
        'hand-fused numpy + solve_ivp': lambda: scipy.integrate.solve_ivp(
            rhs, (timepts[0], timepts[-1]), x0, t_eval=timepts,
            method=SOLVER, **TOLERANCES),
    }
    methods = {'systems.simulate, numpy fast path (LSODA)': SOLVER,
               'systems.simulate, compiled (CVODE)': None,
               'systems.simulate, compiled (odeint)': 'odeint'}
    for name, method in methods.items():
        runs[name] = functools.partial(
            systems.simulate, loop, timepts, steps, estimates=estimates,
            solve_ivp_method=method)
    runs[list(runs)[-1]]()                  # compiled once, not timed
    times, results = dict.fromkeys(runs, np.inf), {}
    for k in range(repeat):
        for name, run in runs.items():
            if name == 'python-control' and k >= 2:
                continue
            seconds, results[name] = best_of(1, run)
            times[name] = min(times[name], seconds)
    fused = times['hand-fused numpy + solve_ivp']
    reference = results['python-control']
    print(f"\n{'one run':46s}{'time [ms]':>11s}{'/ fused':>9s}"
          f"{'agreement':>11s}")
    for name, seconds in times.items():
        if name in methods:
            agree = disagreement(reference.y, systems.simulate(
                loop, timepts, v, estimates=estimates,
                solve_ivp_method=methods[name]).y)
        elif name.startswith('hand'):
            agree = disagreement(reference.x, results[name].y)
        else:
            agree = 0.0
        print(f"{name:46s}{1e3 * seconds:11.2f}{seconds / fused:9.3f}"
              f"{agree:11.1e}")
    return fused, {
        'numpy simulate / fused':
            times['systems.simulate, numpy fast path (LSODA)'] / fused,
        'compiled simulate / fused':
            times['systems.simulate, compiled (CVODE)'] / fused,
        'compiled odeint simulate / fused':
            times['systems.simulate, compiled (odeint)'] / fused}


def variant_sweeps(repeat, count, pool, fused):
    loop, timepts, v, estimates = scenario()
    variants = variants_of(count)

    def sweep(**kwargs):
        return systems.sweep({'adaptive': loop}, variants, timepts, v,
                             estimates=estimates, progress=False, **kwargs)

    def separate(method):
        return [systems.metrics(systems.simulate(
            loop, timepts, v, estimates=estimates, params=dict(variant),
            solve_ivp_method=method)) for variant in variants]

    # Each sweep's metrics against separate runs on its own path.
    apart = {None: separate(None), SOLVER: separate(SOLVER)}
    sweeps = {'compiled, this process': (None, lambda: sweep()),
              f'compiled, {pool._max_workers} warm workers': (
                  None, lambda: sweep(executor=pool)),
              'numpy fast path (LSODA batches)': (
                  SOLVER, lambda: sweep(solve_ivp_method=SOLVER))}
    times, results = dict.fromkeys(sweeps, np.inf), {}
    for k in range(repeat):
        for name, (_, run) in sweeps.items():
            if name.startswith('numpy') and k >= 1:
                continue
            seconds, results[name] = best_of(1, run)
            times[name] = min(times[name], seconds)
    print(f"\n{f'{count} variants, systems.sweep':46s}{'time [s]':>11s}"
          f"{'/ fused':>9s}{'metrics':>11s}")
    for name, seconds in times.items():
        method = sweeps[name][0]
        print(f"{name:46s}{seconds:11.3f}{seconds / fused:9.2f}"
              f"{metric_disagreement(results[name], apart[method]):11.1e}")
    print("  (metrics: largest relative difference from separate runs on "
          "the same path; with the pool, runs that would not fill two "
          "tasks of systems.sweeps.dispatch.LEAST_RUNS run in this process)")
    return {'64 variants / fused run': min(
        t for name, t in times.items() if name.startswith('compiled'))
        / fused}


def study(count, pool):
    loop, timepts, v, estimates = scenario()
    variants = variants_of(count, seed=2)
    with tempfile.TemporaryDirectory() as folder:
        store = os.path.join(folder, 'study.sqlite')
        start = time.perf_counter()
        records = systems.sweep({'adaptive': loop}, variants, timepts, v,
                                estimates=estimates, executor=pool,
                                store=store, progress=False)
        seconds = time.perf_counter() - start
        stored = len(systems.load_records(store))
    failed = sum(not r['ok'] for r in records)
    print(f"\nstudy of {count} variants into a store, "
          f"{pool._max_workers} warm workers: {seconds:.1f} s "
          f"({1e3 * seconds / count:.2f} ms a run; {stored} records stored, "
          f"{failed} failed runs)")
    return {'study of 10,000 [s]': seconds * 10_000 / count}


_PROBE = r'''
import json, time
start = time.perf_counter()
import numba
numba_import = time.perf_counter() - start
import systems
from systems.simulation import compiled
from bench_simulate import scenario
loop, timepts, v, estimates = scenario()
start = time.perf_counter()
compiled.compile_kernels(loop)
generate = time.perf_counter() - start
start = time.perf_counter()
systems.simulate(loop, timepts, v, estimates=estimates)
first = time.perf_counter() - start
start = time.perf_counter()
systems.simulate(loop, timepts, v, estimates=estimates)
second = time.perf_counter() - start
print(json.dumps([numba_import, generate, first, second]))
'''


def compile_times():
    """numba's import, the loop's compile and first run; cold, cached."""
    here = os.path.dirname(os.path.abspath(__file__))
    with tempfile.TemporaryDirectory() as folder:
        env = {**os.environ, 'NUMBA_CACHE_DIR': os.path.join(folder, 'nb'),
               'INTERLACED_CACHE': os.path.join(folder, 'loops'),
               'PYTHONPATH': os.pathsep.join([here, os.path.dirname(here)])}
        rows = {}
        for kind in ('cold', 'cached'):
            out = subprocess.run([sys.executable, '-c', _PROBE], env=env,
                                 capture_output=True, text=True, check=True)
            rows[kind] = json.loads(out.stdout.strip().splitlines()[-1])
    print(f"\n{'compiling the loop, fresh process':36s}{'numba import':>14s}"
          f"{'generate+compile':>18s}{'1st run':>9s}{'total':>8s}"
          f"{'2nd run':>9s}")
    for kind, (imp, gen, first, second) in rows.items():
        print(f"{kind:36s}{imp:14.2f}{gen:18.2f}{first:9.2f}"
              f"{gen + first:8.2f}{1e3 * second:7.1f}ms")
    return {'compile cold [s]': sum(rows['cold'][1:3]),
            'compile cached [s]': sum(rows['cached'][1:3])}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeat', type=int, default=3,
                        help='runs per timing, best taken (default 3)')
    parser.add_argument('--variants', type=int, default=64,
                        help='plant variants of the sweep (default 64)')
    parser.add_argument('--study', type=int, default=10_000,
                        help='variants of the study (default 10,000)')
    parser.add_argument('--workers', type=int, default=os.cpu_count(),
                        help='worker processes (default: every core)')
    parser.add_argument('--quick', action='store_true',
                        help='2 repeats, a study of 1,000')
    parser.add_argument('--single', action='store_true',
                        help='the single-run part only')
    args = parser.parse_args()
    if args.quick:
        args.repeat, args.study = 2, 1000
    cores = len(os.sched_getaffinity(0)) if hasattr(
        os, 'sched_getaffinity') else os.cpu_count()
    print(f"cores: {cores}; numpy {np.__version__}, scipy "
          f"{scipy.__version__}, python-control {ct.__version__}; "
          f"simulations run on {systems.simulation.routes.status()}")
    loop, timepts, _, _ = scenario()
    print(f"scenario: adaptive loop, {len(loop.syslist)} blocks, "
          f"{loop.nstates} states; {timepts[-1]:g} s, {timepts.size} "
          f"points; rtol {TOLERANCES['rtol']:g}, atol "
          f"{TOLERANCES['atol']:g}")
    fused, ratios = single_runs(args.repeat)
    if not args.single:
        with ProcessPoolExecutor(args.workers) as pool:
            print(f"warming {args.workers} workers: pids "
                  f"{sorted(set(pool.map(_warm, range(args.workers))))}")
            ratios.update(variant_sweeps(args.repeat, args.variants, pool,
                                         fused))
            ratios.update(study(args.study, pool))
        ratios.update(compile_times())
    print("\ngoals:")
    for name, value in ratios.items():
        goal = GOALS[name]
        print(f"  {name:34s}{value:9.3f}   (at most {goal:g}: "
              f"{'met' if value <= goal else 'MISSED'})")


if __name__ == '__main__':
    main()
