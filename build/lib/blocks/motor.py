"""Electrical part of the DC motor: the armature circuit."""

from .checks import check_finite, check_positive
from .kernel import Kernel
from .protocol import Block

__all__ = ['motor', 'MOTOR_KERNEL']

_RULES = {'a3': check_finite, 'a4': check_positive, 'a5': check_positive}
#: A kiloampere: a hundred times the stall current of a 48 V drive.
_BOUNDS = {'i': 1e3}


def _motor_update(t, i, u, omega, a3, a4, a5):
    # Text after eq. (16): eta3' = -a3*eta2 - a4*eta3 + a5*u
    return (-a3 * omega - a4 * i + a5 * u,)


#: The armature circuit's equation; its output is its state.
MOTOR_KERNEL = Kernel(params=('a3', 'a4', 'a5'), update=_motor_update)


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
    Block
        Inputs ``u`` [V] and ``omega`` [rad/s]; output and state ``i`` [A]
        (no feedthrough); parameters ``a3``, ``a4``, ``a5``.
    """
    return Block(MOTOR_KERNEL, inputs=['u', 'omega'], outputs=['i'],
                 states=['i'], params={'a3': a3, 'a4': a4, 'a5': a5},
                 name=name, rules=_RULES, state_bounds=_BOUNDS)
