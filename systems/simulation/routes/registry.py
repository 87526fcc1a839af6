"""The registry of routes, from the fastest: the one list `choose` reads.

A new route is one module in this package, with a `base.Route` (or
`base.CompiledRoute`) subclass and its instance, and one line in
`REGISTRY` at the place of its speed.
"""

from systems.simulation.routes.cvode import CVODE
from systems.simulation.routes.odeint import ODEINT
from systems.simulation.routes.python_control import PYTHON_CONTROL
from systems.simulation.routes.solve_ivp import SOLVE_IVP

__all__ = ['REGISTRY', 'SOLVE_IVP_METHODS', 'named', 'claimed',
           'method_names', 'compiled_runner']

#: The routes, from the fastest.
REGISTRY = (
    CVODE,
    ODEINT,
    SOLVE_IVP,
    PYTHON_CONTROL,
)


def named(name):
    """The route of `REGISTRY` called `name` (ValueError if none is)."""
    for route in REGISTRY:
        if route.name == name:
            return route
    raise ValueError(f"no route is called {name!r}: the routes are "
                     f"{[route.name for route in REGISTRY]}")


#: The methods of `scipy.integrate.solve_ivp` by name (its ``METHODS``),
#: which the routes without names of their own run.
SOLVE_IVP_METHODS = ('RK45', 'RK23', 'DOP853', 'Radau', 'BDF', 'LSODA')


def claimed():
    """The ``solve_ivp_method`` names routes claim for themselves."""
    return {name for route in REGISTRY for name in route.names}


def method_names():
    """Every ``solve_ivp_method`` name a run takes: the routes' own
    (``'CVODE'``, ``'odeint'``), then `SOLVE_IVP_METHODS`."""
    return (*sorted(claimed()), *SOLVE_IVP_METHODS)


def compiled_runner(loop, route=None):
    """`loop` made ready by a compiled route: a `base.CompiledRunner`.

    `route` is a compiled route's name (``'CVODE'``, ``'odeint'``), by
    default the fastest available here.  Its ``run(timepts, inputs, x0,
    P, *, rtol, atol, bounds, budget, max_step, first_step, t_eval)``
    integrates once and returns a `systems.simulation.compiled.loop.Run`
    (for tests and benchmarks of the compiled runs themselves;
    `systems.simulate` is the way to simulate).
    """
    chosen = named(route) if route is not None else next(
        r for r in REGISTRY if r.path == 'compiled' and r.missing() is None)
    return chosen.prepare(loop)
