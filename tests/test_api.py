"""The user's view: signal names, overrides, and errors that name culprits."""

import control as ct
import numpy as np
import pytest

import blocks
import systems
from blocks._interlaced import gain_product, inverse_quadratic
from blocks.checks import gain_matrix
from blocks.kernel import GAIN_3X3
from systems import NOMINAL_PLANT, UnknownNameError, simulate

TIMEPTS = np.linspace(0, 0.5, 101)


def nominal_blocks():
    gains = systems.NOMINAL_GAINS
    law = {k: gains[k] for k in ('c1', 'c2', 'k1', 'k2', 'd1', 'gamma_p',
                                 'Gamma')}
    p = NOMINAL_PLANT
    return {
        'arm': blocks.arm(p['a1'], p['a2'], p['b0']),
        'motor': blocks.motor(p['a3'], p['a4'], p['a5']),
        'current_pi': blocks.pi_current_controller(25.0, 5e-3),
        'reference': blocks.reference_model(16.0, 8.0),
        'kfilters': blocks.kfilters(20.0, 100.0),
        'adaptive_law': blocks.adaptive_law(**law),
        'pid': blocks.pid_position_controller(**systems.pid_gains()),
        'monitor': blocks.lyapunov_monitor(p['a1'], p['a2'], p['b0'], **law),
        'ideal_current': blocks.ideal_current_source(),
    }


@pytest.mark.parametrize('name, inputs, outputs, params', [
    ('arm', ['i'], ['theta', 'omega'], ['a1', 'a2', 'b0']),
    ('motor', ['u', 'omega'], ['i'], ['a3', 'a4', 'a5']),
    ('current_pi', ['i_ref', 'i'], ['u'], ['kp', 'Ti', 'u_max']),
    ('reference', ['v'], ['yr', 'yr_dot', 'yr_ddot'], ['lam1', 'lam2']),
    ('kfilters', ['theta', 'i_ref', 'n1', 'n2'], blocks.FILTER_SIGNALS,
     ['k1', 'k2']),
    ('adaptive_law', ['theta', 'yr', 'yr_dot', 'yr_ddot',
                      *blocks.FILTER_SIGNALS],
     ['i_ref', 'n1', 'n2', 'a1_hat', 'a2_hat', 'b0_hat', 'p_hat'],
     ['c1', 'c2', 'k1', 'k2', 'd1', 'gamma_p', 'Gamma', 'sign_b0', 'adapt']),
    ('pid', ['yr', 'theta'], ['i_ref'],
     ['pid_kp', 'pid_ki', 'pid_kd', 'pid_tf']),
    ('monitor', None, ['eps1', 'eps2', 'z1', 'z2', 'V', 'dissipation_rate',
                       'dissipated'],
     ['a1', 'a2', 'b0', 'c1', 'c2', 'k1', 'k2', 'd1', 'gamma_p', 'Gamma']),
])
def test_block_signals_and_parameters(name, inputs, outputs, params):
    block = nominal_blocks()[name]
    assert isinstance(block, ct.NonlinearIOSystem)
    assert block.name == name
    if inputs is not None:
        assert block.input_labels == inputs
    assert block.output_labels == outputs
    assert sorted(block.params) == sorted(params)


def test_no_controller_reads_the_speed_or_the_true_plant():
    b = nominal_blocks()
    for name in ('adaptive_law', 'kfilters', 'pid'):
        assert 'omega' not in b[name].input_labels
        assert not {'a1', 'a2', 'b0', 'a3', 'a4', 'a5'} & set(b[name].params)


def test_block_names_can_be_overridden():
    assert blocks.arm(0.3, 35.0, 15.0, name='link').name == 'link'
    assert blocks.adaptive_law(5, 5, 20, 100, 1, 1, 1, name='law').name == \
        'law'


def test_no_two_blocks_share_a_parameter_name_with_different_meaning():
    """The flat namespace: PID gains carry a prefix, the PI loop's do not."""
    pid = set(nominal_blocks()['pid'].params)
    pi = set(nominal_blocks()['current_pi'].params)
    assert not pid & pi


