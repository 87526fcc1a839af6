"""The requirements of a positioning drive, one class per kind, and
`Margins`, the measure of a sweep.

A new kind is one class here: a `Requirement` (`systems.requirements.
stl`) with its ``name``, ``unit``, `~Requirement.signals` and
`~Requirement.trace` (and `~Requirement.edges` where its margin reads a
window that opens or closes between time points,
`~Requirement.found_at_peaks` where its margin is found at the signals'
peaks alone: undeclared, the margin reads the cubics at the run's
resolution besides); a kind over each
set-point move is a `MoveRequirement` with its
`~MoveRequirement.on_move`.

A requirement's `~Requirement.margin` is its robustness in the sense of
signal temporal logic (STL), in its own physical unit: positive where it
is met with that much to spare, negative where it is violated by that
much.  Each requirement is a formula over the response's signals (the
loop's outputs and the set-point ``v``), built from

* predicates: `below`, `above`, `within` (``limit - |x - of|``);
* temporal operators over windows relative to each time point:
  `always` (the least value in the window) and `eventually` (the
  largest); a window with no time point in it gives ``+inf`` to
  `always` and ``-inf`` to `eventually`, as rtamt's discrete-time
  monitor does;
* `both` (min) and `either` (max);
* the requirements of a positioning drive: `peak` (``|x| <= limit`` at
  every point), `tracks` (``|theta - yr| <= limit`` from `after` seconds
  after each set-point move until the next), `settles` (``|theta - v| <=
  band`` from `time` after each move, in rad) and `overshoot` (of each
  move past its target, in % of the move's size).

Points of evaluation: a margin is evaluated at the response's time
points, and, on a response reported at its solver's steps (simulate's
``resolve_extremes`` on CVODE), at the peaks of the signals' cubics
between them and at the edges of the margin's windows
(`~Requirement.edges`: a move's ``after``, an `always` or `eventually`
window; `systems.requirements.extremes`), so that the margin does not
depend on the spacing of the time points; window edges are matched to
within `EDGE_TOLERANCE`.  `systems.verify` and `systems.worst_case`
ask for the solver's steps, or, on the other routes, a grid refined to a
stated resolution (0.5 ms by default, half the nominal current loop's
time constant), so that a 1 ms current spike between the 5 ms samples of
the paper's scenario is seen (`systems.requirements.verification`).

A run that diverges has no response: `systems.verify` gives it margin
``-inf`` and keeps its error.  Set-point moves are read from ``v``
(`systems.loops.signals.moves`): a set-point given as steps moves at its
jumps' instants; given as samples, a move starts at the sample before
``v`` changes (a ramp of consecutive changing samples is one move); each
lasts until the next one starts, and the record's start is the first
move, from the arm's initial angle.
"""

import math
from dataclasses import dataclass, replace

import numpy as np

from systems.loops.signals import Move, moves
from systems.requirements.extremes import resolved_signals
from systems.requirements.stl import (
    EDGE_TOLERANCE,
    OnFormula,
    Requirement,
    always,
    check_number,
    within,
)

__all__ = ['Margins', 'peak', 'tracks', 'settles', 'overshoot', 'moves',
           'Move', 'Named', 'Peak', 'MoveRequirement', 'Tracks',
           'Settles', 'Overshoot']


def peak(signal, limit, *, unit=None):
    """``|signal| <= limit`` at every time point (e.g. ``peak('i', 10)``)."""
    return Peak(always(within(signal, limit, unit=unit)))


@dataclass(frozen=True)
class Named(OnFormula):
    """A requirement under a name of its own (`with_limit` keeps it)."""

    formula: Requirement
    name: str

    def trace(self, t, signals):
        return self.formula.trace(t, signals)


@dataclass(frozen=True)
class Peak(OnFormula):
    """``|signal| <= limit`` at every time point (`peak`): the formula
    ``always(within(signal, limit))``, named by its signal and limit."""

    formula: Requirement

    @property
    def name(self):
        within = self.formula.formula
        return f'peak |{within.signal}| <= {within.limit:g} ' \
            f'{within.unit}'.rstrip()

    def trace(self, t, signals):
        return self.formula.trace(t, signals)


