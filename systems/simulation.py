"""Simulation of the closed loops, with the checks python-control omits."""

import warnings

import control as ct
import numpy as np

import blocks
from blocks.checks import check_b0, check_finite

from . import fast
from .errors import DivergenceError, SimulationError, UnknownNameError
from .parameters import NOMINAL_ESTIMATES

__all__ = ['simulate', 'simulate_batch', 'validate_params',
           'validate_variants', 'takes_estimates',
           'DEFAULT_STEP_BUDGET', 'DEFAULT_SOLVER',
           'DEFAULT_TOLERANCES']

#: LSODA switches to a stiff (BDF) method when the motor's 5 ms armature
#: time constant and the 1 ms current loop make the problem stiff, and
#: runs non-stiff (Adams) otherwise; it needs no Jacobian from us.
DEFAULT_SOLVER = 'LSODA'

#: Tight enough for the Lyapunov identity to hold to about 1e-6.
DEFAULT_TOLERANCES = {'rtol': 1e-8, 'atol': 1e-10}

_ESTIMATE_KEYS = ('a1', 'a2', 'b0', 'p')

#: Bound of the states whose block declares none (filters, estimates, a
#: user's blocks): far beyond any meaningful value.
GENERIC_STATE_BOUND = 1e9

#: Every `STALL_STEPS` solver steps the guard projects, at the average
#: step size of those steps, how many steps the whole run would take.
#: Past the step budget in `STALL_WINDOWS` windows in a row, the step size
#: has collapsed and the run is stopped (a step of the set-point shrinks
#: the steps for a few hundred only).
STALL_STEPS = 500
STALL_WINDOWS = 4

#: Default step budget of `simulate`: minutes of computing.  Measured
#: here: the paper scenario takes 3,500 steps, a light arm oscillating
#: 12,000, an encoder-quantized angle 11,000 per simulated second.
DEFAULT_STEP_BUDGET = 200_000

_LIKELY_CAUSES = (
    "Likely causes: the wrong sign_b0, gains far outside sane ranges, a "
    "current loop too slow for the adaptive law (kp), or initial "
    "estimates far from the plant.")


class _DivergenceGuard:
    """A per-step check of the solver's state.

    The fast path calls it after every step (``step_check``); for
    python-control it runs as a solve_ivp event (`fast.with_step_check`).
    Raising from here stops a diverging run at the step where it left the
    bounds, instead of letting a stiff solver grind for minutes.
    """

    def __init__(self, loop, t0, tf, state_bounds, step_budget):
        bounds = np.full(loop.nstates, GENERIC_STATE_BOUND)
        for block, offset in zip(loop.syslist, loop.state_offset,
                                 strict=True):
            for state, bound in blocks.declaration(block).state_bounds.items():
                bounds[offset + block.state_labels.index(state)] = bound
        unknown = sorted(set(state_bounds) - set(loop.state_labels))
        if unknown:
            raise UnknownNameError('state', unknown, loop.state_labels)
        for label, bound in state_bounds.items():
            bounds[loop.state_labels.index(label)] = bound
        self.bounds, self.labels = bounds, loop.state_labels
        self.tf, self.steps, self.slow_windows = tf, 0, 0
        self.budget = step_budget
        self.mark = (0, t0)

    def __call__(self, t, x):
        """Check the state x (n,), or the states x (B, n) of a batch.

        In a batch of several variants, the ones at fault are named by
        `fast.VariantsFailedError` (they then run alone, where this raises
        their own `DivergenceError`).
        """
        outside = ~(np.abs(x) <= self.bounds)      # NaN is outside too
        batch = x.ndim == 2 and x.shape[0] > 1
        if outside.any():
            if batch:
                raise fast.VariantsFailedError(
                    np.flatnonzero(outside.any(axis=1)), "a state diverged")
            x, outside = x.reshape(-1), outside.reshape(-1)
            k = int(np.flatnonzero(outside)[0])
            raise DivergenceError(
                f"simulation diverged at t = {t:.4g} s: state "
                f"'{self.labels[k]}' reached {x[k]:.3g} (bound "
                f"{self.bounds[k]:.3g}). {_LIKELY_CAUSES}")
        self.steps += 1
        mark_steps, mark_t = self.mark
        if self.steps - mark_steps >= STALL_STEPS:
            step = (t - mark_t) / (self.steps - mark_steps)
            slow = self.steps + (self.tf - t) / step > self.budget
            self.slow_windows = self.slow_windows + 1 if slow else 0
            if self.slow_windows >= STALL_WINDOWS and batch:
                # Which variant stalls the shared steps is unknown: all
                # run alone (the cost of running the batch apart).
                raise fast.VariantsFailedError(range(x.shape[0]), "stalled")
            if self.slow_windows >= STALL_WINDOWS:
                raise DivergenceError(
                    f"simulation stalled at t = {t:.4g} s: the solver's "
                    f"steps shrank to {step:.2g} s on average, too small to "
                    f"reach t = {self.tf:.4g} s within the step budget of "
                    f"{self.budget:.3g} steps (raise step_budget for a run "
                    f"that is slow on purpose). {_LIKELY_CAUSES}")
            self.mark = (self.steps, t)


