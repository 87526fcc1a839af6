"""Parameter names that differ only in case: a one-letter slip away."""

import warnings

import control as ct
import pytest

import blocks
import systems


def p_controller(name='Kp'):
    """A user's proportional controller whose gain is `name`."""
    return ct.nlsys(None, lambda t, x, u, params: [params[name]
                                                   * (u[0] - u[1])],
                    inputs=['yr', 'theta'], outputs=['i_ref'],
                    params={name: 8.0}, name='p_controller')


def test_a_name_that_differs_only_in_case_warns_naming_both():
    # The current loop's gain is 'kp'; the user's controller calls its
    # own 'Kp'.
    with pytest.warns(blocks.ParameterCaseWarning) as record:
        systems.closed_loop(p_controller('Kp'))
    warning = record[0].message
    assert warning.parameters == ('Kp', 'kp')
    assert warning.blocks == ('p_controller', 'current_pi')
    text = str(warning)
    assert "'Kp'" in text and "'kp'" in text and 'blocks.prefixed' in text
    assert issubclass(blocks.ParameterCaseWarning, UserWarning)


def test_check_loop_warns_on_a_users_own_interconnect():
    loop = ct.interconnect(
        [p_controller('KP'), blocks.pi_current_controller(25.0, 5e-3),
         blocks.motor(36.0, 200.0, 40.0), blocks.arm(0.28, 35.5, 15.6)],
        inputs=['yr'], outputs=['theta'], params={})
    with pytest.warns(blocks.ParameterCaseWarning, match="'KP'"):
        systems.check_loop(loop)


def test_the_toolboxs_loops_and_a_prefixed_block_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter('error', blocks.ParameterCaseWarning)
        systems.adaptive_loop()
        systems.pid_loop()
        systems.feedforward_pid_loop()
        loop = systems.closed_loop(blocks.prefixed(p_controller('Kp'),
                                                   'ctrl_'))
    assert 'ctrl_Kp' in blocks.parameter_names(loop)


def test_a_name_clash_is_still_an_error_not_a_warning():
    with pytest.raises(blocks.ParameterClashError, match="'kp'"):
        systems.closed_loop(p_controller('kp'))
