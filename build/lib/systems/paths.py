"""Which route simulates a loop: the one place where the choice is made.

`simulate`, `simulate_batch` and the sweeps' record keys all ask
`choose`.  The routes (`systems.routes.REGISTRY`, from the fastest) are a
path with a solver:

* ``'CVODE'`` and ``'odeint'`` on the compiled path (`systems.compiled`):
  every block has a kernel and numba is here; CVODE where SUNDIALS can be
  loaded, else odeint's LSODA (with a warning, once per process);
* ``'solve_ivp'`` on the numpy path (`systems.fast`): the fast path's
  evaluation of the same interconnect, with any
  `scipy.integrate.solve_ivp` method (LSODA by default);
* ``'python-control'``: `control.input_output_response` itself, where
  the fast path does not apply (with a warning) or where it is asked for.

``solve_ivp_method`` None takes the fastest route that applies;
``'CVODE'`` or ``'odeint'`` insist on that route; any other name is a
`solve_ivp` method (``'LSODA'`` too: `solve_ivp`'s LSODA, on the numpy
path).
"""

import warnings
from typing import NamedTuple

from . import compiled, fast, routes
from .routes.base import warn_slower

__all__ = ['PATHS', 'Route', 'choose', 'NUMPY_SOLVER']

#: The paths, from the fastest.
PATHS = ('compiled', 'numpy', 'python-control')

#: The solver of the numpy and python-control paths unless one is asked:
#: LSODA switches to a stiff (BDF) method when the motor's 5 ms armature
#: time constant and the 1 ms current loop make the problem stiff.
NUMPY_SOLVER = routes.solve_ivp.DEFAULT_METHOD


class Route(NamedTuple):
    """A chosen route and what runs it.

    Attributes
    ----------
    path : str
        One of `PATHS`.
    method : str
        The solver: ``'CVODE'`` or ``'odeint'`` on the compiled path, a
        `solve_ivp` method otherwise.
    runner : object
        The loop prepared by the route (`systems.routes.Solver.prepare`):
        a compiled loop with its solver, a `systems.fast.NumpyLoop`, or
        None for python-control.
    solver : systems.routes.Solver
        The route of `systems.routes.REGISTRY`.
    """

    path: str
    method: str
    runner: object
    solver: object = None


def _check(loop, method, path):
    """The route `method` names (None for a solve_ivp method); refuses a
    method off its path."""
    if path not in ('auto', *PATHS):
        raise ValueError(f"path must be 'auto' or one of {PATHS}, got "
                         f"{path!r}")
    if method is not None and not isinstance(method, str):
        raise TypeError(f"solve_ivp_method must be a method's name or "
                        f"None, got {method!r}")
    owner = next((r for r in routes.REGISTRY if method in r.names), None)
    if owner is not None and path not in ('auto', owner.path):
        raise ValueError(f"{method} runs on the {owner.path} path only, not "
                         f"path={path!r}: give a solve_ivp method")
    if path == 'compiled' and method is not None and owner is None:
        offered = [r.name for r in routes.REGISTRY if r.path == 'compiled']
        raise ValueError(f"the compiled path offers {' and '.join(offered)} "
                         f"only, not {method!r}")
    return owner


def choose(loop, solve_ivp_method=None, path='auto', *, warn=True,
           stacklevel=3):
    """The `Route` that simulates `loop` with `solve_ivp_method`.

    Parameters
    ----------
    loop : InterconnectedSystem
    solve_ivp_method : str, optional
        None: the fastest route that applies (CVODE, else odeint, on the
        compiled path; LSODA on the others).  ``'CVODE'`` or ``'odeint'``
        ask for that compiled route; any other name is a `solve_ivp`
        method, which the compiled path does not offer.
    path : {'auto', 'compiled', 'numpy', 'python-control'}, optional
        'auto' takes the fastest path that applies; the others insist.
    warn : bool, optional
        Warn when 'auto' falls back to python-control, or to a slower
        route because something is missing here (once per process).

    Raises
    ------
    ValueError
        For a path or route that does not apply (saying why), an unknown
        path, or a compiled solver asked for off the compiled path.
    """
    owner = _check(loop, solve_ivp_method, path)
    skipped, errors = [], []
    for route in routes.REGISTRY:
        if path not in ('auto', route.path) or not route.asked_by(
                solve_ivp_method):
            continue
        lacking = route.missing()
        if lacking is not None:
            skipped.append((route, lacking))
            errors.append(f"{lacking}")
            continue
        try:
            runner = route.prepare(loop)
        except compiled.NotCompiledError as error:
            if path == 'compiled' or owner is route:
                if isinstance(error, compiled.KernelCompileError):
                    raise           # names the block: a ValueError too
                raise ValueError(f"the compiled path does not apply to "
                                 f"'{loop.name}': {error.reason}") from None
            if warn and isinstance(error, compiled.KernelCompileError) \
                    and error.reason not in errors:    # once, not per route
                warnings.warn(f"'{loop.name}' runs on the numpy path: "
                              f"{error}", stacklevel=stacklevel)
            skipped = []        # the loop allows no compiled route
            errors.append(error.reason)
            continue
        except fast.NotCompilableError as error:
            if path == 'numpy':
                raise ValueError(f"path='numpy' does not apply to "
                                 f"'{loop.name}': {error.reason}") from None
            if warn:
                warnings.warn(f"fast path not applicable to '{loop.name}' "
                              f"({error.reason}); using python-control",
                              stacklevel=stacklevel)
            errors.append(error.reason)
            continue
        if warn and skipped and path == 'auto':
            _warn_slower(loop, skipped, route, stacklevel)
        return Route(route.path, route.method_of(solve_ivp_method), runner,
                     route)
    where = f"the {path} path" if path != 'auto' else 'any route'
    raise ValueError(f"{where} does not apply to '{loop.name}' here: "
                     f"{'; '.join(errors)}")


def _warn_slower(loop, skipped, chosen, stacklevel):
    """Warn of the missing pieces, where the loop allows a compiled
    route that is missing here (a loop without kernels does not)."""
    skipped = [(r, m) for r, m in skipped if not m.on_purpose]
    if not skipped:
        return
    if chosen.path != 'compiled':
        from .compiled import codegen
        try:
            codegen.plan(loop)
        except compiled.NotCompiledError:
            return
    warn_slower(loop, skipped, chosen, stacklevel + 1)
