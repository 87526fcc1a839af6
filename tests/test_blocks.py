"""Each block against closed-form facts."""

import control as ct
import numpy as np
import pytest
from scipy.linalg import expm, solve_continuous_lyapunov

import blocks

TIGHT = {'rtol': 1e-10, 'atol': 1e-12}


def response(block, timepts, inputs, x0=0):
    return ct.input_output_response(
        block, timepts, inputs, x0, solve_ivp_method='LSODA',
        solve_ivp_kwargs=TIGHT)


@pytest.mark.parametrize('lam1, lam2', [(16.0, 8.0), (16.0, 10.0)])
def test_reference_model_step_matches_analytic_solution(lam1, lam2):
    """yr'' + lam2 yr' + lam1 yr = lam1 for a unit step, from rest."""
    t = np.linspace(0, 3, 301)
    resp = response(blocks.reference_model(lam1, lam2), t, 1.0)
    roots = np.roots([1, lam2, lam1])
    if np.isclose(roots[0], roots[1]):        # critically damped
        r = roots[0].real
        yr = 1 - (1 - r * t) * np.exp(r * t)
        yr_dot = r**2 * t * np.exp(r * t)
        yr_ddot = r**2 * (1 + r * t) * np.exp(r * t)
    else:                                     # two distinct real roots
        r1, r2 = roots.real
        yr = 1 + (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r1 - r2)
        yr_dot = r1 * r2 * (np.exp(r1 * t) - np.exp(r2 * t)) / (r1 - r2)
        yr_ddot = r1 * r2 * (r1 * np.exp(r1 * t)
                             - r2 * np.exp(r2 * t)) / (r1 - r2)
    np.testing.assert_allclose(resp.outputs['yr'], yr, atol=1e-8)
    np.testing.assert_allclose(resp.outputs['yr_dot'], yr_dot, atol=1e-7)
    np.testing.assert_allclose(resp.outputs['yr_ddot'], yr_ddot, atol=1e-6)
    assert resp.outputs['yr_ddot'][0] == pytest.approx(lam1)  # feedthrough


def test_motor_current_is_a_first_order_lag_to_its_steady_state():
    """i' = -a3 omega - a4 i + a5 u: i(t) = i_ss (1 - exp(-a4 t))."""
    a3, a4, a5 = 36.0, 200.0, 40.0
    voltage, omega = 12.0, 2.0
    t = np.linspace(0, 0.05, 101)
    resp = response(blocks.motor(a3, a4, a5), t, [voltage, omega])
    i_ss = (a5 * voltage - a3 * omega) / a4
    np.testing.assert_allclose(resp.outputs['i'], i_ss * (1 - np.exp(-a4 * t)),
                               atol=1e-9)


def test_arm_equilibrium_balances_gravity_and_torque():
    """At rest a2 sin(theta) = b0 i, and a damped arm settles there."""
    a1, a2, b0, i = 5.0, 35.5, 15.6, 1.2
    arm = blocks.arm(a1, a2, b0)
    theta_eq = np.arcsin(b0 * i / a2)
    np.testing.assert_allclose(arm.dynamics(0, [theta_eq, 0], [i]), 0,
                               atol=1e-12)
    resp = response(arm, np.linspace(0, 8, 201), i)
    assert resp.outputs['theta'][-1] == pytest.approx(theta_eq, abs=1e-6)
    assert resp.outputs['omega'][-1] == pytest.approx(0, abs=1e-6)


def test_pi_integrates_a_constant_error_linearly():
    """u = kp (e + e t/Ti) for a constant error e from v03(0) = 0."""
    kp, Ti, error = 25.0, 5e-3, 0.3
    t = np.linspace(0, 0.02, 41)
    resp = response(blocks.pi_current_controller(kp, Ti), t, [error, 0.0])
    np.testing.assert_allclose(resp.outputs['u'],
                               kp * (error + error * t / Ti), rtol=1e-9)


def test_pi_current_loop_has_no_steady_state_error_despite_back_emf():
    """The integral action removes the back-emf's constant disturbance."""
    loop = ct.interconnect(
        [blocks.pi_current_controller(25.0, 5e-3),
         blocks.motor(36.0, 200.0, 40.0)],
        inputs=['i_ref', 'omega'], outputs=['i', 'u'])
    resp = response(loop, np.linspace(0, 0.1, 201), [2.0, 5.0])
    assert resp.outputs['i'][-1] == pytest.approx(2.0, abs=1e-8)
    # Steady voltage: R*i + Kb*omega in physical units (a4*i + a3*w)/a5.
    assert resp.outputs['u'][-1] == pytest.approx((200 * 2 + 36 * 5) / 40)


