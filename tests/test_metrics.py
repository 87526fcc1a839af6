"""Metrics against responses with known answers."""

import control as ct
import numpy as np
import pytest

import systems
from systems import metrics
from systems.analysis.metrics import identity_residual, lyapunov_rises


def response(t, theta, yr, v, i=None, u=None):
    """A TimeResponseData shaped like a loop's, from given signals."""
    labels, signals = ['theta', 'yr'], [theta, yr]
    for label, signal in (('i', i), ('u', u)):
        if signal is not None:
            labels.append(label)
            signals.append(signal)
    return ct.TimeResponseData(
        t, np.array(signals), None, np.atleast_2d(v), output_labels=labels,
        input_labels=['v'])


def test_first_order_lag_against_a_step_reference():
    """theta = 1 - exp(-t/tau) after a unit step, with yr = v = 1."""
    tau = 0.5
    t = np.linspace(0, 10, 200001)
    theta = 1 - np.exp(-t / tau)
    m = metrics(response(t, theta, np.ones_like(t), np.ones_like(t)))
    # |e| = exp(-t/tau): IAE = tau, ISE = tau/2, ITAE = tau^2 (t -> inf).
    assert m['iae'] == pytest.approx(tau, rel=1e-6)
    assert m['ise'] == pytest.approx(tau / 2, rel=1e-6)
    assert m['itae'] == pytest.approx(tau**2, rel=1e-6)
    assert m['max_abs_error'] == pytest.approx(1.0)
    # 2 % band: exp(-t/tau) = 0.02 at t = tau*ln(50).
    assert m['settling_time'] == pytest.approx(tau * np.log(50), abs=1e-4)
    assert m['overshoot'] == 0.0
    assert np.isnan(m['peak_current']) and np.isnan(m['peak_voltage'])


def test_underdamped_second_order_overshoot():
    """Overshoot of a unit step through wn^2/(s^2 + 2 zeta wn s + wn^2)."""
    zeta, wn = 0.3, 4.0
    t = np.linspace(0, 10, 10001)
    theta = ct.step_response(ct.tf([wn**2], [1, 2 * zeta * wn, wn**2]),
                             t).outputs
    m = metrics(response(t, theta, theta, np.ones_like(t)))
    expected = 100 * np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2))
    assert m['overshoot'] == pytest.approx(expected, rel=1e-3)
    assert m['iae'] == 0.0


def test_pure_step_tracking_error_and_effort():
    """theta stays at 0 while yr = v steps to 2 at t = 1: e = -2 after."""
    t = np.linspace(0, 3, 3001)
    v = np.where(t < 1, 0.0, 2.0)
    current = np.where(t < 1, 0.0, 3.0)
    voltage = -12 * np.ones_like(t)
    m = metrics(response(t, np.zeros_like(t), v, v, i=current, u=voltage))
    assert m['iae'] == pytest.approx(2 * 2.0, abs=2e-3)      # one sample
    assert m['ise'] == pytest.approx(4 * 2.0, abs=4e-3)
    assert m['max_abs_error'] == 2.0
    assert m['settling_time'] == np.inf                     # never settles
    assert m['peak_current'] == 3.0
    assert m['rms_current'] == pytest.approx(3 * np.sqrt(2 / 3), rel=1e-3)
    assert m['peak_voltage'] == 12.0


def test_settling_time_is_measured_from_the_last_move():
    """A second move, downwards: its own band, its own start time."""
    tau = 0.2
    t = np.linspace(0, 8, 80001)
    v = np.where(t < 4, 1.0, -1.0)
    theta = np.where(t < 4, 1 - np.exp(-t / tau),
                     -1 + 2 * np.exp(-(t - 4) / tau))
    m = metrics(response(t, theta, v, v))
    # The move starts at the last sample before the change (3.9999 s);
    # 2 % of a move of size 2 is reached when 2 exp(-t/tau) = 0.04.
    start = t[t < 4][-1]
    assert m['settling_time'] == pytest.approx(
        4 + tau * np.log(50) - start, abs=2e-4)


def test_metrics_of_a_loop_response_have_every_key():
    t, v = systems.setpoint_steps([0.5], hold=3.0)
    m = metrics(systems.simulate(systems.pid_loop(), t, v))
    assert set(m) == {'iae', 'ise', 'itae', 'max_abs_error',
                      'settling_time', 'overshoot', 'peak_current',
                      'rms_current', 'peak_voltage'}
    assert all(np.isfinite(value) for value in m.values())


def lyapunov_response(t, V):
    return ct.TimeResponseData(t, np.atleast_2d(V), None, np.zeros((1,
                               t.size)), output_labels=['V'],
                               input_labels=['v'])


