"""Realistic plant conditions: a noisy, quantized angle sensor, and
parameters that switch during a run (a payload picked up)."""

import numpy as np
import pytest

import systems
import systems.simulation.changes as disturbances
from blocks.angle_sensor import angle_sensor
from systems.simulation.changes import payload_change, simulate_with_change

#: Loosened tolerances for the closed-loop runs here (the errors asserted
#: are 1e-3 rad and up, the solver's error about 1e-6 of that).
LOOSE = {'rtol': 1e-6, 'atol': 1e-8}


def sensor_noise(sensor, t, theta=0.0):
    """The sensor's reading minus `theta` at the times `t`."""
    return np.array([sensor.output(tk, [], [theta])[0] for tk in t]) - theta


# -- angle sensor ------------------------------------------------------------

def test_noise_has_the_requested_standard_deviation():
    sensor = angle_sensor(noise_std=0.01, bandwidth=20.0, duration=20.0)
    t = np.arange(0, 20.0, 1e-3)          # one period, 50 samples per cycle
    w = sensor_noise(sensor, t)
    # Over one period the scaling is exact, and there is no constant term.
    assert np.std(w) == pytest.approx(0.01, rel=1e-9)
    assert abs(np.mean(w)) < 1e-12
    # Over half a period it is a statistical estimate from about 200
    # independent Fourier components: a few per cent (2.6 and 2.4 measured).
    for half in (w[:t.size // 2], w[t.size // 2:]):
        assert np.std(half) == pytest.approx(0.01, rel=0.1)


def test_noise_spectrum_is_white_up_to_the_bandwidth_and_zero_above():
    sensor = angle_sensor(noise_std=0.01, bandwidth=20.0, duration=20.0)
    dt = 1e-3
    t = np.arange(0, 20.0, dt)
    power = np.abs(np.fft.rfft(sensor_noise(sensor, t)))**2
    f = np.fft.rfftfreq(t.size, dt)
    assert power[f > 20.0 + 1e-6].sum() < 1e-20 * power.sum()
    # White within the band: each half of it carries about half the power
    # (0.48 measured for seed 0; 200 components each, so +-0.1 is wide).
    lower = power[(f > 0) & (f <= 10.0)].sum() / power.sum()
    assert lower == pytest.approx(0.5, abs=0.1)


def test_noise_is_reproducible_for_a_seed_and_differs_across_seeds():
    t = np.linspace(0, 5, 2001)
    # Evaluation order does not matter: the noise is a function of t.
    first = sensor_noise(angle_sensor(0.01, seed=3), t)
    again = sensor_noise(angle_sensor(0.01, seed=3), t[::-1])[::-1]
    np.testing.assert_array_equal(first, again)
    other = sensor_noise(angle_sensor(0.01, seed=4), t)
    assert abs(np.corrcoef(first, other)[0, 1]) < 0.2
    assert np.max(np.abs(first - other)) > 0.01


def test_zero_noise_is_the_identity():
    sensor = angle_sensor()
    for theta in (0.0, 1.234567, -2.5, 1e-12):
        assert sensor.output(0.37, [], [theta])[0] == theta


def test_quantization_gives_multiples_of_the_resolution():
    step = 2 * np.pi / 4096
    sensor = angle_sensor(quantization=step)
    theta = np.random.default_rng(1).uniform(-3, 3, 500)
    reading = np.array([sensor.output(0.0, [], [x])[0] for x in theta])
    counts = reading / step
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    assert np.max(np.abs(reading - theta)) <= step / 2 * (1 + 1e-9)


@pytest.mark.parametrize('kwargs, error, name', [
    ({'noise_std': -0.1}, ValueError, 'noise_std'),
    ({'noise_std': 'a'}, TypeError, 'noise_std'),
    ({'noise_std': np.inf}, ValueError, 'noise_std'),
    ({'bandwidth': 0.0}, ValueError, 'bandwidth'),
    ({'quantization': -1e-3}, ValueError, 'quantization'),
    ({'seed': 1.5}, TypeError, 'seed'),
    ({'seed': -1}, ValueError, 'seed'),
    ({'duration': 0.0}, ValueError, 'duration'),
    ({'bandwidth': 2.0, 'duration': 0.2}, ValueError, 'duration'),
])
def test_bad_sensor_arguments_raise_naming_the_parameter(kwargs, error, name):
    with pytest.raises(error, match=f"'{name}'"):
        angle_sensor(**kwargs)


def test_bad_override_at_simulation_time_raises_naming_the_parameter():
    loop = systems.pid_loop(sensor=angle_sensor(0.01, duration=1.0))
    with pytest.raises(ValueError, match="'noise_std'"):
        systems.simulate(loop, [0, 0.01], 0.0, params={'noise_std': -1.0})


def test_loop_with_noisy_sensor_reads_the_angle_plus_the_noise():
    sensor = angle_sensor(noise_std=0.01, duration=5.0, seed=7)
    loop = systems.pid_loop(sensor=sensor)
    t = np.arange(0, 1.0 + 1e-9, 0.005)
    resp = systems.simulate(loop, t, 1.0, solve_ivp_kwargs=LOOSE)
    out = resp.outputs
    np.testing.assert_allclose(out['theta_meas'] - out['theta'],
                               sensor_noise(sensor, t), atol=1e-12)
    # The noise reaches the controller: the current command is noisy.
    assert np.std(np.diff(out['i_ref'])) > 0


# -- parameters that switch during the run -----------------------------------

def test_payload_change_maps_the_payload_to_the_arm_parameters_only():
    after = payload_change(systems.NOMINAL_PHYSICAL['M0'])
    assert set(after) == {'a1', 'a2', 'b0'}
    for key, value in after.items():
        assert value == pytest.approx(systems.NOMINAL_PLANT[key])
    heavier = payload_change(2 * systems.NOMINAL_PHYSICAL['M0'])
    # More inertia: less acceleration per ampere and per unit friction.
    assert heavier['b0'] < after['b0'] and heavier['a1'] < after['a1']


def test_no_change_equals_a_single_simulation():
    loop = systems.pid_loop()
    t, v = systems.setpoint_steps([1.0, 0.0], 1.5)
    whole = systems.simulate(loop, t, v)
    same = simulate_with_change(loop, t, v, 1.0,
                                {'a2': systems.NOMINAL_PLANT['a2']})
    np.testing.assert_array_equal(same.time, whole.time)
    assert same.output_labels == whole.output_labels
    # Restarting the solver changes its steps, not the solution (default
    # tolerances rtol 1e-8, atol 1e-10).
    for label in ('theta', 'omega', 'i', 'u'):
        np.testing.assert_allclose(same.outputs[label], whole.outputs[label],
                                   rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(same.inputs['v'], whole.inputs['v'])


def test_change_time_off_the_grid_is_inserted():
    loop = systems.pid_loop()
    t = np.linspace(0, 1, 11)
    resp = simulate_with_change(loop, t, 1.0, 0.55, payload_change(0.868),
                                solve_ivp_kwargs=LOOSE)
    assert resp.time.size == t.size + 1
    assert 0.55 in resp.time and np.all(np.diff(resp.time) > 0)


def test_angle_is_continuous_across_a_payload_change():
    loop = systems.pid_loop()
    t = np.arange(0, 2.0 + 1e-9, 0.005)
    k = 200                                     # change at t = 1.0 s
    resp = simulate_with_change(loop, t, 1.0, t[k], payload_change(0.868),
                                solve_ivp_kwargs=LOOSE)
    before = systems.simulate(loop, t[:k + 1], 1.0, solve_ivp_kwargs=LOOSE)
    out = resp.outputs
    # The second segment starts from the state reached by the first (to
    # rounding: the solver reports its initial point from interpolation).
    for label in ('theta', 'omega', 'i'):
        assert out[label][k] == pytest.approx(before.outputs[label][-1],
                                              rel=1e-12, abs=1e-15)
    # Across the change theta moves no faster than its speed allows.
    speed = np.max(np.abs(out['omega'][k - 1:k + 2]))
    assert np.max(np.abs(np.diff(out['theta'][k - 1:k + 2]))) \
        <= 1.01 * speed * 0.005
    # The payload takes effect: the held current rises (more gravity
    # torque per ampere of b0), as a2*sin(1)/b0 predicts at the end.
    after = payload_change(0.868)
    assert out['i'][-1] == pytest.approx(
        after['a2'] * np.sin(1.0) / after['b0'], rel=0.05)


@pytest.mark.parametrize('params_after, error, name', [
    ({'M0': 0.868}, systems.UnknownNameError, 'M0'),   # physical, not a1..
    ({'b0': 0.0}, ValueError, 'b0'),
    ({'a2': np.nan}, ValueError, 'a2'),
])
def test_bad_parameter_after_the_change_raises_before_simulating(
        monkeypatch, params_after, error, name):
    calls = []
    monkeypatch.setattr(disturbances, 'simulate',
                        lambda *args, **kwargs: calls.append(args))
    with pytest.raises(error, match=f"'{name}'"):
        simulate_with_change(systems.pid_loop(), [0, 1, 2], 1.0, 1.0,
                             params_after)
    assert calls == []


def test_params_after_must_be_a_dict():
    with pytest.raises(TypeError, match='params_after'):
        simulate_with_change(systems.pid_loop(), [0, 1, 2], 1.0, 1.0,
                             [('a2', 30.0)])


@pytest.mark.parametrize('change_time', [0.0, 2.0, -1.0, 3.0, np.nan])
def test_change_time_must_lie_inside_the_span(change_time):
    with pytest.raises(ValueError, match='change_time'):
        simulate_with_change(systems.pid_loop(), [0, 1, 2], 1.0, change_time,
                             {'a2': 30.0})


def test_adaptive_loop_recovers_from_a_doubled_payload():
    """Holding 1 rad, the payload doubles at t = 2 s.

    Physics: at 1 rad the holding current a2*sin(1)/b0 rises from 1.92 A
    to 3.13 A, so the controller's model misses about 1.2 A, i.e.
    b0*1.2 = 11 rad/s^2 of acceleration: the arm sags by a few hundredths
    of a radian (0.046 rad measured, at t = 2.15 s) until p_hat adapts.
    Measured residuals: 1.1e-5 rad before the change, 2.5e-3 rad in
    5.5..6 s (a slow tail: the estimate p_hat overshoots and relaxes).
    """
    loop = systems.adaptive_loop()
    t = np.arange(0, 6.0 + 1e-9, 0.005)
    resp = simulate_with_change(loop, t, 1.0, 2.0, payload_change(0.868),
                                solve_ivp_kwargs=LOOSE)
    out = resp.outputs
    error = np.abs(out['theta'] - out['yr'])
    residual = error[(t > 1.5) & (t < 2.0)].max()
    peak = error[(t >= 2.0) & (t < 3.0)].max()
    final = error[t > 5.5].max()
    assert residual < 1e-4
    assert 0.02 < peak < 0.1
    assert final < 0.1 * peak
    # The monitor's truth switches with the plant: V jumps at the change.
    k = np.searchsorted(t, 2.0)
    assert out['V'][k] > 1e3 * out['V'][k - 1]
    # p_hat moves toward the new 1/b0 (from 1/15.6 toward 1/9.2).
    assert out['p_hat'][-1] > out['p_hat'][k - 1] + 0.03
