"""Tracking and effort metrics of one closed-loop response."""

from typing import NamedTuple

import control as ct
import numpy as np
from scipy.integrate import trapezoid

from systems.loops.signals import (
    STEPS_ATTRIBUTE,
    moves,
    signal,
    signals_of,
)

__all__ = ['metrics', 'split_moves', 'move_metrics', 'lyapunov_rises',
           'identity_residual', 'Rise', 'SETTLING_BAND', 'RISE_FLOOR']

#: Settling band, as a fraction of the size of the last set-point move.
SETTLING_BAND = 0.02


def _last_move(t, signals):
    """Start time, start value and size of the last set-point move
    (`systems.loops.signals.moves`)."""
    v = signals['v']
    last = moves(t, v, signals['theta'], signals.jumps.get('v'))[-1]
    return t[last.first], last.origin, v[-1] - last.origin


def _settling_and_overshoot(t, theta, start, origin, size):
    """Settling time and overshoot [%] of the move `origin` -> `origin+size`.

    By `control.step_info` on the angle relative to the move's origin,
    ``theta - origin`` against its final value `size`, timed from the
    move's start: its band ``|y/yfinal - 1| < SettlingTimeThreshold`` is
    then the band of `SETTLING_BAND` times the move's size around the
    final set-point, and its overshoot the excursion past the set-point
    relative to the move's size.  Two cases step_info does not cover: an
    angle still outside the band at the end of the record (step_info
    gives nan; here ``inf``, "not settled"), and one that never reaches
    90 % of the move (step_info's rise time has no sample to start from,
    and it raises): not settled, no overshoot.
    """
    after = t >= start
    y, timepts = theta[after] - origin, t[after] - start
    if not np.any(np.sign(size) * (y - 0.9 * size) >= 0):
        return np.inf, 0.0
    info = ct.step_info(y, timepts, yfinal=size,
                        SettlingTimeThreshold=SETTLING_BAND)
    settling = info['SettlingTime']
    return (np.inf if np.isnan(settling) else settling), info['Overshoot']


def metrics(resp):
    """Tracking and effort metrics of a closed-loop response.

    Parameters
    ----------
    resp : TimeResponseData
        A response of a loop with outputs ``theta`` and ``yr`` and input
        ``v``; ``i`` and ``u`` are used where present.

    Returns
    -------
    dict
        ``iae``, ``ise``, ``itae``: integrals of ``|e|``, ``e^2`` and
        ``t*|e|`` for the tracking error ``e = theta - yr`` (trapezoidal
        rule over the response's time points); ``max_abs_error`` [rad];
        ``settling_time`` [s]: time from the start of the last set-point
        move until ``theta`` stays within `SETTLING_BAND` of that move's
        size around the final set-point (``inf`` if it never does within the
        record, 0 for a move of size zero); ``overshoot`` [%]: largest
        excursion past the final set-point in the direction of the last
        move, relative to its size (both by `control.step_info` on
        ``theta`` minus the move's origin, timed from the move's start,
        for which its definitions are these; it does not cover an angle
        that never reaches 90 % of the move: not settled, no overshoot);
        ``peak_current`` and ``rms_current``
        [A]; ``peak_voltage`` [V] (``nan`` without a voltage, e.g. with an
        ideal current).
    """
    t, outputs = signals_of(resp)
    theta, error = outputs['theta'], outputs['theta'] - outputs['yr']

    start, origin, size = _last_move(t, outputs)
    if size == 0:
        settling, overshoot = 0.0, 0.0
    else:
        settling, overshoot = _settling_and_overshoot(t, theta, start,
                                                      origin, size)

    current = outputs.get('i', np.full_like(t, np.nan))
    voltage = outputs.get('u', np.full_like(t, np.nan))
    duration = t[-1] - t[0]
    values = {
        'iae': trapezoid(np.abs(error), t),
        'ise': trapezoid(error**2, t),
        'itae': trapezoid(t * np.abs(error), t),
        'max_abs_error': np.max(np.abs(error)),
        'settling_time': settling,
        'overshoot': overshoot,
        'peak_current': np.max(np.abs(current)),
        'rms_current': np.sqrt(trapezoid(current**2, t) / duration),
        'peak_voltage': np.max(np.abs(voltage)),
    }
    return {key: float(value) for key, value in values.items()}


