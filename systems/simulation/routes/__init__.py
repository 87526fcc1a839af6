"""The routes a loop can be simulated by: one seam for solvers.

A route is a path with a solver (`base.Route`: what it lacks here, how
it prepares a loop, its options and their checks, one run, a batch of
runs, its failure reasons).  `registry.REGISTRY` lists them from the
fastest; `choose` (`choice`) takes the first that is asked for, is
available here and applies to the loop, and returns a `ChosenRoute`,
which runs itself:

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
missing, with a `base.SlowerRouteWarning` once per process).  `status`
says which route runs here and why.

Modules, by job: `base` (the seam and what routes share), one module per
route (`cvode`, `odeint`, `solve_ivp`, `python_control`), `registry`
(the list, from the fastest), `choice` (the choice), `availability`
(`status`).  A fifth
route is one new module here, with a `base.Route` (or
`base.CompiledRoute`) subclass and its instance, and one line in
`registry.REGISTRY` at the place of its speed.
"""

from systems import lazy

#: The public names of the routes, by module (a lazy face, as `systems`'s:
#: reading `availability` here loads no route).
_NAMES = {
    'systems.simulation.routes.availability': ('Missing', 'Status',
                                                'status'),
    'systems.simulation.routes.base': ('Route', 'AnyMethodRoute',
                                       'CompiledRoute', 'CompiledRunner',
                                       'SlowerRouteWarning'),
    'systems.simulation.routes.choice': ('PATHS', 'ChosenRoute', 'choose'),
    'systems.simulation.routes.registry': ('REGISTRY', 'claimed', 'named',
                                           'compiled_runner'),
}

__all__ = [name for names in _NAMES.values() for name in names]

__getattr__, __dir__ = lazy.face(__name__, _NAMES)
