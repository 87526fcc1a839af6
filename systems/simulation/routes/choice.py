"""Which route simulates a loop: the one place where the choice is made.

`simulate`, `simulate_batch` and the sweeps' record keys all ask
`choose`, which reads the routes of `registry.REGISTRY` from the fastest:

* ``'CVODE'`` and ``'odeint'`` on the compiled path
  (`systems.simulation.compiled`): every block has a kernel and numba is
  here; CVODE where SUNDIALS can be loaded, else odeint's LSODA (with a
  warning, once per process);
* ``'solve_ivp'`` on the numpy path (`systems.simulation.numpy_path`):
  the same interconnect evaluated with numpy, with any
  `scipy.integrate.solve_ivp` method (LSODA by default);
* ``'python-control'``: `control.input_output_response` itself, where
  the numpy path does not apply (with a warning) or where it is asked
  for.

``solve_ivp_method`` None takes the fastest route that applies;
``'CVODE'`` or ``'odeint'`` insist on that route; any other name is a
`solve_ivp` method (``'LSODA'`` too: `solve_ivp`'s LSODA, on the numpy
path).  The choice is a `ChosenRoute`, which runs itself.
"""

import warnings
from typing import NamedTuple

from systems.errors import (
    KernelCompileError,
    RouteNotApplicableError,
    closest_names,
)
from systems.simulation.compiled import codegen
from systems.simulation.routes import registry
from systems.simulation.routes.base import warn_slower

__all__ = ['PATHS', 'ChosenRoute', 'choose']

#: The paths, from the fastest.
PATHS = ('compiled', 'numpy', 'python-control')


class ChosenRoute(NamedTuple):
    """A route chosen for a loop, with the loop made ready: it runs itself.

    Attributes
    ----------
    path : str
        One of `PATHS`.
    method : str
        The solver: ``'CVODE'`` or ``'odeint'`` on the compiled path, a
        `solve_ivp` method otherwise.
    runner : object
        The loop made ready by the route (`base.Route.prepare`): a
        compiled loop with its solver, a
        `systems.simulation.numpy_path.NumpyLoop`, or None for
        python-control.
    route : systems.simulation.routes.base.Route
        The route of `registry.REGISTRY`.
    """

    path: str
    method: str
    runner: object
    route: object

    def options(self, kwargs, nstates):
        """The solver's options from `solve_ivp_kwargs`, checked by the
        route (`base.Route.check_options`)."""
        return self.route.check_options(kwargs, nstates)

    def run(self, run, params, options):
        """One checked run (`systems.simulation.arguments.CheckedRun`)
        with parameter overrides `params`: its response."""
        return self.route.run(self.runner, run, params, self.method,
                              options)

    def run_batch(self, run, variants, options, batch_size=None):
        """Runs of many variants: a response, or the `SimulationError`,
        of each (`base.Route.run_batch`)."""
        return self.route.run_batch(self.runner, run, variants,
                                    self.method, options, batch_size)


def _check(method, path):
    """The route `method` names (None for a solve_ivp method); refuses a
    method off its path."""
    if path not in ('auto', *PATHS):
        raise ValueError(f"path must be 'auto' or one of {PATHS}, got "
                         f"{path!r}")
    if method is not None and not isinstance(method, str):
        raise TypeError(f"solve_ivp_method must be a method's name or "
                        f"None, got {method!r}")
    if method is not None and method not in registry.method_names():
        raise ValueError(_unknown_method(method))
    owner = next((r for r in registry.REGISTRY if method in r.names), None)
    if owner is not None and path not in ('auto', owner.path):
        raise ValueError(f"{method} runs on the {owner.path} path only, not "
                         f"path={path!r}: give a solve_ivp method")
    if path == 'compiled' and method is not None and owner is None:
        offered = [r.name for r in registry.REGISTRY
                   if r.path == 'compiled']
        raise ValueError(f"the compiled path offers {' and '.join(offered)} "
                         f"only, not {method!r}")
    return owner


