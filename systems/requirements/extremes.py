"""The extremes of a response between its solver's steps.

A response reported at its solver's steps (`systems.simulate` with
``resolve_extremes`` on the CVODE route) holds, beside each signal's
value at every accepted step, its slope there
(`systems.loops.signals.Slopes`). Between two consecutive points each
signal is then the cubic of its two values and two slopes (Hermite's),
over a step the solver accepted for its tolerance (the margins of the
drive's requirements agree with a 0.05 ms grid's to the grid's own
error, `tests/test_extremes.py`); `with_extremes` adds, in every
interval, the instants where one of the signals the requirements read,
or the difference of two of them in one unit (``theta - yr``,
``theta - v``: what `tracks` and `settles` bound), peaks on its cubic,
with every such signal's value there.  The requirements' margins
(`systems.requirements.kinds.Margins`) then see a peak between two steps
as a dense grid would see it, without the grid.

An interval that ends where an input given as samples turns (the end of
a ramp) ends with the signals' slopes just before the turn.  An interval
that ends where the run restarts (a sample, a set-point's
jump: the response holds the value just after) ends with the signals'
values and slopes just before (`systems.loops.signals.LeftLimits`), and a
point is added just before the restart (`BEFORE`): where a signal is
largest as the run reaches a restart (an angle still creeping up when the
set-point moves on), the margin sees it.  Where a requirement's window
opens or closes between two points (`settles` half a second after a
move, `always` from 1.2 s on: `Requirement.edges`), a point is added
there too: the margin then reads the signals where the window does,
whatever the spacing of the time points.  A requirement whose margin is
not found at the peaks (`Requirement.found_at_peaks`: the closest
approach to a level, the least of `either` of two predicates) gets the
cubics at the run's resolution besides (``resolve_extremes``).
"""

import itertools

import numpy as np

from systems.loops.signals import Signals, signals_of, slopes_of, unit_of
from systems.simulation.grids import divisions

__all__ = ['with_extremes', 'critical_points', 'resolved_signals']

#: Candidates closer than this fraction of their interval to one of its
#: ends are left out: the end itself is a point of the response.
END_FRACTION = 1e-9

#: How far before a restart [s, relative to max(1, |t|)] the point with
#: the signals as they were before it is placed: beyond the tolerance
#: with which set-point moves and windows are matched to their instants
#: (1e-9 relative), so that it counts before the restart.
BEFORE = 4e-9


def resolved_signals(resp, reads, requirements=()):
    """The time points and signals of a response (`signals_of`), with
    the peaks between its solver's steps of the signals `reads` names
    and the edges of the windows of `requirements`
    (`systems.requirements.Requirement.edges`), where the response has
    the signals' slopes (`with_extremes`); where one of the
    `requirements` is not found at the peaks alone
    (`Requirement.found_at_peaks`), also on the signals' cubics at the
    run's resolution (``resolve_extremes``)."""
    t, signals = signals_of(resp)
    slopes = slopes_of(resp)
    if slopes is None:
        return t, signals
    edges = np.concatenate([np.zeros(0), *(r.edges(t, signals)
                                           for r in requirements)])
    spacing = None if all(r.found_at_peaks() for r in requirements) \
        else slopes.resolution
    return with_extremes(t, signals, slopes, reads, edges, spacing)