def test_pi_voltage_limit_holds_and_the_integrator_does_not_wind_up():
    """Saturated at u_max, the loop recovers as soon as the error reverses."""
    kp, Ti, u_max = 25.0, 5e-3, 24.0
    pi = blocks.pi_current_controller(kp, Ti, u_max)
    loop = ct.interconnect(
        [pi, blocks.motor(36.0, 200.0, 40.0)],
        inputs=['i_ref', 'omega'], outputs=['i', 'u'],
        states=None)
    t = np.linspace(0, 0.2, 2001)
    i_ref = np.where(t < 0.1, 10.0, 0.0)       # 10 A needs 50 V > 24 V
    resp = response(loop, t, [i_ref, np.zeros_like(t)])
    u, i = resp.outputs['u'], resp.outputs['i']
    assert np.max(np.abs(u)) <= u_max + 1e-9
    before = t < 0.1
    assert i[before][-1] == pytest.approx(u_max * 40 / 200, rel=1e-6)
    # Back-calculation holds the integrator at the limit: after the command
    # drops, the voltage leaves saturation at once.
    assert u[np.searchsorted(t, 0.1) + 1] < 0
    assert abs(i[-1]) < 1e-6


@pytest.mark.parametrize('k1, k2', [(20.0, 100.0), (0.5, 0.1), (3.0, 40.0)])
def test_filters_are_stable_and_p0_solves_the_lyapunov_equation(k1, k2):
    filters = blocks.kfilters(k1, k2)
    lin = ct.linearize(filters, np.zeros(8), np.zeros(4))
    assert np.max(np.linalg.eigvals(lin.A).real) < 0
    A0 = np.array([[-k1, 1.0], [-k2, 0.0]])
    P0 = blocks.observer_p0(k1, k2)
    np.testing.assert_allclose(P0, solve_continuous_lyapunov(
        A0.T, -2 * np.eye(2)), rtol=1e-12)
    assert np.min(np.linalg.eigvalsh(P0)) > 0


def test_filters_rebuild_the_state_of_a_linear_plant():
    """With n = 0 the observer error obeys eps' = A0 eps.

    eps = x - (xi0 + a1 xi1 + a2 xi2 + b0 v0) is eq. (2); its dynamics
    eps' = A0 eps - n are correction 1 of docs/derivation.md.  The arm (12)
    in output-feedback
    form is driven by a known current and filtered; eps then decays like
    exp(A0 t) from its initial value.
    """
    a1, a2, b0, k1, k2 = 0.3, 35.0, 15.0, 20.0, 100.0
    plant_and_filters = ct.interconnect(
        [blocks.arm(a1, a2, b0), blocks.kfilters(k1, k2),
         ct.nlsys(None, lambda t, x, u, p: [np.sin(3 * t), 0.0, 0.0],
                  inputs=0, outputs=['i', 'n1', 'n2'], name='source'),
         ct.nlsys(None, lambda t, x, u, p: u, inputs=['i'],
                  outputs=['i_ref'], name='copy')],
        inputs=[], outputs=['theta', 'omega', *blocks.FILTER_SIGNALS])
    t = np.linspace(0, 1, 101)
    x0 = np.zeros(plant_and_filters.nstates)
    x0[1] = 1.0                                  # omega(0): eps2(0) = 1
    resp = ct.input_output_response(
        plant_and_filters, t, 0, x0, solve_ivp_method='LSODA',
        solve_ivp_kwargs=TIGHT)
    o = resp.outputs
    x = np.array([o['theta'], o['omega'] + a1 * o['theta']])
    filt = np.array([o[name] for name in blocks.FILTER_SIGNALS])
    eps = x - (filt[0:2] + a1 * filt[2:4] + a2 * filt[4:6] + b0 * filt[6:8])
    A0 = np.array([[-k1, 1.0], [-k2, 0.0]])
    expected = np.array([expm(A0 * tk) @ [0.0, 1.0] for tk in t]).T
    np.testing.assert_allclose(eps, expected, atol=1e-7)


def test_ideal_current_source_passes_the_command_through():
    source = blocks.ideal_current_source()
    assert source.input_labels == ['i_ref'] and source.output_labels == ['i']
    assert source.output(0, [], [1.7]) == pytest.approx([1.7])


def test_pid_output_is_the_filtered_pid_law():
    pid = blocks.pid_position_controller(10.0, 30.0, 1.5, 2e-3)
    integral, theta_filtered, yr, theta = 0.2, 0.49, 1.0, 0.5
    expected = (10.0 * (yr - theta) + 30.0 * integral
                - 1.5 * (theta - theta_filtered) / 2e-3)
    assert pid.output(0, [integral, theta_filtered], [yr, theta]) == \
        pytest.approx([expected])
    assert pid.dynamics(0, [integral, theta_filtered], [yr, theta]) == \
        pytest.approx([yr - theta, (theta - theta_filtered) / 2e-3])


def test_pi_with_ti_equal_to_l_over_r_makes_the_current_a_first_order_lag():
    """Ti = L/R cancels the armature pole: i/i_ref = kp a5/(s + kp a5).

    Exactly, with the speed held at zero (no back-emf); with the arm
    moving, nearly (docs/derivation.md, the current loop).
    """
    kp, a4, a5 = 25.0, 200.0, 40.0
    loop = ct.interconnect(
        [blocks.pi_current_controller(kp, 1 / a4), blocks.motor(36.0, a4, a5)],
        inputs=['i_ref', 'omega'], outputs=['i'])
    t = np.linspace(0, 0.01, 101)
    resp = response(loop, t, [1.5, 0.0])
    np.testing.assert_allclose(resp.outputs['i'],
                               1.5 * (1 - np.exp(-kp * a5 * t)), atol=1e-8)


