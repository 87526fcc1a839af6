"""Simulation of the closed loops, with the checks python-control omits.

`simulate` checks everything before the first step
(`systems.simulation.arguments`, `systems.loops.checks`), takes the
route `systems.simulation.routes.choose` chooses and lets it run under the
divergence guard (`systems.simulation.guard`), and turns every failure
into a typed error naming the likely causes of the loop at hand
(`systems.simulation.diagnosis`).  `simulate_batch` does the same for many
parameter variants.
"""

import numpy as np

from systems.errors import SimulationError
from systems.loops.checks import validate_params, validate_variants
from systems.loops.signals import STEPS_ATTRIBUTE, signals_of
from systems.simulation import numpy_path
from systems.simulation.arguments import CheckedRun, check_count
from systems.simulation.diagnosis import likely_causes, with_causes
from systems.simulation.grids import resolved
from systems.simulation.options import DEFAULT_SOLVER, SimulationOptions
from systems.simulation.routes import choice

__all__ = ['simulate', 'simulate_batch', 'batch_responses']


def simulate(loop, timepts, v, *, params=None, estimates=None,
             initial_state=None, state_bounds=None, step_budget=None,
             solve_ivp_method=DEFAULT_SOLVER, solve_ivp_kwargs=None,
             path='auto', resolve_extremes=None, options=None):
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
        case past the budget (the stall rule of
        `systems.simulation.guard`; ``python benchmarks/step_counts.py``
        prints the paces of legitimate and stuck runs).
    solve_ivp_method : str, optional
        The solver: by default the fastest route that applies
        (`systems.simulation.options.DEFAULT_SOLVER`; the routes are
        `systems.simulation.routes`).  ``'CVODE'`` or ``'odeint'`` insist
        on that compiled route; a `solve_ivp` method (``'LSODA'``,
        ``'BDF'``, ``'RK45'``, ...) runs the numpy path with it.
    solve_ivp_kwargs : dict, optional
        Options of the solver, `DEFAULT_TOLERANCES` unless given: any of
        `scipy.integrate.solve_ivp`'s, or on the compiled path ``rtol``,
        scalar ``atol``, ``max_step``, ``first_step``.  ``rtol`` and
        ``atol`` must be positive (``atol`` may be one value per state
        off the compiled path), ``max_step`` and ``first_step`` positive;
        anything else is refused before the run, naming the option.
    path : {'auto', 'compiled', 'numpy', 'python-control'}, optional
        'auto' takes the fastest path that applies: the compiled path
        (`systems.simulation.compiled`), else the numpy path
        (`systems.simulation.numpy_path`: the same equations as
        `control.input_output_response`, evaluated once per block per
        call), else python-control with a warning giving the reason.  The
        others insist on one path (an error says why it does not apply).
    resolve_extremes : float, optional
        Report the response also where its signals may peak between
        `timepts` (for margins, `systems.verify`): on the CVODE route at
        every step the solver accepts, with the signals' slopes there
        (`systems.loops.signals.slopes_of`: where the requirements find
        the extremes between the points); on the other routes, and for a
        loop with a kernel that reads its time (a pulse of its own that
        no state feels, `systems.simulation.grids.steps_suffice`), at
        `timepts` refined so that no two consecutive points are more than
        this many seconds apart, and at every instant where the run
        restarts (`systems.simulation.grids.refine`).
    options : SimulationOptions, optional
        All of the options above as one value (`sweep`, `verify` and
        `worst_case` pass theirs so), instead of the keywords.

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
    options = _options(options, initial_state=initial_state,
                       state_bounds=state_bounds, step_budget=step_budget,
                       solve_ivp_method=solve_ivp_method,
                       solve_ivp_kwargs=solve_ivp_kwargs, path=path,
                       resolve_extremes=resolve_extremes)
    run = CheckedRun(loop, timepts, v, estimates, options)
    params = dict(params or {})
    validate_params(loop, params)
    route = choice.choose(loop, options.solve_ivp_method, options.path)
    run = resolved(run, route.route.reports_steps)
    resp = route.run(run, params, route.options(run.kwargs, loop.nstates))
    _check_finite_outputs(loop, resp)
    return _with_steps(resp, run)


