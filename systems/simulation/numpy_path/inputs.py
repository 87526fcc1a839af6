"""A run's time points, inputs and initial state, and python-control's
linear interpolation of the inputs.

Time points and inputs are checked by `systems.loops.checks`, the one place
for those rules.
"""

import bisect

import numpy as np

from systems.simulation.arguments import input_signals, time_grid

__all__ = ['times', 'loop_inputs', 'one_state', 'initial_states',
           'interpolate', 'input_at']


def times(timepts):
    """Checked time points (`systems.simulation.arguments.time_grid`)."""
    return time_grid(timepts)


def loop_inputs(inputs, labels, T):
    """Inputs of shape (ninputs, len(T)) (`validation.input_signals`)."""
    return input_signals(inputs, T, labels=list(labels))


def one_state(x0, n):
    """One initial state of n entries from a scalar or a vector."""
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    if x0.size == 1:
        return np.full(n, x0[0])
    if x0.size != n:
        raise ValueError(f"initial_state must have {n} entries, got "
                         f"{x0.size}")
    return x0.copy()


def initial_states(x0, n, N):
    """N initial states (N, n): one shared, or one per variant."""
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim == 2:
        if x0.shape != (N, n):
            raise ValueError(f"initial_state must be one state or of "
                             f"shape ({N}, {n}), got {x0.shape}")
        return x0.copy()
    return np.tile(one_state(x0, n), (N, 1))


def interpolate(T, U, t):
    """python-control's linear interpolation of the inputs, vectorized.

    The same operations as ``input_output_response``'s ``ufun``, so the
    values are the same to the last bit.
    """
    idx = np.clip(np.searchsorted(T, t, side='left'), 1, len(T) - 1)
    dt = (t - T[idx - 1]) / (T[idx] - T[idx - 1])
    return U[..., idx - 1] * (1. - dt) + U[..., idx] * dt


def input_at(T, U):
    """`interpolate` at one time, without numpy's per-call overhead.

    Returns ``at(t) -> list of floats``: Python float arithmetic is the
    same IEEE arithmetic as numpy's, so the values are the same bits.
    """
    Tlist, Ucols, last = T.tolist(), U.T.tolist(), T.size - 1

    def at(t):
        k = min(max(bisect.bisect_left(Tlist, t), 1), last)
        dt = (t - Tlist[k - 1]) / (Tlist[k] - Tlist[k - 1])
        return [a * (1. - dt) + b * dt
                for a, b in zip(Ucols[k - 1], Ucols[k], strict=True)]

    return at
