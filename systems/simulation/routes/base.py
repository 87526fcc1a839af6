"""The seam every route implements, and what the routes share.

A route is a path (where the loop is evaluated: ``'compiled'``,
``'numpy'``, ``'python-control'``) with a solver.  `Route` is its
interface: `Route.missing` (what this machine lacks for it), `prepare`
(the loop made ready, or `RouteNotApplicableError` with the loop's own
reason why not), `check_options` (its options, refused by name before
any run), `run` (one checked run, its failures as the typed errors of
`systems.errors`, in words of its own `failures`) and `run_batch` (many
variants; by default one `run` after the other).  `CompiledRoute` is
what the compiled path's routes share: the loop's `KernelLoop`
(`systems.simulation.compiled`), its run, and its failures in words.
"""

import warnings

import numpy as np

from systems.errors import SimulationError
from systems.simulation.diagnosis import solver_failure
from systems.simulation.options import check_tolerances
from systems.simulation.probe import probe_feedthrough
from systems.simulation.routes.availability import compiled_missing
from systems.simulation.schedule import schedule

__all__ = ['Route', 'AnyMethodRoute', 'CompiledRoute', 'CompiledRunner',
           'SlowerRouteWarning', 'checked_options', 'warn_slower']


class SlowerRouteWarning(UserWarning):
    """A loop runs on a slower route than it allows, something missing."""


class Route:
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
    reports_steps : bool
        Whether it reports a run at its solver's steps (`reports_steps`).
    """

    name = None
    path = None
    failures = {}

    #: Whether the route reports a run at its solver's steps, with the
    #: signals' slopes, where ``resolve_extremes`` asks (else `simulate`
    #: refines the run's time points to that resolution).
    reports_steps = False

    @property
    def names(self):
        """The ``solve_ivp_method`` names that ask for this route."""
        return (self.name,)

    def asked_by(self, method, claimed=()):
        """Whether ``solve_ivp_method=method`` may run on this route.

        `claimed` are the names the registry's routes claim for
        themselves (`systems.simulation.routes.claimed`).
        """
        return method is None or method in self.names

    def method_of(self, method):
        """The solver's name reported for `method` (`ChosenRoute.method`)."""
        return self.name

    def missing(self):
        """What this machine lacks for the route
        (`availability.Missing`), or None."""
        return None

    def prepare(self, loop):
        """The loop made ready for `run` (its runner).

        Raises `systems.errors.RouteNotApplicableError`, with a
        ``reason``, where the route does not apply to the loop.
        """
        raise NotImplementedError

    def check_options(self, kwargs, nstates):
        """The solver's options from `solve_ivp_kwargs`, checked.

        Raises ValueError naming an option the route does not take or a
        value it refuses, before any run.
        """
        raise NotImplementedError

    def run(self, runner, run, params, method, options):
        """One run of a `systems.simulation.arguments.CheckedRun`.

        Returns its `TimeResponseData`; raises the errors
        `systems.simulate` documents.
        """
        raise NotImplementedError

    def run_batch(self, runner, run, variants, method, options,
                  batch_size=None):
        """Runs of many parameter variants, each as `run` gives it.

        An iterable of one response per variant, or the `SimulationError`
        of a variant that failed, in place; by default the variants run
        one after the other, each when the iterator reaches it
        (`batch_size` is the numpy path's concern).
        """
        for params in variants:
            try:
                yield self.run(runner, run, params, method, options)
            except SimulationError as failure:
                yield failure

    def __repr__(self):
        return f"<route {self.name!r} on the {self.path} path>"


class AnyMethodRoute(Route):
    """A route that takes any `solve_ivp` method no other route claims,
    with every `solve_ivp` option (a subclass gives `default_method`)."""

    #: The `solve_ivp` method unless one is asked (set by the subclass).
    default_method = None

    names = ()

    def asked_by(self, method, claimed=()):
        """Any `solve_ivp` method (a name no other route claims)."""
        return method is None or method not in claimed

    def method_of(self, method):
        return method or self.default_method

    def check_options(self, kwargs, nstates):
        check_tolerances(kwargs, nstates, per_state=True)
        return kwargs