KERNEL_BLOCKS = {
    'adaptive law': lambda: blocks.adaptive_law(
        5.0, 5.0, 20.0, 100.0, 1.0, 1.0, np.diag([1.0, 2.0, 3.0])),
    'adaptive law, scalar Gamma': lambda: blocks.adaptive_law(
        5.0, 5.0, 20.0, 100.0, 1.0, 2.0, 3.0),
    'adaptive law, frozen': lambda: blocks.adaptive_law(
        5.0, 5.0, 20.0, 100.0, 1.0, 2.0, 3.0, adapt=False),
    'PI current loop': lambda: blocks.pi_current_controller(25.0, 0.005),
    'PI current loop, limited': lambda: blocks.pi_current_controller(
        25.0, 0.005, u_max=0.5),
    'reference model': lambda: blocks.reference_model(16.0, 8.0),
    'arm': lambda: blocks.arm(1.2, 30.0, 40.0),
    'motor': lambda: blocks.motor(36.0, 200.0, 40.0),
    'filters': lambda: blocks.kfilters(20.0, 100.0),
    'monitor': lambda: blocks.lyapunov_monitor(
        1.2, 30.0, 40.0, 5.0, 5.0, 20.0, 100.0, 1.0, 1.0,
        np.diag([1.0, 2.0, 3.0])),
    'PID': lambda: blocks.pid_position_controller(10.0, 5.0, 1.0, 0.002),
    'ideal current': blocks.ideal_current_source,
}


@pytest.mark.parametrize('name', list(KERNEL_BLOCKS))
def test_kernel_broadcasts_over_columns_as_each_column_alone(name):
    """One kernel serves floats and arrays: columns equal separate calls.

    python-control calls the block's functions (thin wrappers of its
    kernel) with 1-D arrays; the fast path calls the kernel over a time or
    variant axis.  Each column must be what the block gives alone.
    """
    block = KERNEL_BLOCKS[name]()
    own = blocks.declaration(block)
    kernel, packed = own.kernel, own.pack(block.params)
    rng = np.random.default_rng(0)
    X = rng.normal(size=(block.nstates, 5))
    U = rng.normal(size=(block.ninputs, 5))
    if kernel.output_and_update is not None:
        outputs, derivative = kernel.output_and_update(0.1, *X, *U, *packed)
    else:
        derivative = kernel.update(0.1, *X, *U, *packed) \
            if kernel.update else ()
        outputs = X if kernel.output is None else kernel.output(
            0.1, *X, *(U if kernel.feedthrough else ()), *packed)
    outputs = np.broadcast_to(np.array(outputs), (block.noutputs, 5))
    for k in range(5):
        np.testing.assert_allclose(
            outputs[:, k], block.output(0.1, X[:, k], U[:, k]),
            rtol=1e-14, atol=1e-14)
        if block.nstates:
            np.testing.assert_allclose(
                np.array(derivative)[:, k],
                block.dynamics(0.1, X[:, k], U[:, k]), rtol=1e-14,
                atol=1e-14)


def test_entries_unpack_floats_and_pass_arrays_of_columns():
    from blocks.kernel import entries
    values = entries(np.array([1.5, 2.0]))
    assert values == [1.5, 2.0] and all(type(v) is float for v in values)
    columns = np.arange(6.0).reshape(2, 3)
    assert entries(columns) is columns


def test_frozen_law_keeps_its_estimates_and_drops_their_derivatives():
    """adapt=False: zero estimate derivatives, and the command of the law
    with those derivatives (and p_hat's term in beta2) set to zero."""
    rng = np.random.default_rng(2)
    x = np.array([0.2, 20.0, 30.0, 1 / 30.0])
    u = rng.normal(size=12)
    adaptive = blocks.adaptive_law(5.0, 5.0, 20.0, 100.0, 1.0, 2.0, 3.0)
    frozen = blocks.adaptive_law(5.0, 5.0, 20.0, 100.0, 1.0, 2.0, 3.0,
                                 adapt=False)
    np.testing.assert_array_equal(frozen.dynamics(0.0, x, u), np.zeros(4))
    # The same law switched off at simulation time, by its parameter.
    np.testing.assert_array_equal(
        adaptive.output(0.0, x, u, params={'adapt': 0}),
        frozen.output(0.0, x, u))
    assert adaptive.output(0.0, x, u)[0] != frozen.output(0.0, x, u)[0]
    with pytest.raises(ValueError, match="'adapt'"):
        blocks.adaptive_law(5.0, 5.0, 20.0, 100.0, 1.0, 2.0, 3.0,
                            adapt=0.5)


def test_a_kernel_parameter_that_is_not_a_number_is_named():
    def output(t, u, K):
        return (K * u,)

    kernel = blocks.Kernel(params=('K',), output=output)
    with pytest.raises(TypeError, match="kernel parameter 'K'"):
        kernel.pack(['fast'])
    with pytest.raises(TypeError, match="kernel parameter 'K'"):
        kernel.pack([[1.0, 2.0]])
