"""Runs with events on the numpy path: integrate, apply the event, restart.

A run whose `systems.simulation.schedule.Schedule` has events (a set-point
given as steps, sampled blocks) is integrated from one event to the next
with a fresh solver each time (`stepping.integrate`: the solver never
steps across an event), the event applied between two pieces: the
set-point's new level, then each sampled block due (`Samples`).  The step
check sees every step of every piece, as one run: its steps add up, and
its stall rule judges the pace since the run's start.
"""

from typing import NamedTuple

import numpy as np

from systems.simulation.numpy_path.evaluate import scalar_signals
from systems.simulation.numpy_path.stepping import Integration, integrate

__all__ = ['Samples', 'integrate_events', 'SegmentInput']


class Samples:
    """The sampled blocks' work at a sample instant, on Python floats.

    Every block due gives its outputs (held at once, or, with a delay,
    the outputs waiting since its last sample), in the schedule's order,
    the signals evaluated anew before a block whose outputs read its
    inputs; then each computes its next state, and with a delay the
    outputs to apply at its next sample, from its inputs as they then
    are.

    Parameters
    ----------
    diagram : Diagram
    schedule : systems.simulation.schedule.Schedule
    input_at : callable
        The loop's inputs at a time (`SegmentInput` or `inputs.input_at`).
    params : list
        Per block its `params.packed` parameters; a sampled block's law
        packs its own from its dict.
    dicts : list of dict
        Per block its parameter dict.
    """

    def __init__(self, diagram, schedule, input_at, params, dicts):
        self.signals = scalar_signals(diagram, input_at, params)
        self.blocks = []
        for sampled in schedule.sampled:
            b = sampled.block
            start, nlaw, ny = b.states.start, sampled.nlaw, b.noutputs
            self.blocks.append(_Block(
                sampled.law, sampled.law.packed(dicts[b.index]),
                slice(start, start + nlaw),
                slice(start + nlaw, start + nlaw + ny),
                slice(start + nlaw + ny, start + nlaw + 2 * ny)
                if sampled.sampling.delay else None,
                np.array(b.inputs.matrix, dtype=float),
                sampled.law.feedthrough and not sampled.sampling.delay))

    def __call__(self, t, x, due):
        """The state just after the sample instant `t` (a new array)."""
        x = np.array(x, dtype=float)
        sig = None
        running = [b for b, now in zip(self.blocks, due, strict=True) if now]
        for b in running:
            if b.waiting is not None:
                x[b.held] = x[b.waiting]
            else:
                if b.reads and sig is None:
                    sig = np.array(self.signals(t, x))
                u = b.gather @ sig if b.reads else np.zeros(
                    b.gather.shape[0])
                x[b.held] = b.law.outputs(t, x[b.own], u, b.packed)
            sig = None          # a held output changed: signals anew
        sig = np.array(self.signals(t, x))
        updates = []
        for b in running:
            u = b.gather @ sig
            if b.waiting is not None:
                updates.append((b.waiting, b.law.outputs(t, x[b.own], u,
                                                         b.packed)))
            updates.append((b.own, b.law.next_state(t, x[b.own], u,
                                                    b.packed)))
        for where, values in updates:
            x[where] = values
        return x


class _Block(NamedTuple):
    """One sampled block's pieces: its law and packed parameters, where
    its law's states, held and waiting outputs are, its input gather, and
    whether its outputs read its inputs at the instant."""

    law: object
    packed: object
    own: slice
    held: slice
    waiting: slice
    gather: np.ndarray
    reads: bool


class SegmentInput:
    """The loop's inputs during one piece of a run.

    Samples (python-control's linear interpolation, `interpolate`) are
    read at the solver's times; a set-point given as steps is the level
    of the piece, from its start (the solver's last step of a piece ends
    at the next jump, where the new level is not its own yet).
    """

    def __init__(self, interpolated, steps):
        self.interpolated, self.steps = interpolated, steps
        self.level = None

    def start(self, t):
        """A piece begins at `t`: the level from `t` on."""
        if self.steps is not None:
            self.level = [float(self.steps.at(t))]

    def __call__(self, t):
        if self.steps is not None:
            return self.level
        return self.interpolated(t)


def integrate_events(fun, x0, t_eval, schedule, samples, segment, method,
                     options, step_check=None):
    """Integrate piece by piece between the schedule's events.

    Parameters
    ----------
    fun : callable
        The right-hand side ``f(t, x)``, reading `segment` for its inputs.
    x0 : ndarray
        The state at ``t_eval[0]`` (before the first instant's samples).
    t_eval : ndarray
        The output times, from the run's start to its end.
    schedule : Schedule
    samples : Samples
    segment : SegmentInput
    method, options
        The solver (`stepping.integrate`).
    step_check : callable, optional
        Called at the start and after every step of every piece (the
        start of a piece after the first is no step and is not
        reported).

    Returns
    -------
    Integration
        The states at `t_eval`, each just after any event at its instant.
    """
    t0, tf = float(t_eval[0]), float(t_eval[-1])
    x = np.array(x0, dtype=float)
    segment.start(t0)
    if schedule.start.any():
        x = samples(t0, x, schedule.start)
    check = None if step_check is None else _Continued(step_check)
    bounds = [t0, *schedule.times.tolist()]
    if bounds[-1] < tf:
        bounds.append(tf)
    due = dict(zip(schedule.times.tolist(), schedule.due, strict=True))
    ts, ys = [], []
    for ta, tb in zip(bounds[:-1], bounds[1:], strict=True):
        segment.start(ta)
        last = tb == tf and tb not in due
        first = np.searchsorted(t_eval, ta, side='left')
        stop = np.searchsorted(t_eval, tb, side='right' if last else 'left')
        if check is not None:
            check.new_piece()
        piece = integrate(fun, ta, tb, x, t_eval[first:stop], method,
                          options, check)
        ts.append(piece.t)
        ys.append(piece.y)
        if not piece.success:
            return Integration(False, np.concatenate(ts), np.hstack(ys),
                               piece.message, piece.end)
        x = piece.end
        if tb in due and due[tb].any():
            segment.start(tb)          # the samples read the new level
            x = samples(tb, x, due[tb])
    if tf in due and t_eval[-1] == tf:        # the end is an instant
        ts.append(np.array([tf]))
        ys.append(x[:, None])
    return Integration(True, np.concatenate(ts), np.hstack(ys), None, x)


class _Continued:
    """A step check over many pieces: the start of each piece after the
    first is no step (`stepping.integrate` calls it there)."""

    def __init__(self, step_check):
        self.step_check = step_check
        self.started = self.at_start = False

    def new_piece(self):
        self.at_start = self.started

    def __call__(self, t, x):
        if self.at_start:
            self.at_start = False
            return
        self.started = True
        self.step_check(t, x)
