"""The routes a loop can be simulated by: one seam for solvers.

A route is a path with a solver (`base.Solver`: what it lacks here, how
it prepares a loop, its options and their checks, one run, its failure
reasons).  `REGISTRY` lists them from the fastest; `systems.paths.choose`
takes the first that is asked for, is available here and applies to the
loop:

=================  ================  ==========================  =========
route              path              asked by                    needs
=================  ================  ==========================  =========
``CVODE``          compiled          None, ``'CVODE'``           numba,
                                                                 SUNDIALS
``odeint``         compiled          None, ``'odeint'``          numba
``solve_ivp``      numpy             None, any solve_ivp method  -
``python-control`` python-control    ``path='python-control'``   -
=================  ================  ==========================  =========

``solve_ivp_method='LSODA'`` is `solve_ivp`'s LSODA on the numpy path;
the compiled LSODA is ``'odeint'`` (taken by itself where SUNDIALS is
missing, with a `base.SlowerRouteWarning` once per process).

A fifth route is one new module here, with a `base.Solver` (or
`base.CompiledSolver`) subclass and its instance, and one line in
`REGISTRY` at the place of its speed.
"""

from .base import (
    CompiledSolver,
    Missing,
    SlowerRouteWarning,
    Solver,
    check_tolerances,
)
from .cvode import CVODE
from .odeint import ODEINT
from .python_control import PYTHON_CONTROL
from .solve_ivp import SOLVE_IVP

__all__ = ['REGISTRY', 'named', 'claimed', 'Solver', 'CompiledSolver',
           'Missing', 'SlowerRouteWarning', 'check_tolerances']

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


def claimed():
    """The ``solve_ivp_method`` names routes claim for themselves."""
    return {name for route in REGISTRY for name in route.names}