@pytest.mark.parametrize('ideal_current', [False, True])
def test_loop_signals(ideal_current):
    common = ['theta', 'omega', 'yr', 'yr_dot', 'yr_ddot', 'i_ref', 'i']
    drive = [] if ideal_current else ['u']
    adaptive = systems.adaptive_loop(ideal_current)
    assert adaptive.input_labels == ['v']
    assert adaptive.output_labels == [
        *common, *drive, 'a1_hat', 'a2_hat', 'b0_hat', 'p_hat', 'eps1',
        'eps2', 'z1', 'z2', 'V', 'dissipation_rate', 'dissipated']
    pid = systems.pid_loop(ideal_current)
    assert pid.input_labels == ['v']
    assert pid.output_labels == [*common, *drive]


def test_response_outputs_are_addressed_by_name():
    resp = simulate(systems.pid_loop(), TIMEPTS, 0.5)
    assert isinstance(resp, ct.TimeResponseData)
    assert resp.outputs['theta'].shape == TIMEPTS.shape
    np.testing.assert_array_equal(resp.time, TIMEPTS)


def test_setpoint_may_be_an_array_over_the_time_points():
    v = np.where(TIMEPTS < 0.25, 0.0, 0.5)
    resp = simulate(systems.pid_loop(), TIMEPTS, v)
    np.testing.assert_array_equal(resp.inputs['v'], v)
    assert np.max(np.abs(resp.outputs['theta'][TIMEPTS < 0.25])) < 1e-9


def test_parameter_override_reaches_the_plant_and_the_monitor():
    """A heavier arm (smaller b0) slows the start: b0 reaches the arm.

    The Lyapunov identity holding with the override shows the monitor's
    truth followed it too (with a stale b0 it would not).
    """
    loop = systems.adaptive_loop(ideal_current=True)
    heavy = {'b0': NOMINAL_PLANT['b0'] / 2, 'a2': NOMINAL_PLANT['a2'] / 2}
    nominal = simulate(loop, TIMEPTS, 1.0)
    varied = simulate(loop, TIMEPTS, 1.0, params=heavy)
    assert not np.allclose(nominal.outputs['theta'], varied.outputs['theta'])
    V, dissipated = varied.outputs['V'], varied.outputs['dissipated']
    assert np.max(np.abs(V + dissipated - V[0])) < 1e-6 * V[0]


def test_gain_override_equals_building_the_loop_with_that_gain():
    loop = systems.adaptive_loop()
    overridden = simulate(loop, TIMEPTS, 1.0, params={'c1': 8.0})
    built = simulate(systems.adaptive_loop(gains={'c1': 8.0}), TIMEPTS, 1.0)
    np.testing.assert_allclose(overridden.outputs['theta'],
                               built.outputs['theta'], atol=1e-9)


def test_loop_built_on_another_plant_matches_an_override():
    plant = systems.plant_parameters(M0=0.0)
    built = simulate(systems.pid_loop(plant=plant), TIMEPTS, 1.0)
    overridden = simulate(systems.pid_loop(), TIMEPTS, 1.0, params=plant)
    np.testing.assert_allclose(built.outputs['theta'],
                               overridden.outputs['theta'], atol=1e-9)


def test_estimates_set_the_initial_state_and_p_follows_b0():
    loop = systems.adaptive_loop()
    resp = simulate(loop, TIMEPTS[:3], 0.0, estimates={'a2': 20.0, 'b0': 8.0})
    outputs = resp.outputs
    assert outputs['a2_hat'][0] == 20.0
    assert outputs['b0_hat'][0] == 8.0
    assert outputs['p_hat'][0] == pytest.approx(1 / 8.0)
    assert outputs['a1_hat'][0] == systems.NOMINAL_ESTIMATES['a1']


def test_initial_state_by_label():
    resp = simulate(systems.pid_loop(), TIMEPTS, 0.0,
                    initial_state={'arm_theta': 0.3})
    assert resp.outputs['theta'][0] == 0.3


@pytest.mark.parametrize('kwargs, culprit', [
    ({'params': {'kp_pid': 3.0}}, 'kp_pid'),
    ({'params': {'M0': 1.0}}, 'M0'),
    ({'estimates': {'b1': 1.0}}, 'b1'),
    ({'initial_state': {'theta': 1.0}}, 'theta'),
])
def test_unknown_names_raise_naming_them_and_listing_valid_ones(kwargs,
                                                                 culprit):
    loop = systems.adaptive_loop()
    with pytest.raises(UnknownNameError) as info:
        simulate(loop, TIMEPTS, 1.0, **kwargs)
    message = str(info.value)
    assert repr(culprit) in message
    assert 'valid names are' in message


