"""The record of a run's accepted steps, which `runtime.integrate` keeps
where a run is reported at its solver's steps (``resolve_extremes``).

Each row is ``[t, kind, *x]``: kind `STEP` for the end of an accepted
step (or the state just after an event), `LEFT` for the state just
before an event, at its instant.
"""

import numpy as np
from numba import njit

__all__ = ['record_step', 'STEP', 'LEFT']

#: Kinds of the rows: a step's end (or the state just after an event),
#: the state just before an event.
STEP, LEFT = 0.0, 1.0


@njit(cache=True)
def record_step(R, recorded, t, kind, yd):
    """`R` with the row ``[t, kind, *yd]`` at `recorded` (grown twice as
    large where full); the caller counts the row.

    Written with loops, not slices, and returning the array alone: a
    slice assignment and a tuple returned more than doubled the time
    numba takes to compile `runtime.integrate` cold (7.2 s against 3.1
    s; 2.5 s without a record, ``python benchmarks/bench_simulate.py``
    prints the compile times).
    """
    if recorded == R.shape[0]:
        grown = np.empty((2 * R.shape[0], R.shape[1]))
        for row in range(recorded):
            for column in range(R.shape[1]):
                grown[row, column] = R[row, column]
        R = grown
    R[recorded, 0] = t
    R[recorded, 1] = kind
    for i in range(yd.shape[0]):
        R[recorded, i + 2] = yd[i]
    return R