def critical_points(p0, m0, p1, m1):
    """Where cubics peak inside their intervals.

    Parameters
    ----------
    p0, m0, p1, m1 : ndarray (..., k)
        Each cubic's values at the ends of its interval and its slopes
        there, the slopes in units of the interval (slope times length):
        k intervals of any number of signals.

    Returns
    -------
    which : ndarray of int
        The interval (the index along the last axis) of each critical
        point.
    s : ndarray
        Its position in the interval, a fraction in (0, 1).
    """
    # p'(s) = a s^2 + b s + c for Hermite's basis on [0, 1]; p'(0) = m0,
    # p'(1) = m1.  A root inside where the slope changes sign, or where
    # the parabola turns inside with the other sign: only those intervals
    # are solved.
    a = 6 * (p0 - p1) + 3 * (m0 + m1)
    b = 6 * (p1 - p0) - 4 * m0 - 2 * m1
    with np.errstate(invalid='ignore', divide='ignore'):
        vertex = -b / (2 * a)
        turns = (vertex > 0) & (vertex < 1) & (
            (m0 - b * b / (4 * a)) * m0 < 0)
    candidates = np.nonzero((m0 * m1 <= 0) | turns)
    a, b, c = a[candidates], b[candidates], m0[candidates]
    scale = np.abs(a) + np.abs(b) + np.abs(c)
    square = np.abs(a) > 1e-12 * scale
    with np.errstate(invalid='ignore', divide='ignore'):
        root = np.sqrt(b * b - 4 * a * c)
        q = -0.5 * (b + np.copysign(root, b))     # the stable pair
        roots = (np.where(square, q / a, np.nan),
                 np.where(square, c / q, np.nan),
                 np.where(~square & (np.abs(b) > 1e-12 * scale), -c / b,
                          np.nan))
    s = np.stack(roots)
    inside = np.isfinite(s) & (s > END_FRACTION) & (s < 1 - END_FRACTION)
    return candidates[-1][np.nonzero(inside)[-1]], s[inside]


def _hermite(p0, m0, p1, m1, s):
    """Hermite's cubic at `s` (fractions of the interval); a constant one
    is its value exactly (no rounding: a set-point read between its
    samples must not seem to move)."""
    s2, s3 = s * s, s * s * s
    value = ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 +
             (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1)
    return np.where((p0 == p1) & (m0 == 0) & (m1 == 0), p0, value)


def with_extremes(t, signals, slopes, reads, edges=(), spacing=None):
    """`t` and `signals` with the instants where the signals peak between
    consecutive points.

    Parameters
    ----------
    t : ndarray (m,)
        The response's time points.
    signals : systems.loops.signals.Signals
        Its signals there (`systems.loops.signals.signals_of`).
    slopes : systems.loops.signals.Slopes
        Their slopes there, and the values and slopes just before each
        restart.
    reads : set of str
        The signals the requirements read: each, and the difference of
        each two of one unit (`systems.loops.signals.unit_of`), is
        searched for its peaks.
    edges : array_like, optional
        Instants [s] where the signals' values count besides (the edges
        of the requirements' windows): each between two points gets one.
    spacing : float, optional
        Points on the cubics besides, evenly in each interval, so that
        none is longer than this [s] (None: none).

    Returns
    -------
    t : ndarray
    signals : Signals
        The signals of `reads`, with the critical points of those cubics
        inside each interval (`critical_points`), a point just before
        each restart and one at each of `edges` between two points, each
        signal there by its own cubic; the others are
        left out (the requirements read only `reads`).
    """
    names = [name for name in signals
             if name in slopes.slopes and name in reads]
    if t.size < 2 or not names:
        return t, signals
    h = np.diff(t)
    ends = _right_ends(t, slopes.left)
    turns = _right_ends(t, slopes.kinks)
    blind = _unmatched_jumps(t, signals.jumps, ends[0])
    values = {}
    for name in names:
        y, dy = np.asarray(signals[name], float), slopes.slopes[name]
        y1, dy1 = y[1:].copy(), dy[1:].copy()
        if turns[0].size:
            dy1[turns[0]] = slopes.kinks.slopes[name][turns[1]]
        if ends[0].size:
            y1[ends[0]] = slopes.left.values[name][ends[1]]
            dy1[ends[0]] = slopes.left.slopes[name][ends[1]]
        values[name] = (y[:-1], dy[:-1] * h, y1, dy1 * h)
    # A signal constant on every interval (a set-point's steps, a held
    # command) peaks nowhere inside one, nor moves the peaks of another
    # signal's difference with it: it is searched in neither.
    moving = [name for name in names
              if not _constant_between(*values[name])]
    ends_of = [np.array([values[name][part] for name in moving])
               for part in range(4)]
    pairs = np.array([(a, b) for a, b in itertools.combinations(
        range(len(moving)), 2) if unit_of(moving[a]) == unit_of(moving[b])],
        dtype=int).reshape(-1, 2)
    atoms = [np.concatenate([part, part[pairs[:, 0]] - part[pairs[:, 1]]])
             for part in ends_of]
    found = [critical_points(*atoms) if moving else (np.zeros(0, int),
                                                       np.zeros(0)),
             _before_restarts(t, h, ends[0]), _at_edges(t, h, edges),
             _filling(h, spacing)]
    interval = np.concatenate([which for which, _ in found])
    s = np.concatenate([fraction for _, fraction in found])
    if not s.size:
        return t, signals
    instants = t[interval] + s * h[interval]
    fresh = (instants > t[interval]) & ~blind[interval]
    interval, s, instants = interval[fresh], s[fresh], instants[fresh]
    order = np.argsort(np.concatenate([t, instants]), kind='stable')
    widened = {name: np.concatenate([
        np.asarray(signals[name], float),
        _hermite(*(part[interval] for part in values[name]), s)])[order]
        for name in names}
    return np.concatenate([t, instants])[order], Signals(widened,
                                                         signals.jumps)


