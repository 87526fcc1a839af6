"""The block protocol: what a block declares, and what it may not claim.

`blocks.Block` checks its declarations when it is built (a kernel's
arguments against the block's signals and parameters, feedthrough against
its outputs and inputs), `blocks.declaration` reads any python-control
system conservatively, and `blocks.prefixed` renames parameters without
changing the equations.
"""

import control as ct
import numpy as np
import pytest

import blocks
import systems


def _gain(t, u, K):
    return (K * u,)


def gain_block(**kwargs):
    return blocks.Block(blocks.Kernel(params=('K',), output=_gain),
                        inputs=['u'], outputs=['y'], params={'K': 2.0},
                        name='gain', **kwargs)


# -- declarations ------------------------------------------------------------

def test_a_kernel_block_declares_what_its_kernel_is():
    own = blocks.declaration(gain_block())
    assert own.declared and own.kernel is not None and own.vectorized
    np.testing.assert_array_equal(own.feedthrough, [[True]])
    assert own.pack({'K': 3.0}) == (3.0,)


def test_plain_python_control_blocks_are_read_conservatively():
    with_output = ct.nlsys(lambda t, x, u, p: -x, lambda t, x, u, p: x,
                           inputs=1, outputs=1, states=1, name='a')
    states_out = ct.nlsys(lambda t, x, u, p: -x + u, None, inputs=1,
                          outputs=1, states=1, name='b')
    linear = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], name='c')
    direct = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[2.0]], name='d')
    expected = {'a': True, 'b': False, 'c': False, 'd': True}
    for sys in (with_output, states_out, linear, direct):
        own = blocks.declaration(sys)
        assert not own.declared and own.kernel is None
        assert not own.vectorized and not own.rules and not own.shared
        assert bool(own.feedthrough.all()) == expected[sys.name], sys.name


def test_a_finer_feedthrough_names_outputs_and_inputs():
    reference = blocks.reference_model(16.0, 8.0)
    np.testing.assert_array_equal(
        blocks.declaration(reference).feedthrough, [[False], [False],
                                                    [True]])
    with pytest.raises(ValueError, match="output 'z'"):
        gain_block(feedthrough={'z': ['u']})
    with pytest.raises(ValueError, match="input 'w'"):
        gain_block(feedthrough={'y': ['w']})
    with pytest.raises(TypeError, match='True, False or a dict'):
        gain_block(feedthrough='all')


def test_a_block_without_kernel_must_declare_its_feedthrough():
    with pytest.raises(TypeError, match='declare its feedthrough'):
        blocks.Block(None, None, lambda t, x, u, p: [u[0]], inputs=['u'],
                     outputs=['y'], name='plain')
    # Outputs that are the states need no declaration: they read nothing.
    lag = blocks.Block(None, lambda t, x, u, p: [u[0] - x[0]], None,
                       inputs=['u'], outputs=['x'], states=['x'], name='lag')
    assert not blocks.declaration(lag).has_feedthrough


# -- a kernel must match the block it describes ------------------------------

def test_kernel_arguments_are_the_signals_and_parameters_by_name():
    def wrong_names(t, v, K):
        return (K * v,)

    with pytest.raises(TypeError, match=r'expected \(t, u, K\)'):
        blocks.Block(blocks.Kernel(params=('K',), output=wrong_names),
                     inputs=['u'], outputs=['y'], params={'K': 1.0},
                     name='g')

    def too_few(t, u):
        return (u,)

    with pytest.raises(TypeError, match='3 positional arguments'):
        blocks.Block(blocks.Kernel(params=('K',), output=too_few),
                     inputs=['u'], outputs=['y'], params={'K': 1.0},
                     name='g')


def test_a_kernel_output_without_inputs_cannot_claim_feedthrough():
    def state_only(t, x, K):
        return (K * x,)

    def decay(t, x, u, K):
        return (u - K * x,)

    kernel = blocks.Kernel(params=('K',), update=decay, output=state_only,
                           feedthrough=False)
    block = blocks.Block(kernel, inputs=['u'], outputs=['y'], states=['x'],
                         params={'K': 1.0}, name='lag')
    assert not blocks.declaration(block).has_feedthrough
    with pytest.raises(ValueError, match='no feedthrough'):
        blocks.Block(kernel, inputs=['u'], outputs=['y'], states=['x'],
                     params={'K': 1.0}, name='lag', feedthrough=True)


def test_kernel_forms_that_contradict_themselves_are_refused():
    with pytest.raises(ValueError, match='not both'):
        blocks.Kernel(output=_gain, output_and_update=_gain)
    with pytest.raises(ValueError, match='has feedthrough'):
        blocks.Kernel(output_and_update=_gain, feedthrough=False)
    with pytest.raises(ValueError, match='outputs = states'):
        blocks.Kernel(update=_gain, feedthrough=True)
    with pytest.raises(ValueError, match=r"does not take: \['G'\]"):
        blocks.Kernel(params=('K',), output=_gain,
                      expansions={'G': blocks.GAIN_3X3})


def test_a_kernel_needs_the_parameters_it_takes():
    with pytest.raises(ValueError, match=r"\['K'\] that params lacks"):
        blocks.Block(blocks.Kernel(params=('K',), output=_gain),
                     inputs=['u'], outputs=['y'], name='g')


