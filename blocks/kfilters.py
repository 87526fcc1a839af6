"""The observer filters (K-filters) of the interlaced design."""

import control as ct
import numpy as np

from ._arrays import entries
from ._interlaced import FILTER_SIGNALS
from .checks import apply_rules, check_positive, with_rules

__all__ = ['kfilters']

_RULES = {'k1': check_positive, 'k2': check_positive}


def _kfilters_update(t, x, u, params):
    k1, k2 = params['k1'], params['k2']
    xi01, xi02, xi11, xi12, xi21, xi22, v01, v02 = entries(x)
    y, i_ref, n1, n2 = entries(u)
    # Eq. (15), A0 = [[-k1, 1], [-k2, 0]], with phi0 = 0,
    # phi1 = [-y, 0], phi2 = [0, -sin y], sigma = 1:
    return [
        -k1 * xi01 + xi02 + k1 * y + n1,     # xi0' = A0 xi0 + k y + n
        -k2 * xi01 + k2 * y + n2,
        -k1 * xi11 + xi12 - y,               # xi1' = A0 xi1 + phi1(y)
        -k2 * xi11,
        -k1 * xi21 + xi22,                   # xi2' = A0 xi2 + phi2(y)
        -k2 * xi21 - np.sin(y),
        -k1 * v01 + v02,                     # v0' = A0 v0 + e2 uc
        -k2 * v01 + i_ref,
    ]


def kfilters(k1, k2, *, name='kfilters'):
    """Observer filters of eq. (15), driven by the angle and the command.

    Their states build the state estimate of eq. (2),
    ``x = xi0 + a1*xi1 + a2*xi2 + b0*v0 + eps``, in which the unknown
    parameters enter linearly and the observer error ``eps`` obeys
    ``eps' = A0 eps - n``.  The correction ``n`` comes from the adaptive
    law (it interlaces observer and controller).

    Parameters
    ----------
    k1, k2 : float
        Observer gains, > 0, so that ``A0 = [[-k1, 1], [-k2, 0]]`` is
        Hurwitz.  Shared by name with the adaptive law, which must use
        the same values.
    name : str, optional
        System name.

    Returns
    -------
    NonlinearIOSystem
        Inputs ``theta`` [rad], ``i_ref`` [A] (the current command u_c),
        ``n1``, ``n2``; outputs and states ``xi01, xi02, xi11, xi12, xi21,
        xi22, v01, v02``; parameters ``k1``, ``k2``.
    """
    params = apply_rules(_RULES, k1=k1, k2=k2)
    return with_rules(ct.nlsys(
        _kfilters_update, None, inputs=['theta', 'i_ref', 'n1', 'n2'],
        outputs=FILTER_SIGNALS, states=FILTER_SIGNALS, params=params,
        name=name), _RULES)
