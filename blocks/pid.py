"""Linear PID position controller, the baseline to compare against."""

import control as ct

from .checks import apply_rules, check_nonnegative, check_positive, with_rules

__all__ = ['pid_position_controller']

_RULES = {'pid_kp': check_nonnegative, 'pid_ki': check_nonnegative,
          'pid_kd': check_nonnegative, 'pid_tf': check_positive}


def _pid_update(t, x, u, params):
    pid_tf = params['pid_tf']
    integral, theta_filtered = x
    yr, theta = u
    return [yr - theta, (theta - theta_filtered) / pid_tf]


def _pid_output(t, x, u, params):
    pid_kp, pid_ki = params['pid_kp'], params['pid_ki']
    pid_kd, pid_tf = params['pid_kd'], params['pid_tf']
    integral, theta_filtered = x
    yr, theta = u
    # (theta - theta_filtered)/tf is theta filtered by s/(tf*s + 1).
    theta_rate = (theta - theta_filtered) / pid_tf
    return [pid_kp * (yr - theta) + pid_ki * integral - pid_kd * theta_rate]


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
    NonlinearIOSystem
        Inputs ``yr``, ``theta`` [rad]; output ``i_ref`` [A]; states
        ``integral`` [rad s] and ``theta_filtered`` [rad]; parameters
        ``pid_kp, pid_ki, pid_kd, pid_tf``.
    """
    params = apply_rules(_RULES, pid_kp=pid_kp, pid_ki=pid_ki,
                         pid_kd=pid_kd, pid_tf=pid_tf)
    return with_rules(ct.nlsys(
        _pid_update, _pid_output, inputs=['yr', 'theta'], outputs=['i_ref'],
        states=['integral', 'theta_filtered'], params=params, name=name),
        _RULES)
