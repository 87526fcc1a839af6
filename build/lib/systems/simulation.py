"""Simulation of the closed loops, with the checks python-control omits.

`simulate` checks everything before the first step (`systems.validation`,
`systems.initial`), integrates on the fast path (`systems.fast`) or with
python-control, under the divergence guard (`systems.guard`), and turns
every failure into a typed error naming the likely causes of the loop at
hand.  `simulate_batch` does the same for many parameter variants
integrated together.
"""

import numpy as np

from . import fast, paths
from .errors import SimulationError
from .guard import DivergenceGuard, likely_causes, with_causes
from .initial import initial_state as _initial_state
from .initial import takes_estimates
from .routes import check_tolerances
from .validation import (
    check_count,
    check_loop,
    check_state_bounds,
    time_and_setpoint,
    validate_params,
    validate_variants,
)

__all__ = ['simulate', 'simulate_batch', 'CheckedRun', 'validate_params',
           'validate_variants', 'takes_estimates', 'DEFAULT_SOLVER',
           'DEFAULT_TOLERANCES']

#: The default solver: None picks CVODE (BDF) on the compiled path (or,
#: without SUNDIALS, odeint's LSODA there) and LSODA on the others (see
#: `systems.paths`); all cope with the stiff motor (its 5 ms armature
#: time constant and the 1 ms current loop).
DEFAULT_SOLVER = None

