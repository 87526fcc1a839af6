"""Checks of a simulation's arguments, before anything is simulated.

One place for the rules that `simulate`, `simulate_batch`,
`simulate_with_change`, the sweeps and the fast path apply to what a user
gives them: the loop, the time grid, the inputs, parameter overrides,
state bounds, step budgets and batch sizes.  Each check names the
argument at fault and says what it must be, where numpy or scipy would
answer in their own words, or not at all.
"""

import numbers

import control as ct
import numpy as np

import blocks

from .errors import UnknownNameError

__all__ = ['check_loop', 'check_system', 'time_grid', 'input_signals',
           'time_and_setpoint', 'validate_params', 'validate_variants',
           'check_state_bounds', 'check_count', 'MIN_SPAN']

#: Shortest time span a run may have [s].  LSODA squares the span when it
#: chooses its first step: below sqrt(smallest normal double) = 1.5e-154
#: s the square underflows to zero and it never leaves t0 (measured on
#: the PID loop: spans of 1e-150 s run, of 1e-155 s and less stall).
MIN_SPAN = 1e-150

#: Ulps of the times that the span must at least cover: the solvers'
#: smallest step is 10 ulps (scipy), LSODA needs 2 * eps * |t| to start.
_SPAN_ULPS = 100


def check_system(loop, name='loop'):
    """`loop` if it is a continuous-time python-control system, else raise.

    Raises
    ------
    TypeError
        For anything that is not a `control.NonlinearIOSystem` (a string,
        a name; a transfer function: ``ct.ss`` makes it one).
    ValueError
        For a discrete-time system.
    """
    if isinstance(loop, ct.TransferFunction):
        raise TypeError(
            f"{name} must be a python-control system with states (a loop "
            f"from systems.closed_loop(...), say), got the transfer "
            f"function '{loop.name}'; ct.ss(...) makes it a state-space "
            "system, and systems.closed_loop takes it as a controller")
    if not isinstance(loop, ct.NonlinearIOSystem):
        raise TypeError(
            f"{name} must be a python-control system (a loop from "
            f"systems.adaptive_loop(), pid_loop(), closed_loop() or "
            f"ct.interconnect), got {type(loop).__name__} {loop!r:.60}")
    if not ct.isctime(loop):
        raise ValueError(f"{name} '{loop.name}' is discrete time; the "
                         "simulations here integrate continuous time")
    return loop


def check_loop(loop):
    """Check a loop as `closed_loop` checks the loops it builds.

    For a user's own ``ct.interconnect``: its blocks may not have a
    parameter of the same name that they do not both declare shared, or
    share with different values (python-control keeps one value for all
    of them, silently), and every parameter value the loop holds must pass
    its block's rule.  `simulate` and `simulate_batch` apply it to every
    loop they run.

    Parameters
    ----------
    loop : NonlinearIOSystem
        Usually an `InterconnectedSystem`; a single block passes trivially.

    Returns
    -------
    NonlinearIOSystem
        `loop`, checked.

    Raises
    ------
    TypeError, ValueError
        As `check_system` for something that is not a continuous-time
        python-control system; for a parameter value its block refuses.
    blocks.ParameterClashError
        A `ValueError` naming the parameter and both blocks; the way out is
        `blocks.prefixed`.
    """
    check_system(loop)
    if isinstance(loop, ct.InterconnectedSystem):
        blocks.check_parameter_clashes(loop)
        validate_params(loop, loop.params)
    return loop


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
    """Checked time points and the set-point ``v`` on them, both 1-D."""
    timepts = time_grid(timepts)
    return timepts, input_signals(v, timepts)[0]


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
        ignore it silently), listing the valid ones and suggesting the
        closest.
    ValueError, TypeError
        For a value that breaks the rule of a block that has the name
        (e.g. a gain that is not positive, ``Gamma`` not symmetric positive
        definite, ``b0 == 0``, anything not finite), naming the parameter.
    """
    if not isinstance(params, dict):
        raise TypeError(f"params must be a dict of parameter values by "
                        f"name, got {params!r:.60}")
    names = blocks.parameter_names(loop)
    unknown = sorted(set(params) - names)
    if unknown:
        raise UnknownNameError(f"parameter of loop '{loop.name}'", unknown,
                               names)
    leaves = blocks.leaf_blocks(loop.syslist) if isinstance(
        loop, ct.InterconnectedSystem) else [loop]
    for block in leaves:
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
