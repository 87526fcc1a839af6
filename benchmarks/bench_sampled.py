"""Benchmark: digital (sampled-data) controllers against the fused yardstick.

Run from the repository root::

    python benchmarks/bench_sampled.py                # about 2 minutes
    python benchmarks/bench_sampled.py --quick        # without the numpy
                                                      # path's 1 kHz runs

Scenario: the paper's 16 s set-point sequence
(``systems.setpoint_steps(systems.PAPER_SETPOINTS, 4.0)``: 3201 output
points 5 ms apart, a `Steps` set-point with exact jumps), the adaptive
loops starting from estimates at half the true values, rtol 1e-8, atol
1e-10 on every route.  Timed in this process:

* the yardstick (ratio 1): the continuous adaptive loop hand-fused into
  one numpy right-hand side (`benchmarks/fused.py`) integrated by
  ``solve_ivp`` (LSODA) with the loop's parameters and initial state,
  states at the 3201 time points; `fused_rhs` interpolates its set-point
  between samples, so it is given ``np.asarray(v)`` (each jump becomes a
  5 ms ramp: the timing's yardstick, not the digital loops' reference);
* `systems.simulate` of the continuous adaptive loop on CVODE (for
  reference); of ``adaptive_loop(digital=1e-3)`` (1 kHz) on CVODE (the
  compiled path's default), on ``solve_ivp_method='odeint'`` (compiled
  path, LSODA piece by piece) and on ``path='numpy'`` (scipy's LSODA
  piece by piece); of ``pid_loop(digital=1e-3)`` on CVODE and on the
  numpy path; of ``adaptive_loop(digital=1e-4)`` (10 kHz) on CVODE, and,
  if that run fails by its default step budget, again with
  ``step_budget`` raised, to show what it costs (timed once: the failed
  runs compiled it).

Every run is made once first, untimed (compiling the loops is not
measured), then timed best of ``--repeat``, the runs interleaved (the
machine is shared: read the ratios, taken between runs of this process);
a run whose first run took more than `SLOW` seconds is timed once.

The goals of the issue are printed beside their rows: the 1 kHz digital
adaptive loop at most 0.2x the yardstick on CVODE, at most 3x on the
numpy path; the 10 kHz run finishes.  Below, for the CVODE runs, where
the time goes, from the compiled run's own counters (a run of
`systems.simulation.routes.compiled_runner`, no bounds, no budget): the
steps, right-hand sides and Jacobians CVODE made, in all and per sample
interval; and the agreement of the 1 kHz digital adaptive loop between
the routes (largest |theta difference|).
"""

import argparse
import time

import control as ct
import numpy as np
import scipy
import scipy.integrate
from fused import SOLVER, STATES, TOLERANCES, fused_rhs

import blocks
import systems
from systems.simulation import arguments, routes

#: The paper's set-points, each held this long [s].
HOLD = 4.0

#: Sample periods of the digital controllers [s]: 1 kHz and 10 kHz.
PERIOD, FAST = 1e-3, 1e-4

#: Initial estimates: half the true values.
HALF = {k: systems.NOMINAL_PLANT[k] / 2 for k in ('a1', 'a2', 'b0')}

#: A run whose first (untimed) run took longer than this is timed once [s].
SLOW = 2.0

#: The step budget of a 10 kHz run that the default budget stopped.
RAISED_BUDGET = 10**9

BASELINE = 'hand-fused continuous numpy (LSODA)'
CONTINUOUS = 'continuous adaptive, CVODE'
DIGITAL = '1 kHz adaptive, CVODE'
ODEINT = '1 kHz adaptive, odeint'
NUMPY = '1 kHz adaptive, numpy path'
PID = '1 kHz PID, CVODE'
PID_NUMPY = '1 kHz PID, numpy path'
TEN = '10 kHz adaptive, CVODE'
TEN_RAISED = f'10 kHz adaptive, CVODE, budget {RAISED_BUDGET:.0e}'

#: The issue's goals: row -> (largest ratio to the yardstick, its words).
GOALS = {DIGITAL: (0.2, '<= 0.2x'), NUMPY: (3.0, '<= 3x')}


def scenario():
    """The paper's time points and set-point (a `Steps`)."""
    return systems.setpoint_steps(systems.PAPER_SETPOINTS, HOLD)


