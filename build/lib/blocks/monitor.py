"""Teaching monitor: the observer error and the Lyapunov function V2."""

from ._interlaced import (
    ESTIMATE_SIGNALS,
    FILTER_SIGNALS,
    error_coordinates,
    inverse_quadratic,
    observer_p0_diagonal,
)
from .adaptive_law import LAW_RULES
from .checks import check_b0, check_nonnegative
from .kernel import GAIN_3X3, Kernel
from .protocol import Block

__all__ = ['lyapunov_monitor', 'MONITOR_KERNEL']

_RULES = {'a1': check_nonnegative, 'a2': check_nonnegative, 'b0': check_b0,
          **LAW_RULES}

_MONITOR_INPUTS = ['theta', 'omega', 'yr', 'yr_dot', *FILTER_SIGNALS,
                   *ESTIMATE_SIGNALS]


def _monitor(t, dissipated, theta, omega, yr, yr_dot, xi01, xi02, xi11,
             xi12, xi21, xi22, v01, v02, a1_hat, a2_hat, b0_hat, p_hat,
             a1, a2, b0, c1, c2, k1, k2, d1, gamma_p, G11, G12, G13, G21,
             G22, G23, G31, G32, G33):
    """Observer error, error coordinates, V2 and its decrease rate."""
    # Eq. (12): x1 = eta1, x2 = eta2 + a1*eta1; eq. (2): the observer error.
    eps1 = theta - (xi01 + a1 * xi11 + a2 * xi21 + b0 * v01)
    eps2 = omega + a1 * theta - (xi02 + a1 * xi12 + a2 * xi22 + b0 * v02)
    z1, _, z2 = error_coordinates(theta, yr, yr_dot, xi02, xi12, xi22, v02,
                                  a1_hat, a2_hat, p_hat, c1)
    # After eq. (10): V2' = -c1*z1^2 - c2*z2^2 - eps'eps/d1 (ideal current).
    rate = c1 * z1**2 + c2 * z2**2 + (eps1**2 + eps2**2) / d1
    p11, p22 = observer_p0_diagonal(k1, k2)
    p_tilde = 1 / b0 - p_hat
    # Eq. (5) plus z2^2/2: V2 = V1 + z2^2/2 (text before eq. (10)).
    V = (z1**2 / 2
         + inverse_quadratic(G11, G12, G13, G21, G22, G23, G31, G32, G33,
                             a1 - a1_hat, a2 - a2_hat, b0 - b0_hat) / 2
         + abs(b0) / (2 * gamma_p) * p_tilde**2
         + (p11 * eps1**2 - 2 * eps1 * eps2 + p22 * eps2**2) / (2 * d1)
         + z2**2 / 2)
    return (eps1, eps2, z1, z2, V, rate, dissipated), (rate,)


#: The monitor's equations: its state integrates V2's decrease rate.
MONITOR_KERNEL = Kernel(
    params=('a1', 'a2', 'b0', 'c1', 'c2', 'k1', 'k2', 'd1', 'gamma_p',
            'Gamma'),
    output_and_update=_monitor, expansions={'Gamma': GAIN_3X3})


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
    Block
        Inputs ``theta, omega, yr, yr_dot``, the filter states and the
        estimates; outputs ``eps1, eps2`` (observer error), ``z1, z2``
        (error coordinates), ``V`` (V2), ``dissipation_rate``
        (``c1*z1^2 + c2*z2^2 + |eps|^2/d1``) and ``dissipated`` (its
        integral, the state); parameters shared with the arm (``a1, a2,
        b0``) and with the law (its gains).
    """
    params = {'a1': a1, 'a2': a2, 'b0': b0, 'c1': c1, 'c2': c2, 'k1': k1,
              'k2': k2, 'd1': d1, 'gamma_p': gamma_p, 'Gamma': Gamma}
    outputs = ['eps1', 'eps2', 'z1', 'z2', 'V', 'dissipation_rate',
               'dissipated']
    return Block(
        MONITOR_KERNEL, inputs=_MONITOR_INPUTS, outputs=outputs,
        states=['dissipated'], params=params, name=name, rules=_RULES,
        feedthrough={out: _MONITOR_INPUTS for out in outputs[:-1]},
        shared=tuple(params))
