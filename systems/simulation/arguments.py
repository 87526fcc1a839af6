"""A run's arguments, checked before anything is simulated.

One place for the rules that `simulate`, `simulate_batch`,
`simulate_with_change`, the sweeps and the numpy path apply to the time
grid, the inputs, state bounds, step budgets and batch sizes, and the
`CheckedRun` that holds them.  Each check names the argument at fault and
says what it must be, where numpy or scipy would answer in their own
words, or not at all.  The checks of a loop itself (its parameters, its
blocks) are the loops' (`systems.loops.checks`).
"""

import copy
import numbers

import numpy as np

from systems.errors import UnknownNameError
from systems.loops.checks import check_loop
from systems.loops.initial import initial_state as _initial_state
from systems.loops.steps import Steps
from systems.simulation.guard import DivergenceGuard
from systems.simulation.options import SimulationOptions, check_tolerances

__all__ = ['CheckedRun', 'time_grid', 'input_signals', 'time_and_setpoint',
           'check_state_bounds', 'check_count', 'MIN_SPAN']


#: Shortest time span a run may have [s].  LSODA squares the span when it
#: chooses its first step: below sqrt(smallest normal double) = 1.5e-154
#: s the square underflows to zero and it never leaves t0 (measured on
#: the PID loop: spans of 1e-150 s run, of 1e-155 s and less stall).
MIN_SPAN = 1e-150


#: Ulps of the times that the span must at least cover: the solvers'
#: smallest step is 10 ulps (scipy), LSODA needs 2 * eps * |t| to start.
_SPAN_ULPS = 100


def _real_array(name, value):
    """`value` as a float array, refusing text, booleans and complex."""
    array = np.asarray(value)
    kind = array.dtype.kind
    if kind == 'c':
        raise TypeError(f"{name} must be real, got complex values")
    if kind == 'O':
        try:
            return array.astype(float)
        except (TypeError, ValueError):
            pass
    elif kind in 'iuf':
        return array.astype(float)
    raise TypeError(f"{name} must be real numbers, got "
                    f"{type(value).__name__} {value!r:.60}")


def time_grid(timepts):
    """Checked time points: 1-D, finite, strictly increasing, steppable.

    Raises
    ------
    TypeError
        For anything but real numbers.
    ValueError
        For fewer than two points, non-finite or non-increasing ones, or a
        span the solver cannot step across: shorter than `MIN_SPAN`, or
        than 100 floating-point spacings at the grid's times.
    """
    timepts = _real_array('timepts', timepts)
    if timepts.ndim != 1 or timepts.size < 2 or not np.all(
            np.isfinite(timepts)) or np.any(np.diff(timepts) <= 0):
        raise ValueError("timepts must be a 1-D array of at least two "
                         "finite, strictly increasing times")
    t0, tf = timepts[0], timepts[-1]
    span = tf - t0
    if span < MIN_SPAN:
        raise ValueError(
            f"timepts span {span:.3g} s, too short for the solver to step "
            f"across: LSODA squares the span to choose its first step, "
            f"which underflows to zero below 1.5e-154 s; give a span of at "
            f"least {MIN_SPAN:g} s")
    resolution = np.spacing(max(abs(t0), abs(tf)))
    if span < _SPAN_ULPS * resolution:
        raise ValueError(
            f"timepts span {span:.3g} s, which doubles barely resolve at "
            f"t = {tf:.6g} s (spacing {resolution:.3g} s): the solver "
            f"cannot step across it; shift the grid to start near 0")
    return timepts


def input_signals(values, timepts, labels=('v',)):
    """Checked inputs: one real, finite value or one per time point.

    Parameters
    ----------
    values : float or array_like
        A scalar (all inputs, all times), one value per input, or an
        array of shape (len(labels), len(timepts)); with one input, also
        of shape (len(timepts),).
    timepts : ndarray
        Checked time points (`time_grid`).
    labels : sequence of str
        The inputs' names, for messages.

    Returns
    -------
    ndarray, shape (len(labels), len(timepts))

    Raises
    ------
    TypeError
        For text, booleans or complex values.
    ValueError
        For a wrong shape or a value that is not finite.
    """
    name = labels[0] if len(labels) == 1 else 'inputs'
    values = _real_array(name, values)
    shape = (len(labels), timepts.size)
    if values.ndim == 0 or values.shape == (len(labels),):
        values = np.broadcast_to(values.reshape(-1, 1), shape)
    elif len(labels) == 1 and values.shape == timepts.shape:
        values = values.reshape(shape)
    if values.shape != shape:
        per_point = (f"({timepts.size},) or " if len(labels) == 1 else '')
        raise ValueError(
            f"{name} must be a scalar or have one value per time point "
            f"({per_point}{shape}), got shape {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{name} must be finite (no NaN or infinite "
                         "values)")
    return values


def time_and_setpoint(timepts, v):
    """Checked time points and the set-point ``v`` on them, both 1-D.

    A `Steps` set-point is read at the time points (its value just after
    a jump at a jump's instant); an array is checked as `input_signals`
    checks it.
    """
    timepts = time_grid(timepts)
    if isinstance(v, Steps):
        return timepts, v.at(timepts)
    return timepts, input_signals(v, timepts)[0]


