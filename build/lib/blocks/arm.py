"""Mechanical part of the DC-motor-driven single-link arm."""

import numpy as np

from .checks import check_b0, check_nonnegative
from .kernel import Kernel
from .protocol import Block

__all__ = ['arm', 'ARM_KERNEL']

_RULES = {'a1': check_nonnegative, 'a2': check_nonnegative, 'b0': check_b0}
#: 16 turns and 10,000 rpm: a single-link arm past these has run away.
_BOUNDS = {'theta': 100.0, 'omega': 1e3}


def _arm_update(t, theta, omega, i, a1, a2, b0):
    # Eq. (11): eta1' = eta2, eta2' = b0*i - a1*eta2 - a2*sin(eta1)
    return omega, b0 * i - a1 * omega - a2 * np.sin(theta)


#: The arm's equations; its outputs are its states.
ARM_KERNEL = Kernel(params=('a1', 'a2', 'b0'), update=_arm_update)


def arm(a1, a2, b0, *, name='arm'):
    """Single-link arm driven by the motor's armature current, eq. (11).

    The link angle ``theta`` (the paper's ``eta1 = y``) and angular speed
    ``omega`` (``eta2``) obey ``theta'' = b0*i - a1*theta' - a2*sin(theta)``.
    ``omega`` is an output only so that the motor block can compute its
    back-emf; controllers must not read it.

    Parameters
    ----------
    a1 : float
        Viscous friction over inertia, B0/Jt [1/s], >= 0.
    a2 : float
        Gravity torque over inertia, M*g*l/Jt [1/s^2], >= 0.
    b0 : float
        Torque constant over inertia, Kt/Jt [rad/(s^2 A)], nonzero.
    name : str, optional
        System name.

    Returns
    -------
    Block
        Input ``i`` [A]; outputs and states ``theta`` [rad], ``omega``
        [rad/s] (no feedthrough); parameters ``a1``, ``a2``, ``b0``, which
        it shares with blocks that read the true plant (the teaching
        monitor).
    """
    return Block(ARM_KERNEL, inputs=['i'], outputs=['theta', 'omega'],
                 states=['theta', 'omega'],
                 params={'a1': a1, 'a2': a2, 'b0': b0}, name=name,
                 rules=_RULES, state_bounds=_BOUNDS,
                 shared=('a1', 'a2', 'b0'), causes=(
                     "plant parameters (a1, a2, b0) far from any arm the "
                     "controller was designed for",))
