"""Quantities of the interlaced design shared by the law and the monitor.

Symbols follow the seed paper and ``shared/notes/derivation.md``: filter
states ``xi0 = [xi01, xi02]``, ``xi1``, ``xi2``, ``v0``; estimates
``thetahat = [a1_hat, a2_hat, b0_hat]`` and ``p_hat`` (of ``1/b0``).
"""

import numpy as np

__all__ = ['FILTER_SIGNALS', 'REFERENCE_SIGNALS', 'ESTIMATE_SIGNALS',
           'observer_p0', 'observer_p0_diagonal', 'observer_correction_gain',
           'error_coordinates']

#: Filter states of eq. (15), in the order the filter block outputs them.
FILTER_SIGNALS = ['xi01', 'xi02', 'xi11', 'xi12', 'xi21', 'xi22',
                  'v01', 'v02']

#: Outputs of the reference model of eq. (16).
REFERENCE_SIGNALS = ['yr', 'yr_dot', 'yr_ddot']

#: Parameter estimates of eq. (14), the adaptive law's states.
ESTIMATE_SIGNALS = ['a1_hat', 'a2_hat', 'b0_hat', 'p_hat']


def observer_p0(k1, k2):
    """Solution P0 of ``A0' P0 + P0 A0 = -2 I``, ``A0 = [[-k1, 1], [-k2, 0]]``.

    Closed form (solved by hand, checked against SciPy in the tests), so
    that the law can use it on every right-hand-side call at no cost.

    Parameters
    ----------
    k1, k2 : float
        Filter gains, > 0 (then A0 is Hurwitz and P0 positive definite).

    Returns
    -------
    ndarray of shape (2, 2)
    """
    p11, p22 = observer_p0_diagonal(k1, k2)
    return np.array([[p11, -1.0], [-1.0, p22]])


def observer_p0_diagonal(k1, k2):
    """Diagonal ``p11, p22`` of `observer_p0` (its off-diagonal is -1).

    Plain arithmetic, so that it broadcasts over arrays of gains.
    """
    return (1 + k2) / k1, (1 + k2 + k1**2) / (k1 * k2)


def observer_correction_gain(k1, k2):
    """``P0^{-1} e2`` of eq. (14)'s correction, in closed form.

    ``P0^{-1} = [[p22, 1], [1, p11]]/(p11*p22 - 1)``, so ``P0^{-1} e2 =
    [1, p11]/(p11*p22 - 1)``; returned as two entries that broadcast.
    """
    p11, p22 = observer_p0_diagonal(k1, k2)
    det = p11 * p22 - 1
    return 1 / det, p11 / det


def error_coordinates(theta, yr, yr_dot, xi02, xi12, xi22, v02,
                      a1_hat, a2_hat, p_hat, c1):
    """Tracking error z1, the function Psi and the second error z2.

    Returns
    -------
    z1, Psi, z2 : float
        ``z1 = y - yr``; ``Psi = c1*z1 + xi02 - yr' + a1_hat*(xi12 - y)
        + a2_hat*xi22`` (text after eq. (12)); ``z2 = v02 + p_hat*Psi``,
        i.e. ``v02 - alpha1`` with ``alpha1 = -p_hat*Psi``.
    """
    z1 = theta - yr
    Psi = c1 * z1 + xi02 - yr_dot + a1_hat * (xi12 - theta) + a2_hat * xi22
    return z1, Psi, v02 + p_hat * Psi
