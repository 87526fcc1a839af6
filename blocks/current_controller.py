"""PI controller that makes the armature current follow its command."""

import control as ct

from .checks import positive_params

__all__ = ['pi_current_controller']


def _pi_update(t, x, u, params):
    Ti = params['Ti']
    i_ref, i = u
    # Eq. (17): v03' = (uc - eta3)/Ti
    return [(i_ref - i) / Ti]


def _pi_output(t, x, u, params):
    kp = params['kp']
    i_ref, i = u
    # Eq. (17): u = kp*(uc - eta3) + v03
    return [kp * (i_ref - i) + x[0]]


def pi_current_controller(kp, Ti, *, name='current_pi'):
    """PI current controller of eq. (17), the inner loop of both designs.

    ``u = kp*(i_ref - i) + v03`` with ``v03' = (i_ref - i)/Ti``.  Choosing
    ``Ti = L/R`` cancels the armature pole, leaving a current loop of
    bandwidth about ``kp/L``: it must be much faster than the arm for the
    adaptive design's assumption (current = command) to hold.

    Parameters
    ----------
    kp : float
        Proportional gain [V/A], > 0.
    Ti : float
        Integral time constant [s], > 0.
    name : str, optional
        System name.

    Returns
    -------
    NonlinearIOSystem
        Inputs ``i_ref`` and ``i`` [A]; output ``u`` [V]; state ``v03``
        [V]; parameters ``kp``, ``Ti``.
    """
    params = positive_params(kp=kp, Ti=Ti)
    return ct.nlsys(
        _pi_update, _pi_output, inputs=['i_ref', 'i'], outputs=['u'],
        states=['v03'], params=params, name=name)
