"""Second-order reference model that turns a set-point into a trajectory."""

from .checks import check_positive
from .kernel import Kernel
from .protocol import Block

__all__ = ['reference_model', 'REFERENCE_KERNEL']

_RULES = {'lam1': check_positive, 'lam2': check_positive}


def _reference(t, x1d, x2d, v, lam1, lam2):
    """Outputs ``yr, yr', yr''`` and the derivatives of ``x1d, x2d``."""
    # Eq. (16): x1d' = x2d, x2d' = -lam2*x2d - lam1*x1d + lam1*v
    x2d_dot = -lam2 * x2d - lam1 * x1d + lam1 * v
    # Text after eq. (16): yr = x1d, yr' = x2d, yr'' = x2d'
    return (x1d, x2d, x2d_dot), (x2d, x2d_dot)


#: The reference model's equations (yr'' reads v: feedthrough).
REFERENCE_KERNEL = Kernel(params=('lam1', 'lam2'),
                          output_and_update=_reference)


def reference_model(lam1, lam2, *, name='reference'):
    """Reference model of eq. (16), ``yr'' + lam2*yr' + lam1*yr = lam1*v``.

    It gives the smooth trajectory ``yr`` and its first two derivatives
    that the adaptive law needs; ``yr_ddot`` depends on ``v`` directly.
    ``lam2 = 2*sqrt(lam1)`` is critically damped (no overshoot).

    Parameters
    ----------
    lam1 : float
        Squared natural frequency [1/s^2], > 0.
    lam2 : float
        Damping coefficient, 2*zeta*wn [1/s], > 0.
    name : str, optional
        System name.

    Returns
    -------
    Block
        Input ``v`` [rad] (desired angle); outputs ``yr`` [rad], ``yr_dot``
        [rad/s], ``yr_ddot`` [rad/s^2] (only ``yr_ddot`` reads ``v`` at the
        same instant); states ``x1d``, ``x2d``; parameters ``lam1``,
        ``lam2``.
    """
    return Block(REFERENCE_KERNEL, inputs=['v'],
                 outputs=['yr', 'yr_dot', 'yr_ddot'], states=['x1d', 'x2d'],
                 params={'lam1': lam1, 'lam2': lam2}, name=name,
                 rules=_RULES, feedthrough={'yr_ddot': ['v']})
