"""The stepping loop: solve_ivp's steps, with a check after every step.

`integrate` makes the same solver calls as ``scipy.integrate.solve_ivp``
and gives the same solution at the requested times, and calls a step
check at the start and after every accepted step (as solve_ivp evaluates
an event, without its bookkeeping).  Options that only solve_ivp's driver
knows (`SOLVE_IVP_ONLY`) send a run to solve_ivp itself, with the step
check as one more event (`with_step_check`).
"""

from typing import NamedTuple

import numpy as np
import scipy.integrate

from systems.simulation.guard import VariantsFailedError

__all__ = ['SOLVE_IVP_ONLY', 'NonFiniteError',
           'with_step_check', 'SolverOptions', 'solver_options',
           'Integration', 'integrate', 'solve', 'RMS_METHODS',
           'IMPLICIT_METHODS']

#: Options of `solve_ivp` that its driver handles, not the solver classes:
#: given one, `NumpyLoop.simulate` calls `solve_ivp` itself.
SOLVE_IVP_ONLY = {'events', 'dense_output', 'args', 'vectorized'}

#: Methods of `solve_ivp` whose error test is an RMS norm over all states.
RMS_METHODS = ('RK23', 'RK45', 'DOP853', 'Radau', 'BDF')

#: Methods that use a Jacobian.
IMPLICIT_METHODS = ('LSODA', 'BDF', 'Radau')


class NonFiniteError(VariantsFailedError):
    """Variants (columns) of a batch whose derivatives are not finite."""

    def __init__(self, columns):
        super().__init__(columns, "non-finite derivatives")


class _StepCheckEvent:
    """A step check run as a solve_ivp event (never a sign change)."""

    terminal = False

    def __init__(self, step_check):
        self.step_check = step_check

    def __call__(self, t, y):
        self.step_check(t, y)
        return 1.0


def with_step_check(step_check, events=None):
    """solve_ivp's ``events``: `step_check` first, then the given ones.

    solve_ivp evaluates every event at the start and once after every step
    (within a step only to locate a sign change, which this one never has),
    so the check runs where the numpy path's own stepping loop runs it.
    """
    events = events or []
    return [_StepCheckEvent(step_check),
            *(events if isinstance(events, list | tuple) else [events])]


class SolverOptions(NamedTuple):
    """A run's solver: `method`, its options `kwargs`, times `t_eval`."""

    method: object
    kwargs: dict
    t_eval: np.ndarray


def solver_options(solve_ivp_method, solve_ivp_kwargs, T, t_eval):
    """`SolverOptions` from python-control's arguments.

    As `control.input_output_response`: ``method`` in the options wins
    over `solve_ivp_method`, ``t_eval`` 'T' means the time points `T`;
    the times are checked as solve_ivp checks them.
    """
    kwargs = dict(solve_ivp_kwargs or {})
    method = kwargs.pop('method', None) or solve_ivp_method
    if 't_eval' in kwargs:
        t_eval = kwargs.pop('t_eval')
    if isinstance(t_eval, str) and t_eval == 'T':
        t_eval = T
    if t_eval is not None:
        t_eval = np.asarray(t_eval, dtype=float)
        if t_eval.ndim != 1:
            raise ValueError("`t_eval` must be 1-dimensional.")
        if np.any(t_eval < T[0]) or np.any(t_eval > T[-1]):
            raise ValueError("Values in `t_eval` are not within `t_span`.")
        if np.any(np.diff(t_eval) <= 0):
            raise ValueError("Values in `t_eval` are not properly sorted.")
    return SolverOptions(method, kwargs, t_eval)


class Integration(NamedTuple):
    """A solution: `success`, times `t`, states `y` (n, len(t)), the
    solver's `message` where it failed, and the state where the solver
    ended (`end`, where known)."""

    success: bool
    t: np.ndarray
    y: np.ndarray
    message: str
    end: np.ndarray = None


def integrate(fun, t0, tf, y0, t_eval, method, options, step_check=None):
    """`solve_ivp`'s stepping loop, with a step check.

    The same calls as ``solve_ivp(fun, (t0, tf), y0, t_eval=t_eval,
    method=method, **options)``, and the same solution at `t_eval` (the
    solver's own steps if None).  ``step_check(t, y)`` is called at the
    start and after every step; it may raise to stop the run.
    """
    solver_class = getattr(scipy.integrate, method) \
        if isinstance(method, str) else method
    solver = solver_class(fun, t0, y0, tf, vectorized=False, **options)
    if t_eval is None:
        ts, ys = [np.array([t0])], [np.asarray(y0, dtype=float)[:, None]]
    else:
        ts, ys = [], []
    first, message = 0, None
    if step_check is not None:
        step_check(t0, solver.y)        # as solve_ivp evaluates events
    while True:
        message = solver.step()
        if solver.status == 'failed':
            break
        t = solver.t
        if step_check is not None:
            step_check(t, solver.y)
        if t_eval is None:
            ts.append(np.array([t]))
            ys.append(solver.y[:, None].copy())
        else:
            stop = np.searchsorted(t_eval, t, side='right')
            if stop > first:
                ts.append(t_eval[first:stop])
                ys.append(solver.dense_output()(t_eval[first:stop]))
                first = stop
        if solver.status == 'finished':
            break
    t_out = np.hstack(ts) if ts else np.empty(0)
    y_out = np.hstack(ys) if ys else np.empty((np.size(y0), 0))
    return Integration(solver.status != 'failed', t_out, y_out, message,
                       np.array(solver.y, dtype=float))


def not_finite(t, y):
    """Message for a solution whose states stopped being finite."""
    first = np.flatnonzero(~np.all(np.isfinite(y), axis=0))[0]
    return (f"the states are not finite from t = {t[first]:g} on (a block "
            "returned NaN or inf)")


def solve(fun, t0, tf, y0, options, step_check=None):
    """Integrate with `options` (`SolverOptions`): an `Integration`.

    By `integrate`, or by solve_ivp itself where the options need its
    driver.  A solution whose states are not finite is a failure.
    """
    kwargs = dict(options.kwargs)
    if SOLVE_IVP_ONLY & set(kwargs):
        if step_check is not None:
            kwargs['events'] = with_step_check(step_check,
                                               kwargs.get('events'))
        soln = scipy.integrate.solve_ivp(
            fun, (t0, tf), y0, t_eval=options.t_eval, method=options.method,
            **kwargs)
        result = Integration(soln.success, soln.t, soln.y, soln.message)
    else:
        result = integrate(fun, t0, tf, y0, options.t_eval, options.method,
                           kwargs, step_check)
    if result.success and not np.all(np.isfinite(result.y)):
        result = result._replace(success=False,
                                 message=not_finite(result.t, result.y))
    return result