class CompiledRunner:
    """A compiled loop made ready by a route: ``run`` integrates once.

    A subclass gives ``run(timepts, inputs, x0, P, *, rtol, atol, bounds,
    budget, max_step, first_step, t_eval, steps, schedule)``, which
    returns a `systems.simulation.compiled.loop.Run`: `steps` the input
    given as steps (or None), `schedule` the run's events
    (`systems.simulation.schedule.Schedule`, or None: none).

    Attributes
    ----------
    kernel_loop : systems.simulation.compiled.loop.KernelLoop
    """

    def __init__(self, kernel_loop):
        self.kernel_loop = kernel_loop

    def packed(self, params=None):
        """The packed parameter vector of a run (`KernelLoop.packed`)."""
        return self.kernel_loop.packed(params)

    def schedule(self, run):
        """The `Schedule` of a run (a `CheckedRun`) of the loop."""
        return schedule(self.kernel_loop.plan.diagram, run.timepts,
                        run.steps, run.options.continued)

    @staticmethod
    def events(schedule):
        """A schedule as the compiled driver takes it: the event times,
        which sampled blocks run at each and at the start (uint8)."""
        if schedule is None:
            return (np.zeros(0), np.zeros((0, 0), np.uint8),
                    np.zeros(0, np.uint8))
        return (np.ascontiguousarray(schedule.times, dtype=float),
                np.ascontiguousarray(schedule.due, dtype=np.uint8),
                np.ascontiguousarray(schedule.start, dtype=np.uint8))


class CompiledRoute(Route):
    """A route of the compiled path: the loop's `KernelLoop` and a solver.

    A subclass gives `name`, `failures`, `prepare` (a `CompiledRunner`)
    and `failure` (a failed `Run` in words).
    """

    path = 'compiled'

    #: Options of `solve_ivp_kwargs` that the compiled solvers take.
    OPTIONS = ('rtol', 'atol', 'max_step', 'first_step')

    def missing(self):
        return compiled_missing()

    def check_options(self, kwargs, nstates):
        return checked_options(self, kwargs, self.OPTIONS)

    def run(self, runner, run, params, method, options):
        probe_feedthrough(run.loop, run.x0, params, run.timepts[0])
        guard = run.new_guard()
        if self.reports_steps and run.options.resolve_extremes is not None:
            options = {**options, 'solver_steps': True}
        result = runner.run(run.timepts, run.v, run.x0,
                            runner.packed(params), bounds=guard.bounds,
                            budget=guard.budget, steps=run.steps,
                            schedule=runner.schedule(run),
                            **options)
        return self.outcome(runner.kernel_loop, result, run, params, guard)

    def outcome(self, kernel_loop, result, run, params, guard):
        """The response of a `Run`, or its failure as the typed error.

        `run` is the `systems.simulation.arguments.CheckedRun`, `guard`
        its `DivergenceGuard` (its bounds and budget were the run's).
        """
        guard.steps = result.steps      # what it judged, as the others'
        detail = (f"; its right-hand side was not finite "
                  f"{result.not_finite} times (a block divided by zero or "
                  "returned inf or NaN)" if result.not_finite else '')
        if result.status in ('diverged', 'not finite'):
            raise guard.divergence(result.t, result.state, result.value,
                                   result.steps, detail)
        if result.status == 'stalled':
            raise guard.stall(result.t, result.steps, detail)
        if result.status != 'done':
            message = self.failure(result)
            if result.not_finite:
                message += (
                    f"; the right-hand side was not finite "
                    f"{result.not_finite} times (a block divided by zero "
                    "or returned inf or NaN: the other paths raise the "
                    "block's own error there)")
            raise solver_failure(kernel_loop.loop, message)
        return kernel_loop.response(result, run.v, params, run.timepts,
                                    run.steps, run.options.resolve_extremes)

    def failure(self, run):
        """What went wrong in a `Run` that is not done, in words."""
        raise NotImplementedError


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
            "(systems.simulation.routes.status() says which route runs and "
            "why)", SlowerRouteWarning, stacklevel=stacklevel + 1)
