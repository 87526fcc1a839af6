"""Every kind of python-control system in the loop builders, and the
signals a controller may read.

Each loop is simulated by `systems.simulate` on its default path and
compared with `control.input_output_response` at the same tolerances:
largest difference over the outputs, each scaled by max(1, its largest
magnitude)."""

import warnings

import control as ct
import numpy as np
import pytest

import blocks
import systems
from systems import MEASURED_SIGNALS, SignalError

# Samples, not steps: these tests compare with python-control's own
# response, which interpolates its inputs linearly.
TIMEPTS, V = systems.setpoint_steps([1.0, 0.5], hold=1.5)
V = np.asarray(V)
S = ct.tf('s')
PD = 10 + 1.5 * S / (0.002 * S + 1)      # a filtered PD current command


def _error():
    return ct.summing_junction(inputs=['yr', '-theta'], output='e')


def _gain(t, x, u, params):
    return [params.get('K', 10.0) * u[0]]


def _nested():
    return ct.interconnect([_error(), ct.tf(PD, inputs='e',
                                            outputs='i_ref')],
                           inputs=['yr', 'theta'], outputs=['i_ref'],
                           name='pd_inside')


KINDS = {
    'summing junction and tf': lambda: [
        _error(), ct.tf(PD, inputs='e', outputs='i_ref')],
    'ss': lambda: [_error(), ct.ss(PD, inputs='e', outputs='i_ref',
                                   name='pd_ss')],
    'nested interconnect': lambda: _nested(),
    'nlsys with params': lambda: [_error(), ct.nlsys(
        None, _gain, inputs=['e'], outputs=['i_ref'], params={'K': 10.0},
        name='p_with_params')],
    'nlsys without params': lambda: [_error(), ct.nlsys(
        None, _gain, inputs=['e'], outputs=['i_ref'], name='p_plain')],
}


def scaled_difference(response, reference):
    return max(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))
               for a, b in zip(response.outputs, reference.outputs,
                               strict=True))


def reference(loop, **kwargs):
    """python-control's own simulation, at `simulate`'s tolerances."""
    return ct.input_output_response(
        loop, TIMEPTS, V, systems.initial_state(loop),
        solve_ivp_method='LSODA',
        solve_ivp_kwargs=dict(systems.DEFAULT_TOLERANCES), **kwargs)


@pytest.mark.parametrize('kind', KINDS)
def test_each_kind_of_system_builds_and_simulates_as_python_control(kind):
    loop = systems.closed_loop(KINDS[kind]())
    assert systems.check_loop(loop) is loop
    response = systems.simulate(loop, TIMEPTS, V)
    assert scaled_difference(response, reference(loop)) < 1e-6
    # not a vacuous agreement: the arm moves toward the set-point
    assert np.max(response.outputs['theta']) > 0.3


def test_an_nlsys_parameter_override_reaches_it_as_in_python_control():
    loop = systems.closed_loop(KINDS['nlsys with params']())
    response = systems.simulate(loop, TIMEPTS, V, params={'K': 12.0})
    expected = reference(loop, params={'K': 12.0})
    assert scaled_difference(response, expected) < 1e-6
    assert scaled_difference(response, reference(loop)) > 1e-4


def test_a_mimo_transfer_function_is_the_sum_of_its_entries():
    """python-control realizes a MIMO tf only with Slycot; the loop
    builder realizes it entry by entry: the same loop as its two SISO
    entries summed, which python-control builds and simulates."""
    mimo = ct.tf([[[10.0], [1.5, 0.0]]], [[[1.0], [0.002, 1.0]]],
                 inputs=['e', 'e_copy'], outputs='i_ref', name='pd_mimo')
    copy = ct.summing_junction(inputs=['e'], output='e_copy', name='copy')
    loop = systems.closed_loop([_error(), copy, mimo])
    entries = [_error(),
               ct.tf(10.0, 1.0, inputs='e', outputs='p', name='p'),
               ct.tf([1.5, 0.0], [0.002, 1.0], inputs='e', outputs='d',
                     name='d'),
               ct.summing_junction(inputs=['p', 'd'], output='i_ref')]
    summed = systems.closed_loop(entries)
    assert systems.check_loop(loop) is loop
    response = systems.simulate(loop, TIMEPTS, V)
    assert scaled_difference(response, reference(summed)) < 1e-6