def test_unknown_parameter_lists_the_loops_parameters():
    with pytest.raises(UnknownNameError, match="'kp_pid'") as info:
        simulate(systems.pid_loop(), TIMEPTS, 1.0, params={'kp_pid': 3.0})
    for valid in ('pid_kp', 'kp', 'Ti', 'a1', 'lam1'):
        assert valid in str(info.value)
    assert isinstance(info.value, KeyError)


def test_estimates_for_a_loop_without_adaptive_law_raise():
    with pytest.raises(ValueError, match='no adaptive law'):
        simulate(systems.pid_loop(), TIMEPTS, 1.0, estimates={'a1': 0.1})


@pytest.mark.parametrize('factory, kwargs, culprit', [
    (systems.adaptive_loop, {'gains': {'c3': 1.0}}, 'c3'),
    (systems.adaptive_loop, {'plant': {'a6': 1.0}}, 'a6'),
    (systems.pid_loop, {'pid': {'pid_kx': 1.0}}, 'pid_kx'),
    (systems.pid_loop, {'gains': {'c1': 1.0}}, 'c1'),
])
def test_loop_factories_refuse_unknown_names(factory, kwargs, culprit):
    with pytest.raises(UnknownNameError, match=repr(culprit)):
        factory(**kwargs)


@pytest.mark.parametrize('timepts, v', [
    (np.array([0.0, 1.0, 1.0]), 1.0),
    (np.array([[0.0, 1.0]]), 1.0),
    (np.array([0.0]), 1.0),
    (TIMEPTS, np.ones(5)),
])
def test_bad_time_grid_or_setpoint_shape_raises(timepts, v):
    with pytest.raises(ValueError):
        simulate(systems.pid_loop(), timepts, v)


@pytest.mark.parametrize('factory, kwargs, culprit', [
    (blocks.kfilters, {'k1': 0.0, 'k2': 1.0}, 'k1'),
    (blocks.kfilters, {'k1': 1.0, 'k2': float('nan')}, 'k2'),
    (blocks.reference_model, {'lam1': -1.0, 'lam2': 8.0}, 'lam1'),
    (blocks.pi_current_controller, {'kp': 25.0, 'Ti': 0.0}, 'Ti'),
    (blocks.arm, {'a1': 0.3, 'a2': 35.0, 'b0': 0.0}, 'b0'),
    (blocks.motor, {'a3': 36.0, 'a4': -200.0, 'a5': 40.0}, 'a4'),
    (blocks.pid_position_controller,
     {'pid_kp': 1, 'pid_ki': 1, 'pid_kd': 1, 'pid_tf': 0}, 'pid_tf'),
])
def test_blocks_refuse_invalid_parameters_naming_them(factory, kwargs,
                                                       culprit):
    with pytest.raises(ValueError, match=f"'{culprit}'"):
        factory(**kwargs)


@pytest.mark.parametrize('Gamma, error', [
    (np.array([[1.0, 2.0, 0], [0, 1.0, 0], [0, 0, 1.0]]), 'symmetric'),
    (np.diag([1.0, -1.0, 1.0]), 'positive definite'),
    (np.ones(2), 'shape'),
    ('big', 'numeric'),
])
def test_adaptation_gain_must_be_symmetric_positive_definite(Gamma, error):
    with pytest.raises((ValueError, TypeError), match=error):
        blocks.adaptive_law(5, 5, 20, 100, 1, 1, Gamma)


@pytest.mark.parametrize('Gamma, diagonal', [
    (2.0, [2.0, 2.0, 2.0]), ([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]),
    (2 * np.eye(3), [2.0, 2.0, 2.0])])
def test_adaptation_gain_scalar_and_vector_forms(Gamma, diagonal):
    law = blocks.adaptive_law(5, 5, 20, 100, 1, 1, Gamma)
    # A scalar is kept as one (cheapest to apply), other forms as a matrix.
    assert np.ndim(law.params['Gamma']) == (0 if np.ndim(Gamma) == 0 else 2)
    np.testing.assert_array_equal(gain_matrix(law.params['Gamma']),
                                  np.diag(diagonal))


