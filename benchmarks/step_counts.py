"""Step counts behind the stall rule of `systems.simulation.guard`.

Run from the repository root::

    python benchmarks/step_counts.py             # about 2 minutes
    python benchmarks/step_counts.py --long      # + the 300 s runs (3 min)
    python benchmarks/step_counts.py wild quant  # some cases only

Each case runs through `systems.simulate` (LSODA, rtol 1e-8, atol 1e-10 unless
said) with a guard that records ``(t, steps)`` after every solver step and
whose budget never stops a run (the states' bounds still do). For each case it
prints the steps taken, where the run ended, the largest average pace (steps
per simulated second since the start) from the
`systems.simulation.guard.STALL_EVIDENCE`-th step on, and what the default rule
would have done: the step at which it stops the run, or that it lets it
complete.  Counted steps only; the seconds of computing are printed for
orientation (the machine is shared).
"""

import argparse
import time

import numpy as np

import blocks
import systems
from systems.simulation import arguments, guard, schedule

#: Steps after which a recorded run is cut off (it is then stuck).
CAP = 60_000


class _Recorder(guard.DivergenceGuard):
    last = None

    def __init__(self, loop, t0, tf, state_bounds, step_budget=None,
                 steps=None):
        super().__init__(loop, t0, tf, state_bounds, 10**12, steps)
        self.default = guard.default_step_budget(
            t0, tf, schedule.restart_instants(loop, t0, tf, steps).size)
        self.record = []
        _Recorder.last = self

    def __call__(self, t, x):
        super().__call__(t, x)
        self.record.append((t, self.steps))
        if self.steps >= self.cap:
            raise systems.DivergenceError('cut off', time=t,
                                          steps=self.steps)


def _rich(span, dt=0.01):
    t = np.arange(0, span + dt / 2, dt)
    return t, 1 + 0.8 * np.sin(0.7 * t) + 0.5 * np.sin(2.3 * t)


def _paper():
    return systems.setpoint_steps(systems.PAPER_SETPOINTS, 4.0)


HALF = {k: systems.NOMINAL_PLANT[k] / 2 for k in ('a1', 'a2', 'b0')}
WILD = {'lam1': 324.4, 'k2': 0.333, 'kp': 363.0, 'b0': 1.0, 'c1': 273.9,
        'u_max': 33.6, 'd1': 465.9, 'a2': 195.9, 'gamma_p': 172.9,
        'c2': 206.3, 'a1': 7.85, 'Gamma': 50.8, 'k1': 0.05, 'Ti': 20.2,
        'lam2': 379.0}
ENCODER = 2 * np.pi / 4096


def cases():
    """Name -> (what, loop, timepts, v, simulate's keyword arguments)."""
    short = np.linspace(0, 5, 1001)
    return {
        'paper': ('legitimate', systems.adaptive_loop(), *_paper(),
                  {'estimates': HALF}),
        'paper_pid': ('legitimate', systems.pid_loop(), *_paper(), {}),
        'noise': ('legitimate', systems.adaptive_loop(
            sensor=blocks.angle_sensor(noise_std=2e-3, duration=16.0)),
            *_paper(), {'estimates': HALF}),
        'quant': ('legitimate', systems.adaptive_loop(
            sensor=blocks.angle_sensor(quantization=ENCODER)), *_paper(),
            {'estimates': HALF}),
        'quant_pid': ('legitimate', systems.pid_loop(
            sensor=blocks.angle_sensor(quantization=ENCODER)), *_paper(),
            {}),
        'light_arm': ('legitimate', systems.adaptive_loop(),
                      *systems.setpoint_steps([0.5, 1.5, 2.5, -1, 0], 4.0),
                      {'params': systems.plant_parameters(M0=0.0)}),
        'rich_120_ideal': ('legitimate', systems.adaptive_loop(True),
                           *_rich(120.0), {}),
        'wrong_sign_b0': ('divergent', systems.adaptive_loop(), short, 1.0,
                          {'params': {'sign_b0': -1.0},
                           'estimates': {'b0': -15.6}}),
        'wild_gains': ('divergent', systems.adaptive_loop(monitor=False),
                       np.linspace(0, 0.3, 61), 1.0,
                       {'params': WILD, 'solve_ivp_kwargs':
                        {'rtol': 1e-6, 'atol': 1e-8}}),
        'tiny_Ti': ('divergent', systems.adaptive_loop(), short, 1.0,
                    {'params': {'Ti': 1e-7}}),
        'tiny_Ti_pid': ('divergent', systems.pid_loop(), short, 1.0,
                        {'params': {'Ti': 1e-7}}),
        'far_estimates': ('divergent', systems.adaptive_loop(), short, 1.0,
                          {'estimates': {'b0': 0.05, 'a2': 500.0,
                                         'a1': 50.0}}),
    }


def long_cases():
    return {
        'rich_300_ideal': ('legitimate', systems.adaptive_loop(True),
                           *_rich(300.0), {}),
        'rich_300_real': ('legitimate', systems.adaptive_loop(),
                          *_rich(300.0), {}),
    }


def verdict(record, t0, span, budget):
    """Where the default rule stops a recorded run, or None."""
    for t, n in record:
        if n > budget or (n >= guard.STALL_EVIDENCE
                          and n * span > budget * (t - t0)):
            return t, n
    return None


def measure(name, what, loop, timepts, v, kwargs, cap):
    _Recorder.cap = cap
    start = time.perf_counter()
    arguments.DivergenceGuard = _Recorder
    try:
        systems.simulate(loop, timepts, v, **kwargs)
        outcome = 'completed'
    except systems.DivergenceError as error:
        outcome = ('cut off' if str(error).startswith('cut off') else
                   f"diverged at t = {error.time:.3g} s")
    finally:
        arguments.DivergenceGuard = guard.DivergenceGuard
    elapsed = time.perf_counter() - start
    rec = _Recorder.last
    t0, span = timepts[0], timepts[-1] - timepts[0]
    ts = np.array([t for t, _ in rec.record])
    ns = np.array([n for _, n in rec.record])
    late = ns >= guard.STALL_EVIDENCE
    pace = (f"{np.max(ns[late] / (ts[late] - t0)):9.3g}" if late.any()
            else '        -')
    stop = verdict(rec.record, t0, span, rec.default)
    if stop is not None:
        rule = (f"stalled at step {stop[1]}, t = {stop[0]:.3g} s "
                f"(pace {stop[1] / (stop[0] - t0):.3g} /s)")
    else:
        rule = 'completes' if outcome == 'completed' else 'not reached'
    print(f"{name:15s} {what:10s} {ns[-1]:8d} steps to t = {ts[-1]:8.4g} "
          f"of {span:6.4g} s ({outcome}, {elapsed:5.1f} s); peak pace "
          f"{pace} /s; default rule: {rule}", flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('names', nargs='*', help='cases to run (all)')
    parser.add_argument('--long', action='store_true',
                        help='also the 300 s runs')
    args = parser.parse_args()
    table = cases()
    if args.long:
        table.update(long_cases())
    for name, (what, loop, timepts, v, kwargs) in table.items():
        if args.names and name not in args.names:
            continue
        cap = CAP if what == 'divergent' else 10**9
        measure(name, what, loop, timepts, v, kwargs, cap)


if __name__ == '__main__':
    main()
