"""Runs that go wrong fail fast and clearly; the same inputs, same outputs."""

import control as ct
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import blocks
import systems
from systems import DivergenceError, SimulationError, simulate

TIMEPTS = np.linspace(0, 1, 201)


def test_wrong_sign_of_b0_is_reported_as_divergence():
    """Told the wrong sign, the law pushes the arm away: it must not hang.

    Measured: reported after 0.6 s of computing, at t = 0.22 s of
    simulated time, when the armature current passes 1 kA (before the
    guard, LSODA ground on for minutes).
    """
    with pytest.raises(DivergenceError) as info:
        simulate(systems.adaptive_loop(), np.linspace(0, 5, 1001), 1.0,
                 params={'sign_b0': -1.0}, estimates={'b0': -15.6})
    message = str(info.value)
    assert 'diverged at t = ' in message and 'motor_i' in message
    assert 'sign_b0' in message                 # the likely causes
    assert isinstance(info.value, RuntimeError)


def test_state_bounds_can_be_tightened_by_label():
    with pytest.raises(DivergenceError, match="'arm_theta' reached"):
        simulate(systems.pid_loop(), TIMEPTS, 1.0,
                 state_bounds={'arm_theta': 0.5})
    with pytest.raises(systems.UnknownNameError, match="'theta'"):
        simulate(systems.pid_loop(), TIMEPTS, 1.0,
                 state_bounds={'theta': 0.5})


def test_a_stalled_solver_is_reported(monkeypatch):
    """The stall rule, exercised with a threshold any run trips."""
    monkeypatch.setattr(systems.simulation, 'STALL_STEPS', 20)
    with pytest.raises(DivergenceError, match='stalled at t = '):
        simulate(systems.pid_loop(), TIMEPTS, 1.0, step_budget=100)
    simulate(systems.pid_loop(), TIMEPTS, 1.0)      # the default budget


def test_gains_far_outside_sane_ranges_stop_as_stalled():
    """A grinding run: found by hypothesis, kept as an example.

    Before the guard it took minutes for 0.3 s; measured: stopped after
    about 10 s of computing (on a loaded machine), at t = 0.05 s, with
    steps of 1e-6 s.
    """
    wild = {'lam1': 324.4, 'k2': 0.333, 'kp': 363.0, 'b0': 1.0,
            'c1': 273.9, 'u_max': 33.6, 'd1': 465.9, 'a2': 195.9,
            'gamma_p': 172.9, 'c2': 206.3, 'a1': 7.85, 'Gamma': 50.8,
            'k1': 0.05, 'Ti': 20.2, 'lam2': 379.0}
    with pytest.raises(DivergenceError, match='stalled'):
        simulate(systems.adaptive_loop(monitor=False),
                 np.linspace(0, 0.3, 61), 1.0, params=wild,
                 solve_ivp_kwargs={'rtol': 1e-6, 'atol': 1e-8})


def _chatter(t, x, u, params):
    return [-1e3 * np.sign(x[0] - 0.3 * u[0])]


def test_a_solver_failure_raises_with_the_solvers_message():
    """A discontinuous right-hand side that LSODA gives up on."""
    chatter = ct.nlsys(_chatter, lambda t, x, u, p: [x[0]], inputs=['yr'],
                       outputs=['i_ref'], states=['x'], name='chatter')
    with pytest.raises(SimulationError, match='solve_ivp failed: '):
        simulate(systems.closed_loop(chatter), TIMEPTS, 1.0)


@pytest.mark.parametrize('use_fast_path, message', [
    (True, "output 'garbage' is not finite at t = "),
    # One NaN contaminates every signal of python-control's output sweep.
    (False, 'non-finite')])
def test_a_non_finite_output_is_never_returned(use_fast_path, message):
    """An observer block whose output turns NaN: the run is refused."""
    broken = ct.nlsys(None, lambda t, x, u, p: [np.nan if t > 0.5 else 0.0],
                      inputs=['theta'], outputs=['garbage'], name='broken')
    loop = systems.closed_loop(
        blocks.pid_position_controller(**systems.pid_gains()),
        extra_blocks=[broken], outputs=['garbage'])
    with pytest.raises(SimulationError, match=message):
        simulate(loop, TIMEPTS, 1.0, use_fast_path=use_fast_path)


def test_the_same_inputs_give_identical_outputs():
    sensor = blocks.angle_sensor(noise_std=2e-3, bandwidth=20.0, seed=7,
                                 duration=2.0)
    loop = systems.adaptive_loop(sensor=sensor)
    first = simulate(loop, TIMEPTS, 1.0, params={'kp': 30.0})
    again = simulate(loop, TIMEPTS, 1.0, params={'kp': 30.0})
    np.testing.assert_array_equal(np.asarray(first.outputs),
                                  np.asarray(again.outputs))
    rebuilt = systems.adaptive_loop(sensor=blocks.angle_sensor(
        noise_std=2e-3, bandwidth=20.0, seed=7, duration=2.0))
    np.testing.assert_array_equal(
        np.asarray(simulate(rebuilt, TIMEPTS, 1.0,
                            params={'kp': 30.0}).outputs),
        np.asarray(first.outputs))


# Property-based: random parameter sets, valid and invalid.
POSITIVE = ('c1', 'c2', 'k1', 'k2', 'd1', 'gamma_p', 'lam1', 'lam2', 'kp',
            'Ti')
SHORT = np.linspace(0, 0.3, 61)
LOOP = systems.adaptive_loop(monitor=False)

valid_sets = st.fixed_dictionaries({}, optional={
    **{name: st.floats(0.05, 500.0) for name in POSITIVE},
    'Gamma': st.floats(0.01, 100.0),
    'sign_b0': st.sampled_from([1.0, -1.0]),
    'a1': st.floats(0.0, 20.0), 'a2': st.floats(0.0, 200.0),
    'b0': st.floats(1.0, 100.0) | st.floats(-100.0, -1.0),
    'u_max': st.floats(1.0, 100.0),
})

invalid_values = st.one_of(
    st.tuples(st.sampled_from(POSITIVE),
              st.floats(-100.0, 0.0) | st.just(float('nan'))
              | st.just(float('inf'))),
    st.tuples(st.just('sign_b0'), st.floats(-0.99, 0.99)),
    st.tuples(st.just('b0'), st.just(0.0)),
    st.tuples(st.just('Gamma'), st.floats(-10.0, 0.0)),
)


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(valid_sets)
def test_a_valid_set_simulates_finitely_or_reports_divergence(params):
    try:
        resp = simulate(LOOP, SHORT, 1.0, params=params,
                        solve_ivp_kwargs={'rtol': 1e-6, 'atol': 1e-8})
    except (DivergenceError, SimulationError):
        return                          # a clear failure, never a hang
    assert np.all(np.isfinite(np.asarray(resp.outputs)))


@settings(max_examples=25, deadline=None, derandomize=True)
@given(valid_sets, invalid_values)
def test_an_invalid_set_raises_naming_a_bad_key(params, bad):
    key, value = bad
    with pytest.raises((ValueError, TypeError)) as info:
        simulate(LOOP, SHORT, 1.0, params={**params, key: value})
    assert f"'{key}'" in str(info.value)
