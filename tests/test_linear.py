"""python-control's linear tools on the loops: rest points, loop gains."""

import warnings

import control as ct
import numpy as np
import pytest

import blocks
import systems
from systems import NOMINAL_GAINS, NOMINAL_PLANT, pid_gains


def plant_and_pid(theta0):
    """P(s) (i_ref -> theta: PI loop, motor, arm) and C(s), by hand."""
    p, g = NOMINAL_PLANT, NOMINAL_GAINS
    plant = ct.interconnect(
        [blocks.arm(p['a1'], p['a2'], p['b0']),
         blocks.motor(p['a3'], p['a4'], p['a5']),
         blocks.pi_current_controller(g['kp'], g['Ti'])],
        inputs=['i_ref'], outputs=['theta'], params={})
    i0 = p['a2'] * np.sin(theta0) / p['b0']
    x0 = [theta0, 0.0, i0, p['a4'] / p['a5'] * i0]
    P = ct.linearize(plant, x0, [i0])
    k = pid_gains()
    s = ct.tf('s')
    C = k['pid_kp'] + k['pid_ki'] / s + k['pid_kd'] * s / (k['pid_tf'] * s
                                                           + 1)
    return P, C


@pytest.mark.parametrize('theta0', [0.0, 2.5])
def test_pid_loop_gain_at_the_current_command_is_c_times_p(theta0):
    L = systems.loop_gain(systems.pid_loop(), 'i_ref', theta0)
    assert L.input_labels == ['i_ref'] and L.output_labels == ['i_ref']
    assert 'arm_theta' in L.state_labels and 'pid_integral' in L.state_labels
    P, C = plant_and_pid(theta0)
    w = 1j * np.logspace(-1, 3, 9)
    np.testing.assert_allclose(L(w), (C * P)(w), rtol=1e-8)
    # The sign convention of margin: feedback(L, 1) has the closed loop's
    # poles, all but the reference model's double pole at -4 (it feeds
    # the loop from outside; its states are not in L).
    assert 'reference_x1d' not in L.state_labels
    closed = systems.linearize_loop(systems.pid_loop(), theta0).poles()
    loop = ct.feedback(L, 1).poles()
    reference = np.array([-4.0, -4.0])
    np.testing.assert_allclose(
        np.sort_complex(np.concatenate([loop, reference])),
        np.sort_complex(closed), rtol=1e-5, atol=1e-5)
    gm, pm, *_ = ct.stability_margins(L)
    assert pm > 0


def test_loop_gain_at_the_angle_has_the_same_margins():
    at_current = systems.loop_gain(systems.pid_loop(), 'i_ref')
    at_angle = systems.loop_gain(systems.pid_loop(), 'theta')
    assert at_angle.input_labels == ['theta']
    np.testing.assert_allclose(ct.stability_margins(at_angle)[:4],
                               ct.stability_margins(at_current)[:4],
                               rtol=1e-6)


def test_linearized_pid_loop_step_info_in_a_line():
    T = systems.linearize_loop(systems.pid_loop())
    assert T.input_labels == ['v'] and 'theta' in T.output_labels
    info = ct.step_info(T['theta', 'v'])
    assert info['SteadyStateValue'] == pytest.approx(1.0)
    assert 0 < info['SettlingTime'] < 5


def test_rest_point_balances_gravity():
    rest = systems.rest_point(systems.pid_loop(), 1.0)
    x = dict(zip(rest.system.state_labels, rest.states, strict=True))
    assert x['arm_theta'] == pytest.approx(1.0)
    assert x['arm_omega'] == pytest.approx(0.0, abs=1e-12)
    assert x['motor_i'] == pytest.approx(
        NOMINAL_PLANT['a2'] * np.sin(1.0) / NOMINAL_PLANT['b0'], rel=1e-9)
    assert np.max(np.abs(rest.system.dynamics(0, rest.states, [1.0]))) \
        < 1e-9


