"""The closed loops on the nominal plant: convergence, bounds, baseline."""

import numpy as np
import pytest

import systems
from systems import NOMINAL_GAINS, NOMINAL_PLANT, simulate

from .conftest import tracking_error

#: A 24 V drive: about twice the 11.4 V that holding the arm horizontal
#: takes (parameters note), the usual supply for a motor of this size.
DRIVE_VOLTAGE = 24.0
#: Holding the arm horizontal takes a2/b0 = 2.3 A; the 5 ohm winding at
#: 24 V stalls at 4.8 A.
STALL_CURRENT = DRIVE_VOLTAGE / 5.0


@pytest.fixture(scope='module')
def adaptive_step(request):
    """Full loop, nominal plant, estimates at half the truth, 1 rad step."""
    half = {key: NOMINAL_PLANT[key] / 2 for key in ('a1', 'a2', 'b0')}
    timepts = np.linspace(0, 8, 1601)
    return simulate(systems.adaptive_loop(), timepts, 1.0, estimates=half)


def test_adaptive_tracking_error_converges(adaptive_step):
    t, error = adaptive_step.time, np.abs(tracking_error(adaptive_step))
    print(f"largest |theta - yr| {np.max(error):.3g} rad; after 2 s "
          f"{np.max(error[t >= 2]):.3g}; after 6 s "
          f"{np.max(error[t >= 6]):.3g}")
    # Measured: largest 0.064 rad during the move, 1.7e-3 rad after 2 s,
    # 2e-7 rad after 6 s (the solver's accuracy).
    assert np.max(error) < 0.1
    assert np.max(error[t >= 2]) < 5e-3
    assert np.max(error[t >= 6]) < 1e-5
    # Monotone envelope: each second's largest error is below the last's.
    per_second = [np.max(error[(t >= k) & (t < k + 1)]) for k in range(1, 6)]
    assert all(np.diff(per_second) < 0)


def test_adaptive_estimates_stay_bounded(adaptive_step):
    for name in ('a1', 'a2', 'b0'):
        estimate = adaptive_step.outputs[f'{name}_hat']
        assert np.all(np.isfinite(estimate))
        assert np.max(np.abs(estimate)) < 10 * abs(NOMINAL_PLANT[name])
    p_hat = adaptive_step.outputs['p_hat']
    assert np.all(p_hat > 0)                  # sign(b0) is respected
    assert np.max(p_hat) < 10 / NOMINAL_PLANT['b0']


def test_adaptive_current_and_voltage_stay_plausible(adaptive_step):
    t, outputs = adaptive_step.time, adaptive_step.outputs
    print(f"peak current {np.max(np.abs(outputs['i'])):.3g} A; peak voltage "
          f"{np.max(np.abs(outputs['u'])):.3g} V (u(0) = "
          f"{outputs['u'][0]:.3g} V), "
          f"{np.max(np.abs(outputs['u'][t >= 0.005])):.3g} V after 5 ms")
    assert np.max(np.abs(outputs['i'])) < STALL_CURRENT
    # At the step the command jumps (yr'' has a feedthrough from v) and
    # the PI loop answers with u = kp*i_ref(0): a one-sample spike,
    # analytic, after which the voltage stays within a 24 V drive.
    assert outputs['u'][0] == pytest.approx(
        NOMINAL_GAINS['kp'] * outputs['i_ref'][0])
    assert np.max(np.abs(outputs['u'][t >= 0.005])) < DRIVE_VOLTAGE


def test_adaptive_loop_holds_the_arm_where_gravity_needs_current():
    """At rest at v, the current balances gravity: b0*i = a2*sin(v)."""
    timepts = np.linspace(0, 6, 1201)
    resp = simulate(systems.adaptive_loop(), timepts, 2.0)
    assert resp.outputs['theta'][-1] == pytest.approx(2.0, abs=1e-5)
    assert resp.outputs['i'][-1] == pytest.approx(
        NOMINAL_PLANT['a2'] * np.sin(2.0) / NOMINAL_PLANT['b0'], rel=1e-4)