@pytest.mark.parametrize('Gamma', [2.0, [1.0, 2.0, 3.0],
                                   [[2.0, 0.5, 0.0], [0.5, 1.0, 0.2],
                                    [0.0, 0.2, 3.0]]])
def test_gain_entries_product_and_inverse_form_are_the_matrix_ones(Gamma):
    """Gamma as nine kernel scalars gives gain_matrix's product and inverse.

    Each variant's Gamma is nine scalars, so a batch of any number of
    variants cannot be mistaken for one matrix.
    """
    rng = np.random.default_rng(3)
    entries = GAIN_3X3.expand(Gamma)
    matrix = gain_matrix(Gamma)
    np.testing.assert_array_equal(np.reshape(entries, (3, 3)), matrix)
    vector = rng.normal(size=3)
    np.testing.assert_allclose(gain_product(*entries, *vector),
                               matrix @ vector, rtol=1e-15)
    np.testing.assert_allclose(inverse_quadratic(*entries, *vector),
                               vector @ np.linalg.solve(matrix, vector),
                               rtol=1e-14)
    columns = rng.normal(size=(3, 5))
    np.testing.assert_allclose(np.array(gain_product(*entries, *columns)),
                               matrix @ columns, rtol=1e-14)


def test_sign_of_b0_must_be_plus_or_minus_one():
    with pytest.raises(ValueError, match="'sign_b0'"):
        blocks.adaptive_law(5, 5, 20, 100, 1, 1, 1, sign_b0=0.5)


def test_controller_reading_the_speed_is_refused():
    cheat = ct.nlsys(None, lambda t, x, u, p: [-u[0] - u[1]],
                     inputs=['theta', 'omega'], outputs=['i_ref'],
                     name='cheat')
    with pytest.raises(ValueError, match="reads 'omega'"):
        systems.closed_loop(cheat)


def test_controller_must_output_a_current_command():
    wrong = ct.nlsys(None, lambda t, x, u, p: u, inputs=['theta'],
                     outputs=['u'], name='wrong')
    with pytest.raises(ValueError, match="'i_ref'"):
        systems.closed_loop(wrong)


def test_a_users_own_controller_is_one_argument():
    """A proportional controller with gravity feedforward at the set-point.

    Its steady state is computable: b0*(kp*(v - theta) + a2/b0*sin(v))
    = a2*sin(theta) is met at theta = v.  Without a speed measurement it
    adds no damping, so the arm is given heavy friction (a1 = 20/s).
    """
    a2_over_b0 = NOMINAL_PLANT['a2'] / NOMINAL_PLANT['b0']

    def law(t, x, u, params):
        v, theta = u
        return [8.0 * (v - theta) + a2_over_b0 * np.sin(v)]

    mine = ct.nlsys(None, law, inputs=['v', 'theta'], outputs=['i_ref'],
                    name='mine')
    loop = systems.closed_loop(mine, name='my_loop')
    assert loop.name == 'my_loop' and loop.input_labels == ['v']
    resp = simulate(loop, np.linspace(0, 8, 801), 1.2, params={'a1': 20.0})
    assert resp.outputs['theta'][-1] == pytest.approx(1.2, abs=1e-6)


def test_plant_parameters_map_the_literature_arm():
    """The numbers of the parameters note."""
    plant = systems.plant_parameters()
    expected = {'a1': 0.281, 'a2': 35.54, 'b0': 15.58, 'a3': 36.0,
                'a4': 200.0, 'a5': 40.0}
    for key, value in expected.items():
        assert plant[key] == pytest.approx(value, abs=5e-3)
    assert plant == NOMINAL_PLANT


def test_plant_parameters_follow_physical_changes():
    nominal = systems.plant_parameters()
    heavier = systems.plant_parameters(M0=2 * 0.434)
    assert heavier['b0'] < nominal['b0']        # more inertia
    # The holding current a2/b0 = M g l/Kt grows with the payload's weight.
    assert heavier['a2'] / heavier['b0'] == pytest.approx(
        nominal['a2'] / nominal['b0'] * (0.506 / 2 + 0.868) / (0.506 / 2
                                                                + 0.434))
    hot = systems.plant_parameters(R=1.2 * 5.0)
    assert hot['a4'] == pytest.approx(1.2 * nominal['a4'])
    assert systems.plant_parameters(B0=0.0)['a1'] == 0.0


