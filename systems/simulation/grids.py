"""Time grids refined so that a response resolves what happens between
its time points.

`refine` is the grid on which `systems.verify` and `systems.worst_case`
evaluate margins on a route that does not report its solver's steps (and
`systems.simulate` reports a run with ``resolve_extremes`` on such a
route): the given time points, refined to a stated resolution, with the
instants where a run restarts besides.
"""

import math

import numpy as np

import blocks
from systems.loops.steps import Steps
from systems.simulation.arguments import time_and_setpoint
from systems.simulation.schedule import SNAP, restart_instants

__all__ = ['refine', 'resolved', 'steps_suffice', 'divisions',
           'RESOLUTION']

#: Default resolution of the output grid on which margins are evaluated
#: [s]: half the nominal current loop's time constant.
RESOLUTION = 0.5e-3


def refine(timepts, v, resolution=RESOLUTION, instants=()):
    """Time points refined to `resolution`, and `v` interpolated on them.

    Parameters
    ----------
    timepts, v : array_like
        As `simulate` takes them (checked as it checks them).
    resolution : float or None
        Largest spacing of the refined grid [s]; None keeps `timepts`.
    instants : array_like, optional
        Times [s] the grid must hold besides (those within the span): the
        restarts of a run (`systems.simulation.schedule.
        restart_instants`), where a sampled command or the set-point
        jumps.

    Returns
    -------
    timepts : ndarray
        Every given time point, in each interval the fewest evenly spaced
        points that make the spacing at most `resolution`, and every one
        of `instants` (one within `SNAP` of a grid point is that point).
    v : ndarray or Steps
        `v` linearly interpolated (the input `simulate` would apply
        anyway); a set-point given as steps stays the same steps, on the
        new grid.
    """
    given = v if isinstance(v, Steps) else None
    timepts, v = time_and_setpoint(timepts, v)
    fine = timepts
    if resolution is not None:
        resolution = float(resolution)
        if not (0 < resolution < math.inf):
            raise ValueError(f"resolution must be positive and finite, got "
                             f"{resolution}")
        steps = divisions(np.diff(timepts), resolution)
        fractions = np.concatenate([np.arange(n) / n for n in steps])
        start = np.repeat(timepts[:-1], steps)
        fine = np.append(start + fractions * np.repeat(np.diff(timepts),
                                                       steps), timepts[-1])
    fine = _with_instants(fine, np.asarray(instants, dtype=float))
    if given is not None:
        return fine, given.on(fine)
    return fine, np.interp(fine, timepts, v)


def divisions(lengths, resolution):
    """The fewest equal parts of each interval (`lengths` [s]) that make
    none longer than `resolution` [s] (at least one each)."""
    return np.maximum(1, np.ceil(lengths / resolution
                                 * (1 - 1e-12)).astype(int))


def _with_instants(grid, instants):
    """`grid` with the `instants` within its span that it lacks."""
    tolerance = SNAP * max(1.0, abs(grid[0]), abs(grid[-1]))
    instants = instants[(instants > grid[0]) & (instants < grid[-1])]
    if not instants.size:
        return grid
    k = np.clip(np.searchsorted(grid, instants), 1, grid.size - 1)
    apart = np.minimum(np.abs(grid[k] - instants),
                       np.abs(grid[k - 1] - instants)) > tolerance
    return np.union1d(grid, instants[apart])


def steps_suffice(loop, reports_steps):
    """Whether a run of `loop` at its solver's steps resolves its
    extremes: on a route that reports them (`reports_steps`), for a loop
    none of whose blocks' kernels reads its time (`blocks.Kernel.
    reads_time`: a pulse of a block's own, in time, moves no state the
    solver resolves, and is seen only where an output is evaluated).
    Sampled blocks hold their outputs between samples, where every run
    restarts."""
    return reports_steps and not any(
        kernel is not None and kernel.reads_time()
        for kernel in (blocks.declaration(block).kernel
                       for block in blocks.leaf_blocks([loop])))


def resolved(run, reports_steps):
    """A `systems.simulation.arguments.CheckedRun` as its route resolves
    its extremes (``resolve_extremes`` of its options).

    The run itself where no resolution is asked or its solver's steps
    suffice (`steps_suffice`); else the run on its time points
    refined to the resolution, with the instants where it restarts
    (`refine`; `CheckedRun.on`: the same span, set-point steps and
    guard).
    """
    resolution = run.options.resolve_extremes
    if resolution is None or steps_suffice(run.loop, reports_steps):
        return run
    instants = restart_instants(run.loop, run.timepts[0], run.timepts[-1],
                                run.steps)
    return run.on(*refine(run.timepts, run.v if run.steps is None
                          else run.steps, resolution, instants))