#: Tight enough for the Lyapunov identity to hold to about 1e-6.
DEFAULT_TOLERANCES = {'rtol': 1e-8, 'atol': 1e-10}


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
        tolerances and step sizes checked (`systems.routes.
        check_tolerances`), each route checking the rest
        (`systems.routes.Solver.check_options`).
    """

    def __init__(self, loop, timepts, v, estimates, initial_state,
                 state_bounds, step_budget, solve_ivp_kwargs):
        self.loop = check_loop(loop)
        self.timepts, self.v = time_and_setpoint(timepts, v)
        self.x0 = _initial_state(loop, estimates, initial_state)
        self.bounds = check_state_bounds(loop, state_bounds)
        self.budget = check_count('step_budget', step_budget)
        if not isinstance(solve_ivp_kwargs, dict | None):
            raise TypeError(f"solve_ivp_kwargs must be a dict of solve_ivp "
                            f"options, got {solve_ivp_kwargs!r:.60}")
        self.kwargs = {**DEFAULT_TOLERANCES, **(solve_ivp_kwargs or {})}
        check_tolerances(self.kwargs, self.loop.nstates, per_state=True)
        self.new_guard()            # the initial state within its bounds

    def new_guard(self):
        """A fresh guard; refuses an initial state past its bounds."""
        guard = DivergenceGuard(self.loop, self.timepts[0], self.timepts[-1],
                                self.bounds, self.budget)
        outside = ~(np.abs(self.x0) <= guard.bounds)
        if outside.any():
            k = int(np.flatnonzero(outside)[0])
            raise ValueError(
                f"initial state '{self.loop.state_labels[k]}' = "
                f"{self.x0[k]:.3g} is past its bound {guard.bounds[k]:.3g}"
                " (state_bounds)")
        return guard


def simulate(loop, timepts, v, *, params=None, estimates=None,
             initial_state=None, state_bounds=None, step_budget=None,
             solve_ivp_method=DEFAULT_SOLVER, solve_ivp_kwargs=None,
             path='auto'):
    """Simulate a closed loop over `timepts` for a set-point `v`.

    Parameters
    ----------
    loop : InterconnectedSystem
        A loop from `adaptive_loop`, `pid_loop` or `closed_loop`, or a
        user's ``ct.interconnect`` (checked by `check_loop`).
    timepts : array_like
        Increasing time points [s]; the response is reported at these.
    v : float or array_like
        Desired angle [rad], constant or one value per time point (linearly
        interpolated in between: give a sample on each edge of a step).
    params : dict, optional
        Overrides of any parameter of the loop's blocks, by name (true
        plant ``a1..a5, b0``, gains ``c1, ..., kp, Ti, pid_kp, ...``).
    estimates : dict, optional
        Initial estimates with any of the keys ``a1, a2, b0, p``; see
        `systems.initial_state`.
    initial_state : dict, optional
        Initial values by the loop's state labels (e.g. ``'arm_theta'``);
        all other states start at zero.
    state_bounds : dict, optional
        Bounds by state label overriding the blocks' own (the arm's 100 rad
        and 1000 rad/s, the motor's 1000 A, the PI integrator's 10 kV;
        `guard.GENERIC_STATE_BOUND` for the others), each > 0.  A state
        past its bound or a non-finite state ends the run with
        `DivergenceError`.
    step_budget : int, optional
        Most solver steps the run may take, a positive integer; by default
        100,000 per simulated second (at least 10,000).  From its
        10,000th step on, a run is stopped with `DivergenceError` as soon
        as its average pace so far (steps per simulated second since the
        start) would, over the whole span, overrun the budget; and in any
        case past the budget.  Measured paces: at most 47,000 steps/s for
        legitimate runs (a quantized encoder), above 190,000 for stuck
        ones (see `systems.guard`).
    solve_ivp_method : str, optional
        The solver.  By default CVODE (variable-order BDF, SUNDIALS) on the
        compiled path, where every block of the loop has a kernel (where
        SUNDIALS is missing, ODEPACK's LSODA through
        `scipy.integrate.odeint`, with a warning once per process), and
        LSODA (`scipy.integrate.solve_ivp`) on the other paths; all cope
        with the stiff motor.  ``'CVODE'`` or ``'odeint'`` insist on that
        compiled route; a `solve_ivp` method (``'LSODA'``, ``'BDF'``,
        ``'RK45'``, ...) runs the numpy fast path with it (see
        `systems.paths`, `systems.routes`).
    solve_ivp_kwargs : dict, optional
        Options of the solver, `DEFAULT_TOLERANCES` unless given: any of
        `scipy.integrate.solve_ivp`'s, or on the compiled path ``rtol``,
        scalar ``atol``, ``max_step``, ``first_step``.  ``rtol`` and
        ``atol`` must be positive (``atol`` may be one value per state
        off the compiled path), ``max_step`` and ``first_step`` positive;
        anything else is refused before the run, naming the option.
    path : {'auto', 'compiled', 'numpy', 'python-control'}, optional
        'auto' takes the fastest path that applies: the compiled path
        (`systems.compiled`, the default solver), else the numpy fast path
        (`systems.fast`: the same equations as
        `control.input_output_response`, evaluated once per block per
        call), else python-control with a warning giving the reason.  The
        others insist on one path (an error says why it does not apply).

    Returns
    -------
    TimeResponseData
        Outputs addressed by name, e.g. ``resp.outputs['theta']``.

    Raises
    ------
    UnknownNameError
        For a name in `params`, `estimates`, `initial_state` or
        `state_bounds` that the loop does not have (python-control would
        ignore it silently), suggesting the closest valid ones.
    DivergenceError
        When the run diverges or stalls (see `state_bounds`,
        `step_budget`): at the step where it happens, with the time, the
        state and the likely causes of this loop (its blocks'
        declarations).
    AlgebraicLoopError
        When the loop's signals have no consistent values at an instant (a
        cycle of direct-feedthrough blocks), naming the blocks.
    SimulationError
        When the solver fails, with its message, or an output is not
        finite.
    FeedthroughError
        When a block declared without feedthrough reads its inputs.
    ValueError, TypeError
        Before anything is simulated: for a loop that is not a python-
        control system or has a parameter clash (`check_loop`); a value
        its block refuses (`validate_params`); estimates given to a loop
        without an adaptive law; time points, set-points, an initial state,
        bounds or a step budget that are not what they must be (each
        message names the argument).
    """
    run = CheckedRun(loop, timepts, v, estimates, initial_state,
                     state_bounds, step_budget, solve_ivp_kwargs)
    params = dict(params or {})
    validate_params(loop, params)
    route = paths.choose(loop, solve_ivp_method, path)
    options = route.solver.check_options(run.kwargs, loop.nstates)
    resp = _response(route, run, params, options)
    _check_finite_outputs(loop, resp)
    return resp


def _response(route, run, params, options):
    """The response of one checked run on its route."""
    return route.solver.run(route.runner, run, params, route.method,
                            options)


def simulate_batch(loop, timepts, v, variants, *, estimates=None,
                   initial_state=None, state_bounds=None, step_budget=None,
                   solve_ivp_method=DEFAULT_SOLVER, solve_ivp_kwargs=None,
                   path='auto', batch_size=None, return_exceptions=False):
    """Simulate a loop on many parameter variants.

    Each response is the one `simulate` gives for that variant.  On the
    compiled path the variants run one after the other (each takes its own
    steps: a few milliseconds each); on the numpy fast path they are
    integrated together in batches, as one system (block functions
    broadcast over a variant axis, `systems.fast`), in which each passes
    an error test at least as strict as alone, so each equals its own run
    to the solver's tolerance.  Every variant is checked as `simulate`
    checks a run: one that diverges or fails gets the error `simulate`
    would raise, and the others go on.

    Parameters
    ----------
    loop : InterconnectedSystem
        A loop from `adaptive_loop`, `pid_loop` or `closed_loop`, or a
        user's ``ct.interconnect`` (checked by `check_loop`).
    timepts, v : array_like
        Time points and set-point, as for `simulate`, shared by all.
    variants : sequence of dict
        Parameter overrides of each variant, as `simulate`'s `params`.
    estimates, initial_state, state_bounds, step_budget : optional
        As for `simulate`, shared by all variants.
    solve_ivp_method, solve_ivp_kwargs, path : optional
        As for `simulate` (solve_ivp's ``events``, ``dense_output`` and
        ``args`` are not available in a batch).
    batch_size : int, optional
        Variants per integration on the numpy fast path, a positive
        integer; by default its fixed batch size
        (`systems.fast.NumpyLoop.simulate_batch`).
    return_exceptions : bool, optional
        Put a failed variant's exception (`DivergenceError`,
        `SimulationError`, ...) in its place instead of raising the first.

    Returns
    -------
    list of TimeResponseData (or exceptions)
        One per variant, in order.

    Raises
    ------
    UnknownNameError, ValueError, TypeError
        Before any run, as `simulate` does, for any variant (the message
        gives its index), and for a `batch_size` that is not a positive
        integer.
    DivergenceError, SimulationError
        For a failed variant, unless `return_exceptions`.
    """
    run = CheckedRun(loop, timepts, v, estimates, initial_state,
                     state_bounds, step_budget, solve_ivp_kwargs)
    variants = [dict(variant or {}) for variant in variants]
    validate_variants(loop, variants)
    batch_size = check_count('batch_size', batch_size)
    refused = sorted(fast.SOLVE_IVP_ONLY & set(run.kwargs))
    if refused:
        raise ValueError(f"solve_ivp options {refused} are not available "
                         "in a batch: use simulate")
    route = paths.choose(loop, solve_ivp_method, path)
    options = route.solver.check_options(run.kwargs, loop.nstates)
    if route.path == 'numpy':
        results = route.runner.simulate_batch(
            run.timepts, run.v, run.x0, variants, t_eval=run.timepts,
            solve_ivp_method=route.method, solve_ivp_kwargs=run.kwargs,
            batch_size=batch_size, return_exceptions=True,
            new_step_check=run.new_guard)
        results = [_checked(loop, result) for result in results]
    else:
        # Compiled runs are cheapest apart (each variant takes its own
        # steps); python-control has no batches.
        results = []
        for variant in variants:
            try:
                resp = _response(route, run, variant, options)
                _check_finite_outputs(loop, resp)
                results.append(resp)
            except SimulationError as failure:
                results.append(failure)
    if not return_exceptions:
        for result in results:
            if isinstance(result, Exception):
                raise result
    return results


def _checked(loop, result):
    """A batch's result for one variant as `simulate` would give it."""
    if isinstance(result, SimulationError):
        return with_causes(result, loop, 'solver')
    if isinstance(result, Exception):
        return result
    try:
        _check_finite_outputs(loop, result)
    except SimulationError as error:
        return error
    return result


def _check_finite_outputs(loop, resp):
    outputs = np.asarray(resp.outputs).reshape(len(resp.output_labels), -1)
    bad = ~np.isfinite(outputs)
    if bad.any():
        row, col = (int(k[0]) for k in np.nonzero(bad))
        raise SimulationError(
            f"output '{resp.output_labels[row]}' of '{loop.name}' is not "
            f"finite at t = {resp.time[col]:.4g} s",
            causes=likely_causes(loop, 'divergence'))