def _law_state_offset(loop):
    """Index of ``a1_hat`` in the loop's state vector, or None."""
    for block, offset in zip(loop.syslist, loop.state_offset, strict=True):
        if list(block.state_labels) == blocks.ESTIMATE_SIGNALS:
            return offset
    return None


def validate_params(loop, params):
    """Check parameter overrides for `loop` as its blocks' factories would.

    Parameters
    ----------
    loop : InterconnectedSystem
        The loop the overrides are for.
    params : dict
        Parameter name to value.

    Raises
    ------
    UnknownNameError
        For a name that no block of the loop has (python-control would
        ignore it silently), listing the valid ones.
    ValueError, TypeError
        For a value that breaks the rule of a block that has the name
        (e.g. a gain that is not positive, ``Gamma`` not symmetric positive
        definite, ``b0 == 0``, anything not finite), naming the parameter.
    """
    names = blocks.parameter_names(loop)
    unknown = sorted(set(params) - names)
    if unknown:
        raise UnknownNameError(f"parameter of loop '{loop.name}'", unknown,
                               names)
    for block in blocks.leaf_blocks(loop.syslist):
        rules = blocks.declaration(block)
        for name in set(params) & set(block.params):
            rules.rule(name)(name, params[name])


def validate_variants(loop, variants, name=None):
    """`validate_params` for each variant, naming the culprit's index.

    Parameters
    ----------
    loop : InterconnectedSystem
    variants : sequence of dict
    name : str, optional
        The loop's name in messages (its system name by default).

    Raises
    ------
    UnknownNameError, ValueError, TypeError
        As `validate_params`, the message giving the variant's index and
        the loop.
    """
    name = loop.name if name is None else name
    for index, variant in enumerate(variants):
        try:
            validate_params(loop, variant)
        except UnknownNameError as error:
            raise UnknownNameError(
                f"parameter in variant {index} for loop '{name}'",
                error.unknown, blocks.parameter_names(loop)) from None
        except (ValueError, TypeError) as error:
            raise type(error)(f"variant {index} for loop '{name}': "
                              f"{error}") from None


def takes_estimates(loop):
    """Whether `loop` has an adaptive law, whose initial estimates are set."""
    return _law_state_offset(loop) is not None


