"""The compiled path with LSODA (`scipy.integrate.odeint`): numba only.

The loop's generated right-hand side and a compiled finite-difference
Jacobian (``odeint_rhs``, ``odeint_jacobian`` of the generated module,
`systems.simulation.compiled.codegen`) are integrated by ODEPACK's LSODA, which
steps in Fortran and calls the compiled functions for every right-hand
side and Jacobian.  It needs numba and scipy only, so it runs wherever
numba has wheels; where SUNDIALS cannot be loaded it is the route
``path='auto'`` takes (with a warning, once per process), and it can be
asked for by ``solve_ivp_method='odeint'`` (``'LSODA'`` stays
`solve_ivp`'s LSODA on the numpy path).

odeint has no step hook: the guard (state bounds, finite states, the stall rule
of `systems.simulation.guard.stall_code`) judges the states at the output
points, after the run.  A divergence or stall is therefore reported at the
first output point where it shows (the time resolution of a report is the
spacing of the time points), a state that leaves its bound and comes back
between two output points is not seen, and a stuck run is cut short by LSODA's
step limit per output interval (the step budget), so it may end with up to
budget + 1 steps more than the budget.  A run where a state passes its bound or
that stalls is located first and made again up to there (`_Runner`), so that
LSODA does not grind on after the fault (``python
benchmarks/bench_odeint_faults.py`` prints what that saves).
"""

import warnings
from typing import NamedTuple

import numpy as np

from systems.simulation import compiled
from systems.simulation.guard import STALL_EVIDENCE, stall_code
from systems.simulation.routes.base import CompiledRoute, CompiledRunner

__all__ = ['ODEINT', 'OPTIONS']

#: Options of `solve_ivp_kwargs` that the route takes (``max_step`` and
#: ``first_step`` are odeint's ``hmax`` and ``h0``).
OPTIONS = CompiledRoute.OPTIONS


class _Odeint(CompiledRoute):
    name = 'odeint'
    failures = {
        'solver': "LSODA (scipy.integrate.odeint) gave up (its message "
                  "says why)",
    }

    def prepare(self, loop):
        return _Runner(compiled.compile_kernels(loop))

    def failure(self, run):
        """What went wrong in a run that is not done, in words."""
        return (f"LSODA (scipy.integrate.odeint) gave up at t = "
                f"{run.t:.4g} s after {run.steps} steps: {run.message}")


def _first_past(X, bounds):
    """Index of the first row with a state past its bound, or None."""
    outside = ~(np.abs(X) <= bounds)
    rows = np.flatnonzero(outside.any(axis=1))
    return (int(rows[0]), int(np.flatnonzero(outside[rows[0]])[0])) \
        if rows.size else None


class _Runner(CompiledRunner):
    """A `KernelLoop` integrated by odeint: `run` integrates once.

    A run that goes wrong is located first: the generated right-hand
    side freezes (derivatives 0) once it is given a state past its bound
    or the stall rule holds for its calls (at least LSODA's steps), so
    that LSODA ends quickly instead of grinding on after the fault.  Then
    the run is made again, unfrozen, up to the first output point at or
    past the time of the freeze and the one after, then up to twice as
    many points, and so on, until its rows show the fault (they are the
    report: the same rows, step for step, as a run over all the output
    points, for LSODA's steps do not depend on the output points after
    them) or it covers all the points.  A run that goes well and never
    freezes is integrated once.
    """

    #: Whether a run that goes wrong is located first (False: every run
    #: integrated once, unfrozen, as the report is made in any case).
    locate = True

    def run(self, timepts, inputs, x0, P, *, rtol, atol, bounds, budget,
            max_step=0.0, first_step=0.0, t_eval=None, steps=None,
            schedule=None):
        """Integrate; a `systems.simulation.compiled.loop.Run` (see the
        module notes for what the guard sees; a run with events, piece by
        piece: `_pieces`)."""
        from systems.simulation.compiled import runtime
        T, t_eval, buffer = self.kernel_loop.buffer(timepts, inputs, P,
                                                    t_eval, steps=steps)
        bounds = np.asarray(bounds, dtype=float)
        solve = _Solve(self.kernel_loop.module, np.array(x0, dtype=float),
                       buffer, bounds, int(budget), t_eval[-1],
                       {'rtol': rtol, 'atol': atol, 'h0': first_step,
                        'hmax': max_step}, t_eval[0])
        if (schedule is not None and schedule.hybrid) or steps is not None:
            report = _pieces(solve, t_eval, schedule, self.events(schedule))
            return self.kernel_loop.result(report.times, report.states,
                                           buffer, report.info,
                                           report.message)
        report = solve(t_eval, self.locate)
        if report.frozen_at is not None:  # made again, unfrozen, up to it
            size = int(np.searchsorted(t_eval, report.frozen_at)) + 2
            while True:
                report = solve(t_eval[:size])
                if size >= t_eval.size or \
                        report.info.status != runtime.STATUS['done']:
                    break
                size *= 2         # the fault not shown yet: further
        return self.kernel_loop.result(report.times, report.states, buffer,
                                       report.info, report.message)