def test_check_loop_takes_a_users_interconnect_of_every_kind():
    nominal = systems.NOMINAL_PLANT
    plant = [blocks.reference_model(10.0, 25.0),
             blocks.arm(nominal['a1'], nominal['a2'], nominal['b0']),
             blocks.ideal_current_source()]
    loop = ct.interconnect(
        [*plant, _nested(), ct.nlsys(None, _gain, inputs=['theta'],
                                     outputs=['unused'], name='observer')],
        inputs=['v'], outputs=['theta', 'omega', 'yr_dot', 'yr_ddot',
                               'i_ref', 'unused'], params={})
    assert systems.check_loop(loop) is loop


def test_a_transfer_function_given_as_a_loop_says_how_to_make_it_one():
    with pytest.raises(TypeError, match=r'ct\.ss'):
        systems.check_loop(ct.tf(PD))


def _mistake(pattern):
    """`closed_loop` of a controller with one mistake; python-control's
    own warnings (an input nothing drives) are not the answer sought."""
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        with pytest.raises(SignalError) as info:
            systems.closed_loop(pattern[0], **pattern[1])
    return info.value


def test_an_input_no_block_produces_is_refused_naming_it():
    typo = [ct.summing_junction(inputs=['yr', '-thta'], output='e'),
            ct.tf(PD, inputs='e', outputs='i_ref', name='pd')]
    error = _mistake((typo, {}))
    assert error.signal == 'thta' and error.measured == MEASURED_SIGNALS
    message = str(error)
    assert "'thta'" in message and "did you mean 'theta'" in message
    assert all(signal in message for signal in MEASURED_SIGNALS)


@pytest.mark.parametrize('ideal_current', [False, True])
def test_an_output_another_block_produces_is_refused_naming_it(
        ideal_current):
    """python-control would add the controller's 'i' to the motor's (or
    the ideal source's) current, silently."""
    both = ct.nlsys(None, lambda t, x, u, p: [u[0] - u[1], 0.0],
                    inputs=['yr', 'theta'], outputs=['i_ref', 'i'],
                    name='both')
    error = _mistake(([both], {'ideal_current': ideal_current}))
    assert error.signal == 'i' and error.block == 'both'
    source = 'ideal_current' if ideal_current else 'motor'
    assert f"block '{source}'" in str(error)
    assert all(signal in str(error) for signal in MEASURED_SIGNALS)


def test_two_controller_blocks_giving_the_command_are_refused():
    twice = [ct.tf(PD, inputs='e', outputs='i_ref', name='first'),
             ct.tf(PD, inputs='e', outputs='i_ref', name='second'),
             _error()]
    assert _mistake((twice, {})).signal == 'i_ref'


def test_a_signal_that_is_not_measured_is_refused():
    reads_voltage = ct.nlsys(None, lambda t, x, u, p: [u[0] - u[1]],
                             inputs=['yr', 'u'], outputs=['i_ref'],
                             name='reads_voltage')
    error = _mistake(([reads_voltage], {}))
    assert error.signal == 'u' and 'not measured' in str(error)


def test_an_observers_output_named_like_a_plant_signal_is_refused():
    echo = ct.nlsys(None, lambda t, x, u, p: [u[0]], inputs=['theta'],
                    outputs=['theta'], name='echo')
    controller = blocks.pid_position_controller(**systems.pid_gains())
    error = _mistake(([controller], {'extra_blocks': [echo]}))
    assert error.signal == 'theta' and error.block == 'echo'
