"""Second-order reference model that turns a set-point into a trajectory."""

import control as ct

from .checks import apply_rules, check_positive, with_rules

__all__ = ['reference_model']

_RULES = {'lam1': check_positive, 'lam2': check_positive}


def _reference_terms(x, u, params):
    lam1, lam2 = params['lam1'], params['lam2']
    x1d, x2d = x
    # Eq. (16): x1d' = x2d, x2d' = -lam2*x2d - lam1*x1d + lam1*v
    return x1d, x2d, -lam2 * x2d - lam1 * x1d + lam1 * u[0]


def _reference_update(t, x, u, params):
    return list(_reference_terms(x, u, params)[1:])


def _reference_output(t, x, u, params):
    # Text after eq. (16): yr = x1d, yr' = x2d, yr'' = x2d'
    return list(_reference_terms(x, u, params))


def _reference_output_and_update(t, x, u, params):
    """`_reference_output` and `_reference_update` from one call."""
    terms = _reference_terms(x, u, params)
    return list(terms), list(terms[1:])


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
    NonlinearIOSystem
        Input ``v`` [rad] (desired angle); outputs ``yr`` [rad], ``yr_dot``
        [rad/s], ``yr_ddot`` [rad/s^2]; states ``x1d``, ``x2d``;
        parameters ``lam1``, ``lam2``.
    """
    params = apply_rules(_RULES, lam1=lam1, lam2=lam2)
    block = ct.nlsys(
        _reference_update, _reference_output, inputs=['v'],
        outputs=['yr', 'yr_dot', 'yr_ddot'], states=['x1d', 'x2d'],
        params=params, name=name)
    block.output_and_update = _reference_output_and_update
    return with_rules(block, _RULES)
