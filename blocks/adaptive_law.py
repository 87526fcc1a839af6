"""The interlaced adaptive control law: estimates, correction and command."""

import numpy as np

from ._interlaced import (
    ESTIMATE_SIGNALS,
    FILTER_SIGNALS,
    REFERENCE_SIGNALS,
    error_coordinates,
    gain_product,
    observer_correction_gain,
)
from .checks import (
    check_flag,
    check_gain_matrix,
    check_positive,
    check_sign,
)
from .kernel import GAIN_3X3, Kernel
from .protocol import Block

__all__ = ['adaptive_law', 'LAW_RULES', 'LAW_KERNEL']

#: Rules of the law's gains (the monitor shares them).
LAW_RULES = {'c1': check_positive, 'c2': check_positive,
             'k1': check_positive, 'k2': check_positive,
             'd1': check_positive, 'gamma_p': check_positive,
             'Gamma': check_gain_matrix}

_INPUTS = ['theta', *REFERENCE_SIGNALS, *FILTER_SIGNALS]

#: Gains that the law shares with the filters (k1, k2) and the monitor.
_SHARED = ('c1', 'c2', 'k1', 'k2', 'd1', 'gamma_p', 'Gamma')


def _law(t, a1_hat, a2_hat, b0_hat, p_hat, theta, yr, yr_dot, yr_ddot,
         xi01, xi02, xi11, xi12, xi21, xi22, v01, v02,
         c1, c2, k1, k2, d1, gamma_p, G11, G12, G13, G21, G22, G23, G31,
         G32, G33, sign_b0, adapt):
    """Outputs ``i_ref, n1, n2`` and the estimates; their derivatives.

    The printed equations with corrections 1-4 of docs/derivation.md
    (its section "The law in full" lists these lines); ``y = theta``.
    With ``adapt = 0`` every derivative of the estimates is zero, here and
    where it enters the command: the certainty-equivalence backstepping
    controller on frozen estimates.
    """
    z1, Psi, z2 = error_coordinates(theta, yr, yr_dot, xi02, xi12, xi22,
                                    v02, a1_hat, a2_hat, p_hat, c1)
    g = p_hat * (c1 - a1_hat)                       # g = -d(alpha1)/dy
    # omega_bar after eq. (10); rho = [xi12 - y, xi22, 0], so that the
    # tuning function after eq. (6) is tau1 = Gamma*rho*z1.
    phi1 = xi12 - theta
    omega_bar1, omega_bar2, omega_bar3 = -g * phi1, -g * xi22, -g * v02 - z1

    # Eq. (14): thetahat' = tau1 - Gamma*omegabar*z2 = Gamma*(rho*z1 -
    # omegabar*z2) (correction 2: eq. (10) and the text after it print
    # thetahat without the dot), p_hat' = gamma_p*sign(b0)*z1*Psi.
    a1_hat_dot, a2_hat_dot, b0_hat_dot = gain_product(
        G11, G12, G13, G21, G22, G23, G31, G32, G33,
        adapt * (phi1 * z1 - omega_bar1 * z2),
        adapt * (xi22 * z1 - omega_bar2 * z2), -adapt * omega_bar3 * z2)
    p_hat_dot = adapt * gamma_p * sign_b0 * z1 * Psi
    # Eq. (14): the correction n = d1*P0^{-1}*e2*(z1 + g*z2), a 2-vector
    # (clarification B).
    e1, e2 = observer_correction_gain(k1, k2)       # P0^{-1} e2
    damping = d1 * (z1 + g * z2)
    n1, n2 = e1 * damping, e2 * damping

    # beta2, the known terms of z2' (text after eq. (13)); its term
    # gamma_p*sign(b0)*Psi^2*z1 is Psi*p_hat'.
    beta2 = (p_hat * (c1 * (xi02 - yr_dot) + k2 * (theta - xi01)
                      - a1_hat * (xi02 + k2 * xi11)
                      - a2_hat * (k2 * xi21 + np.sin(theta)) - yr_ddot)
             + Psi * p_hat_dot - k2 * v01)

    # Eq. (13): + omegabar'thetahat as (13) prints it (correction 4: the
    # general law after eq. (10) has -), and the bracket multiplying the
    # estimates' derivatives (correction 3: (13) prints the estimates).
    i_ref = (-c2 * z2 - beta2 + omega_bar1 * a1_hat + omega_bar2 * a2_hat
             + omega_bar3 * b0_hat
             - p_hat * (phi1 * a1_hat_dot + xi22 * a2_hat_dot + n2))
    return ((i_ref, n1, n2, a1_hat, a2_hat, b0_hat, p_hat),
            (a1_hat_dot, a2_hat_dot, b0_hat_dot, p_hat_dot))


