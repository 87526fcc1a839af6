"""Requirements with signed margins: signal temporal logic on responses.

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
points, and nowhere between them; window edges are matched to within
`EDGE_TOLERANCE`.  `systems.verify` and `systems.worst_case` therefore
simulate on a grid refined to a stated resolution (0.5 ms by default,
half the nominal current loop's time constant), so that a 1 ms current
spike between the 5 ms samples of the paper's scenario is seen; a
feature shorter than the resolution can pass unseen.

A run that diverges has no response: `systems.verify` gives it margin
``-inf`` and keeps its error.  Set-point moves are read from ``v``: a
move starts at the sample before ``v`` changes (a ramp of consecutive
changing samples is one move) and lasts until the next one starts; the
record's start is the first move, from the arm's initial angle.
"""

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .stl import (
    EDGE_TOLERANCE,
    SIGNAL_UNITS,
    OnFormula,
    Requirement,
    above,
    always,
    below,
    both,
    check_number,
    either,
    eventually,
    signals_of,
    within,
)

__all__ = ['Requirement', 'Margins', 'below', 'above', 'within', 'always',
           'eventually', 'both', 'either', 'peak', 'tracks', 'settles',
           'overshoot', 'signals_of', 'moves', 'Move', 'Named',
           'SIGNAL_UNITS', 'EDGE_TOLERANCE']


def peak(signal, limit, *, unit=None):
    """``|signal| <= limit`` at every time point (e.g. ``peak('i', 10)``)."""
    requirement = always(within(signal, limit, unit=unit))
    return Named(requirement, f'peak |{signal}| <= {float(limit):g}'
                 f' {requirement.unit}'.rstrip())


@dataclass(frozen=True)
class Named(OnFormula):
    """A requirement under a name of its own."""

    formula: Requirement
    name: str

    def trace(self, t, signals):
        return self.formula.trace(t, signals)


class Move(NamedTuple):
    """A set-point move: samples ``first`` to ``stop`` (excluded)."""

    first: int
    stop: int
    origin: float
    target: float


def moves(t, v, theta):
    """The set-point moves of a response (see the module notes)."""
    changes = np.flatnonzero(np.diff(v) != 0)
    breaks = np.flatnonzero(np.diff(changes) != 1)
    firsts = changes[np.concatenate([[0], breaks + 1])] \
        if changes.size else changes
    lasts = changes[np.concatenate([breaks, [changes.size - 1]])] \
        if changes.size else changes
    starts = [0, *firsts.tolist()]
    stops = [*firsts.tolist(), t.size]
    origins = [theta[0], *v[firsts]]
    targets = [v[0], *v[lasts + 1]]
    return [Move(*move) for move in zip(starts, stops, origins, targets,
                                        strict=True)]


@dataclass(frozen=True)
class MoveRequirement(Requirement):
    """`tracks`, `settles` or `overshoot`: a predicate over each move."""

    kind: str                   # 'tracks', 'settles' or 'overshoot'
    limit: float
    after: float = 0.0

    @property
    def name(self):
        if self.kind == 'tracks':
            return f'tracks |theta - yr| <= {self.limit:g} rad after ' \
                f'{self.after:g} s'
        if self.kind == 'settles':
            return f'settles within {self.limit:g} rad in {self.after:g} s'
        return f'overshoot <= {self.limit:g} %'

    @property
    def unit(self):
        return '%' if self.kind == 'overshoot' else 'rad'

    def signals(self):
        return {'theta', 'v'} | ({'yr'} if self.kind == 'tracks' else set())

    def trace(self, t, signals):
        theta, v = signals['theta'], signals['v']
        value = np.full(t.shape, np.inf)
        for k, move in enumerate(moves(t, v, theta)):
            span = slice(move.first, move.stop)
            if self.kind == 'overshoot':
                size = move.target - move.origin
                if size != 0:
                    value[span] = self.limit - 100 * np.sign(size) * (
                        theta[span] - move.target) / abs(size)
                continue
            gate = t[span] >= t[move.first] + self.after - EDGE_TOLERANCE
            if move.stop - move.first > 1 and not gate.any():
                raise ValueError(
                    f"{self.name} checks nothing of move {k} (at "
                    f"{t[move.first]:g} s, lasting "
                    f"{t[move.stop - 1] - t[move.first]:g} s): ask for "
                    "less than the move's duration")
            of = signals['yr' if self.kind == 'tracks' else 'v'][span]
            value[span] = np.where(gate, self.limit - np.abs(
                theta[span] - of), np.inf)
        return np.minimum.accumulate(value[::-1])[::-1]


def _nonnegative(name, value):
    value = check_number(value, name)
    if not 0 <= value < math.inf:
        raise ValueError(f"{name} must be finite and >= 0, got {value}")
    return value


def tracks(limit, after=0.0):
    """``|theta - yr| <= limit`` [rad] from `after` [s] after each move.

    Until the next move starts; margin in rad.
    """
    return MoveRequirement('tracks', check_number(limit),
                           _nonnegative('after', after))


def settles(time, band):
    """``|theta - v| <= band`` [rad] from `time` [s] after each move.

    The angle is within `band` of the set-point from `time` after each
    move until the next; margin in rad (band minus the largest distance
    from the set-point in that stretch).
    """
    return MoveRequirement('settles', check_number(band),
                           _nonnegative('time', time))


def overshoot(limit):
    """Overshoot of each move past its target at most `limit` [%].

    At every point of each move (size ``target - origin``, nonzero),
    ``limit - 100 * sign(size) * (theta - target) / |size|``: margin in
    percentage points of the move's size.  A move that stops short of its
    target has a margin above `limit` by how far short it stays.
    """
    return MoveRequirement('overshoot', check_number(limit))


@dataclass(frozen=True)
class Margins:
    """The measure of a sweep: each requirement's margin by name."""

    requirements: tuple         # of (name, Requirement) pairs

    def signals(self):
        """Every signal the requirements read."""
        return set().union(*(r.signals() for _, r in self.requirements))

    def __call__(self, resp):
        t, signals = signals_of(resp)
        return {name: requirement.margin_of(t, signals)
                for name, requirement in self.requirements}