def _constant_between(p0, m0, p1, m1):
    """Whether a signal's cubics are constant on every interval."""
    return not (m0.any() or m1.any()) and np.array_equal(p0, p1)


def _before_restarts(t, h, ends):
    """A point just before each restart (the intervals `ends`), where the
    signals are as they were before it: `BEFORE` (relative to max(1,
    |t|)) before the instant, early enough that `systems.loops.signals.
    moves` and the requirements' windows (`EDGE_TOLERANCE`) place it
    before the restart."""
    offset = BEFORE * np.maximum(1.0, np.abs(t[ends + 1]))
    room = h[ends] > 2 * offset
    return ends[room], 1 - offset[room] / h[ends][room]


def _filling(h, spacing):
    """The intervals and positions of the points that make no interval
    (lengths `h`) longer than `spacing` (None: none)."""
    if spacing is None:
        return np.zeros(0, int), np.zeros(0)
    parts = divisions(h, spacing)
    interval = np.repeat(np.arange(h.size), parts - 1)
    first = np.repeat(np.cumsum(parts - 1) - (parts - 1), parts - 1)
    k = np.arange(interval.size) - first + 1        # 1 .. parts - 1
    return interval, k / parts[interval]


def _at_edges(t, h, edges):
    """The intervals and positions of the `edges` strictly inside one
    (farther than `END_FRACTION` of it from its ends)."""
    edges = np.asarray(edges, float)
    edges = edges[(edges > t[0]) & (edges < t[-1])]
    k = np.clip(np.searchsorted(t, edges, 'right') - 1, 0, h.size - 1)
    s = (edges - t[k]) / h[k]
    inside = (s > END_FRACTION) & (s < 1 - END_FRACTION)
    return k[inside], s[inside]


def _unmatched_jumps(t, jumps, ends):
    """Whether each interval ends at a jump of an input (`jumps`) for
    which no value before it is known (none of `ends`): its cubic would
    join the values on the two sides of the jump, so it is not searched.
    """
    blind = np.zeros(max(t.size - 1, 0), bool)
    for times in jumps.values():
        k = np.searchsorted(t, np.asarray(times, float))
        at = (k > 0) & (k < t.size)
        at[at] = t[k[at]] == np.asarray(times, float)[at]
        blind[k[at] - 1] = True
    blind[ends] = False
    return blind


def _right_ends(t, left):
    """Which intervals end where the run restarts: their indices, and
    the index of that restart among the `left` limits."""
    if left is None or not left.time.size:
        return np.zeros(0, int), np.zeros(0, int)
    k = np.searchsorted(t, left.time)
    at = (k < t.size) & (k > 0)
    at[at] = t[k[at]] == left.time[at]
    return k[at] - 1, np.flatnonzero(at)