def simulate_batch(loop, timepts, v, variants, *, estimates=None,
                   initial_state=None, state_bounds=None, step_budget=None,
                   solve_ivp_method=DEFAULT_SOLVER, solve_ivp_kwargs=None,
                   path='auto', resolve_extremes=None, batch_size=None,
                   return_exceptions=False, options=None):
    """Simulate a loop on many parameter variants.

    Each response is the one `simulate` gives for that variant.  On the
    compiled path the variants run one after the other (each takes its own
    steps: a few milliseconds each); on the numpy path they are integrated
    together in batches, as one system (block functions broadcast over a
    variant axis, `systems.simulation.numpy_path`), in which each passes an
    error test at least as strict as alone, so each equals its own run to the
    solver's tolerance.  Every variant is checked as `simulate` checks a run:
    one that diverges or fails gets the error `simulate` would raise, and the
    others go on.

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
    resolve_extremes : float, optional
        As for `simulate`.
    solve_ivp_method, solve_ivp_kwargs, path, options : optional
        As for `simulate` (solve_ivp's ``events``, ``dense_output`` and
        ``args`` are not available in a batch).
    batch_size : int, optional
        Variants per integration on the numpy path, a positive
        integer; by default its fixed batch size
        (`systems.simulation.numpy_path.NumpyLoop.simulate_batch`).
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
    options = _options(options, initial_state=initial_state,
                       state_bounds=state_bounds, step_budget=step_budget,
                       solve_ivp_method=solve_ivp_method,
                       solve_ivp_kwargs=solve_ivp_kwargs, path=path,
                       resolve_extremes=resolve_extremes)
    results = list(batch_responses(loop, timepts, v, variants,
                                   estimates=estimates, options=options,
                                   batch_size=batch_size))
    if not return_exceptions:
        for result in results:
            if isinstance(result, Exception):
                raise result
    return results


def batch_responses(loop, timepts, v, variants, *, estimates=None,
                    options=None, batch_size=None):
    """`simulate_batch`'s results one at a time, each made when asked for.

    Everything is checked at the call, as `simulate_batch` checks it; on
    the compiled path each run is made as the iterator reaches it, so
    that a study measures each response and lets it go (responses held
    together cost time, in memory that is never reused); the numpy path
    integrates its batches together, all at the call.

    Parameters
    ----------
    loop, timepts, v, variants, estimates, batch_size
        As for `simulate_batch`.
    options : SimulationOptions, optional
        All of `simulate_batch`'s other options as one value.

    Returns
    -------
    iterator
        Of one `TimeResponseData`, or the `SimulationError` of a failed
        variant, per variant in order.

    Raises
    ------
    UnknownNameError, ValueError, TypeError
        At the call, as `simulate_batch` does.
    """
    options = SimulationOptions() if options is None else options
    run = CheckedRun(loop, timepts, v, estimates, options)
    variants = [dict(variant or {}) for variant in variants]
    validate_variants(loop, variants)
    batch_size = check_count('batch_size', batch_size)
    refused = sorted(numpy_path.SOLVE_IVP_ONLY & set(run.kwargs))
    if refused:
        raise ValueError(f"solve_ivp options {refused} are not available "
                         "in a batch: use simulate")
    route = choice.choose(loop, options.solve_ivp_method, options.path,
                          stacklevel=4)
    run = resolved(run, route.route.reports_steps)
    results = route.run_batch(run, variants,
                              route.options(run.kwargs, loop.nstates),
                              batch_size)
    return (_with_steps(_checked(loop, result), run) for result in results)


def _options(options, **keywords):
    """`options`, or the `SimulationOptions` of the keywords given (those
    not at their defaults), not both."""
    given = {name: value for name, value in keywords.items()
             if value is not None and (name, value) != ('path', 'auto')}
    return SimulationOptions.given(options, given, 'simulate')


def _with_steps(resp, run):
    """The response with its set-point's steps, where given so
    (`systems.loops.signals.STEPS_ATTRIBUTE`: its moves are at the
    jumps)."""
    if run.steps is not None and not isinstance(resp, Exception):
        setattr(resp, STEPS_ATTRIBUTE, {'v': run.steps})
    return resp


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
    _, signals = signals_of(resp)
    outputs = np.array([signals[label] for label in resp.output_labels])
    bad = ~np.isfinite(outputs)
    if bad.any():
        row, col = (int(k[0]) for k in np.nonzero(bad))
        raise SimulationError(
            f"output '{resp.output_labels[row]}' of '{loop.name}' is not "
            f"finite at t = {resp.time[col]:.4g} s",
            causes=likely_causes(loop, 'divergence'))

