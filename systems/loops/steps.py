"""A set-point given as steps: exact jumps, not ramps between samples.

python-control interpolates an input linearly between the given time
points, so a jump becomes a ramp one spacing long, and a result then
depends on the spacing.  A `Steps` is a piecewise-constant signal with
its jump times: `systems.simulate` stops the integration at every jump
and restarts it with the new level (on every route), and a value at a
jump instant is the value just after it.  Read as an array (``np.asarray``,
what python-control reads), it gives its samples on its grid: the old
ramps, for python-control's own functions; numpy's functions and the
array's own methods (``v.max()``, ``v[k]``) read those samples too.
"""

import numpy as np
from numpy.lib.mixins import NDArrayOperatorsMixin

__all__ = ['Steps']


def _float_vector(name, value):
    array = np.asarray(value)
    if array.dtype.kind not in 'iuf' or array.ndim != 1 or array.size == 0 \
            or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be a non-empty 1-D sequence of "
                         f"finite real numbers, got {value!r:.60}")
    return array.astype(float)


class Steps(NDArrayOperatorsMixin):
    """A piecewise-constant signal: ``levels[k]`` from ``times[k]`` on.

    Right-continuous: at ``times[k]`` it is ``levels[k]`` already; before
    ``times[0]``, ``levels[0]``.

    Parameters
    ----------
    times : sequence of float
        Strictly increasing times [s] at which the levels begin.
    levels : sequence of float
        The value from each time on.
    grid : sequence of float, optional
        Time points at which it is read as an array (`setpoint_steps`
        gives its own); without one, ``np.asarray`` refuses.

    Attributes
    ----------
    times, levels : ndarray
    grid : ndarray or None
    """

    def __init__(self, times, levels, grid=None):
        times = _float_vector('times', times)
        levels = _float_vector('levels', levels)
        if times.size != levels.size:
            raise ValueError(f"Steps needs one level per time, got "
                             f"{times.size} times and {levels.size} levels")
        if np.any(np.diff(times) <= 0):
            raise ValueError("the times of Steps must be strictly "
                             "increasing")
        self.times, self.levels = times, levels
        self.grid = None if grid is None else _float_vector('grid', grid)
        for array in (self.times, self.levels, self.grid):
            if array is not None:
                array.flags.writeable = False

    def at(self, t):
        """The value at times `t` (just after a jump, at its instant)."""
        index = np.searchsorted(self.times, np.asarray(t, dtype=float),
                                side='right') - 1
        return self.levels[np.maximum(index, 0)]

    def jumps(self, t0, tf):
        """The times in ``(t0, tf]`` where the value changes."""
        changes = self.times[1:][np.diff(self.levels) != 0]
        return changes[(changes > t0) & (changes <= tf)]

    def on(self, grid):
        """The same steps, read as an array on another grid."""
        return Steps(self.times, self.levels, grid)

    def __array__(self, dtype=None, copy=None):
        if self.grid is None:
            raise TypeError(
                "a Steps without a grid has no samples to give as an "
                "array: give it one (steps.on(timepts)) or read it at "
                "times (steps.at(t))")
        return self.at(self.grid).astype(dtype or float)

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        inputs = [np.asarray(x) if isinstance(x, Steps) else x
                  for x in inputs]
        return getattr(ufunc, method)(*inputs, **kwargs)

    def __len__(self):
        return len(np.asarray(self))

    def __getitem__(self, index):
        return np.asarray(self)[index]

    def __iter__(self):
        return iter(np.asarray(self))

    def __getattr__(self, name):
        # The samples' own (``v.max()``, ``v.reshape(1, -1)``, ``v.size``):
        # where a set-point was an array before, it still reads as one.
        if name.startswith('_') or self.__dict__.get('grid') is None:
            raise AttributeError(f"'Steps' object has no attribute {name!r}")
        return getattr(np.asarray(self), name)

    def __reduce__(self):
        return Steps, (self.times, self.levels, self.grid)

    def __repr__(self):
        pairs = ', '.join(f'{t:g} s: {v:g}' for t, v in
                          zip(self.times[:6], self.levels[:6], strict=True))
        more = ', ...' if self.times.size > 6 else ''
        return f"Steps({pairs}{more})"