@pytest.mark.parametrize('kwargs, error', [
    ({'M0': -0.1}, ValueError), ({'L': 0.0}, ValueError),
    ({'Rw': 5.0}, UnknownNameError),
])
def test_plant_parameters_refuse_unphysical_or_unknown(kwargs, error):
    with pytest.raises(error, match=repr(next(iter(kwargs)))):
        systems.plant_parameters(**kwargs)


def test_sensor_hook_rewires_the_controller_to_the_measurement():
    offset = ct.nlsys(None, lambda t, x, u, p: [u[0] + 0.1],
                      inputs=['theta'], outputs=['theta_meas'], name='bias')
    loop = systems.pid_loop(sensor=offset)
    law = next(b for b in loop.syslist if b.name == 'pid')
    assert law.input_labels == ['yr', 'theta_meas']
    resp = simulate(loop, np.linspace(0, 10, 1001), 1.0)
    # The PID nulls the measured error: the true angle ends off by the bias.
    assert resp.outputs['theta_meas'][-1] == pytest.approx(1.0, abs=1e-5)
    assert resp.outputs['theta'][-1] == pytest.approx(0.9, abs=1e-5)


@pytest.mark.parametrize('override, culprit, error', [
    ({'kp': -1.0}, 'kp', ValueError),
    ({'c2': 0.0}, 'c2', ValueError),
    ({'k1': float('inf')}, 'k1', ValueError),
    ({'Gamma': np.diag([1.0, -1.0, 1.0])}, 'Gamma', ValueError),
    ({'Gamma': np.ones((2, 2))}, 'Gamma', ValueError),
    ({'sign_b0': 0.3}, 'sign_b0', ValueError),
    ({'b0': 0.0}, 'b0', ValueError),
    ({'a4': float('nan')}, 'a4', ValueError),
    ({'lam1': 'fast'}, 'lam1', TypeError),
    ({'u_max': -24.0}, 'u_max', ValueError),
])
def test_overrides_are_checked_by_the_blocks_rules(override, culprit,
                                                    error):
    """python-control would pass these values on to the solver."""
    with pytest.raises(error, match=f"'{culprit}'"):
        simulate(systems.adaptive_loop(), TIMEPTS, 1.0, params=override)


@pytest.mark.parametrize('override', [
    {'Gamma': 2.0}, {'Gamma': [1.0, 2.0, 3.0]}, {'u_max': np.inf},
    {'sign_b0': -1}, {'a1': 0.0}])
def test_valid_overrides_in_every_accepted_form_pass(override):
    systems.validate_params(systems.adaptive_loop(), override)


def test_a_users_block_parameter_must_be_finite():
    block = ct.nlsys(None, lambda t, x, u, p: [p['gain'] * u[0]],
                     inputs=['theta'], outputs=['i_ref'],
                     params={'gain': -3.0}, name='mine')
    loop = systems.closed_loop(block)
    systems.validate_params(loop, {'gain': -5.0})     # sign: its business
    with pytest.raises(ValueError, match="'gain'"):
        systems.validate_params(loop, {'gain': float('nan')})


def test_non_finite_time_points_or_setpoints_raise():
    with pytest.raises(ValueError, match='finite'):
        simulate(systems.pid_loop(), [0.0, np.nan, 1.0], 1.0)
    with pytest.raises(ValueError, match='finite'):
        simulate(systems.pid_loop(), TIMEPTS, np.full(TIMEPTS.shape, np.inf))


@pytest.mark.parametrize('estimates, culprit', [
    ({'a2': float('nan')}, "estimates['a2']"),
    ({'b0': 0.0}, "estimates['b0']"),
    ({'p': 'one'}, "estimates['p']")])
def test_bad_initial_estimates_raise_naming_them(estimates, culprit):
    with pytest.raises((ValueError, TypeError)) as info:
        simulate(systems.adaptive_loop(), TIMEPTS, 1.0, estimates=estimates)
    assert culprit in str(info.value)


# -- arguments checked before anything is simulated -----------------------