#: The law's equations: command, correction and estimates in one call.
LAW_KERNEL = Kernel(
    params=('c1', 'c2', 'k1', 'k2', 'd1', 'gamma_p', 'Gamma', 'sign_b0',
            'adapt'),
    output_and_update=_law, expansions={'Gamma': GAIN_3X3})


def adaptive_law(c1, c2, k1, k2, d1, gamma_p, Gamma, sign_b0=1, *,
                 adapt=True, name='adaptive_law'):
    """Adaptive law of eqs. (13)-(14): current command from angle and filters.

    Reads only the measured angle ``theta``, the reference model's
    outputs and the filter states; it never sees the plant's parameters
    (only ``sign_b0``) nor the arm's speed.  Its states are the estimates
    of the parameter vector ``[a1, a2, b0]`` (the paper's theta; the input
    ``theta`` is the angle y) and of ``p = 1/b0``; their initial values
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
        forms mean a diagonal.  Symmetric positive definite (the Lyapunov
        identity needs the symmetry: clarification A of
        docs/derivation.md).
    sign_b0 : {1, -1}, optional
        Sign of b0, the only plant fact the controller knows.
    adapt : bool, optional
        True (the paper's law) adapts the estimates; False freezes them at
        their initial values, and drops their derivatives from the
        command: the certainty-equivalence backstepping controller, to
        see what adaptation buys.  A parameter ``adapt`` (1 or 0), so it
        can be switched at simulation time too.
    name : str, optional
        System name.

    Returns
    -------
    Block
        Inputs ``theta, yr, yr_dot, yr_ddot, xi01, ..., v02``; outputs
        ``i_ref`` [A] (the paper's u_c), ``n1``, ``n2`` (the correction of
        the filters), ``a1_hat, a2_hat, b0_hat, p_hat``; states the four
        estimates; parameters ``c1, c2, k1, k2, d1, gamma_p, Gamma``
        (shared with the filters and the monitor), ``sign_b0`` and
        ``adapt``.
    """
    return Block(
        LAW_KERNEL, inputs=_INPUTS,
        outputs=['i_ref', 'n1', 'n2', *ESTIMATE_SIGNALS],
        states=ESTIMATE_SIGNALS,
        params={'c1': c1, 'c2': c2, 'k1': k1, 'k2': k2, 'd1': d1,
                'gamma_p': gamma_p, 'Gamma': Gamma, 'sign_b0': sign_b0,
                'adapt': adapt},
        name=name, rules={**LAW_RULES, 'sign_b0': check_sign,
                          'adapt': check_flag},
        # The estimates are outputs as they are: only the command and the
        # correction read the inputs.
        feedthrough={out: _INPUTS for out in ('i_ref', 'n1', 'n2')},
        shared=_SHARED, causes=(
            "the wrong sign_b0", "adaptive-law gains far outside sane "
            "ranges (c1, c2, k1, k2, d1, gamma_p, Gamma)",
            "initial estimates far from the plant (a b0 estimate near "
            "zero or of the wrong sign)"))