def loops():
    """Name -> (loop, estimates, simulate's options) of each timed run."""
    continuous = systems.adaptive_loop()
    digital = systems.adaptive_loop(digital=PERIOD)
    pid = systems.pid_loop(digital=PERIOD)
    fast = systems.adaptive_loop(digital=FAST)
    return {
        CONTINUOUS: (continuous, HALF, {}),
        DIGITAL: (digital, HALF, {}),
        ODEINT: (digital, HALF, {'solve_ivp_method': 'odeint'}),
        NUMPY: (digital, HALF, {'path': 'numpy'}),
        PID: (pid, None, {}),
        PID_NUMPY: (pid, None, {'path': 'numpy'}),
        TEN: (fast, HALF, {}),
    }


def fused_run(loop, timepts, v):
    """The yardstick: a call that integrates the hand-fused loop once."""
    assert list(loop.state_labels) == STATES, loop.state_labels
    params = {key: value for sys in blocks.leaf_blocks(loop.syslist)
              for key, value in sys.params.items()}
    samples = np.asarray(v, dtype=float)
    rhs = fused_rhs(params, timepts, samples)
    x0 = systems.initial_state(loop, HALF)
    return lambda: scipy.integrate.solve_ivp(
        rhs, (timepts[0], timepts[-1]), x0, t_eval=timepts, method=SOLVER,
        **TOLERANCES)


def simulation(loop, timepts, v, estimates, options):
    """A call that simulates once: its response, or the failure raised."""
    def run():
        try:
            return systems.simulate(loop, timepts, v, estimates=estimates,
                                    **options)
        except systems.SimulationError as failure:
            return failure
    return run


def timed(runs, repeat):
    """Best wall time of each run and its last result, interleaved.

    Each run is made once first, untimed; one whose first run took more
    than `SLOW` seconds is timed once, the others `repeat` times.
    """
    first, results = {}, {}
    for name, run in runs.items():
        start = time.perf_counter()
        results[name] = run()
        first[name] = time.perf_counter() - start
    times = dict.fromkeys(runs, np.inf)
    counts = dict.fromkeys(runs, 0)
    for k in range(repeat):
        for name, run in runs.items():
            if k >= 1 and first[name] > SLOW:
                continue
            start = time.perf_counter()
            results[name] = run()
            times[name] = min(times[name], time.perf_counter() - start)
            counts[name] += 1
    return times, counts, results


def failed(result):
    return isinstance(result, systems.SimulationError)


def outcome(result):
    """A failed run in a few words ('' for a response)."""
    if not failed(result):
        return ''
    where = getattr(result, 'time', None)
    kind = 'stalled' if 'stalled' in str(result) else type(result).__name__
    return (kind + ('' if where is None else f" at t = {where:.3g} s")
            + '; timed to the failure')


def goal_of(name, ratio, result):
    """The goal beside a row, met or not ('' for a row without one)."""
    if name == TEN:
        return ('finishes: ' + ('NOT met (' + outcome(result) + ')'
                                if failed(result) else 'met'))
    if name not in GOALS:
        return ''
    limit, words = GOALS[name]
    if failed(result):
        return f"{words}: NOT met ({outcome(result)})"
    return f"{words}: {'met' if ratio <= limit else 'NOT met'}"


def theta(result):
    """The arm angle of a response."""
    return result.y[list(result.output_labels).index('theta')]


