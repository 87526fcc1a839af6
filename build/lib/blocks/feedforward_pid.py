"""PID with feed-forward of the nominal model's current along the reference.

The PID baseline lags behind the reference trajectory: nothing in it knows
what current the arm needs to follow ``yr``.  The nominal model does:
along ``theta = yr`` the arm of eq. (11), ``theta'' = b0*i - a1*theta' -
a2*sin(theta)``, needs

    i_ff = (yr'' + a1n*yr' + a2n*sin(yr)) / b0n,

computed from the reference model's outputs (not from the measurement)
with the nominal ``a1n, a2n, b0n`` (names of their own: the arm's
``a1, a2, b0`` are the true plant's, and the loop builders refuse a clash).
Next to the plain PID it shows what feed-forward buys, and next to the
adaptive law (whose command contains the same terms, with estimates) what
adaptation adds.
"""

import numpy as np

from .checks import check_b0, check_nonnegative, check_positive
from .kernel import Kernel, jitable
from .pid import PID_KERNEL
from .protocol import Block

__all__ = ['feedforward_pid_controller', 'FEEDFORWARD_PID_KERNEL',
           'nominal_current']

#: The PID's rules (as `blocks.pid_position_controller`'s) and the model's.
_RULES = {'pid_kp': check_nonnegative, 'pid_ki': check_nonnegative,
          'pid_kd': check_nonnegative, 'pid_tf': check_positive,
          'a1n': check_nonnegative, 'a2n': check_nonnegative,
          'b0n': check_b0}

#: The PID's own equations (blocks/pid.py), called from the kernel below.
_pid = jitable(PID_KERNEL.output_and_update)


@jitable
def nominal_current(yr, yr_dot, yr_ddot, a1n, a2n, b0n):
    """The nominal model's current along the reference (eq. (11) solved)."""
    return (yr_ddot + a1n * yr_dot + a2n * np.sin(yr)) / b0n


def _feedforward_pid(t, integral, deviation_filtered, yr, yr_dot, yr_ddot,
                     theta, pid_kp, pid_ki, pid_kd, pid_tf, a1n, a2n, b0n):
    """The PID's command plus the feed-forward; the PID's derivatives.

    The PID of blocks/pid.py on the deviation ``theta - yr`` against a
    set-point of zero: the same proportional and integral terms, and its
    derivative (filtered) on the deviation instead of the angle.
    """
    (i_pid,), derivatives = _pid(t, integral, deviation_filtered, 0.0,
                                 theta - yr, pid_kp, pid_ki, pid_kd, pid_tf)
    i_ff = nominal_current(yr, yr_dot, yr_ddot, a1n, a2n, b0n)
    return (i_pid + i_ff,), derivatives


#: The controller's equations: command and PID states from one call.
FEEDFORWARD_PID_KERNEL = Kernel(
    params=('pid_kp', 'pid_ki', 'pid_kd', 'pid_tf', 'a1n', 'a2n', 'b0n'),
    output_and_update=_feedforward_pid)


def feedforward_pid_controller(pid_kp, pid_ki, pid_kd, pid_tf, a1n, a2n, b0n,
                               *, name='feedforward_pid'):
    """PID position controller plus the nominal model's feed-forward current.

    ``i_ref = kp*e + ki*int(e) + kd*s/(tf*s + 1)*e + (yr'' + a1n*yr' +
    a2n*sin(yr))/b0n`` with ``e = yr - theta``: the PID of
    `blocks.pid_position_controller` with the same gains, and the same
    feedback from the angle (``C(s)`` from ``-theta`` to ``i_ref``: the
    same loop gain and margins), but its derivative on the error.  Along
    ``theta = yr`` the PID then commands nothing and the feed-forward alone
    is the current the nominal model needs; with the derivative on the
    measurement, as in the baseline, the PID would command ``-kd*yr'``
    against every motion, a term ``b0*kd`` (24/s nominal) times the
    feed-forward's acceleration term, and the feed-forward would make the
    tracking worse, not better.  ``yr`` is smooth (the reference model's
    output), so the derivative of the error has no kick.

    Parameters
    ----------
    pid_kp, pid_ki, pid_kd, pid_tf : float
        The PID's gains and derivative filter time constant, as for
        `blocks.pid_position_controller`.
    a1n, a2n : float
        The nominal model's friction and gravity coefficients [1/s,
        1/s^2], >= 0.
    b0n : float
        The nominal model's acceleration per ampere [rad/(A s^2)],
        nonzero.
    name : str, optional
        System name.

    Returns
    -------
    Block
        Inputs ``yr, yr_dot, yr_ddot`` (the reference model's outputs) and
        ``theta``; output ``i_ref`` [A] (direct feedthrough); states
        ``integral`` [rad s] (of ``e``) and ``deviation_filtered`` [rad]
        (``theta - yr`` through the derivative filter); parameters
        ``pid_kp, pid_ki, pid_kd, pid_tf, a1n, a2n, b0n``.
    """
    return Block(
        FEEDFORWARD_PID_KERNEL, inputs=['yr', 'yr_dot', 'yr_ddot', 'theta'],
        outputs=['i_ref'], states=['integral', 'deviation_filtered'],
        params={'pid_kp': pid_kp, 'pid_ki': pid_ki, 'pid_kd': pid_kd,
                'pid_tf': pid_tf, 'a1n': a1n, 'a2n': a2n, 'b0n': b0n},
        name=name, rules=_RULES, causes=(
            "PID gains that destabilize the loop (pid_kp, pid_ki, pid_kd, "
            "pid_tf)", "a nominal model far from the plant (a1n, a2n, "
            "b0n): the feed-forward then pushes the wrong current"))