class _Report(NamedTuple):
    """What the guard makes of one odeint run."""

    times: np.ndarray
    states: np.ndarray           # (m, n)
    info: object                 # a `systems.simulation.compiled.runtime.Info`
    message: str                 # odeint's, for a solver failure
    frozen_at: float = None      # where a located run froze, if it did


class _Solve(NamedTuple):
    """One loop's odeint runs: ``solve(t_eval, locate)`` is a `_Report`
    (`locate`: freeze at a fault, see `_Runner`); a piece of a run with
    events starts at ``t_eval[0]`` from `x0`, after `before` steps since
    the run's start `t0` (the stall rule judges the whole run)."""

    module: object
    x0: np.ndarray
    buffer: np.ndarray
    bounds: np.ndarray
    budget: int
    tf: float
    options: dict
    t0: float
    before: int = 0

    def __call__(self, t_eval, locate=False):
        from scipy.integrate import ODEintWarning, odeint

        from systems.simulation.compiled import runtime
        module, budget, buffer = self.module, self.budget, self.buffer
        # The generated right-hand side's (`codegen.odeint_frozen`):
        # locating (0, 1 once frozen) or not (-1), the time frozen, the
        # calls, and the stall rule's t0, span and budget.
        fault = np.array([0.0 if locate else -1.0, 0.0, 0.0, t_eval[0],
                          self.tf - t_eval[0], budget])
        buffer[runtime.NOT_FINITE] = 0.0
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always', ODEintWarning)
            X, info = odeint(
                module.odeint_rhs, self.x0, t_eval,
                args=(buffer, np.empty(self.x0.size), self.bounds, fault),
                Dfun=module.odeint_jacobian, col_deriv=True,
                full_output=True, mxstep=budget + 1, printmessg=False,
                tfirst=True, **self.options)
        failed = any(issubclass(w.category, ODEintWarning) for w in caught)
        steps = np.concatenate([[0], info['nst']]).astype(np.int64) + \
            self.before
        reached = np.concatenate([[t_eval[0]], info['tcur']])
        filled = t_eval.size
        if failed:       # rows up to the failure (garbage after it)
            short = np.flatnonzero(reached[1:] < t_eval[1:])
            filled = int(short[0]) + 1 if short.size else filled
        times = np.array(t_eval[:filled])
        if filled < t_eval.size:     # the next row: where it stopped
            times = np.append(times, reached[filled])
        X, steps = X[:times.size], steps[:times.size]
        status, row, state, value = runtime.STATUS['done'], None, 0, 0.0
        past = _first_past(X, self.bounds)
        stalled = _first_stall(steps, times, self.t0, self.tf, budget)
        if past is not None and (stalled is None or past[0] <= stalled):
            row, state = past
            value = float(X[row, state])
            status = runtime.STATUS['diverged' if np.isfinite(value)
                                    else 'not finite']
        elif stalled is not None:
            row, status = stalled, runtime.STATUS['stalled']
        elif failed:
            row, status = times.size - 1, -1
        if row is not None:     # the report ends where the guard stopped
            times, X = times[:row + 1], X[:row + 1]
        last = times.size - 1
        result = runtime.Info(
            status, float(times[last]), state, value, int(steps[last]),
            int(info['nfe'][last - 1]) if last else 0,
            int(info['nje'][last - 1]) if last else 0, 0.0)
        message = info['message'] if status == -1 else ''
        if row is not None and status != -1:
            times, X = times[:-1], X[:-1]     # the states before the fault
        return _Report(times, np.ascontiguousarray(X), result, message,
                       fault[1] if fault[0] > 0.0 else None)


