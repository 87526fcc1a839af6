"""Which path simulates a loop: compiled, numpy or python-control.

The one place where the choice is made (`simulate`, `simulate_batch` and
the sweeps' record keys all ask `choose`):

* ``'compiled'`` (`systems.compiled`): every block has a kernel, the
  compiled path is available here, and the solver is its own, CVODE
  (the default, ``solve_ivp_method=None``, or ``'CVODE'``);
* ``'numpy'`` (`systems.fast`): the fast path's evaluation of the same
  interconnect, with any `scipy.integrate.solve_ivp` method (LSODA by
  default);
* ``'python-control'``: `control.input_output_response` itself, where
  the fast path does not apply (with a warning) or where it is asked for.
"""

import warnings
from typing import NamedTuple

from . import compiled, fast

__all__ = ['PATHS', 'Route', 'choose', 'NUMPY_SOLVER']

#: The paths, from the fastest.
PATHS = ('compiled', 'numpy', 'python-control')

#: The solver of the numpy and python-control paths unless one is asked:
#: LSODA switches to a stiff (BDF) method when the motor's 5 ms armature
#: time constant and the 1 ms current loop make the problem stiff.
NUMPY_SOLVER = 'LSODA'


class Route(NamedTuple):
    """A chosen path and what runs it.

    Attributes
    ----------
    path : str
        One of `PATHS`.
    method : str
        The solver: ``'CVODE'`` on the compiled path, a `solve_ivp`
        method otherwise.
    runner : object
        The loop compiled for that path: a
        `systems.compiled.loop.KernelLoop`, a `systems.fast.CompiledLoop`,
        or None for python-control.
    """

    path: str
    method: str
    runner: object


def _fast(loop, path, warn, stacklevel):
    try:
        return Route('numpy', None, fast.compile_loop(loop))
    except fast.NotCompilableError as error:
        if path == 'numpy':
            raise ValueError(f"path='numpy' does not apply to "
                             f"'{loop.name}': {error.reason}") from None
        if warn:
            warnings.warn(f"fast path not applicable to '{loop.name}' "
                          f"({error.reason}); using python-control",
                          stacklevel=stacklevel + 1)
        return Route('python-control', None, None)


def choose(loop, solve_ivp_method=None, path='auto', *, warn=True,
           stacklevel=3):
    """The `Route` that simulates `loop` with `solve_ivp_method`.

    Parameters
    ----------
    loop : InterconnectedSystem
    solve_ivp_method : str, optional
        None: CVODE on the compiled path where it applies, LSODA on the
        others.  ``'CVODE'`` asks for the compiled path; any other name is
        a `solve_ivp` method, which the compiled path does not offer.
    path : {'auto', 'compiled', 'numpy', 'python-control'}, optional
        'auto' takes the fastest path that applies; the others insist.
    warn : bool, optional
        Warn when 'auto' falls back to python-control.

    Raises
    ------
    ValueError
        For a path that does not apply (saying why), an unknown path, or
        CVODE asked for off the compiled path.
    """
    if path not in ('auto', *PATHS):
        raise ValueError(f"path must be 'auto' or one of {PATHS}, got "
                         f"{path!r}")
    if solve_ivp_method is not None and not isinstance(solve_ivp_method,
                                                       str):
        raise TypeError(f"solve_ivp_method must be a method's name or "
                        f"None, got {solve_ivp_method!r}")
    cvode = solve_ivp_method == compiled.SOLVER
    if cvode and path in ('numpy', 'python-control'):
        raise ValueError(f"CVODE runs on the compiled path only, not "
                         f"path={path!r}: give a solve_ivp method")
    if path == 'compiled' and solve_ivp_method not in (None,
                                                       compiled.SOLVER):
        raise ValueError(f"the compiled path offers CVODE only, not "
                         f"{solve_ivp_method!r}")
    if path in ('auto', 'compiled') and solve_ivp_method in (
            None, compiled.SOLVER):
        try:
            return Route('compiled', compiled.SOLVER,
                         compiled.compile_kernels(loop))
        except compiled.NotCompiledError as error:
            if path == 'compiled' or cvode:
                raise ValueError(f"the compiled path does not apply to "
                                 f"'{loop.name}': {error.reason}") from None
    method = solve_ivp_method or NUMPY_SOLVER
    if path == 'python-control':
        return Route('python-control', method, None)
    route = _fast(loop, path, warn, stacklevel)
    return route._replace(method=method)