def split_moves(resp):
    """The response cut into one piece per set-point move.

    Each piece starts where a move starts (`systems.loops.signals.moves`:
    at a step's instant for a set-point given as steps, else at the last
    sample before ``v`` changes, so that `systems.metrics` sees the move
    as that piece's last) and ends before the next move starts; the
    first starts at the record's start.

    Parameters
    ----------
    resp : TimeResponseData
        A response with input ``v``.

    Returns
    -------
    list of TimeResponseData
        The pieces, with the outputs and input ``v`` of `resp`.
    """
    t, signals = signals_of(resp)
    v, jumps = signals['v'], signals.jumps.get('v')
    found = moves(t, v, signals['theta'], jumps)
    # A piece ends where the next move starts: at the sample before the
    # next ramp (a ramp's first sample, still at the old level), or before
    # the next jump's instant.
    ends = [m.stop - (jumps is not None) for m in found[:-1]] + [t.size - 1]
    outputs = np.vstack([signals[label] for label in resp.output_labels])
    steps = getattr(resp, STEPS_ATTRIBUTE, None)
    pieces = []
    for a, b in zip([m.first for m in found], ends, strict=True):
        piece = ct.TimeResponseData(
            t[a:b + 1], outputs[:, a:b + 1], inputs=v[np.newaxis, a:b + 1],
            output_labels=resp.output_labels, input_labels=['v'])
        if steps is not None:
            setattr(piece, STEPS_ATTRIBUTE, steps)
        pieces.append(piece)
    return pieces


def move_metrics(resp):
    """`metrics` of each set-point move of a response (see `split_moves`).

    `metrics` gives the settling time and overshoot of a response's last
    move; this list has them for every move, in order (the other keys
    are those of each move's piece of the record).
    """
    return [metrics(piece) for piece in split_moves(resp)]


def identity_residual(resp, relative=True):
    """How far the design's Lyapunov identity is off.

    With an ideal current ``V2(t) - V2(0) + integral of (c1 z1^2 + c2
    z2^2 + |eps|^2/d1)`` vanishes (docs/derivation.md); the monitor
    outputs V2 (``V``) and the integral (``dissipated``).

    Parameters
    ----------
    resp : TimeResponseData
        A response of an adaptive loop with its monitor.
    relative : bool, optional
        True (default): relative to V2(0); False: as it is.

    Returns
    -------
    float
        ``max |V(t) + dissipated(t) - V(0)|`` over the record (divided by
        ``V(0)`` if `relative`): the solver's accuracy with an ideal
        current, the current loop's effect with the motor and PI loop.

    Raises
    ------
    ValueError
        For `relative` when V2(0) is 0 (estimates that start at the true
        values, no initial error): there is nothing to be relative to.
    """
    V = signal(resp, 'V')
    largest = float(np.max(np.abs(V + signal(resp, 'dissipated')
                                  - V[0])))
    if not relative:
        return largest
    if not V[0] > 0:
        raise ValueError(f"V2(0) is {V[0]!r}, nothing to be relative to "
                         "(estimates at the true values and no initial "
                         "error): use relative=False")
    return largest / float(V[0])


#: Default floor of `lyapunov_rises`, relative to the largest ``|V|``:
#: changes below it are the solver's rounding at the default tolerances
#: (rtol 1e-8), not rises.
RISE_FLOOR = 1e-9


class Rise(NamedTuple):
    """A stretch of samples over which the Lyapunov function rises.

    Attributes
    ----------
    start, end : float
        First and last sample of the stretch [s].
    amount : float
        ``V(end) - V(start)``.
    largest_step : float
        The largest rise between two consecutive samples of the stretch.
    largest_step_time : float
        The sample that ends that largest rise [s].
    """

    start: float
    end: float
    amount: float
    largest_step: float
    largest_step_time: float


def lyapunov_rises(resp, floor=None):
    """Where and by how much the Lyapunov function V2 rises.

    With an ideal current the design guarantees ``V2' <= 0``: no rise.
    With the motor and the PI current loop ``V2`` may rise (the term
    ``(b0/d1) eps' P0 e2 (i - i_ref)`` has no sign).

    Parameters
    ----------
    resp : TimeResponseData
        A response with output ``V`` (the monitor's V2).
    floor : float, optional
        Rises between two samples of at most `floor` are not counted
        (default `RISE_FLOOR` times the largest ``|V|``).

    Returns
    -------
    list of Rise
        One per maximal run of consecutive samples over which ``V`` rises
        by more than `floor` from one sample to the next, in time order.
    """
    t = np.asarray(resp.time)
    V = signal(resp, 'V')
    floor = RISE_FLOOR * np.max(np.abs(V)) if floor is None else floor
    rising = np.diff(V) > floor
    edges = np.flatnonzero(np.diff(np.concatenate(
        [[False], rising, [False]]).astype(int)))
    stretches = []
    for first, last in zip(edges[::2], edges[1::2], strict=True):
        steps = np.diff(V[first:last + 1])
        k = int(np.argmax(steps))
        stretches.append(Rise(float(t[first]), float(t[last]),
                              float(V[last] - V[first]), float(steps[k]),
                              float(t[first + k + 1])))
    return stretches
