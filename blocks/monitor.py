"""Teaching monitor: the observer error and the Lyapunov function V2."""

import control as ct
import numpy as np

from ._arrays import entries
from ._interlaced import (
    ESTIMATE_SIGNALS,
    FILTER_SIGNALS,
    error_coordinates,
    observer_p0_diagonal,
)
from .adaptive_law import LAW_RULES
from .checks import (
    apply_rules,
    check_b0,
    check_nonnegative,
    gain_matrix,
    with_rules,
)

__all__ = ['lyapunov_monitor']

_RULES = {'a1': check_nonnegative, 'a2': check_nonnegative, 'b0': check_b0,
          **LAW_RULES}

_MONITOR_INPUTS = ['theta', 'omega', 'yr', 'yr_dot', *FILTER_SIGNALS,
                   *ESTIMATE_SIGNALS]


def _errors(u, params):
    """Observer error eps (two rows), z1, z2 and V2's decrease rate."""
    a1, a2, b0 = params['a1'], params['a2'], params['b0']
    c1, c2, d1 = params['c1'], params['c2'], params['d1']
    (theta, omega, yr, yr_dot, xi01, xi02, xi11, xi12, xi21, xi22, v01, v02,
     a1_hat, a2_hat, _, p_hat) = entries(u)

    # Eq. (12): x1 = eta1, x2 = eta2 + a1*eta1; eq. (2): the observer error.
    eps = (theta - (xi01 + a1 * xi11 + a2 * xi21 + b0 * v01),
           omega + a1 * theta - (xi02 + a1 * xi12 + a2 * xi22 + b0 * v02))
    z1, _, z2 = error_coordinates(theta, yr, yr_dot, xi02, xi12, xi22, v02,
                                  a1_hat, a2_hat, p_hat, c1)
    # After eq. (10): V2' = -c1*z1^2 - c2*z2^2 - eps'eps/d1 (ideal current).
    rate = c1 * z1**2 + c2 * z2**2 + (eps[0]**2 + eps[1]**2) / d1
    return eps, z1, z2, rate


def _monitor_update(t, x, u, params):
    # Only the rate: V2 (a linear solve) is not needed to integrate.
    return [_errors(u, params)[3]]


def _monitor_output(t, x, u, params):
    a1, a2, b0 = params['a1'], params['a2'], params['b0']
    d1, gamma_p = params['d1'], params['gamma_p']
    Gamma = gain_matrix(params['Gamma'], check=False)
    eps, z1, z2, rate = _errors(u, params)
    a1_hat, a2_hat, b0_hat, p_hat = u[12:16]
    theta_tilde = np.array([a1 - a1_hat, a2 - a2_hat, b0 - b0_hat])
    p_tilde = 1 / b0 - p_hat
    p11, p22 = observer_p0_diagonal(params['k1'], params['k2'])
    # Eq. (5) plus z2^2/2: V2 = V1 + z2^2/2 (text before eq. (10)).
    V = (z1**2 / 2
         + np.sum(theta_tilde * np.linalg.solve(Gamma, theta_tilde),
                  axis=0) / 2
         + abs(b0) / (2 * gamma_p) * p_tilde**2
         + (p11 * eps[0]**2 - 2 * eps[0] * eps[1] + p22 * eps[1]**2)
         / (2 * d1)
         + z2**2 / 2)
    return [eps[0], eps[1], z1, z2, V, rate, x[0]]


def lyapunov_monitor(a1, a2, b0, c1, c2, k1, k2, d1, gamma_p, Gamma, *,
                     name='monitor'):
    """Observer error and Lyapunov function of the closed loop (teaching).

    Not part of the controller: it reads the true plant parameters and the
    arm's speed, which is how ``eps`` (eq. (2)) and ``V2`` (eq. (5) plus
    ``z2^2/2``) are defined.  Its one state integrates the guaranteed
    decrease rate, so that with an ideal current loop the identity
    ``V(t) + dissipated(t) = V(0)`` can be checked to solver accuracy.

    Parameters
    ----------
    a1, a2, b0 : float
        True plant parameters; share their names with the arm block so that
        a parameter override reaches both.
    c1, c2, k1, k2, d1, gamma_p, Gamma : float or array_like
        The adaptive law's gains (shared by name with the law).
    name : str, optional
        System name.

    Returns
    -------
    NonlinearIOSystem
        Inputs ``theta, omega, yr, yr_dot``, the filter states and the
        estimates; outputs ``eps1, eps2`` (observer error), ``z1, z2``
        (error coordinates), ``V`` (V2), ``dissipation_rate``
        (``c1*z1^2 + c2*z2^2 + |eps|^2/d1``) and ``dissipated`` (its
        integral, the state).
    """
    params = apply_rules(_RULES, a1=a1, a2=a2, b0=b0, c1=c1, c2=c2, k1=k1,
                         k2=k2, d1=d1, gamma_p=gamma_p, Gamma=Gamma)
    return with_rules(ct.nlsys(
        _monitor_update, _monitor_output, inputs=_MONITOR_INPUTS,
        outputs=['eps1', 'eps2', 'z1', 'z2', 'V', 'dissipation_rate',
                 'dissipated'],
        states=['dissipated'], params=params, name=name), _RULES)