def _initial_state(loop, estimates, initial_state):
    x0 = np.zeros(loop.nstates)
    unknown = sorted(set(initial_state or {}) - set(loop.state_labels))
    if unknown:
        raise UnknownNameError('state', unknown, loop.state_labels)
    for label, value in (initial_state or {}).items():
        x0[loop.state_labels.index(label)] = value

    offset = _law_state_offset(loop)
    if offset is None:
        if estimates:
            raise ValueError(f"loop '{loop.name}' has no adaptive law: "
                             "it takes no initial estimates")
        return x0
    estimates = dict(estimates or {})
    unknown = sorted(set(estimates) - set(_ESTIMATE_KEYS))
    if unknown:
        raise UnknownNameError('estimate', unknown, _ESTIMATE_KEYS)
    estimates = {key: check_finite(f'estimates[{key!r}]', value)
                 for key, value in estimates.items()}
    if 'b0' in estimates and 'p' not in estimates:
        estimates['p'] = 1 / check_b0("estimates['b0']", estimates['b0'])
    # Estimates given in initial_state by label take precedence.
    given = set(initial_state or {})
    for k, key in enumerate(_ESTIMATE_KEYS):
        if loop.state_labels[offset + k] not in given:
            x0[offset + k] = estimates.get(key, NOMINAL_ESTIMATES[key])
    return x0


def simulate(loop, timepts, v, *, params=None, estimates=None,
             initial_state=None, state_bounds=None,
             step_budget=DEFAULT_STEP_BUDGET, solve_ivp_method=DEFAULT_SOLVER,
             solve_ivp_kwargs=None, use_fast_path=True):
    """Simulate a closed loop over `timepts` for a set-point `v`.

    Parameters
    ----------
    loop : InterconnectedSystem
        A loop from `adaptive_loop`, `pid_loop` or `closed_loop`.
    timepts : array_like
        Increasing time points [s]; the response is reported at these.
    v : float or array_like
        Desired angle [rad], constant or one value per time point (linearly
        interpolated in between: give a sample on each edge of a step).
    params : dict, optional
        Overrides of any parameter of the loop's blocks, by name (true
        plant ``a1..a5, b0``, gains ``c1, ..., kp, Ti, pid_kp, ...``).
    estimates : dict, optional
        Initial estimates with any of the keys ``a1, a2, b0, p``.  Missing
        ones default to the nominal model's values (`NOMINAL_ESTIMATES`),
        except ``p`` which defaults to ``1/b0`` of the given ``b0``.
    initial_state : dict, optional
        Initial values by the loop's state labels (e.g. ``'arm_theta'``);
        all other states start at zero.
    state_bounds : dict, optional
        Bounds by state label overriding the blocks' own (the arm's 100 rad
        and 1000 rad/s, the motor's 1000 A, the PI integrator's 10 kV;
        `GENERIC_STATE_BOUND` for the others).  A state past its bound, a
        non-finite state or a stalled solver ends the run with
        `DivergenceError`.
    step_budget : int, optional
        Most solver steps the run may take: a run whose steps shrink so
        far that it would need more (a step-size collapse) stops with
        `DivergenceError`.
    solve_ivp_method : str, optional
        Method of `scipy.integrate.solve_ivp`; LSODA copes with the stiff
        motor.
    solve_ivp_kwargs : dict, optional
        Options of `scipy.integrate.solve_ivp`; `DEFAULT_TOLERANCES`
        unless given.
    use_fast_path : bool, optional
        Integrate through `systems.fast` (the same equations as
        `control.input_output_response`, several times faster: one
        evaluation per block per call, outputs rebuilt in one vectorized
        pass).  A loop it cannot compile falls back to python-control with
        a warning that gives the reason; False always uses python-control.

    Returns
    -------
    TimeResponseData
        Outputs addressed by name, e.g. ``resp.outputs['theta']``.

    Raises
    ------
    UnknownNameError
        For a name in `params`, `estimates`, `initial_state` or
        `state_bounds` that the loop does not have (python-control would
        ignore it silently).
    DivergenceError
        When the run diverges (see `state_bounds`): at the step where it
        happens, with the time, the state and the likely causes.
    SimulationError
        When the solver fails, with its message, or an output is not
        finite.
    ValueError, TypeError
        For a parameter value its block refuses (see `validate_params`),
        estimates given to a loop without an adaptive law, or time points
        and set-points of the wrong shape or not finite.
    """
    timepts, v = _time_and_setpoint(timepts, v)
    params = dict(params or {})
    validate_params(loop, params)
    x0 = _initial_state(loop, estimates, initial_state)
    kwargs = {**DEFAULT_TOLERANCES, **(solve_ivp_kwargs or {})}
    guard = _DivergenceGuard(loop, timepts[0], timepts[-1],
                             dict(state_bounds or {}), step_budget)
    try:
        resp = _integrate(loop, timepts, v, x0, params, solve_ivp_method,
                          kwargs, use_fast_path, guard)
    except DivergenceError:
        raise
    except RuntimeError as error:
        raise _simulation_error(loop, error) from error
    _check_finite_outputs(resp)
    return resp