def _first_stall(steps, times, t0, tf, budget):
    """Index of the first output point where the stall rule fires (steps
    and times since the run's start `t0`)."""
    span = tf - t0
    for k in np.flatnonzero(steps >= min(STALL_EVIDENCE, budget + 1)):
        if stall_code(int(steps[k]), times[k] - t0, span, budget):
            return int(k)
    return None


def _pieces(solve, t_eval, schedule, events):
    """A run with events, piece by piece (`systems.simulation.schedule`):
    odeint from one event to the next, the event applied between two (the
    new level, the module's ``discrete``), the guard's bounds checked
    after it; a `_Report` of the whole run, its rows at an event's
    instant just after it."""
    from systems.simulation.compiled import runtime
    times, due, start = events
    module, buffer = solve.module, solve.buffer
    t0, tf = float(t_eval[0]), float(t_eval[-1])
    x = np.array(solve.x0, dtype=float)
    buffer[runtime.PIECE] = t0
    if start.any():
        module.discrete(t0, x, buffer, start)
    bounds = [t0, *times.tolist()]
    if bounds[-1] < tf:
        bounds.append(tf)
    rows, states = [], []
    steps = calls = jacobians = 0
    for k, (ta, tb) in enumerate(zip(bounds[:-1], bounds[1:],
                                     strict=True)):
        fault = _first_past(x[None], solve.bounds)
        if fault is not None:
            info = runtime.Info(runtime.STATUS['diverged' if np.isfinite(
                x[fault[1]]) else 'not finite'], ta, fault[1],
                float(x[fault[1]]), steps, calls, jacobians, 0.0)
            return _Report(np.array(rows), np.array(states).reshape(
                len(rows), x.size), info, '')
        buffer[runtime.PIECE] = ta
        event = k < times.size
        inside = t_eval[(t_eval >= ta) & ((t_eval < tb) | (
            (t_eval == tb) & (not event)))]
        points = np.unique(np.concatenate([[ta], inside, [tb]]))
        piece = solve._replace(x0=x, before=steps)(points)
        keep = np.isin(piece.times, inside)
        rows += piece.times[keep].tolist()
        states += piece.states[keep].tolist()
        steps = piece.info.steps
        calls += piece.info.rhs_calls
        jacobians += piece.info.jacobians
        if piece.info.status != runtime.STATUS['done'] or \
                piece.times.size < points.size:
            info = piece.info._replace(steps=steps, rhs_calls=calls,
                                       jacobians=jacobians)
            return _Report(np.array(rows), np.array(states).reshape(
                len(rows), x.size), info, piece.message)
        x = np.array(piece.states[-1])
        if event:
            buffer[runtime.PIECE] = tb
            if due[k].any():
                module.discrete(tb, x, buffer, due[k])
            if tb == tf and t_eval[-1] == tf:
                rows.append(tf)
                states.append(x.tolist())
    info = runtime.Info(runtime.STATUS['done'], tf, 0, 0.0, steps, calls,
                        jacobians, 0.0)
    return _Report(np.array(rows), np.array(states).reshape(
        len(rows), x.size), info, '')


#: The route (registered in `systems.simulation.routes.REGISTRY`).
ODEINT = _Odeint()
