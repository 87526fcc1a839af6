"""Quantities of the interlaced design shared by the law and the monitor.

Symbols follow the seed paper and ``docs/derivation.md``: filter
states ``xi0 = [xi01, xi02]``, ``xi1``, ``xi2``, ``v0``; estimates
``thetahat = [a1_hat, a2_hat, b0_hat]`` and ``p_hat`` (of ``1/b0``).
"""

import numpy as np

from .kernel import jitable

__all__ = ['FILTER_SIGNALS', 'REFERENCE_SIGNALS', 'ESTIMATE_SIGNALS',
           'observer_p0', 'observer_p0_diagonal', 'observer_correction_gain',
           'error_coordinates', 'gain_product', 'inverse_quadratic']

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


@jitable
def observer_p0_diagonal(k1, k2):
    """Diagonal ``p11, p22`` of `observer_p0` (its off-diagonal is -1).

    Plain arithmetic, so that it broadcasts over arrays of gains.
    """
    return (1 + k2) / k1, (1 + k2 + k1**2) / (k1 * k2)


@jitable
def observer_correction_gain(k1, k2):
    """``P0^{-1} e2`` of eq. (14)'s correction, in closed form.

    ``P0^{-1} = [[p22, 1], [1, p11]]/(p11*p22 - 1)``, so ``P0^{-1} e2 =
    [1, p11]/(p11*p22 - 1)``; returned as two entries that broadcast.
    Both are nonzero: the correction moves both entries of ``xi0``
    (clarification B of docs/derivation.md).
    """
    p11, p22 = observer_p0_diagonal(k1, k2)
    det = p11 * p22 - 1
    return 1 / det, p11 / det


@jitable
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


@jitable
def gain_product(G11, G12, G13, G21, G22, G23, G31, G32, G33, e1, e2, e3):
    """``Gamma @ [e1, e2, e3]`` from the nine entries of Gamma, row by row."""
    return (G11 * e1 + G12 * e2 + G13 * e3,
            G21 * e1 + G22 * e2 + G23 * e3,
            G31 * e1 + G32 * e2 + G33 * e3)


@jitable
def inverse_quadratic(G11, G12, G13, G21, G22, G23, G31, G32, G33,
                      e1, e2, e3):
    """``e' Gamma^{-1} e`` for ``e = [e1, e2, e3]``, by cofactors.

    ``Gamma^{-1} = adj(Gamma)/det(Gamma)``; Gamma is positive definite
    (its rule), so ``det > 0``.
    """
    c11, c12, c13 = G22 * G33 - G23 * G32, G13 * G32 - G12 * G33, \
        G12 * G23 - G13 * G22
    c21, c22, c23 = G23 * G31 - G21 * G33, G11 * G33 - G13 * G31, \
        G13 * G21 - G11 * G23
    c31, c32, c33 = G21 * G32 - G22 * G31, G12 * G31 - G11 * G32, \
        G11 * G22 - G12 * G21
    det = G11 * c11 + G12 * c21 + G13 * c31
    return (e1 * (c11 * e1 + c12 * e2 + c13 * e3)
            + e2 * (c21 * e1 + c22 * e2 + c23 * e3)
            + e3 * (c31 * e1 + c32 * e2 + c33 * e3)) / det