@pytest.mark.parametrize('v, error, words', [
    ('one', TypeError, 'v must be real numbers'),
    (1.0 + 2j, TypeError, 'v must be real'),
    (np.full(TIMEPTS.shape, 1j), TypeError, 'v must be real'),
    (True, TypeError, 'v must be real numbers'),
])
def test_a_setpoint_that_is_not_real_is_refused(v, error, words):
    with pytest.raises(error, match=words):
        simulate(systems.pid_loop(), TIMEPTS, v)


@pytest.mark.parametrize('loop', ['adaptive_loop', 42, None,
                                  ct.tf([1], [1, 1])])
def test_a_loop_that_is_not_a_python_control_system_is_refused(loop):
    with pytest.raises(TypeError, match='loop must be a python-control '
                                        'system'):
        simulate(loop, TIMEPTS, 1.0)
    with pytest.raises(TypeError, match='loop must be a python-control '
                                        'system'):
        systems.simulate_batch(loop, TIMEPTS, 1.0, [{}])


def test_a_non_finite_initial_state_is_refused_naming_it():
    with pytest.raises(ValueError, match=r"initial_state\['arm_theta'\]"):
        simulate(systems.pid_loop(), TIMEPTS, 1.0,
                 initial_state={'arm_theta': np.nan})
    with pytest.raises(TypeError, match='dict of values by state label'):
        simulate(systems.pid_loop(), TIMEPTS, 1.0, initial_state=[0.3])


def test_an_initial_state_past_its_bound_is_refused_before_the_run():
    with pytest.raises(ValueError, match="'arm_theta' = 200 is past its "
                                         "bound 100"):
        simulate(systems.pid_loop(), TIMEPTS, 1.0,
                 initial_state={'arm_theta': 200.0})


@pytest.mark.parametrize('bound', [-1.0, 0.0, np.nan])
def test_a_state_bound_must_be_positive(bound):
    """Not a divergence at t = 0: the bound itself is wrong."""
    with pytest.raises(ValueError, match=r"state_bounds\['arm_theta'\] "
                                         "must be a magnitude > 0"):
        simulate(systems.pid_loop(), TIMEPTS, 1.0,
                 state_bounds={'arm_theta': bound})
    with pytest.raises(TypeError, match=r"state_bounds\['arm_theta'\]"):
        simulate(systems.pid_loop(), TIMEPTS, 1.0,
                 state_bounds={'arm_theta': 'tight'})


@pytest.mark.parametrize('timepts, words', [
    ([0.0, 1e-300], 'too short for the solver to step across'),
    ([0.0, 1e-160], 'underflows to zero'),
    ([1e9, 1e9 + 1e-6], 'doubles barely resolve'),
])
def test_a_span_the_solver_cannot_step_across_is_refused_up_front(
        timepts, words):
    """Not a stall: LSODA never leaves t0 on a span of 1e-155 s or less."""
    with pytest.raises(ValueError, match=words):
        simulate(systems.pid_loop(), timepts, 1.0)


def test_the_shortest_accepted_span_runs():
    resp = simulate(systems.pid_loop(), [0.0, 1e-150], 1.0)
    assert resp.time[-1] == 1e-150


def test_b0_may_start_at_zero_with_an_explicit_p():
    """Nothing in the law divides by b0_hat; only p = 1/b0 needs b0."""
    resp = simulate(systems.adaptive_loop(), TIMEPTS, 1.0,
                    estimates={'b0': 0.0, 'p': 1 / NOMINAL_PLANT['b0']})
    assert resp.outputs['b0_hat'][0] == 0.0
    assert np.all(np.isfinite(np.asarray(resp.outputs)))
    with pytest.raises(ValueError, match=r"estimates\['b0'\].*estimates"
                                         r"\['p'\]"):
        simulate(systems.adaptive_loop(), TIMEPTS, 1.0,
                 estimates={'b0': 0.0})


@pytest.mark.parametrize('size, error', [
    (0, ValueError), (-2, ValueError), ('4', TypeError), (2.5, TypeError)])
def test_batch_size_must_be_a_positive_integer(size, error):
    with pytest.raises(error, match='batch_size must be a positive '
                                    'integer'):
        systems.simulate_batch(systems.pid_loop(), TIMEPTS, 1.0, [{}, {}],
                               batch_size=size)