def test_declared_bounds_and_shared_names_must_be_the_blocks_own():
    with pytest.raises(ValueError, match="bounds of states it does not"):
        gain_block(state_bounds={'x': 1.0})
    with pytest.raises(ValueError, match="shares parameters it does not"):
        gain_block(shared=['L'])
    with pytest.raises(ValueError, match="bound of 'x' must be positive"):
        blocks.Block(None, lambda t, x, u, p: [u[0] - x[0]], None,
                     inputs=['u'], outputs=['x'], states=['x'], name='lag',
                     state_bounds={'x': -1.0})


def test_parameters_are_checked_by_their_rules_when_built():
    with pytest.raises(ValueError, match="'K' must be positive"):
        blocks.Block(blocks.Kernel(params=('K',), output=_gain),
                     inputs=['u'], outputs=['y'], params={'K': -1.0},
                     name='g', rules={'K': blocks.checks.check_positive})
    with pytest.raises(ValueError, match="'K' must be finite"):
        blocks.Block(blocks.Kernel(params=('K',), output=_gain),
                     inputs=['u'], outputs=['y'], params={'K': np.inf},
                     name='g')


# -- prefixed: other names, the same equations -------------------------------

def _response(loop, params=None):
    timepts, v = systems.setpoint_steps([1.0], hold=1.0)
    return systems.simulate(loop, timepts, v, params=params)


def _p_plain(name='kp', value=8.0):
    return ct.nlsys(None, lambda t, x, u, p: [p[name] * (u[0] - u[1])],
                    inputs=['yr', 'theta'], outputs=['i_ref'],
                    params={name: value}, name='p_controller')


@pytest.mark.parametrize('kind', ['plain', 'kernel Block', 'Block'])
def test_prefixed_renames_parameters_and_keeps_the_equations(kind):
    if kind == 'plain':
        block = _p_plain('K')
    elif kind == 'kernel Block':
        block = blocks.Block(
            blocks.Kernel(params=('K',), output=_p_kernel),
            inputs=['yr', 'theta'], outputs=['i_ref'], params={'K': 8.0},
            name='p_controller', rules={'K': blocks.checks.check_positive})
    else:
        block = blocks.Block(
            None, None, lambda t, x, u, p: [p['K'] * (u[0] - u[1])],
            inputs=['yr', 'theta'], outputs=['i_ref'], params={'K': 8.0},
            name='p_controller', feedthrough=True)
    renamed = blocks.prefixed(block, 'ctrl_')
    assert set(renamed.params) == {'ctrl_K'}
    assert type(renamed) is type(block)
    theta = _response(systems.closed_loop(block)).outputs['theta']
    again = _response(systems.closed_loop(renamed)).outputs['theta']
    np.testing.assert_allclose(again, theta, rtol=1e-12, atol=1e-12)
    # The new name addresses it at simulation time.
    faster = _response(systems.closed_loop(renamed), {'ctrl_K': 16.0})
    slower = _response(systems.closed_loop(block), {'K': 16.0})
    np.testing.assert_allclose(faster.outputs['theta'],
                               slower.outputs['theta'], rtol=1e-12,
                               atol=1e-12)
    if kind == 'kernel Block':
        assert 'ctrl_K' in blocks.declaration(renamed).rules
        with pytest.raises(ValueError, match="'ctrl_K' must be positive"):
            _response(systems.closed_loop(renamed), {'ctrl_K': -1.0})


def _p_kernel(t, yr, theta, K):
    return (K * (yr - theta),)


def test_prefixed_refuses_names_the_block_does_not_have():
    with pytest.raises(ValueError, match=r"no parameters \['x'\]"):
        blocks.prefixed(_p_plain(), 'ctrl_', names=['x'])
    with pytest.raises(ValueError, match='non-empty string'):
        blocks.prefixed(_p_plain(), '')


# -- clashes -----------------------------------------------------------------

def test_clashes_name_the_parameter_and_both_blocks():
    with pytest.raises(blocks.ParameterClashError) as info:
        blocks.check_parameter_clashes(
            [_p_plain(), blocks.pi_current_controller(25.0, 0.005)])
    assert info.value.parameter == 'kp'
    assert info.value.blocks == ('p_controller', 'current_pi')


def test_shared_names_must_have_equal_values():
    filters = blocks.kfilters(20.0, 100.0)
    law = blocks.adaptive_law(5.0, 5.0, 20.0, 100.0, 1.0, 1.0, 1.0)
    blocks.check_parameter_clashes([filters, law])
    other = blocks.adaptive_law(5.0, 5.0, 30.0, 100.0, 1.0, 1.0, 1.0)
    with pytest.raises(blocks.ParameterClashError, match='different values'):
        blocks.check_parameter_clashes([filters, other])


def test_clashes_are_found_inside_nested_interconnects():
    inner = ct.interconnect([blocks.pi_current_controller(25.0, 0.005),
                             blocks.motor(36.0, 200.0, 40.0)],
                            inputs=['i_ref', 'omega'], outputs=['i'],
                            name='drive')
    with pytest.raises(blocks.ParameterClashError, match="'kp'"):
        blocks.check_parameter_clashes([_p_plain(), inner])
    assert {'kp', 'Ti', 'u_max', 'a3', 'a4', 'a5'} <= \
        blocks.parameter_names(inner)