def test_lyapunov_rises_finds_each_rising_stretch():
    t = np.arange(10.0)
    V = np.array([5.0, 4.0, 4.5, 4.75, 3.0, 3.0, 2.0, 2.2, 1.0, 0.5])
    first, second = lyapunov_rises(lyapunov_response(t, V))
    assert (first.start, first.end) == (1.0, 3.0)
    assert first.amount == pytest.approx(0.75)
    assert first.largest_step == pytest.approx(0.5)
    assert first.largest_step_time == 2.0
    assert (second.start, second.end, second.largest_step_time) == \
        (6.0, 7.0, 7.0)
    assert second.amount == pytest.approx(0.2)


def test_lyapunov_rises_ignores_rounding_below_the_floor():
    t = np.arange(4.0)
    V = np.array([1.0, 1.0 + 1e-12, 0.5, 0.5])
    assert lyapunov_rises(lyapunov_response(t, V)) == []
    assert len(lyapunov_rises(lyapunov_response(t, V),
                                              floor=0.0)) == 1
    assert lyapunov_rises(
        lyapunov_response(t, -np.arange(4.0))) == []


def test_settling_and_overshoot_are_step_infos_on_the_move():
    """The same numbers as control.step_info on theta - v0, from the move."""
    zeta, wn = 0.4, 3.0
    t = np.linspace(0, 12, 12001)
    move = -1.5 * ct.step_response(ct.tf([wn**2], [1, 2 * zeta * wn,
                                                   wn**2]), t).outputs
    theta = np.where(t < 2, 0.5, 0.5 + np.interp(t - 2, t, move))
    v = np.where(t < 2, 0.5, -1.0)
    m = metrics(response(t, theta, theta, v))
    start = t[t < 2][-1]
    after = t >= start
    info = ct.step_info(theta[after] - 0.5, t[after] - start, yfinal=-1.5)
    assert m['settling_time'] == pytest.approx(info['SettlingTime'])
    assert m['overshoot'] == pytest.approx(info['Overshoot'])
    assert m['overshoot'] == pytest.approx(
        100 * np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2)), rel=1e-3)


def test_metrics_give_the_last_move_and_move_metrics_each_move():
    """What docs/loops.md says ("Metrics"): settling time and overshoot of
    the last move
    from `metrics`, of every move from `move_metrics`."""
    tau = 0.2
    t = np.linspace(0, 8, 8001)
    v = np.where(t < 4, 1.0, -1.0)
    # First move: a first-order lag (no overshoot); second: underdamped,
    # overshooting by exp(-pi a/w) of its size.
    a, w, s = 2.0, 4.0, np.clip(t - 4, 0, None)
    second = -1 + 2 * np.exp(-a * s) * (np.cos(w * s)
                                        + a / w * np.sin(w * s))
    theta = np.where(t < 4, 1 - np.exp(-t / tau), second)
    resp = response(t, theta, v, v)
    each = systems.move_metrics(resp)
    assert len(each) == 2
    assert each[0]['settling_time'] == pytest.approx(tau * np.log(50),
                                                     abs=2e-3)
    assert each[0]['overshoot'] == 0.0
    assert each[1]['overshoot'] == pytest.approx(
        100 * np.exp(-np.pi * a / w), rel=1e-3)
    last = metrics(resp)
    for key in ('settling_time', 'overshoot'):
        assert last[key] == pytest.approx(each[-1][key], abs=1e-12)
        assert last[key] != pytest.approx(each[0][key])


def test_identity_residual_is_relative_to_v2_at_the_start():
    t = np.linspace(0, 1, 11)
    V = 4.0 * np.exp(-t)
    exact = 4.0 - V                           # what V2 dissipated
    outputs = np.vstack([V, exact + 0.002 * np.sin(np.pi * t)])
    resp = ct.TimeResponseData(t, outputs, None, np.zeros((1, t.size)),
                               output_labels=['V', 'dissipated'],
                               input_labels=['v'])
    assert identity_residual(resp) == pytest.approx(0.002 / 4.0)


def test_identity_residual_from_v2_zero_is_absolute_only():
    t = np.linspace(0, 1, 11)
    outputs = np.vstack([np.zeros_like(t), 1e-15 * t])
    resp = ct.TimeResponseData(t, outputs, None, np.zeros((1, t.size)),
                               output_labels=['V', 'dissipated'],
                               input_labels=['v'])
    assert identity_residual(resp, relative=False) == pytest.approx(1e-15)
    with pytest.raises(ValueError, match='relative=False'):
        identity_residual(resp)