def check_state_bounds(loop, state_bounds):
    """State bounds by label as a dict of positive floats.

    Raises
    ------
    UnknownNameError
        For a label the loop's states do not have.
    TypeError, ValueError
        For a bound that is not a real number > 0 (``inf``: no bound); a
        zero or negative bound would stop every run at its start.
    """
    state_bounds = dict(state_bounds or {})
    unknown = sorted(set(state_bounds) - set(loop.state_labels))
    if unknown:
        raise UnknownNameError('state', unknown, loop.state_labels)
    checked = {}
    for label, bound in state_bounds.items():
        name = f'state_bounds[{label!r}]'
        value = _real_array(name, bound)
        if value.ndim != 0 or not value > 0:
            raise ValueError(f"{name} must be a magnitude > 0 past which the "
                             f"state is meaningless, got {bound!r}")
        checked[label] = float(value)
    return checked


def check_count(name, value, optional=True):
    """A positive integer (an integral float too), or None if `optional`.

    Raises
    ------
    TypeError
        For text, booleans, or a non-integral number.
    ValueError
        For zero or a negative number.
    """
    if value is None and optional:
        return None
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        count = int(value)
    elif isinstance(value, numbers.Real) and not isinstance(value, bool) \
            and float(value).is_integer():
        count = int(value)
    else:
        raise TypeError(f"{name} must be a positive integer"
                        f"{' or None' if optional else ''}, got {value!r}")
    if count < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return count


class CheckedRun:
    """A run's arguments, checked as `simulate` checks them.

    Shared by `simulate`, `simulate_batch` and the sweeps, which check a
    run's arguments before the first run.  Raises what `simulate`
    documents for these arguments.

    Attributes
    ----------
    loop : NonlinearIOSystem
        Checked by `check_loop`.
    timepts, v : ndarray
        The time grid and the set-point on it.
    x0 : ndarray
        The initial state (`systems.initial_state`).
    bounds : dict
        Checked state bounds by label.
    budget : int or None
        The step budget (None: the default rule).
    kwargs : dict
        solve_ivp's options, `DEFAULT_TOLERANCES` unless given; the
        tolerances and step sizes checked
        (`systems.simulation.options.check_tolerances`), each route
        checking the rest (`systems.simulation.routes.Route.
        check_options`).
    options : SimulationOptions
        What the run was asked with.
    steps : Steps or None
        The set-point where it was given as steps (its jumps are exact:
        the routes stop at each), None for samples (interpolated
        linearly, as python-control interpolates them).
    """

    def __init__(self, loop, timepts, v, estimates, options):
        if not isinstance(options, SimulationOptions):
            raise TypeError(f"options must be a SimulationOptions, got "
                            f"{options!r:.60}")
        self.loop = check_loop(loop)
        self.options = options
        self.timepts, self.v = time_and_setpoint(timepts, v)
        self.steps = v if isinstance(v, Steps) else None
        self.x0 = _initial_state(loop, estimates, options.initial_state)
        self.bounds = check_state_bounds(loop, options.state_bounds)
        self.budget = check_count('step_budget', options.step_budget)
        self.kwargs = dict(options.solve_ivp_kwargs)
        check_tolerances(self.kwargs, self.loop.nstates, per_state=True)
        self._guard = self._checked_guard()   # the initial state in bounds

    def settings(self, reports_steps=False):
        """What of the run, besides the loop, its route, parameters and
        measure, decides its result: for a record's key.

        Resolved values (the initial state, the bounds given, the step
        budget the stall rule applies, the solver's options with their
        defaults), so that two ways of asking for the same run have one
        key; ``resolve_extremes`` where given, as the run applies it:
        at its solver's steps where they suffice (`reports_steps`:
        `systems.simulation.grids.steps_suffice`), with the resolution
        still (the spacing at which a margin not found at the peaks reads
        the cubics), else the resolution of the grid.
        """
        steps = None if self.steps is None else [
            self.steps.times, self.steps.levels]
        settings = {'timepts': self.timepts, 'v': self.v, 'v steps': steps,
                    'initial state': self.x0,
                    'state_bounds': dict(sorted(self.bounds.items())),
                    'step_budget': self.new_guard().budget,
                    'solve_ivp_kwargs': self.kwargs}
        resolution = self.options.resolve_extremes
        if resolution is not None:
            settings['resolve_extremes'] = ['solver steps', resolution] \
                if reports_steps else resolution
        return settings

    def on(self, timepts, v):
        """The same run reported at other time points of the same span
        (`systems.simulation.grids.resolved`): its initial state, bounds,
        guard and options stand; `timepts` and `v` are checked as
        `simulate` checks them.

        Raises
        ------
        ValueError
            For time points that do not span the run's (its guard and its
            step budget are the span's).
        """
        timepts, v = time_and_setpoint(timepts, v)
        if (timepts[0], timepts[-1]) != (self.timepts[0], self.timepts[-1]):
            raise ValueError(
                f"the time points span [{timepts[0]:g}, {timepts[-1]:g}] s, "
                f"not the run's [{self.timepts[0]:g}, {self.timepts[-1]:g}] "
                "s")
        run = copy.copy(self)
        run.timepts, run.v = timepts, v
        return run

    def new_guard(self):
        """A fresh guard (`DivergenceGuard.fresh`): each attempt of the run
        counts its steps anew."""
        return self._guard.fresh()

    def _checked_guard(self):
        """The run's guard; refuses an initial state past its bounds."""
        guard = DivergenceGuard(self.loop, self.timepts[0], self.timepts[-1],
                                self.bounds, self.budget, self.steps)
        outside = ~(np.abs(self.x0) <= guard.bounds)
        if outside.any():
            k = int(np.flatnonzero(outside)[0])
            raise ValueError(
                f"initial state '{self.loop.state_labels[k]}' = "
                f"{self.x0[k]:.3g} is past its bound {guard.bounds[k]:.3g}"
                " (state_bounds)")
        return guard