def test_simulate_with_change_checks_as_simulate_does():
    loop = systems.pid_loop()
    with pytest.raises(TypeError, match='v must be real numbers'):
        systems.simulate_with_change(loop, [0, 1, 2], 'up', 1.0,
                                     {'a2': 30.0})
    with pytest.raises(TypeError, match='loop must be a python-control'):
        systems.simulate_with_change('pid', [0, 1, 2], 1.0, 1.0,
                                     {'a2': 30.0})


def test_an_unknown_name_suggests_the_closest_valid_ones():
    with pytest.raises(UnknownNameError, match="did you mean 'pid_kp'"):
        simulate(systems.pid_loop(), TIMEPTS, 1.0, params={'kp_pid': 3.0})
    with pytest.raises(UnknownNameError, match="did you mean 'Gamma'"):
        simulate(systems.adaptive_loop(), TIMEPTS, 1.0,
                 params={'gamma': 3.0})


# -- parameter clashes: refused, and prefixes as the way out --------------

A2_OVER_B0 = NOMINAL_PLANT['a2'] / NOMINAL_PLANT['b0']


def p_controller(gain_name, gain):
    """A user's P controller with gravity feedforward, gain by name."""

    def law(t, x, u, params):
        yr, theta = u
        return [params[gain_name] * (yr - theta) + A2_OVER_B0 * np.sin(yr)]

    return ct.nlsys(None, law, inputs=['yr', 'theta'], outputs=['i_ref'],
                    params={gain_name: gain}, name='mine')


def iae(resp):
    error = np.abs(resp.outputs['theta'] - resp.outputs['yr'])
    return float(np.trapezoid(error, resp.time))


def test_a_users_gain_named_like_the_current_loops_is_refused():
    """Issue 10, item 1: python-control would run both with one kp."""
    with pytest.raises(blocks.ParameterClashError) as info:
        systems.closed_loop(p_controller('kp', 8.0))
    assert info.value.parameter == 'kp'
    assert set(info.value.blocks) == {'mine', 'current_pi'}
    assert "'kp'" in str(info.value) and 'blocks.prefixed' in str(
        info.value)


def test_a_prefixed_controller_runs_with_its_own_gain():
    timepts = np.linspace(0, 4, 801)
    params = {'a1': 20.0}
    prefixed = simulate(systems.closed_loop(blocks.prefixed(
        p_controller('kp', 8.0), 'ctrl_')), timepts, 1.0, params=params)
    named_k = simulate(systems.closed_loop(p_controller('K', 8.0)),
                       timepts, 1.0, params=params)
    at_25 = simulate(systems.closed_loop(p_controller('K', 25.0)),
                     timepts, 1.0, params=params)
    print(f"IAE: prefixed {iae(prefixed):.4g}, K = 8 {iae(named_k):.4g}, "
          f"K = 25 {iae(at_25):.4g}")
    assert iae(prefixed) == pytest.approx(iae(named_k), rel=1e-9)
    assert abs(iae(prefixed) - iae(at_25)) > 0.1 * iae(at_25)
    # An override by the prefixed name reaches the controller only.
    loop = systems.closed_loop(blocks.prefixed(p_controller('kp', 8.0),
                                               'ctrl_'))
    moved = simulate(loop, timepts, 1.0, params={**params, 'ctrl_kp': 25.0})
    assert iae(moved) == pytest.approx(iae(at_25), rel=1e-9)


def test_the_ten_names_shared_on_purpose_pass_when_equal():
    loop = systems.adaptive_loop()
    assert systems.check_loop(loop) is loop
    holders = {}
    for block in loop.syslist:
        for name in block.params:
            holders.setdefault(name, []).append(block.name)
    shared = {name for name, owners in holders.items() if len(owners) > 1}
    assert shared == {'k1', 'k2', 'c1', 'c2', 'd1', 'gamma_p', 'Gamma',
                      'a1', 'a2', 'b0'}


