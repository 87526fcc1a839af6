"""The Lyapunov identity that proves the adaptive law right.

With the arm driven by the command itself (ideal current), the design
gives ``V2' = -c1 z1^2 - c2 z2^2 - |eps|^2/d1`` exactly
(``docs/derivation.md``; ``tests/test_derivation.py`` checks it
symbolically).
The monitor integrates the right-hand side as a state (``dissipated``),
so ``V2(t) + dissipated(t) - V2(0)`` must vanish to integration accuracy
for any gains, initial estimates and reference.  Run ``pytest -s`` to see
the residuals.
"""

import numpy as np
import pytest

import systems
from systems import NOMINAL_PLANT, simulate

RTOL = systems.DEFAULT_TOLERANCES['rtol']


def random_case(seed):
    """Gains, initial estimates and a two-step reference drawn at random."""
    rng = np.random.default_rng(seed)
    basis = rng.normal(size=(3, 3))
    gains = {
        'c1': rng.uniform(1, 10), 'c2': rng.uniform(1, 10),
        'k1': rng.uniform(5, 40), 'k2': rng.uniform(20, 200),
        'd1': rng.uniform(0.5, 5), 'gamma_p': rng.uniform(0.2, 5),
        'Gamma': basis @ basis.T + 0.2 * np.eye(3),    # symmetric, > 0
    }
    estimates = {
        'a1': NOMINAL_PLANT['a1'] * rng.uniform(0, 2),
        'a2': NOMINAL_PLANT['a2'] * rng.uniform(0.3, 1.7),
        'b0': NOMINAL_PLANT['b0'] * rng.uniform(0.3, 2),
        'p': rng.uniform(0.3, 3) / NOMINAL_PLANT['b0'],
    }
    levels = rng.uniform(-2, 2.5, size=2)
    return gains, estimates, levels


@pytest.fixture(scope='module')
def ideal_loop():
    return systems.adaptive_loop(ideal_current=True)


@pytest.mark.parametrize('seed', range(5))
def test_lyapunov_identity_holds_with_ideal_current(ideal_loop, seed):
    gains, estimates, levels = random_case(seed)
    timepts, v = systems.setpoint_steps(levels, hold=2.0, dt=0.005)
    resp = simulate(ideal_loop, timepts, v, params=gains, estimates=estimates)
    V, dissipated = resp.outputs['V'], resp.outputs['dissipated']
    V0 = V[0]
    residual = np.max(np.abs(V + dissipated - V0)) / V0
    print(f"seed {seed}: V2(0) = {V0:.4g}, largest relative residual "
          f"{residual:.2e}")
    # Integration accuracy: the solver's relative tolerance, with a
    # margin of 100 for the error accumulated over 800 samples.
    assert residual < 100 * RTOL
    # V2 never rises (up to the same accuracy) and really decreases.
    assert np.max(np.diff(V)) < 100 * RTOL * V0
    assert V[-1] < V0


def relative_residual(resp):
    """Largest |V2(t) + dissipated(t) - V2(0)| over V2(0)."""
    V, dissipated = resp.outputs['V'], resp.outputs['dissipated']
    return float(np.max(np.abs(V + dissipated - V[0])) / V[0])


def test_identity_is_only_approximate_through_the_real_current_loop(
        ideal_loop, half_estimates):
    """With the motor and PI loop in between, i != i_ref: V2 is perturbed.

    The slower the current loop, the further the arm's current lags the
    command the design assumed, and the larger the residual: the nominal
    current loop (kp = 25 V/A, 1000 rad/s) nearly meets the assumption, a
    slow one (kp = 2 V/A, 80 rad/s) visibly does not.
    """
    timepts = np.linspace(0, 3, 601)
    full_loop = systems.adaptive_loop()
    residuals = {
        'ideal': relative_residual(simulate(
            ideal_loop, timepts, 1.0, estimates=half_estimates)),
        'kp=25': relative_residual(simulate(
            full_loop, timepts, 1.0, estimates=half_estimates)),
        'kp=2': relative_residual(simulate(
            full_loop, timepts, 1.0, estimates=half_estimates,
            params={'kp': 2.0})),
    }
    print('relative residuals:', residuals)
    assert residuals['ideal'] < 100 * RTOL
    assert 100 * residuals['ideal'] < residuals['kp=25'] < 1e-4
    # The current lags the command by 1/(kp*a5): 12.5 times longer with
    # kp = 2; the residual grows at least in that proportion.
    assert 10 * residuals['kp=25'] < residuals['kp=2']


def test_without_adaptation_the_identity_fails(half_estimates):
    """Why `adaptive_loop(adapt=False)` leaves the monitor out by default.

    With frozen estimates V2' = -(c1 z1^2 + c2 z2^2 + |eps|^2/d1) loses
    the cancellation the update law buys: the terms in the parameter
    errors, theta_tilde' Gamma^-1 theta_hat' and |b0| p_tilde p_hat' /
    gamma_p, stay behind with theta_hat' = p_hat' = 0.  Measured: residual
    3.2e-5 of V2(0) against 3e-12 with adaptation.
    """
    timepts = np.linspace(0, 6, 1201)
    residuals = {adapt: relative_residual(simulate(
        systems.adaptive_loop(True, adapt=adapt, monitor=True), timepts,
        1.0, estimates=half_estimates)) for adapt in (True, False)}
    print('relative residuals by adapt:', residuals)
    assert residuals[True] < 100 * RTOL
    assert residuals[False] > 1e3 * residuals[True]
    assert residuals[False] > 1e-6
