"""A run's events: the instants where integration stops and restarts.

A set-point given as steps (`systems.loops.steps.Steps`) jumps at known
times, and a sampled block (`blocks.sampled`) runs at known instants; a
solver told of neither would step across them (a jump becomes whatever
its steps make of it, a sample would never happen).  `Schedule` lists
them: every route integrates from one event to the next, applies the
event (the set-point's new level; each sampled block due, in the order of
`systems.simulation.diagram.sampling`), and restarts from there.

An event within `SNAP` of an output time is moved onto it, so that a
value reported at an event's instant is the value just after the event
whatever the rounding of the two times.
"""

from typing import NamedTuple

import numpy as np

import blocks
from systems.simulation.diagram.sampling import sampled_blocks

__all__ = ['Schedule', 'schedule', 'restart_instants', 'SNAP']

#: Times closer than this (relative to the run's time scale, at least
#: 1 s) are one instant [s per s].
SNAP = 1e-9


class Schedule(NamedTuple):
    """The events of one run.

    Attributes
    ----------
    sampled : tuple of systems.simulation.diagram.sampling.Sampled
        The loop's sampled blocks, in the order they run at an instant.
    start : ndarray of bool (len(sampled),)
        The sampled blocks that run at the run's first instant.
    times : ndarray (m,)
        The events after the start, increasing, the last at most the
        run's end.
    due : ndarray of bool (m, len(sampled))
        Which sampled blocks run at each event.
    jumps : ndarray of bool (m,)
        Whether the set-point jumps at each event.
    """

    sampled: tuple
    start: np.ndarray
    times: np.ndarray
    due: np.ndarray
    jumps: np.ndarray

    @property
    def hybrid(self):
        """Whether the run has anything but its start and its end."""
        return bool(self.times.size or self.start.any())


def _snapped(times, onto, tolerance):
    """`times` moved onto the nearest of `onto` where within `tolerance`."""
    if not times.size or not onto.size:
        return times
    k = np.clip(np.searchsorted(onto, times), 1, onto.size - 1)
    nearest = np.where(np.abs(onto[k - 1] - times) <= np.abs(
        onto[k] - times), onto[k - 1], onto[k])
    return np.where(np.abs(nearest - times) <= tolerance, nearest, times)


def schedule(diagram, timepts, steps=None, continued=False):
    """The `Schedule` of a run of `diagram` over `timepts`.

    Parameters
    ----------
    diagram : systems.simulation.diagram.Diagram
    timepts : ndarray
        The run's checked time points (output times).
    steps : Steps or None
        The set-point, where given as steps.
    continued : bool, optional
        The run continues one that ended at its first instant: the samples
        due there are in its initial state already (none at the start).
    """
    t0, tf = float(timepts[0]), float(timepts[-1])
    tolerance = SNAP * max(1.0, abs(t0), abs(tf))
    order = sampled_blocks(diagram)
    instants = [_snapped(s.sampling.instants(t0, tf), timepts, tolerance)
                for s in order]
    jumps = np.zeros(0) if steps is None else _snapped(
        steps.jumps(t0, tf), timepts, tolerance)
    every = np.concatenate([jumps, *instants]) if order else jumps
    every = np.sort(every[every > t0 + tolerance])
    if every.size:          # one event per instant, within the tolerance
        every = every[np.concatenate([[True], np.diff(every) > tolerance])]
    start = np.array([not continued and bool(times.size)
                      and abs(times[0] - t0) <= tolerance
                      for times in instants], dtype=bool)
    due = np.zeros((every.size, len(order)), dtype=bool)
    for j, times in enumerate(instants):
        due[:, j] = _near(every, times, tolerance)
    return Schedule(order, start, every, due, _near(every, jumps, tolerance))


def restart_instants(loop, t0, tf, steps=None):
    """The instants in ``(t0, tf]`` where a run of `loop` stops and
    restarts: the samples of its sampled blocks and the jumps of `steps`
    (the set-point, where given as steps), each instant once.

    Parameters
    ----------
    loop : InputOutputSystem
    t0, tf : float
        The run's span [s].
    steps : Steps or None

    Returns
    -------
    ndarray
        Increasing times [s].
    """
    t0, tf = float(t0), float(tf)
    tolerance = SNAP * max(1.0, abs(t0), abs(tf))
    times = [np.zeros(0) if steps is None else steps.jumps(t0, tf)]
    for block in blocks.leaf_blocks([loop]):
        timing = blocks.declaration(block).sampling
        if timing is not None:
            times.append(timing.instants(t0, tf))
    every = np.sort(np.concatenate(times))
    every = every[(every > t0 + tolerance) & (every <= tf + tolerance)]
    if every.size:
        every = every[np.concatenate([[True], np.diff(every) > tolerance])]
    return every


def _near(times, among, tolerance):
    """Whether each of `times` is within `tolerance` of one of `among`."""
    if not among.size or not times.size:
        return np.zeros(times.size, dtype=bool)
    k = np.clip(np.searchsorted(among, times), 1, among.size - 1) \
        if among.size > 1 else np.zeros(times.size, dtype=int)
    close = np.abs(among[k] - times) <= tolerance
    if among.size > 1:
        close |= np.abs(among[k - 1] - times) <= tolerance
    return close
