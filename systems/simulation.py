"""Simulation of the closed loops, with the checks python-control omits."""

import control as ct
import numpy as np

import blocks
from blocks.checks import check_params

from .errors import UnknownNameError
from .parameters import NOMINAL_ESTIMATES

__all__ = ['simulate', 'validate_params', 'takes_estimates', 'DEFAULT_SOLVER',
           'DEFAULT_TOLERANCES']

#: LSODA switches to a stiff (BDF) method when the motor's 5 ms armature
#: time constant and the 1 ms current loop make the problem stiff, and
#: runs non-stiff (Adams) otherwise; it needs no Jacobian from us.
DEFAULT_SOLVER = 'LSODA'

#: Tight enough for the Lyapunov identity to hold to about 1e-6.
DEFAULT_TOLERANCES = {'rtol': 1e-8, 'atol': 1e-10}

_ESTIMATE_KEYS = ('a1', 'a2', 'b0', 'p')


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
    unknown = sorted(set(params) - set(loop.params))
    if unknown:
        raise UnknownNameError(f"parameter of loop '{loop.name}'", unknown,
                               loop.params)
    for block in loop.syslist:
        check_params(block, params)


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
    if 'b0' in estimates and 'p' not in estimates:
        estimates['p'] = 1 / estimates['b0']
    # Estimates given in initial_state by label take precedence.
    given = set(initial_state or {})
    for k, key in enumerate(_ESTIMATE_KEYS):
        if loop.state_labels[offset + k] not in given:
            x0[offset + k] = estimates.get(key, NOMINAL_ESTIMATES[key])
    return x0


def simulate(loop, timepts, v, *, params=None, estimates=None,
             initial_state=None, solve_ivp_method=DEFAULT_SOLVER,
             solve_ivp_kwargs=None):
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
    solve_ivp_method : str, optional
        Method of `scipy.integrate.solve_ivp`; LSODA copes with the stiff
        motor.
    solve_ivp_kwargs : dict, optional
        Options of `scipy.integrate.solve_ivp`; `DEFAULT_TOLERANCES`
        unless given.

    Returns
    -------
    TimeResponseData
        Outputs addressed by name, e.g. ``resp.outputs['theta']``.

    Raises
    ------
    UnknownNameError
        For a name in `params`, `estimates` or `initial_state` that the
        loop does not have (python-control would ignore it silently).
    ValueError, TypeError
        For a parameter value its block refuses (see `validate_params`),
        estimates given to a loop without an adaptive law, or time points
        and set-points of the wrong shape or not finite.
    """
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

    params = dict(params or {})
    validate_params(loop, params)
    x0 = _initial_state(loop, estimates, initial_state)
    kwargs = {**DEFAULT_TOLERANCES, **(solve_ivp_kwargs or {})}
    return ct.input_output_response(
        loop, timepts, v, x0, params=params, t_eval=timepts,
        solve_ivp_method=solve_ivp_method, solve_ivp_kwargs=kwargs)
