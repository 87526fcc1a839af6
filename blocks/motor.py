"""Electrical part of the DC motor: the armature circuit."""

import control as ct

from .checks import (
    apply_rules,
    check_finite,
    check_positive,
    with_bounds,
    with_rules,
)

__all__ = ['motor']

_RULES = {'a3': check_finite, 'a4': check_positive, 'a5': check_positive}
#: A kiloampere: a hundred times the stall current of a 48 V drive.
_BOUNDS = {'i': 1e3}


def _motor_update(t, x, u, params):
    a3, a4, a5 = params['a3'], params['a4'], params['a5']
    i = x[0]
    voltage, omega = u
    # Text after eq. (16): eta3' = -a3*eta2 - a4*eta3 + a5*u
    return [-a3 * omega - a4 * i + a5 * voltage]


def motor(a3, a4, a5, *, name='motor'):
    """Armature circuit of the DC motor, ``i' = -a3*omega - a4*i + a5*u``.

    This is the paper's electrical part (given in the text after eq. (16)),
    with ``i = eta3`` the armature current and ``u`` the input voltage.
    In physical terms ``L*i' = -Kb*omega - R*i + u``.

    Parameters
    ----------
    a3 : float
        Back-emf constant over inductance, Kb/L [A/(s rad/s)], finite.
    a4 : float
        Resistance over inductance, R/L [1/s], > 0.
    a5 : float
        Inverse inductance, 1/L [A/(V s)], > 0.
    name : str, optional
        System name.

    Returns
    -------
    NonlinearIOSystem
        Inputs ``u`` [V] and ``omega`` [rad/s]; output and state ``i`` [A];
        parameters ``a3``, ``a4``, ``a5``.
    """
    params = apply_rules(_RULES, a3=a3, a4=a4, a5=a5)
    block = ct.nlsys(
        _motor_update, None, inputs=['u', 'omega'], outputs=['i'],
        states=['i'], params=params, name=name)
    return with_bounds(with_rules(block, _RULES), _BOUNDS)