def _unknown_method(method):
    """The message refusing an unknown ``solve_ivp_method``."""
    close = closest_names(method, registry.method_names())
    hint = f" (did you mean {' or '.join(map(repr, close))}?)" \
        if close else ''
    paths = {}
    for route in registry.REGISTRY:
        paths.setdefault(route.path, []).extend(route.names)
    offered = ', '.join(f"{' or '.join(map(repr, names))} (the {path} "
                        "path)" for path, names in paths.items() if names)
    return (f"unknown solve_ivp_method {method!r}{hint}: give None (the "
            f"fastest route here), {offered}, or a method of scipy's "
            f"solve_ivp ({', '.join(map(repr, registry.SOLVE_IVP_METHODS))}"
            "; the numpy path); names are case-sensitive")


def choose(loop, solve_ivp_method=None, path='auto', *, warn=True,
           stacklevel=3):
    """The `ChosenRoute` that simulates `loop` with `solve_ivp_method`.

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
        path, a compiled solver asked for off the compiled path, or a
        method none of the routes has (listing the valid names and
        suggesting the closest: ``'lsoda'`` -> ``'LSODA'``), before
        anything runs.
    """
    owner = _check(solve_ivp_method, path)
    claimed = registry.claimed()
    skipped, errors = [], []
    for route in registry.REGISTRY:
        if path not in ('auto', route.path) or not route.asked_by(
                solve_ivp_method, claimed):
            continue
        lacking = route.missing()
        if lacking is not None:
            skipped.append((route, lacking))
            if f"{lacking}" not in errors:      # once, not per route
                errors.append(f"{lacking}")
            continue
        try:
            runner = route.prepare(loop)
        except RouteNotApplicableError as error:
            if route.path == 'compiled':
                _compiled_refused(loop, error, path, owner is route, warn,
                                  errors, stacklevel)
                skipped = []        # the loop allows no compiled route
            elif path == route.path:
                raise ValueError(f"path={path!r} does not apply to "
                                 f"'{loop.name}': {error.reason}") from None
            elif warn and route.path == 'numpy':
                warnings.warn(f"numpy path not applicable to '{loop.name}' "
                              f"({error.reason}); using python-control",
                              stacklevel=stacklevel)
            errors.append(error.reason)
            continue
        if warn and skipped and path == 'auto':
            _warn_slower(loop, skipped, route, stacklevel)
        return ChosenRoute(route.path, route.method_of(solve_ivp_method),
                           runner, route)
    where = f"the {path} path" if path != 'auto' else 'any route'
    raise ValueError(f"{where} does not apply to '{loop.name}' here: "
                     f"{'; '.join(errors)}")


def _compiled_refused(loop, error, path, insisted, warn, errors,
                      stacklevel):
    """A compiled route that does not apply: raised where it was insisted
    on, else warned of where numba refused a block's kernel."""
    if path == 'compiled' or insisted:
        if isinstance(error, KernelCompileError):
            raise error             # names the block: a ValueError too
        raise ValueError(f"the compiled path does not apply to "
                         f"'{loop.name}': {error.reason}") from None
    if warn and isinstance(error, KernelCompileError) \
            and error.reason not in errors:    # once, not per route
        warnings.warn(f"'{loop.name}' runs on the numpy path: {error}",
                      stacklevel=stacklevel + 1)


def _warn_slower(loop, skipped, chosen, stacklevel):
    """Warn of the missing pieces, where the loop allows a compiled
    route that is missing here (a loop without kernels does not)."""
    skipped = [(r, m) for r, m in skipped if not m.on_purpose]
    if not skipped:
        return
    if chosen.path != 'compiled':
        try:
            codegen.plan(loop)
        except RouteNotApplicableError:
            return
    warn_slower(loop, skipped, chosen, stacklevel + 1)