def simulate_batch(loop, timepts, v, variants, *, estimates=None,
                   initial_state=None, state_bounds=None,
                   step_budget=DEFAULT_STEP_BUDGET,
                   solve_ivp_method=DEFAULT_SOLVER, solve_ivp_kwargs=None,
                   batch_size=None, return_exceptions=False):
    """Simulate a loop on many parameter variants, integrated together.

    Each response is the one `simulate` gives for that variant, to the
    solver's tolerance: the variants are integrated as one system (block
    functions broadcast over a variant axis, `systems.fast`), in which
    each passes an error test at least as strict as alone.  Every variant
    is checked as `simulate` checks a run: one that diverges or fails is
    rerun alone and gets the error `simulate` would raise.

    Parameters
    ----------
    loop : InterconnectedSystem
        A loop from `adaptive_loop`, `pid_loop` or `closed_loop`.
    timepts, v : array_like
        Time points and set-point, as for `simulate`, shared by all.
    variants : sequence of dict
        Parameter overrides of each variant, as `simulate`'s `params`.
    estimates, initial_state, state_bounds, step_budget : optional
        As for `simulate`, shared by all variants.
    solve_ivp_method, solve_ivp_kwargs : optional
        As for `simulate` (solve_ivp's ``events``, ``dense_output`` and
        ``args`` are not available in a batch).
    batch_size : int, optional
        Variants per integration; by default chosen by measurement (see
        `systems.fast.CompiledLoop.simulate_batch`): a variant runs alone
        first, and batches that would cost more than running their
        variants apart (very different step sizes) are cut down.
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
        gives its index).
    DivergenceError, SimulationError
        For a failed variant, unless `return_exceptions`.
    """
    timepts, v = _time_and_setpoint(timepts, v)
    variants = [dict(variant or {}) for variant in variants]
    validate_variants(loop, variants)
    x0 = _initial_state(loop, estimates, initial_state)
    kwargs = {**DEFAULT_TOLERANCES, **(solve_ivp_kwargs or {})}
    refused = sorted(fast.SOLVE_IVP_ONLY & set(kwargs))
    if refused:
        raise ValueError(f"solve_ivp options {refused} are not available "
                         "in a batch: use simulate")
    bounds = dict(state_bounds or {})

    def new_guard():
        return _DivergenceGuard(loop, timepts[0], timepts[-1], bounds,
                                step_budget)

    new_guard()                                 # checks the bound names
    compiled = _compiled(
        loop, 'simulating the variants one by one with python-control',
        stacklevel=3)
    if compiled is None:
        results = []
        for variant in variants:
            try:
                results.append(simulate(
                    loop, timepts, v, params=variant, estimates=estimates,
                    initial_state=initial_state, state_bounds=state_bounds,
                    step_budget=step_budget,
                    solve_ivp_method=solve_ivp_method,
                    solve_ivp_kwargs=solve_ivp_kwargs, use_fast_path=False))
            except (DivergenceError, SimulationError) as failure:
                results.append(failure)
    else:
        results = compiled.simulate_batch(
            timepts, v, x0, variants, t_eval=timepts,
            solve_ivp_method=solve_ivp_method, solve_ivp_kwargs=kwargs,
            batch_size=batch_size, return_exceptions=True,
            new_step_check=new_guard)
        results = [_checked(loop, result) for result in results]
    if not return_exceptions:
        for result in results:
            if isinstance(result, Exception):
                raise result
    return results


