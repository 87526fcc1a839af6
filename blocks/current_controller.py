"""PI controller that makes the armature current follow its command."""

import numpy as np

from .checks import check_limit, check_positive
from .kernel import Kernel, saturate
from .protocol import Block

__all__ = ['pi_current_controller', 'PI_KERNEL']

_RULES = {'kp': check_positive, 'Ti': check_positive, 'u_max': check_limit}
#: Ten kilovolts of integrated voltage: no drive of this arm gets there.
_BOUNDS = {'v03': 1e4}


def _pi(t, v03, i_ref, i, kp, Ti, u_max):
    """The drive's voltage ``u`` and the integrator's ``v03'``."""
    error = i_ref - i
    # Eq. (17): u = kp*(uc - eta3) + v03, then the drive's voltage limit.
    voltage = kp * error + v03
    u = saturate(voltage, u_max)
    # Eq. (17) in standard form (choice C of docs/derivation.md),
    # v03' = kp*(uc - eta3)/Ti; the back-calculation term (zero while the
    # drive is not saturated) stops the integrator winding up.
    return (u,), ((kp * error + u - voltage) / Ti,)


#: The PI loop's equations: output and integrator from one call.
PI_KERNEL = Kernel(params=('kp', 'Ti', 'u_max'), output_and_update=_pi)

def pi_current_controller(kp, Ti, u_max=np.inf, *, name='current_pi'):
    """PI current controller of eq. (17), the inner loop of both designs.

    ``u = kp*(i_ref - i) + v03`` with ``v03' = kp*(i_ref - i)/Ti``, i.e.
    ``u = kp*(1 + 1/(Ti*s))*(i_ref - i)``.  The paper prints
    ``v03' = (uc - eta3)/Ti``, in which Ti is not a time (its units are
    A s/V); the standard form used here makes Ti the integration time
    constant the text names (the printed form is this one with Ti
    replaced by ``kp*Ti``): choice C of docs/derivation.md.  Choosing
    ``Ti = L/R`` then cancels the armature pole, exactly while the arm
    stands still and nearly while it moves (the back-emf moves the pole,
    for the nominal arm from -200 to -197.15 rad/s; docs/derivation.md
    gives the numbers): the current follows its command as a first-order
    lag of bandwidth ``kp/L`` (``kp*a5``), which must be much faster than
    the arm for the adaptive design's assumption (current = command) to
    hold.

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
    Block
        Inputs ``i_ref`` and ``i`` [A]; output ``u`` [V] (direct
        feedthrough: the proportional term); state ``v03`` [V];
        parameters ``kp``, ``Ti``, ``u_max``.
    """
    return Block(PI_KERNEL, inputs=['i_ref', 'i'], outputs=['u'],
                 states=['v03'], params={'kp': kp, 'Ti': Ti, 'u_max': u_max},
                 name=name, rules=_RULES, state_bounds=_BOUNDS, causes=(
                     "a current loop too slow or too aggressive for the "
                     "position controller (kp, Ti)",))
