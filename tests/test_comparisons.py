"""The loops that separate causes: frozen estimates, PID + feed-forward."""

import control as ct
import numpy as np
import pytest

import blocks
import systems
from systems import NOMINAL_PLANT, pid_gains, simulate

from .conftest import tracking_error

SMALL = systems.setpoint_steps([0.5, 0.0], 3.0)
HEAVY = systems.plant_parameters(M0=3 * systems.NOMINAL_PHYSICAL['M0'])


def feedforward_block(**model):
    return blocks.feedforward_pid_controller(
        **pid_gains(), **systems.loops.comparisons.nominal_model(model))


def test_feedforward_is_the_nominal_models_current_along_the_reference():
    """theta = yr, PID at rest: i_ref = (yr'' + a1 yr' + a2 sin yr)/b0."""
    block = feedforward_block()
    yr, yr_dot, yr_ddot = 0.7, -1.3, 4.0
    i_ref, = block.output(0.0, [0.0, 0.0], [yr, yr_dot, yr_ddot, yr])
    a1, a2, b0 = (NOMINAL_PLANT[k] for k in ('a1', 'a2', 'b0'))
    assert i_ref == pytest.approx((yr_ddot + a1 * yr_dot + a2 * np.sin(yr))
                                  / b0, rel=1e-12)


def test_feedforward_pid_feedback_is_the_baselines_pid():
    """From -theta to i_ref both controllers are the filtered PID C(s)."""
    pid = blocks.pid_position_controller(**pid_gains())
    ff = feedforward_block()
    w = 1j * np.logspace(-1, 3, 7)
    own = ct.linearize(ff, [0, 0], [0, 0, 0, 0], copy_names=True)
    base = ct.linearize(pid, [0, 0], [0, 0], copy_names=True)
    np.testing.assert_allclose(own['i_ref', 'theta'](w),
                               base['i_ref', 'theta'](w), rtol=1e-10)
    # Its derivative acts on the error: from yr it is C(s) itself (plus
    # the feed-forward's sin(yr) slope a2/b0 at yr = 0).
    g = pid_gains()
    s = ct.tf('s')
    C = g['pid_kp'] + g['pid_ki'] / s + g['pid_kd'] * s / (g['pid_tf'] * s
                                                           + 1)
    slope = NOMINAL_PLANT['a2'] / NOMINAL_PLANT['b0']
    np.testing.assert_allclose(own['i_ref', 'yr'](w), C(w) + slope,
                               rtol=1e-10)


def test_feedforward_parameters_have_names_of_their_own():
    loop = systems.feedforward_pid_loop()
    names = blocks.parameter_names(loop)
    assert {'a1n', 'a2n', 'b0n', 'a1', 'a2', 'b0'} <= names
    blocks.check_parameter_clashes(loop)        # no clash with the arm
    with pytest.raises(ValueError, match='b0n'):
        simulate(loop, *SMALL, params={'b0n': 0.0})
    with pytest.raises(systems.UnknownNameError):
        systems.feedforward_pid_loop(model={'b0': 1.0})


def test_feedforward_pid_tracks_the_nominal_plant_nearly_exactly():
    """Feed-forward of the true model: the PID is left nearly nothing."""
    pid = simulate(systems.pid_loop(), *SMALL)
    ff = simulate(systems.feedforward_pid_loop(ideal_current=True), *SMALL)
    e_pid, e_ff = (np.max(np.abs(tracking_error(r))) for r in (pid, ff))
    print(f"nominal small step: largest |theta - yr| PID {e_pid:.3g}, "
          f"PID + feed-forward (ideal current) {e_ff:.3g} rad")
    # Measured: 0.087 rad against 1e-11 rad (the solver's accuracy): with
    # the model right and an ideal current, theta = yr solves the loop.
    assert e_ff < 1e-6 < 1e-3 * e_pid


def test_feedforward_of_a_wrong_model_leaves_the_pid_to_correct():
    ff = simulate(systems.feedforward_pid_loop(), *SMALL, params=HEAVY)
    error = np.abs(tracking_error(ff))
    t = ff.time
    assert np.max(error) > 1e-3                # the model is wrong
    assert np.max(error[t >= 5.5]) < 0.1 * np.max(error)   # integral action


def test_frozen_estimates_stay_at_their_initial_values():
    start = {'a1': 0.2, 'a2': 30.0, 'b0': 12.0, 'p': 0.09}
    resp = simulate(systems.adaptive_loop(adapt=False), *SMALL,
                    estimates=start, params=HEAVY)
    for key, value in start.items():
        np.testing.assert_array_equal(resp.outputs[f'{key}_hat'], value)


def test_frozen_law_on_the_true_values_is_the_adaptive_law():
    """Estimates at the truth do not move: both laws give one response."""
    adaptive = simulate(systems.adaptive_loop(ideal_current=True,
                                              monitor=False), *SMALL)
    frozen = simulate(systems.adaptive_loop(ideal_current=True, adapt=False),
                      *SMALL)
    np.testing.assert_allclose(frozen.outputs['theta'],
                               adaptive.outputs['theta'], atol=1e-7)


def test_comparison_loops_are_four_loops_on_the_same_plant():
    loops = systems.comparison_loops()
    assert tuple(loops) == systems.COMPARISON_NAMES
    iae = {name: systems.metrics(simulate(loop, *SMALL, params=HEAVY))['iae']
           for name, loop in loops.items()}
    print('small step, payload x3, IAE:', {k: round(v, 4)
                                           for k, v in iae.items()})
    # Measured: adaptive 0.45, frozen 0.36, PID 0.15, PID + FF 0.084 (one
    # small move gives adaptation little to learn from; notebook 02 runs
    # the variation grid).  The feed-forward's model is wrong by a factor
    # of two in b0 and still helps the PID.
    assert iae['PID + feed-forward'] < iae['PID']
    for loop in loops.values():
        assert 'i_ref' in loop.output_labels and 'u' in loop.output_labels