def _law_parts(changed_block, name):
    """Filters, law, monitor and arm with `name` of one block changed."""
    g = systems.NOMINAL_GAINS
    law = {k: g[k] for k in ('c1', 'c2', 'k1', 'k2', 'd1', 'gamma_p',
                             'Gamma')}
    p = {k: NOMINAL_PLANT[k] for k in ('a1', 'a2', 'b0')}
    values = {'kfilters': {'k1': law['k1'], 'k2': law['k2']},
              'adaptive_law': dict(law), 'monitor': {**p, **law},
              'arm': dict(p)}
    values[changed_block][name] = 1.5 * np.asarray(
        values[changed_block][name])
    return [blocks.kfilters(**values['kfilters']),
            blocks.adaptive_law(**values['adaptive_law']),
            blocks.lyapunov_monitor(**values['monitor']),
            blocks.arm(**values['arm'])]


@pytest.mark.parametrize('changed_block, name', [
    ('kfilters', 'k1'), ('kfilters', 'k2'), ('adaptive_law', 'c1'),
    ('monitor', 'c2'), ('monitor', 'd1'), ('adaptive_law', 'gamma_p'),
    ('monitor', 'Gamma'), ('arm', 'a1'), ('monitor', 'a2'), ('arm', 'b0')])
def test_a_name_shared_on_purpose_raises_when_the_values_differ(
        changed_block, name):
    with pytest.raises(blocks.ParameterClashError, match='different '
                                                         'values') as info:
        blocks.check_parameter_clashes(_law_parts(changed_block, name))
    assert info.value.parameter == name
    assert changed_block in info.value.blocks


def _clashing_interconnect():
    """A user's own interconnect: the P controller next to the PI loop."""
    p = NOMINAL_PLANT
    return ct.interconnect(
        [blocks.reference_model(16.0, 8.0), p_controller('kp', 8.0),
         blocks.arm(p['a1'], p['a2'], p['b0']),
         blocks.motor(p['a3'], p['a4'], p['a5']),
         blocks.pi_current_controller(25.0, 5e-3)],
        inputs=['v'], outputs=['theta', 'yr', 'yr_dot', 'yr_ddot'],
        name='mine_loop')


def test_check_loop_refuses_a_clash_in_a_users_interconnect():
    with pytest.raises(blocks.ParameterClashError, match="'kp'"):
        systems.check_loop(_clashing_interconnect())
    with pytest.raises(blocks.ParameterClashError, match="'kp'"):
        simulate(_clashing_interconnect(), TIMEPTS, 1.0)
    with pytest.raises(blocks.ParameterClashError, match="'kp'"):
        systems.simulate_batch(_clashing_interconnect(), TIMEPTS, 1.0, [{}])


@pytest.mark.parametrize('factory', [
    systems.adaptive_loop, systems.pid_loop,
    lambda: systems.adaptive_loop(ideal_current=True)])
def test_python_control_gives_the_answer_simulate_gives(factory):
    """From `systems.initial_state`, the same response to 1e-6 (scaled)."""
    loop = factory()
    estimates = {'a2': 20.0, 'b0': 8.0} if systems.takes_estimates(
        loop) else None
    ours = simulate(loop, TIMEPTS, 1.0, estimates=estimates)
    theirs = ct.input_output_response(
        loop, TIMEPTS, 1.0, systems.initial_state(loop, estimates),
        solve_ivp_method='LSODA',
        solve_ivp_kwargs=dict(systems.DEFAULT_TOLERANCES))
    assert theirs.output_labels == ours.output_labels
    for label in ours.output_labels:
        a, b = ours.outputs[label], theirs.outputs[label]
        scale = max(1.0, np.max(np.abs(b)))
        assert np.max(np.abs(a - b)) / scale < 1e-6, label


def test_initial_state_places_estimates_and_labels():
    loop = systems.adaptive_loop()
    x0 = systems.initial_state(loop, {'b0': 8.0},
                               {'arm_theta': 0.3, 'adaptive_law_a1_hat': 2.0})
    state = dict(zip(loop.state_labels, x0, strict=True))
    assert state['arm_theta'] == 0.3
    assert state['adaptive_law_b0_hat'] == 8.0
    assert state['adaptive_law_p_hat'] == 1 / 8.0
    assert state['adaptive_law_a1_hat'] == 2.0      # by label: it wins
    assert state['adaptive_law_a2_hat'] == systems.NOMINAL_ESTIMATES['a2']
    assert np.count_nonzero(x0) == 5
