"""PI controller that makes the armature current follow its command."""

import control as ct
import numpy as np

from .checks import (
    apply_rules,
    check_limit,
    check_positive,
    with_bounds,
    with_rules,
)

__all__ = ['pi_current_controller']

_RULES = {'kp': check_positive, 'Ti': check_positive, 'u_max': check_limit}
#: Ten kilovolts of integrated voltage: no drive of this arm gets there.
_BOUNDS = {'v03': 1e4}


def _pi_terms(x, u, params):
    """Error, unsaturated and saturated voltage, and v03'."""
    kp, Ti, u_max = params['kp'], params['Ti'], params['u_max']
    i_ref, i = u
    error = i_ref - i
    # Eq. (17): u = kp*(uc - eta3) + v03, then the drive's voltage limit.
    voltage = kp * error + x[0]
    if isinstance(voltage, float) and isinstance(u_max, float):
        saturated = min(max(voltage, -u_max), u_max)    # scalar: cheapest
    else:
        saturated = np.minimum(np.maximum(voltage, -u_max), u_max)
    # Eq. (17) in standard form, v03' = kp*(uc - eta3)/Ti; the
    # back-calculation term (zero while the drive is not saturated) stops
    # the integrator winding up.
    return saturated, (kp * error + saturated - voltage) / Ti


def _pi_update(t, x, u, params):
    return [_pi_terms(x, u, params)[1]]


def _pi_output(t, x, u, params):
    return [_pi_terms(x, u, params)[0]]


def _pi_output_and_update(t, x, u, params):
    """`_pi_output` and `_pi_update` from one call (see the adaptive law)."""
    saturated, derivative = _pi_terms(x, u, params)
    return [saturated], [derivative]


def pi_current_controller(kp, Ti, u_max=np.inf, *, name='current_pi'):
    """PI current controller of eq. (17), the inner loop of both designs.

    ``u = kp*(i_ref - i) + v03`` with ``v03' = kp*(i_ref - i)/Ti``, i.e.
    ``u = kp*(1 + 1/(Ti*s))*(i_ref - i)``.  The paper prints
    ``v03' = (uc - eta3)/Ti``, in which Ti is not a time (its units are
    A s/V); the standard form used here makes Ti the integration time
    constant the text names (the printed form is this one with Ti
    replaced by ``kp*Ti``).  Choosing ``Ti = L/R`` then cancels the
    armature pole: the current follows its command as a first-order lag
    of bandwidth ``kp/L`` (``kp*a5``), which must be much faster than the
    arm for the adaptive design's assumption (current = command) to hold.

    With a finite ``u_max`` the drive saturates at ``+-u_max`` and the
    integrator is wound back by back-calculation,
    ``v03' = (kp*e + sat(u) - u)/Ti``: while saturated the integrator
    state settles at the limit, so the loop leaves saturation as soon as
    the error changes sign.

    Parameters
    ----------
    kp : float
        Proportional gain [V/A], > 0.
    Ti : float
        Integral time constant [s], > 0.
    u_max : float, optional
        Voltage limit of the drive [V], > 0; infinite (the default) for an
        unlimited drive.
    name : str, optional
        System name.

    Returns
    -------
    NonlinearIOSystem
        Inputs ``i_ref`` and ``i`` [A]; output ``u`` [V]; state ``v03``
        [V]; parameters ``kp``, ``Ti``, ``u_max``.
    """
    params = apply_rules(_RULES, kp=kp, Ti=Ti, u_max=u_max)
    block = ct.nlsys(
        _pi_update, _pi_output, inputs=['i_ref', 'i'], outputs=['u'],
        states=['v03'], params=params, name=name)
    block.output_and_update = _pi_output_and_update
    return with_bounds(with_rules(block, _RULES), _BOUNDS)