def test_adaptive_loop_at_rest_without_its_monitor():
    loop = systems.adaptive_loop()
    rest = systems.rest_point(loop, 1.0)
    assert 'monitor' not in [block.name for block in rest.system.syslist]
    x = dict(zip(rest.system.state_labels, rest.states, strict=True))
    assert x['adaptive_law_b0_hat'] == systems.NOMINAL_ESTIMATES['b0']
    L = systems.loop_gain(loop, 'i_ref', 1.0)
    assert np.all(np.isfinite(L.A))
    # Every state but the reference model's: the law, filters and plant.
    assert set(L.state_labels) == set(rest.system.state_labels) - {
        'reference_x1d', 'reference_x2d'}


def test_initial_state_starts_python_control_where_simulate_does():
    loop = systems.adaptive_loop()
    t, v = systems.setpoint_steps([1.0], 0.5)
    half = {key: NOMINAL_PLANT[key] / 2 for key in ('a1', 'a2', 'b0')}
    ours = systems.simulate(loop, t, v, estimates=half)
    theirs = ct.input_output_response(
        loop, t, v, systems.initial_state(loop, half),
        solve_ivp_method='LSODA', solve_ivp_kwargs={'rtol': 1e-8,
                                                     'atol': 1e-10})
    np.testing.assert_allclose(theirs.outputs['theta'],
                               ours.outputs['theta'], atol=1e-6)


def test_bad_cuts_are_refused():
    loop = systems.pid_loop()
    with pytest.raises(systems.UnknownNameError, match='i_ref'):
        systems.loop_gain(loop, 'i_reff')
    with pytest.raises(ValueError, match='rest'):
        systems.rest_point(systems.adaptive_loop(), 1.0,
                           estimates={'a2': 1.0})


ESTIMATE_STATES = {f'adaptive_law_{name}'
                   for name in blocks.ESTIMATE_SIGNALS}


def test_adaptive_linearization_has_integrators_unless_held():
    loop = systems.adaptive_loop()
    free = systems.linearize_loop(loop)
    held = systems.linearize_loop(loop, hold_estimates=True)
    assert ESTIMATE_STATES <= set(free.state_labels)
    assert not ESTIMATE_STATES & set(held.state_labels)
    assert set(held.state_labels) == set(free.state_labels) - \
        ESTIMATE_STATES
    # The estimates integrate: four poles at s = 0, no final value.
    assert np.sum(np.abs(free.poles()) < 1e-9) == 4
    assert not np.isfinite(
        ct.step_info(free['theta', 'v'])['SettlingTime'])
    # Held, the loop is asymptotically stable and the angle follows v.
    assert np.max(held.poles().real) < 0
    info = ct.step_info(held['theta', 'v'])
    assert all(np.isfinite(value) for value in info.values())
    assert info['SteadyStateValue'] == pytest.approx(1.0, rel=1e-6)
    # The held states' rows of A are the whole loop's, estimates removed.
    keep = [free.state_labels.index(label) for label in held.state_labels]
    np.testing.assert_array_equal(held.A, free.A[np.ix_(keep, keep)])


def test_hold_estimates_changes_nothing_without_an_adaptive_law():
    pid = systems.pid_loop()
    np.testing.assert_array_equal(
        systems.linearize_loop(pid, hold_estimates=True).A,
        systems.linearize_loop(pid).A)


@pytest.mark.parametrize('theta0', [0.0, 1.0])
@pytest.mark.parametrize('hold', [False, True])
def test_margin_of_the_adaptive_loop_gain_runs_without_warnings(theta0,
                                                                 hold):
    L = systems.loop_gain(systems.adaptive_loop(), 'i_ref', theta0,
                          hold_estimates=hold)
    assert bool(ESTIMATE_STATES & set(L.state_labels)) == (
        theta0 != 0 and not hold)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        gm, pm, wcg, wcp = ct.margin(L)
    assert pm > 0 and wcp > 0


def test_states_the_return_does_not_see_leave_the_gain_unchanged():
    # At theta0 = 0 the estimates are dropped as unseen: the frequency
    # response is the same as with them held.
    loop = systems.adaptive_loop()
    L = systems.loop_gain(loop, 'i_ref', 0.0)
    held = systems.loop_gain(loop, 'i_ref', 0.0, hold_estimates=True)
    w = 1j * np.logspace(-1, 4, 11)
    np.testing.assert_allclose(L(w), held(w), rtol=1e-12)