@dataclass(frozen=True)
class MoveRequirement(Requirement):
    """A predicate over each set-point move (`Tracks`, `Settles`,
    `Overshoot`; `moves` reads the moves from ``v``).

    A subclass gives `name`, `unit`, the signals it reads beside
    ``theta`` and ``v`` (`reads`) and `on_move`, its margin at the points
    of one move; the requirement's robustness at a point is the least
    margin from there to the end.
    """

    limit: float
    after: float = 0.0

    unit = 'rad'
    reads = frozenset()
    limit_slope = 1

    def signals(self):
        return {'theta', 'v', *self.reads}

    def with_limit(self, limit):
        return replace(self, limit=check_number(limit))

    def edges(self, t, signals):
        """Where each move's check starts: `after` seconds after it."""
        if self.after == 0:
            return np.zeros(0)
        return np.array([t[move.first] + self.after
                         for move in self._moves(t, signals)])

    def trace(self, t, signals):
        value = np.full(t.shape, np.inf)
        for k, move in enumerate(self._moves(t, signals)):
            span = slice(move.first, move.stop)
            value[span] = self.on_move(t, signals, k, move, span)
        return np.minimum.accumulate(value[::-1])[::-1]

    @staticmethod
    def _moves(t, signals):
        jumps = getattr(signals, 'jumps', {}).get('v')
        return moves(t, signals['v'], signals['theta'], jumps)

    def on_move(self, t, signals, k, move, span):
        """The margin at the points `span` of move `k` (``+inf`` where
        nothing is required)."""
        raise NotImplementedError

    def gated(self, t, distance, k, move, span):
        """``limit - distance`` from `after` seconds after the move's
        start, ``+inf`` before; refuses a move it would not check."""
        gate = t[span] >= t[move.first] + self.after - EDGE_TOLERANCE
        if move.stop - move.first > 1 and not gate.any():
            raise ValueError(
                f"{self.name} checks nothing of move {k} (at "
                f"{t[move.first]:g} s, lasting "
                f"{t[move.stop - 1] - t[move.first]:g} s): ask for "
                "less than the move's duration")
        return np.where(gate, self.limit - distance, np.inf)


class _FoundAtPeaks:
    """The drive's move kinds: the least from each point on of a margin
    linear in a signal or in a same-unit difference's size, found at its
    peaks (not its greatest).  A `MoveRequirement` of one's own declares
    its own (undeclared: not found at the peaks)."""

    def found_at_peaks(self, extreme=None):
        return extreme != 'max'


class Tracks(_FoundAtPeaks, MoveRequirement):
    """``|theta - yr| <= limit`` [rad] from `after` [s] after each move."""

    reads = frozenset({'yr'})

    @property
    def name(self):
        return f'tracks |theta - yr| <= {self.limit:g} rad after ' \
            f'{self.after:g} s'

    def on_move(self, t, signals, k, move, span):
        return self.gated(t, np.abs(signals['theta'][span]
                                    - signals['yr'][span]), k, move, span)


class Settles(_FoundAtPeaks, MoveRequirement):
    """``|theta - v| <= limit`` [rad] from `after` [s] after each move."""

    @property
    def name(self):
        return f'settles within {self.limit:g} rad in {self.after:g} s'

    def on_move(self, t, signals, k, move, span):
        return self.gated(t, np.abs(signals['theta'][span]
                                    - signals['v'][span]), k, move, span)


class Overshoot(_FoundAtPeaks, MoveRequirement):
    """The overshoot of each move past its target at most `limit` [%]."""

    unit = '%'

    @property
    def name(self):
        return f'overshoot <= {self.limit:g} %'

    def on_move(self, t, signals, k, move, span):
        size = move.target - move.origin
        if size == 0:
            return np.inf
        return self.limit - 100 * np.sign(size) * (
            signals['theta'][span] - move.target) / abs(size)


def _nonnegative(name, value):
    value = check_number(value, name)
    if not 0 <= value < math.inf:
        raise ValueError(f"{name} must be finite and >= 0, got {value}")
    return value


def tracks(limit, after=0.0):
    """``|theta - yr| <= limit`` [rad] from `after` [s] after each move.

    Until the next move starts; margin in rad.
    """
    return Tracks(check_number(limit), _nonnegative('after', after))


def settles(time, band):
    """``|theta - v| <= band`` [rad] from `time` [s] after each move.

    The angle is within `band` of the set-point from `time` after each
    move until the next; margin in rad (band minus the largest distance
    from the set-point in that stretch).
    """
    return Settles(check_number(band), _nonnegative('time', time))


def overshoot(limit):
    """Overshoot of each move past its target at most `limit` [%].

    At every point of each move (size ``target - origin``, nonzero),
    ``limit - 100 * sign(size) * (theta - target) / |size|``: margin in
    percentage points of the move's size.  A move that stops short of its
    target has a margin above `limit` by how far short it stays.
    """
    return Overshoot(check_number(limit))


@dataclass(frozen=True)
class Margins:
    """The measure of a sweep: each requirement's margin by name.

    On a response reported at its solver's steps, the margins are taken
    with the peaks between the steps (`systems.requirements.extremes`).
    """

    requirements: tuple         # of (name, Requirement) pairs

    def signals(self):
        """Every signal the requirements read."""
        return set().union(*(r.signals() for _, r in self.requirements))

    def __call__(self, resp):
        t, signals = resolved_signals(
            resp, self.signals(),
            [requirement for _, requirement in self.requirements])
        return {name: requirement.margin_of(t, signals)
                for name, requirement in self.requirements}
