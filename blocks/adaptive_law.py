"""The interlaced adaptive control law: estimates, correction and command."""

import control as ct
import numpy as np

from ._arrays import entries
from ._interlaced import (
    ESTIMATE_SIGNALS,
    FILTER_SIGNALS,
    REFERENCE_SIGNALS,
    error_coordinates,
    observer_correction_gain,
)
from .checks import (
    apply_gain,
    apply_rules,
    check_gain_matrix,
    check_positive,
    check_sign,
    with_rules,
)

__all__ = ['adaptive_law', 'LAW_RULES']

#: Rules of the law's gains (the monitor shares them).
LAW_RULES = {'c1': check_positive, 'c2': check_positive,
             'k1': check_positive, 'k2': check_positive,
             'd1': check_positive, 'gamma_p': check_positive,
             'Gamma': check_gain_matrix}


def _law_terms(x, u, params):
    """Everything the law computes from its state and inputs.

    Returns the estimate derivatives ``thetahat'`` (three entries),
    ``p_hat'``, the correction ``n`` (two entries) and the current command
    ``uc``, each a scalar or, where the signals are, an array.  The printed
    equations are used with the corrections of the derivation note.
    """
    c1, c2, k1, k2 = params['c1'], params['c2'], params['k1'], params['k2']
    d1, gamma_p, sign_b0 = params['d1'], params['gamma_p'], params['sign_b0']

    a1_hat, a2_hat, b0_hat, p_hat = entries(x)
    (y, yr, yr_dot, yr_ddot, xi01, xi02, xi11, xi12, xi21, xi22, v01,
     v02) = entries(u)

    z1, Psi, z2 = error_coordinates(y, yr, yr_dot, xi02, xi12, xi22, v02,
                                    a1_hat, a2_hat, p_hat, c1)
    g = p_hat * (c1 - a1_hat)                      # g = -d(alpha1)/dy
    # omega_bar after eq. (10) and the tuning function tau1 = [(xi12 -
    # y)*z1, xi22*z1, 0], entry by entry: plain arithmetic broadcasts over
    # arrays of signals and costs little on scalars.
    phi1 = xi12 - y
    omega_bar = (-g * phi1, -g * xi22, -g * v02 - z1)

    # Eq. (14): thetahat' = Gamma*(tau1 - omegabar*z2) (eq. (10) printed
    # without the dot), p_hat' = gamma_p*sign(b0)*z1*Psi, and the
    # correction n = d1*P0^{-1}*e2*(z1 + p_hat*(c1 - a1_hat)*z2).
    thetahat_dot = apply_gain(params['Gamma'], (
        phi1 * z1 - omega_bar[0] * z2, xi22 * z1 - omega_bar[1] * z2,
        -omega_bar[2] * z2))
    p_hat_dot = gamma_p * sign_b0 * z1 * Psi
    e1, e2 = observer_correction_gain(k1, k2)       # P0^{-1} e2
    damping = d1 * (z1 + g * z2)
    n = (e1 * damping, e2 * damping)

    # beta2, the known terms of z2' (text after eq. (13)).
    beta2 = (p_hat * (c1 * (xi02 - yr_dot) + k2 * (y - xi01)
                      - a1_hat * (xi02 + k2 * xi11)
                      - a2_hat * (k2 * xi21 + np.sin(y)) - yr_ddot)
             + gamma_p * sign_b0 * Psi**2 * z1 - k2 * v01)

    # Eq. (13), with the bracket multiplying the estimates' derivatives.
    uc = (-c2 * z2 - beta2 + omega_bar[0] * a1_hat + omega_bar[1] * a2_hat
          + omega_bar[2] * b0_hat
          - p_hat * (phi1 * thetahat_dot[0] + xi22 * thetahat_dot[1]
                     + n[1]))
    return thetahat_dot, p_hat_dot, n, uc


def _law_update(t, x, u, params):
    thetahat_dot, p_hat_dot, _, _ = _law_terms(x, u, params)
    return [*thetahat_dot, p_hat_dot]


def _law_output(t, x, u, params):
    _, _, n, uc = _law_terms(x, u, params)
    return [uc, n[0], n[1], *x]


def _law_output_and_update(t, x, u, params):
    """`_law_output` and `_law_update` from one evaluation of the terms.

    Attached to the block as ``output_and_update``, which the toolbox's
    fast path (`systems.fast`) calls in place of the two; python-control
    ignores it.
    """
    thetahat_dot, p_hat_dot, n, uc = _law_terms(x, u, params)
    return [uc, n[0], n[1], *x], [*thetahat_dot, p_hat_dot]


def adaptive_law(c1, c2, k1, k2, d1, gamma_p, Gamma, sign_b0=1, *,
                 name='adaptive_law'):
    """Adaptive law of eqs. (13)-(14): current command from angle and filters.

    Reads only the measured angle ``theta``, the reference model's
    outputs and the filter states; it never sees the plant's parameters
    (only ``sign_b0``) nor the arm's speed.  Its states are the estimates
    of ``theta = [a1, a2, b0]`` and of ``p = 1/b0``; their initial values
    are the initial estimates.

    Parameters
    ----------
    c1, c2 : float
        Error feedback gains of the two backstepping steps, > 0.
    k1, k2 : float
        Observer gains, > 0; must equal the filters' (shared by name).
    d1 : float
        Nonlinear damping weight of the observer error, > 0.
    gamma_p : float
        Adaptation gain of ``p_hat``, > 0.
    Gamma : float, array_like of shape (3,) or (3, 3)
        Adaptation gain of ``[a1_hat, a2_hat, b0_hat]``; scalar or vector
        forms mean a diagonal.  Symmetric positive definite.
    sign_b0 : {1, -1}, optional
        Sign of b0, the only plant fact the controller knows.
    name : str, optional
        System name.

    Returns
    -------
    NonlinearIOSystem
        Inputs ``theta, yr, yr_dot, yr_ddot, xi01, ..., v02``; outputs
        ``i_ref`` [A] (the paper's u_c), ``n1``, ``n2`` (the correction of
        the filters), ``a1_hat, a2_hat, b0_hat, p_hat``; states the four
        estimates; parameters ``c1, c2, k1, k2, d1, gamma_p, Gamma,
        sign_b0``.
    """
    rules = {**LAW_RULES, 'sign_b0': check_sign}
    params = apply_rules(rules, c1=c1, c2=c2, k1=k1, k2=k2, d1=d1,
                         gamma_p=gamma_p, Gamma=Gamma, sign_b0=sign_b0)
    block = with_rules(ct.nlsys(
        _law_update, _law_output,
        inputs=['theta', *REFERENCE_SIGNALS, *FILTER_SIGNALS],
        outputs=['i_ref', 'n1', 'n2', *ESTIMATE_SIGNALS],
        states=ESTIMATE_SIGNALS, params=params, name=name), rules)
    block.output_and_update = _law_output_and_update
    return block
