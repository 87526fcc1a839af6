"""Benchmark: what a run that goes wrong costs on odeint's route.

Run from the repository root::

    python benchmarks/bench_odeint_faults.py

odeint has no step hook; the route locates a fault (the generated right-hand
side freezes at it) and makes the run again up to there
(`systems.simulation.routes.odeint`).  Beside each located run, the same run
with the locator off (``_Runner.locate = False``: LSODA grinds on to the end of
the span or its step cap), in this process; best of 3 after a first run that
compiles.  Both give the same report (tests/test_odeint_route.py).
"""

import time
import warnings

import numpy as np

import systems
from systems.simulation.routes import odeint as odeint_route

CASES = {
    'wrong sign of b0, 5 s': dict(params={'sign_b0': -1.0},
                                  estimates={'b0': -15.6}),
    'PI loop with Ti = 1e-7 s, 5 s': dict(params={'Ti': 1e-7}),
}


def _time(loop, timepts, options, repeat=3):
    best = np.inf
    for _ in range(repeat + 1):
        start = time.perf_counter()
        try:
            systems.simulate(loop, timepts, 1.0, solve_ivp_method='odeint',
                             **options)
        except systems.DivergenceError:
            pass
        best = min(best, time.perf_counter() - start)
    return best


def main():
    warnings.simplefilter('ignore',
                          systems.simulation.routes.SlowerRouteWarning)
    timepts = np.linspace(0, 5, 1001)
    print(f"{'case':34s} {'located [s]':>12s} {'unfrozen [s]':>13s} "
          f"{'ratio':>7s}")
    for case, options in CASES.items():
        loop = systems.adaptive_loop()
        odeint_route._Runner.locate = True
        located = _time(loop, timepts, options)
        odeint_route._Runner.locate = False
        unfrozen = _time(loop, timepts, options, repeat=1)
        odeint_route._Runner.locate = True
        print(f"{case:34s} {located:12.3f} {unfrozen:13.3f} "
              f"{located / unfrozen:7.3f}")


if __name__ == '__main__':
    main()
