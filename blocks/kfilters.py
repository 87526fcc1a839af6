"""The observer filters (K-filters) of the interlaced design."""

import numpy as np

from ._interlaced import FILTER_SIGNALS
from .checks import check_positive
from .kernel import Kernel
from .protocol import Block

__all__ = ['kfilters', 'KFILTERS_KERNEL']

_RULES = {'k1': check_positive, 'k2': check_positive}


def _kfilters_update(t, xi01, xi02, xi11, xi12, xi21, xi22, v01, v02,
                     theta, i_ref, n1, n2, k1, k2):
    # Eq. (15), A0 = [[-k1, 1], [-k2, 0]], with phi0 = 0,
    # phi1 = [-y, 0], phi2 = [0, -sin y], sigma = 1 (y = theta):
    return (
        -k1 * xi01 + xi02 + k1 * theta + n1,     # xi0' = A0 xi0 + k y + n
        -k2 * xi01 + k2 * theta + n2,
        -k1 * xi11 + xi12 - theta,               # xi1' = A0 xi1 + phi1(y)
        -k2 * xi11,
        -k1 * xi21 + xi22,                       # xi2' = A0 xi2 + phi2(y)
        -k2 * xi21 - np.sin(theta),
        -k1 * v01 + v02,                         # v0' = A0 v0 + e2 uc
        -k2 * v01 + i_ref,
    )


#: The filters' equations; their outputs are their states.
KFILTERS_KERNEL = Kernel(params=('k1', 'k2'), update=_kfilters_update)


def kfilters(k1, k2, *, name='kfilters'):
    """Observer filters of eq. (15), driven by the angle and the command.

    Their states build the state estimate of eq. (2),
    ``x = xi0 + a1*xi1 + a2*xi2 + b0*v0 + eps``, in which the unknown
    parameters enter linearly and the observer error ``eps`` obeys
    ``eps' = A0 eps - n`` (correction 1 of docs/derivation.md: the text
    after eq. (3) prints ``+ n``).  The correction ``n`` comes from the
    adaptive law (it interlaces observer and controller).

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
    Block
        Inputs ``theta`` [rad], ``i_ref`` [A] (the current command u_c),
        ``n1``, ``n2``; outputs and states ``xi01, xi02, xi11, xi12, xi21,
        xi22, v01, v02`` (no feedthrough); parameters ``k1``, ``k2``,
        shared with the adaptive law and the monitor.
    """
    return Block(KFILTERS_KERNEL, inputs=['theta', 'i_ref', 'n1', 'n2'],
                 outputs=FILTER_SIGNALS, states=FILTER_SIGNALS,
                 params={'k1': k1, 'k2': k2}, name=name, rules=_RULES,
                 shared=('k1', 'k2'))
