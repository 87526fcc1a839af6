"""Linear PID position controller, the baseline to compare against."""

from .checks import check_nonnegative, check_positive
from .kernel import Kernel
from .protocol import Block

__all__ = ['pid_position_controller', 'PID_KERNEL']

_RULES = {'pid_kp': check_nonnegative, 'pid_ki': check_nonnegative,
          'pid_kd': check_nonnegative, 'pid_tf': check_positive}


def _pid(t, integral, theta_filtered, yr, theta, pid_kp, pid_ki, pid_kd,
         pid_tf):
    """The current command and the derivatives of the two states."""
    error = yr - theta
    # (theta - theta_filtered)/tf is theta filtered by s/(tf*s + 1).
    theta_rate = (theta - theta_filtered) / pid_tf
    i_ref = pid_kp * error + pid_ki * integral - pid_kd * theta_rate
    return (i_ref,), (error, theta_rate)


#: The PID's equations: command and states from one call.
PID_KERNEL = Kernel(params=('pid_kp', 'pid_ki', 'pid_kd', 'pid_tf'),
                    output_and_update=_pid)


def pid_position_controller(pid_kp, pid_ki, pid_kd, pid_tf, *, name='pid'):
    """PID on the angle error with a filtered derivative on the measurement.

    ``i_ref = kp*(yr - theta) + ki*int(yr - theta) - kd*s/(tf*s + 1)*theta``.
    The derivative acts on the measured angle only (no derivative kick
    from the reference) and is filtered so that the controller is proper.
    Like the adaptive law it reads only ``theta`` and outputs a current
    command; the gains carry a ``pid_`` prefix so they cannot collide with
    the PI current loop's ``kp`` in python-control's flat parameter space.

    Parameters
    ----------
    pid_kp : float
        Proportional gain [A/rad], >= 0.
    pid_ki : float
        Integral gain [A/(rad s)], >= 0.
    pid_kd : float
        Derivative gain [A s/rad], >= 0.
    pid_tf : float
        Time constant of the derivative filter [s], > 0.
    name : str, optional
        System name.

    Returns
    -------
    Block
        Inputs ``yr``, ``theta`` [rad]; output ``i_ref`` [A] (direct
        feedthrough); states ``integral`` [rad s] and ``theta_filtered``
        [rad]; parameters ``pid_kp, pid_ki, pid_kd, pid_tf``.
    """
    return Block(PID_KERNEL, inputs=['yr', 'theta'], outputs=['i_ref'],
                 states=['integral', 'theta_filtered'],
                 params={'pid_kp': pid_kp, 'pid_ki': pid_ki,
                         'pid_kd': pid_kd, 'pid_tf': pid_tf},
                 name=name, rules=_RULES, causes=(
                     "PID gains that destabilize the loop (pid_kp, pid_ki, "
                     "pid_kd, pid_tf)",))
