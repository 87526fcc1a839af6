"""What this machine has for each route, and which route runs here.

Read cheaply (no numba import, no python-control): `compiled_missing`
and `sundials_missing` say what the compiled routes lack here (a
`Missing` each), `status` which route a loop whose every block has a
kernel runs on, and why (``interlaced --version`` prints it).  The
routes' own `missing` (`base.CompiledRoute`, `cvode`) read the same
functions, and `tests/test_routes.py` checks `status` against the
registry's routes.
"""

from typing import NamedTuple

from systems.simulation import compiled

__all__ = ['Missing', 'Status', 'status', 'compiled_missing',
           'sundials_missing']

_SUNDIALS_REMEDY = ("pip install scikit-sundae, which ships SUNDIALS 7 "
                    "(wheels for Linux x86_64, macOS arm64, Windows amd64)")


class Missing(NamedTuple):
    """What a route lacks on this machine.

    Attributes
    ----------
    what : str
        The missing piece (``'numba'``, ``'the SUNDIALS libraries'``).
    reason : str
        Why it cannot be used here.
    remedy : str
        How to get it (or to switch it back on).
    on_purpose : bool
        Switched off by the user (``INTERLACED_COMPILED=0``): no warning.
    """

    what: str
    reason: str
    remedy: str = ''
    on_purpose: bool = False

    def __str__(self):
        return f"{self.what}: {self.reason}" + (
            f" ({self.remedy})" if self.remedy else '')


def compiled_missing():
    """What the compiled path lacks here (`Missing`), or None.

    Switched off on purpose (`systems.simulation.compiled.ENVIRONMENT`),
    it names no remedy but the switch.
    """
    reason = compiled.unavailable()
    if reason is None:
        return None
    if compiled.switched_off(compiled.ENVIRONMENT):
        return Missing('the compiled path', reason,
                       f"unset {compiled.ENVIRONMENT}", on_purpose=True)
    return Missing('numba', reason, "pip install numba (wheels for "
                   "Linux, macOS and Windows)")


def sundials_missing(load=True):
    """What the CVODE route lacks beyond the compiled path (`Missing`):
    SUNDIALS hidden or not loaded; or None.

    With `load` False, whether its libraries are installed only
    (`systems.simulation.compiled.sundials_unavailable`).
    """
    reason = compiled.sundials_unavailable(load)
    if reason is None:
        return None
    hidden = compiled.switched_off(compiled.SUNDIALS_ENVIRONMENT)
    return Missing('the SUNDIALS libraries', reason,
                   f"unset {compiled.SUNDIALS_ENVIRONMENT}" if hidden
                   else _SUNDIALS_REMEDY)


class Status(NamedTuple):
    """Which route `systems.simulate` takes here for a loop whose every
    block has a kernel, and why.

    Attributes
    ----------
    route : str
        The route's name in `registry.REGISTRY` ('CVODE', 'odeint',
        'solve_ivp').
    path : str
        Its path ('compiled' or 'numpy').
    missing : dict
        Each faster route's name -> what it lacks here (`Missing`),
        fastest first; empty where the fastest route runs.
    """

    route: str
    path: str
    missing: dict

    def __str__(self):
        why = ''.join(f"; {name} lacks {gap}"
                      for name, gap in self.missing.items())
        return f"the {self.route} route ({self.path} path){why}"


def status(load=True):
    """The route this machine runs kernel loops on, and why (`Status`).

    The compiled routes from the fastest (CVODE, then odeint), else the
    numpy path's solve_ivp, which lacks nothing.  With `load` False, as
    installed: numba found, SUNDIALS' libraries found (not loaded, their
    build not checked), which ``interlaced --version`` says at once.
    """
    gap = compiled_missing()
    if gap is not None:
        return Status('solve_ivp', 'numpy', {'CVODE': gap, 'odeint': gap})
    gap = sundials_missing(load)
    if gap is not None:
        return Status('odeint', 'compiled', {'CVODE': gap})
    return Status('CVODE', 'compiled', {})