def counters(loop, timepts, v, estimates, period):
    """The compiled run's own counters: a `Run`, its time [s], intervals.

    One run of `routes.compiled_runner` (after one untimed run, but for
    the slow 10 kHz loop, compiled by its simulations already), with no
    state bounds and no step budget, CVODE's tolerances as above.
    """
    runner = routes.compiled_runner(loop)
    run = arguments.CheckedRun(loop, timepts, v, estimates,
                               systems.SimulationOptions())
    schedule = runner.schedule(run)

    def once():
        return runner.run(run.timepts, np.atleast_2d(run.v), run.x0,
                          runner.packed(), bounds=np.full(loop.nstates,
                                                          1e9),
                          budget=1e9, steps=run.steps, schedule=schedule,
                          **TOLERANCES)

    if period != FAST:          # the 10 kHz run is slow: once is enough
        once()
    start = time.perf_counter()
    result = once()
    seconds = time.perf_counter() - start
    span = timepts[-1] - timepts[0]
    intervals = None if period is None else round(span / period)
    return result, seconds, intervals, schedule.times.size


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeat', type=int, default=3,
                        help='runs per timing, best taken (default 3)')
    parser.add_argument('--quick', action='store_true',
                        help="skip the numpy path's 1 kHz runs (seconds "
                        "each)")
    args = parser.parse_args()
    print(f"numpy {np.__version__}, scipy {scipy.__version__}, "
          f"python-control {ct.__version__}; simulations run on "
          f"{routes.status()}")
    timepts, v = scenario()
    cases = loops()
    if args.quick:
        del cases[NUMPY], cases[PID_NUMPY]
    continuous = cases[CONTINUOUS][0]
    print(f"scenario: paper's set-points {systems.PAPER_SETPOINTS}, "
          f"{HOLD:g} s each ({timepts[-1]:g} s, {timepts.size} points); "
          f"estimates at half the truth; rtol {TOLERANCES['rtol']:g}, atol "
          f"{TOLERANCES['atol']:g}; best of {args.repeat} interleaved, "
          f"after one untimed run each (compiling excluded); a run slower "
          f"than {SLOW:g} s timed once")
    runs = {BASELINE: fused_run(continuous, timepts, v)}
    runs.update({name: simulation(loop, timepts, v, estimates, options)
                 for name, (loop, estimates, options) in cases.items()})
    times, counts, results = timed(runs, args.repeat)
    if failed(results[TEN]):     # what a 10 kHz run costs when it may
        loop, estimates, _ = cases[TEN]
        run = simulation(loop, timepts, v, estimates,
                         {'step_budget': RAISED_BUDGET})
        start = time.perf_counter()     # compiled by the failed run: once
        results[TEN_RAISED] = run()
        times[TEN_RAISED] = time.perf_counter() - start
        counts[TEN_RAISED] = 1

    fused = times[BASELINE]
    print(f"\n{'one run, 16 s':40s}{'runs':>5s}{'time [ms]':>11s}"
          f"{'/ fused':>9s}   goal")
    for name, seconds in times.items():
        ratio = seconds / fused
        print(f"{name:40s}{counts[name]:5d}{1e3 * seconds:11.1f}"
              f"{ratio:9.3f}   {goal_of(name, ratio, results[name])}")
    if args.quick:
        print(f"  ({GOALS[NUMPY][1]} on the numpy path: not measured, "
              "--quick)")

    print(f"\nwhere CVODE's time goes (compiled runner, one run){'':4s}"
          f"per sample interval")
    print(f"{'run':27s}{'[ms]':>7s}{'events':>7s}{'steps':>9s}{'rhs':>9s}"
          f"{'jac':>7s}{'steps':>7s}{'rhs':>6s}{'jac':>6s}{'us/step':>8s}")
    for name, period in ((CONTINUOUS, None), (DIGITAL, PERIOD),
                         (PID, PERIOD), (TEN, FAST)):
        loop, estimates, _ = cases[name]
        run, seconds, intervals, events = counters(loop, timepts, v,
                                                   estimates, period)
        label = name.removesuffix(', CVODE')
        if run.status != 'done':
            label += f' ({run.status})'
        per = ('' if period is None else
               f"{run.steps / intervals:7.2f}{run.rhs_calls / intervals:6.1f}"
               f"{run.jacobians / intervals:6.2f}")
        print(f"{label:27s}{1e3 * seconds:7.1f}{events:7d}{run.steps:9d}"
              f"{run.rhs_calls:9d}{run.jacobians:7d}{per:19s}"
              f"{1e6 * seconds / run.steps:8.2f}")
    print("  (events: the stops of the run, samples and set-point jumps; "
          "at each CVODE restarts, at order 1; rhs: right-hand sides, "
          "those of the Newton iterations included)")

    print("\nagreement of the 1 kHz digital adaptive loop, largest "
          "|theta difference| [rad]:")
    reference = results[DIGITAL]
    others = [name for name in (ODEINT, NUMPY) if name in results]
    for name in others:
        if failed(reference) or failed(results[name]):
            print(f"  {name} vs CVODE: not compared (a run failed)")
            continue
        difference = np.max(np.abs(theta(results[name]) - theta(reference)))
        print(f"  {name.removeprefix('1 kHz adaptive, '):10s} vs CVODE"
              f"{difference:10.1e}")
    if not failed(reference) and not failed(results[CONTINUOUS]):
        sampling = np.max(np.abs(theta(reference)
                                 - theta(results[CONTINUOUS])))
        print(f"  (for scale: 1 kHz vs the continuous loop, both CVODE: "
              f"{sampling:.1e}, the sampling's own effect)")


if __name__ == '__main__':
    main()
