"""odeint's route locates a run that goes wrong, and reports it as the
run unfrozen would.

odeint has no step hook: its guard judges the states at the output points.  So
that LSODA does not grind on for seconds after a fault, the generated
right-hand side freezes once it is given a state past its bound, and the run is
made again, unfrozen, up to there (`systems.simulation.routes.odeint`).  Each
case here is run located and unfrozen (``_Runner.locate = False``): the two
`Run`s must be equal, field for field, the states bit for bit.
"""

import numpy as np
import pytest

import systems
from systems.simulation import compiled, routes
from systems.simulation.routes import odeint as odeint_route

pytestmark = pytest.mark.skipif(
    compiled.unavailable() is not None,
    reason=f"compiled path unavailable: {compiled.unavailable()}")

TOLERANCES = {'rtol': 1e-8, 'atol': 1e-10}
HALF = {key: systems.NOMINAL_PLANT[key] / 2 for key in ('a1', 'a2', 'b0')}


def _rate_peak():
    """The PID loop's reference rate 'reference_x2d' on a step: its
    largest value at 20 ms output points and on a 0.05 ms grid (1.4704
    and 1.4715 rad/s, at 0.25 s; LSODA's steps near the peak reach the
    latter's)."""
    fine = np.linspace(0, 2, 40001)
    resp = systems.simulate(systems.pid_loop(), fine, 1.0, path='numpy')
    rate = resp.states['reference_x2d']
    return float(rate[::400].max()), float(rate.max())


def _run(loop, timepts, v, *, params=None, estimates=None, bounds=None,
         budget=None):
    kernel_loop = routes.compiled_runner(loop, 'odeint')
    x0 = systems.initial_state(loop, estimates)
    limits = np.full(loop.nstates, 1e9)
    for label, bound in (bounds or {}).items():
        limits[loop.state_labels.index(label)] = bound
    budget = budget or systems.simulation.guard.default_step_budget(timepts[0],
                                                         timepts[-1])
    return kernel_loop.run(timepts, np.broadcast_to(v, timepts.shape)
                           .reshape(1, -1), x0, kernel_loop.packed(params),
                           bounds=limits, budget=budget,
                           **TOLERANCES)


def _cases():
    t1 = np.linspace(0, 1, 201)
    at_points, between = _rate_peak()
    return {
        # Diverges: 'motor_i' passes 1 kA at 0.22 s.
        'wrong sign of b0': (systems.adaptive_loop(
            gains={'sign_b0': -1.0}), t1, 1.0,
            {'estimates': {**HALF, 'b0': -15.6},
             'bounds': {'motor_i': 1e3}}),
        # Stalls (10,000 steps in the first 0.04 s).  A state passes its
        # bound between output points before the stall shows at one:
        # located, not seen in the run made again up to there, so the
        # whole run is made unfrozen.
        'estimates far off': (systems.adaptive_loop(), t1[:101], 1.0,
                              {'estimates': {'b0': 0.05, 'a2': 500.0,
                                             'a1': 50.0},
                               'bounds': {'motor_i': 1e3}}),
        # A bound tightened below the arm's overshoot (1.0025 rad).
        'overshoot past a bound': (systems.pid_loop(),
                                   np.linspace(0, 2, 401), 1.0,
                                   {'bounds': {'arm_theta': 1.001}}),
        # A bound between the rate's peak at the output points and the
        # peak LSODA's steps reach: located, never at an output point.
        'a bound passed between output points': (
            systems.pid_loop(), np.linspace(0, 2, 101), 1.0,
            {'bounds': {'reference_x2d': (at_points + between) / 2}}),
    }


CASES = _cases()

#: Each case's status, and how many odeint runs it takes located (the
#: first one frozen at the fault, then unfrozen up to it and on, twice as
#: many points each time, until the rows show it; measured): one where
#: nothing freezes the run; two where the first run made again shows the
#: fault; more where it does not yet (estimates far off: the stall rule
#: holds for the calls before it holds for the steps at an output point;
#: a bound passed between output points: never, so on to the end).
EXPECTED = {'wrong sign of b0': ('diverged', 2),
            'estimates far off': ('stalled', 4),
            'overshoot past a bound': ('diverged', 2),
            'a bound passed between output points': ('done', 5)}


@pytest.fixture
def solves(monkeypatch):
    """The odeint runs made (the number of output points of each)."""
    calls = []
    solve = odeint_route._Solve.__call__

    def counted(self, t_eval, locate=False):
        calls.append(t_eval.size)
        return solve(self, t_eval, locate)

    monkeypatch.setattr(odeint_route._Solve, '__call__', counted)
    return calls


@pytest.mark.parametrize('case', list(CASES))
def test_a_located_run_is_reported_as_the_unfrozen_run(case, solves,
                                                      monkeypatch):
    loop, timepts, v, options = CASES[case]
    located = _run(loop, timepts, v, **options)
    made = list(solves)
    monkeypatch.setattr(odeint_route._Runner, 'locate', False)
    unfrozen = _run(loop, timepts, v, **options)
    print(f"{case}: {located.status} at t = {located.t:.4g} s, "
          f"{located.steps} steps; odeint runs of {made} points")
    assert (located.status, len(made)) == EXPECTED[case]
    assert made[0] == timepts.size and made[1] < made[0]
    for before, after in zip(made[1:], made[2:], strict=False):
        assert after == min(2 * before, timepts.size)
    for field in located._fields:
        a, b = getattr(located, field), getattr(unfrozen, field)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=field)
        else:
            assert a == b, field


def test_a_run_that_goes_well_is_integrated_once(solves):
    result = _run(systems.adaptive_loop(), np.linspace(0, 2, 401), 1.0,
                  estimates=HALF)
    assert result.status == 'done' and solves == [401]
