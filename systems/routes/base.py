"""The seam every route implements, and what the routes share.

A route is a path (where the loop is evaluated: ``'compiled'``,
``'numpy'``, ``'python-control'``) with a solver.  `Solver` is its
interface: `Solver.missing` (what this machine lacks for it), `prepare`
(the loop made ready, or the loop's own reason why not), `check_options`
(its options, refused by name before any run) and `run` (one checked
run, its failures as the typed errors of `systems.errors`, in words of
its own `failures`).
"""

import warnings
from typing import NamedTuple

import numpy as np

__all__ = ['Solver', 'AnyMethodSolver', 'CompiledSolver', 'Missing',
           'SlowerRouteWarning', 'check_tolerances', 'checked_options',
           'warn_slower']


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


class SlowerRouteWarning(UserWarning):
    """A loop runs on a slower route than it allows, something missing."""


class Solver:
    """A route: one solver on one path (subclass it, one file per route).

    Attributes
    ----------
    name : str
        The registry's name of the route, also the name it is asked for
        by (``solve_ivp_method``) where `asked_by` is not overridden.
    path : str
        Where the loop is evaluated: 'compiled', 'numpy' or
        'python-control'.
    failures : dict
        Status of a failed run -> what it means (for the errors raised).
    """

    name = None
    path = None
    failures = {}

    @property
    def names(self):
        """The ``solve_ivp_method`` names that ask for this route."""
        return (self.name,)

    def asked_by(self, method):
        """Whether ``solve_ivp_method=method`` may run on this route."""
        return method is None or method in self.names

    def method_of(self, method):
        """The solver's name reported for `method` (`paths.Route.method`)."""
        return self.name

    def missing(self):
        """What this machine lacks for the route (`Missing`), or None."""
        return None

    def prepare(self, loop):
        """The loop made ready for `run` (its runner).

        Raises the path's own error where the route does not apply to the
        loop (`systems.compiled.NotCompiledError`,
        `systems.fast.NotCompilableError`), with a ``reason``.
        """
        raise NotImplementedError

    def check_options(self, kwargs, nstates):
        """The solver's options from `solve_ivp_kwargs`, checked.

        Raises ValueError naming an option the route does not take or a
        value it refuses, before any run.
        """
        raise NotImplementedError

    def run(self, runner, run, params, method, options):
        """One run of a `systems.simulation.CheckedRun`: its response.

        Raises the errors `systems.simulate` documents.
        """
        raise NotImplementedError

    def __repr__(self):
        return f"<route {self.name!r} on the {self.path} path>"


class AnyMethodSolver(Solver):
    """A route that takes any `solve_ivp` method no other route claims,
    with every `solve_ivp` option (a subclass gives `default_method`)."""

    #: The `solve_ivp` method unless one is asked (set by the subclass).
    default_method = None

    names = ()

    def asked_by(self, method):
        """Any `solve_ivp` method (a name no other route claims)."""
        from . import claimed
        return method is None or method not in claimed()

    def method_of(self, method):
        return method or self.default_method

    def check_options(self, kwargs, nstates):
        check_tolerances(kwargs, nstates, per_state=True)
        return kwargs


class CompiledSolver(Solver):
    """A route of the compiled path: the loop's `KernelLoop` and a solver.

    A subclass gives `name`, `failures`, `prepare` (a runner whose
    ``run(timepts, inputs, x0, P, *, rtol, atol, bounds, budget,
    max_step, first_step, t_eval)`` returns a
    `systems.compiled.loop.Run`) and `failure` (a failed `Run` in words).
    """

    path = 'compiled'

    #: Options of `solve_ivp_kwargs` that the compiled solvers take.
    OPTIONS = ('rtol', 'atol', 'max_step', 'first_step')

    def missing(self):
        from systems import compiled
        return compiled.missing()

    def check_options(self, kwargs, nstates):
        return checked_options(self, kwargs, self.OPTIONS)

    def run(self, runner, run, params, method, options):
        from systems import fast
        fast.probe_feedthrough(run.loop, run.x0, params, run.timepts[0])
        guard = run.new_guard()
        kernel_loop = runner.kernel_loop
        result = runner.run(run.timepts, run.v, run.x0,
                            kernel_loop.packed(params), bounds=guard.bounds,
                            budget=guard.budget, **options)
        return kernel_loop.outcome(result, run, params, guard, self.failure)

    def failure(self, run):
        """What went wrong in a `Run` that is not done, in words."""
        raise NotImplementedError


def _refuse(name, value, must):
    raise ValueError(f"solve_ivp_kwargs[{name!r}] must be {must}, got "
                     f"{value!r:.60}")


def _number(name, value, must, positive=True, infinite=False):
    if isinstance(value, bool) or np.ndim(value) != 0:
        _refuse(name, value, must)
    try:
        number = float(value)
    except (TypeError, ValueError):
        _refuse(name, value, must)
    if np.isnan(number) or (np.isinf(number) and not infinite) or \
            number < 0 or (positive and number == 0):
        _refuse(name, value, must)
    return number


def check_tolerances(kwargs, nstates, per_state=False):
    """Refuse tolerances and step sizes no solver can honour, by name.

    ``rtol`` and ``atol`` must be positive finite numbers (``atol`` also
    one per state where `per_state`, as `solve_ivp` takes it);
    ``max_step`` positive (``inf``: no limit) and ``first_step`` positive
    finite, where given.  An ``atol`` of 0 (pure relative error) fails
    inside the solvers as soon as a state passes through zero.
    """
    for name in ('rtol', 'atol'):
        if name not in kwargs:
            continue
        value = kwargs[name]
        if name == 'atol' and per_state and np.ndim(value) == 1 and \
                len(value) == nstates:
            for item in value:
                _number(name, item, 'positive finite numbers, one per state')
            continue
        _number(name, value, 'a positive finite number' + (
            f" (or {nstates} of them, one per state)"
            if name == 'atol' and per_state else ''))
    if 'max_step' in kwargs:
        _number('max_step', kwargs['max_step'], 'a positive number (inf: '
                'no limit)', infinite=True)
    if 'first_step' in kwargs and kwargs['first_step'] is not None:
        _number('first_step', kwargs['first_step'], 'a positive finite '
                'number')


def checked_options(route, kwargs, names):
    """A compiled solver's options (`names`) as floats; others refused.

    Absent ``max_step`` and ``first_step`` are 0 (the solver's own
    choice), an infinite ``max_step`` too.
    """
    refused = sorted(set(kwargs) - set(names))
    if refused:
        raise ValueError(
            f"solver options {refused} are not available on the "
            f"{route.name} route (it takes {', '.join(names)}); give a "
            "solve_ivp method (e.g. solve_ivp_method='LSODA') or "
            "path='numpy' to use them")
    check_tolerances(kwargs, 0)
    options = {name: float(kwargs.get(name, 0.0)) for name in names}
    if options.get('max_step') == np.inf:
        options['max_step'] = 0.0
    return options


_warned = set()


def warn_slower(loop, skipped, chosen, stacklevel):
    """Warn once per process per missing piece that slows a loop down."""
    for route, missing in skipped:
        if missing.what in _warned:
            continue
        _warned.add(missing.what)
        warnings.warn(
            f"'{loop.name}' runs on the {chosen.name} route "
            f"({chosen.path} path), slower than the {route.name} route it "
            f"allows: {missing}; this warning is given once per process "
            "(systems.compiled.status() says which route runs and why)",
            SlowerRouteWarning, stacklevel=stacklevel + 1)
