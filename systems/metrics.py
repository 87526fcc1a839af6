"""Tracking and effort metrics of one closed-loop response."""

import control as ct
import numpy as np
from scipy.integrate import trapezoid

__all__ = ['metrics', 'split_moves', 'move_metrics', 'SETTLING_BAND']

#: Settling band, as a fraction of the size of the last set-point move.
SETTLING_BAND = 0.02


def _last_move(t, v, theta):
    """Start time, start value and size of the last set-point move."""
    changes = np.flatnonzero(np.diff(v) != 0)
    if changes.size == 0:
        return t[0], theta[0], v[-1] - theta[0]
    # A step between two samples is a ramp between them (python-control
    # interpolates inputs linearly): the move starts at the earlier one.
    # Consecutive changing samples (a ramp) belong to the same move.
    breaks = np.flatnonzero(np.diff(changes) != 1)
    first = changes[breaks[-1] + 1] if breaks.size else changes[0]
    return t[first], v[first], v[-1] - v[first]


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
        move, relative to its size; ``peak_current`` and ``rms_current``
        [A]; ``peak_voltage`` [V] (``nan`` without a voltage, e.g. with an
        ideal current).
    """
    t = np.asarray(resp.time)
    # Plain arrays: python-control's NamedSignal would leak into the dict.
    outputs = {label: np.asarray(resp.outputs[label])
               for label in resp.output_labels}
    theta, error = outputs['theta'], outputs['theta'] - outputs['yr']
    v = np.broadcast_to(resp.inputs['v'], t.shape) \
        if np.ndim(resp.inputs['v']) == 0 else np.asarray(resp.inputs['v'])

    start, _, size = _last_move(t, v, theta)
    after = t >= start
    deviation = theta[after] - v[-1]
    if size == 0:
        settling, overshoot = 0.0, 0.0
    else:
        outside = np.flatnonzero(np.abs(deviation) > SETTLING_BAND * abs(size))
        if outside.size == 0:
            settling = 0.0
        elif outside[-1] == deviation.size - 1:
            settling = np.inf
        else:
            settling = t[after][outside[-1] + 1] - start
        overshoot = max(0.0, 100 * np.max(np.sign(size) * deviation)
                        / abs(size))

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

    Each piece starts at the last sample before a step of ``v`` (so that
    `systems.metrics` sees the step as that piece's last move) and ends at
    the last sample before the next step; the first starts at t = 0.

    Parameters
    ----------
    resp : TimeResponseData
        A response with input ``v``.

    Returns
    -------
    list of TimeResponseData
        The pieces, with the outputs and input ``v`` of `resp`.
    """
    t = np.asarray(resp.time)
    v = np.broadcast_to(resp.inputs['v'], t.shape)
    steps = np.flatnonzero(np.diff(v) != 0)
    edges = [0, *steps, t.size - 1]
    outputs = np.vstack([resp.outputs[label] for label in resp.output_labels])
    return [ct.TimeResponseData(
        t[a:b + 1], outputs[:, a:b + 1], inputs=v[np.newaxis, a:b + 1],
        output_labels=resp.output_labels, input_labels=['v'])
        for a, b in zip(edges[:-1], edges[1:], strict=True)]


def move_metrics(resp):
    """`metrics` of each set-point move of a response (see `split_moves`)."""
    return [metrics(piece) for piece in split_moves(resp)]