@pytest.mark.parametrize('setpoint', [1.0, 2.5, -1.0])
def test_pid_tracks_the_nominal_plant_without_steady_state_error(setpoint):
    timepts = np.linspace(0, 10, 2001)
    resp = simulate(systems.pid_loop(), timepts, setpoint)
    error = tracking_error(resp)
    # Integral action: the error dies out, and the current holds gravity.
    assert abs(error[-1]) < 1e-6
    assert resp.outputs['i'][-1] == pytest.approx(
        NOMINAL_PLANT['a2'] * np.sin(setpoint) / NOMINAL_PLANT['b0'],
        rel=1e-4)


def test_pid_gains_place_a_triple_pole_on_the_linearized_arm():
    gains = systems.pid_gains(pole=8.0)
    a1, a2, b0 = (NOMINAL_PLANT[k] for k in ('a1', 'a2', 'b0'))
    closed = np.poly1d([1, a1 + b0 * gains['pid_kd'],
                        a2 + b0 * gains['pid_kp'], b0 * gains['pid_ki']])
    np.testing.assert_allclose(closed.coeffs, np.poly([-8, -8, -8]))


def test_pid_loop_linearization_has_the_filtered_pid_polynomial():
    """Ideal-current PID loop at rest: the exact 4th-order polynomial.

    With the derivative filter s/(tf s + 1) the characteristic polynomial
    is s (s^2 + a1 s + a2)(tf s + 1) + b0 ((kp s + ki)(tf s + 1) + kd s^2)
    (the reference model's two poles, -4 and -4, come on top).
    """
    import control as ct
    gains = systems.pid_gains()
    a1, a2, b0 = (NOMINAL_PLANT[k] for k in ('a1', 'a2', 'b0'))
    kp, ki, kd, tf = (gains[k] for k in ('pid_kp', 'pid_ki', 'pid_kd',
                                         'pid_tf'))
    s = np.poly1d([1, 0])
    expected = (s * (s**2 + a1 * s + a2) * (tf * s + 1)
                + b0 * ((kp * s + ki) * (tf * s + 1) + kd * s**2))
    expected = expected * np.poly1d([1, 8, 16])
    loop = systems.pid_loop(ideal_current=True)
    lin = ct.linearize(loop, np.zeros(loop.nstates), 0)
    np.testing.assert_allclose(np.poly(lin.A), expected.coeffs / tf,
                               rtol=1e-6)


# -- the certainty-equivalence controller: the law with frozen estimates --

def test_frozen_estimates_stay_at_their_initial_values(half_estimates):
    loop = systems.adaptive_loop(adapt=False)
    # V2 is no Lyapunov function without adaptation: no monitor by default.
    assert 'V' not in loop.output_labels and 'eps1' not in loop.output_labels
    resp = simulate(loop, np.linspace(0, 2, 401), 1.0,
                    estimates=half_estimates)
    for name, value in half_estimates.items():
        assert np.all(resp.outputs[f'{name}_hat'] == value)
    assert np.all(resp.outputs['p_hat'] == 1 / half_estimates['b0'])
    assert abs(resp.outputs['theta'][-1] - 1.0) < 0.05


def test_adapt_switched_off_at_simulation_time_is_the_frozen_loop(
        half_estimates):
    timepts = np.linspace(0, 2, 401)
    switched = simulate(systems.adaptive_loop(monitor=False), timepts, 1.0,
                        params={'adapt': 0}, estimates=half_estimates)
    frozen = simulate(systems.adaptive_loop(adapt=False), timepts, 1.0,
                      estimates=half_estimates)
    np.testing.assert_array_equal(np.asarray(switched.outputs),
                                  np.asarray(frozen.outputs))
    assert systems.adaptive_loop(adapt=False, monitor=True).output_labels[
        -1] == 'dissipated'                  # asked for: included