def _checked(loop, result):
    """A batch's result for one variant as `simulate` would give it."""
    if isinstance(result, RuntimeError) and not isinstance(
            result, DivergenceError | SimulationError):
        error = _simulation_error(loop, result)
        error.__cause__ = result
        return error
    if isinstance(result, Exception):
        return result
    try:
        _check_finite_outputs(result)
    except SimulationError as error:
        return error
    return result


def _simulation_error(loop, error):
    """The SimulationError for a solver's RuntimeError."""
    # python-control says 'solve_ivp failed: <the solver's message>', or
    # 'algebraic loop detected', also when a signal is NaN (which its
    # fixed-point sweep over the blocks' outputs never settles).
    reason = str(error)
    if 'algebraic loop' in reason:
        reason = ("no consistent signals: an algebraic loop, or a signal "
                  "that became non-finite (NaN)")
    return SimulationError(f"simulation of '{loop.name}' failed: {reason}. "
                           f"{_LIKELY_CAUSES}")


def _compiled(loop, fallback, stacklevel):
    """`fast.compile_loop(loop)`, or None with a warning naming `fallback`."""
    try:
        return fast.compile_loop(loop)
    except fast.NotCompilableError as error:
        warnings.warn(f"fast path not applicable to '{loop.name}' "
                      f"({error.reason}); {fallback}", stacklevel=stacklevel)
        return None


def _time_and_setpoint(timepts, v):
    """Checked time points and set-point arrays."""
    timepts = np.asarray(timepts, dtype=float)
    if timepts.ndim != 1 or timepts.size < 2 or not np.all(
            np.isfinite(timepts)) or np.any(np.diff(timepts) <= 0):
        raise ValueError("timepts must be a 1-D array of at least two "
                         "finite, strictly increasing times")
    v = np.broadcast_to(np.asarray(v, dtype=float), timepts.shape) \
        if np.ndim(v) == 0 else np.asarray(v, dtype=float)
    if v.shape != timepts.shape:
        raise ValueError(f"v must be a scalar or have one value per time "
                         f"point ({timepts.size}), got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError("v must be finite (no NaN or infinite set-points)")
    return timepts, v


def _integrate(loop, timepts, v, x0, params, method, kwargs, use_fast_path,
               guard):
    """The response, by the fast path where it applies.

    The fast path runs the guard after every step in its own stepping
    loop; python-control gets it as a solve_ivp event (the same checks,
    with the event machinery's cost).
    """
    compiled = _compiled(loop, 'using python-control', stacklevel=4) \
        if use_fast_path else None
    if compiled is not None:
        return compiled.simulate(
            timepts, v, x0, params=params, t_eval=timepts,
            solve_ivp_method=method, solve_ivp_kwargs=kwargs,
            step_check=guard)
    kwargs = {**kwargs,
              'events': fast.with_step_check(guard, kwargs.get('events'))}
    return ct.input_output_response(
        loop, timepts, v, x0, params=params, t_eval=timepts,
        solve_ivp_method=method, solve_ivp_kwargs=kwargs)


def _check_finite_outputs(resp):
    outputs = np.asarray(resp.outputs).reshape(len(resp.output_labels), -1)
    bad = ~np.isfinite(outputs)
    if bad.any():
        row, col = (int(k[0]) for k in np.nonzero(bad))
        raise SimulationError(
            f"output '{resp.output_labels[row]}' is not finite at t = "
            f"{resp.time[col]:.4g} s. {_LIKELY_CAUSES}")
