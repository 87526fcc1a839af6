"""Signal temporal logic on responses: predicates, windows, min and max.

The core of `systems.requirements` (see there): a `Requirement`'s
robustness at each time point (`Requirement.trace`) and its margin, the
robustness at the first time point.  Predicates `below`, `above`,
`within`; `always` and `eventually` over a window ``[t + start, t +
end]`` of the time points (an empty window gives ``+inf`` to `always`,
``-inf`` to `eventually`, as rtamt's discrete-time monitor does; edges
matched to within `EDGE_TOLERANCE`); `both` (min) and `either` (max).
"""

import math
from dataclasses import dataclass, replace

import numpy as np

from systems.errors import UnknownNameError
from systems.loops.signals import unit_of
from systems.requirements.extremes import resolved_signals

__all__ = ['Requirement', 'OnFormula', 'Predicate', 'Below', 'Above',
           'Within', 'Temporal', 'Always', 'Eventually', 'Combination',
           'Both', 'Either', 'below', 'above', 'within', 'always',
           'eventually', 'both', 'either', 'check_number', 'EDGE_TOLERANCE']


#: Window edges closer than this to a time point include it [s].
EDGE_TOLERANCE = 1e-9


class Requirement:
    """A formula whose robustness at each time point is a signed margin.

    Subclasses give ``name``, ``unit``, `signals` and `trace`; one whose
    margin moves with a limit alone gives `limit_slope`, ``limit`` and
    `with_limit` besides.
    """

    #: How the margin moves with the limit: +1 where it is the limit less
    #: what the signals give (`below`, `within`, `peak`, the move kinds),
    #: -1 where it is what the signals give less the limit (`above`);
    #: None where no limit alone moves it (`both`, `either`, a kind of
    #: one's own that does not say).
    limit_slope = None

    def with_limit(self, limit):
        """The same requirement with another limit.

        Its margin on any response is this one's plus ``limit_slope *
        (limit - self.limit)`` (a margin of ``+-inf`` stays so): a
        report's margins move to it without a run
        (`VerifyReport.with_limit`).

        Raises
        ------
        TypeError
            Where the margin does not move with one limit alone
            (`limit_slope` is None).
        ValueError
            For a limit that is nan.
        """
        raise TypeError(
            f"requirement '{self.name}' ({type(self).__name__}) has no "
            "limit that moves its margin alone: give the new requirement "
            "to systems.verify")

    def margin(self, resp):
        """The margin of the requirement on a response, in `unit`.

        The robustness at the response's first time point; on a
        response reported at its solver's steps, with the peaks between
        them (`systems.requirements.extremes`).

        Raises
        ------
        UnknownNameError
            For a signal the response does not have.
        ValueError
            For a signal with values that are not finite.
        """
        t, signals = resolved_signals(resp, self.signals(), [self])
        return self.margin_of(t, signals)

    def found_at_peaks(self, extreme=None):
        """Whether its margin is found at the signals' peaks and its
        windows' edges alone.

        Declared by each kind; where nothing is declared (a kind of
        one's own), False, the conservative answer.  A response reported
        at its solver's steps is then read also on the signals' cubics at
        the spacing the run was asked with (``resolve_extremes``), as a
        grid of that spacing would be: a margin that turns where a signal
        crosses a level between two steps (``eventually(within(theta,
        0.01, of=1.0))``, the least of ``either`` two predicates) is seen
        at least as finely as on the grid.

        Parameters
        ----------
        extreme : {None, 'min', 'max'}, optional
            None: the margin itself (the robustness at the first point);
            'min' or 'max': the least or the greatest of its robustness
            over a window (what an enclosing `always` or `eventually`
            takes).
        """
        return False

    def edges(self, t, signals):
        """The instants where the windows of its margin open or close.

        The margin is the robustness at the first time point: where a
        window it reads (`always`, `eventually`, a move's ``after``) has
        an edge between two points, the value there counts, and a
        response reported at its solver's steps gets a point there
        (`systems.requirements.extremes`), so that the margin does not
        depend on where the time points fall.  None by default (a
        predicate reads every point alike); a kind of one's own with
        windows gives them here.  Windows nested in windows are read at
        the points (steps, peaks and these edges), as in discrete-time
        STL.

        Parameters
        ----------
        t : ndarray
            The response's time points.
        signals : systems.loops.signals.Signals
            Its signals there.

        Returns
        -------
        ndarray
            Instants [s], in any order.
        """
        return np.zeros(0)

    def margin_of(self, t, signals):
        """`margin` from time points and a dict of signal arrays."""
        for name in self.signals():
            if name not in signals:
                raise UnknownNameError('signal', [name], signals)
            if not np.all(np.isfinite(signals[name])):
                raise ValueError(f"signal '{name}' has values that are not "
                                 f"finite: requirement '{self.name}' has "
                                 "no margin")
        return float(self.trace(t, signals)[0])

    def __str__(self):
        return self.name


class OnFormula(Requirement):
    """A requirement on one formula (``formula``): its unit, signals and
    limit (`with_limit` gives the formula another)."""

    @property
    def unit(self):
        return self.formula.unit

    def signals(self):
        return self.formula.signals()

    def edges(self, t, signals):
        return self.formula.edges(t, signals)

    def found_at_peaks(self, extreme=None):
        return self.formula.found_at_peaks(extreme)

    @property
    def limit_slope(self):
        return self.formula.limit_slope

    @property
    def limit(self):
        return self.formula.limit

    def with_limit(self, limit):
        if self.limit_slope is None:
            return super().with_limit(limit)        # refused, naming self
        return replace(self, formula=self.formula.with_limit(limit))


def _unit(signal, unit):
    return unit_of(signal) if unit is None else unit


@dataclass(frozen=True)
class Predicate(Requirement):
    """A predicate on a signal (`Below`, `Above`, `Within`): its margin
    at each time point from ``x = signal - of``.

    A subclass gives `symbol` (how its name reads) and `margins`.
    """

    signal: str
    limit: float
    of: object = 0.0            # a number or another signal's name
    unit: str = ''

    #: How the name reads, around ``x`` and the limit (``'{x} <= '``).
    symbol = None

    @property
    def name(self):
        x = self.signal if self.of == 0.0 else f'{self.signal} - {self.of}'
        return f'{self.symbol.format(x=x)}{self.limit:g} {self.unit}'.rstrip()

    def signals(self):
        return {self.signal} | ({self.of} if isinstance(self.of, str)
                                else set())

    def trace(self, t, signals):
        of = signals[self.of] if isinstance(self.of, str) else self.of
        return self.margins(signals[self.signal] - of)

    def with_limit(self, limit):
        return replace(self, limit=check_number(limit))

    def found_at_peaks(self, extreme=None):
        """Linear in ``x``: its least and greatest margins are at the peaks
        of ``x`` (`Within` says otherwise for its greatest), which are
        searched where ``x`` is a signal or the difference of two in one
        unit (`systems.requirements.extremes`)."""
        return not isinstance(self.of, str) or \
            unit_of(self.of) == unit_of(self.signal)

    def margins(self, x):
        """The margin at each point of ``x = signal - of``."""
        raise NotImplementedError


class Below(Predicate):
    """``signal <= limit``: margin ``limit - signal``."""

    symbol = '{x} <= '
    limit_slope = 1

    def margins(self, x):
        return self.limit - x


class Above(Predicate):
    """``signal >= limit``: margin ``signal - limit``."""

    symbol = '{x} >= '
    limit_slope = -1

    def margins(self, x):
        return x - self.limit


class Within(Predicate):
    """``|signal - of| <= limit``: margin ``limit - |signal - of|``."""

    symbol = '|{x}| <= '
    limit_slope = 1

    def found_at_peaks(self, extreme=None):
        """Its least margin is at a peak of ``x``, its greatest where
        ``x`` crosses zero (between two steps, as a rule)."""
        return extreme != 'max' and super().found_at_peaks(extreme)

    def margins(self, x):
        return self.limit - np.abs(x)


def check_number(limit, what='limit'):
    limit = float(limit)
    if math.isnan(limit):
        raise ValueError(f"{what} must be a number, got nan")
    return limit


def below(signal, limit, *, unit=None):
    """``signal <= limit``: margin ``limit - signal`` at each point."""
    return Below(signal, check_number(limit), unit=_unit(signal, unit))


def above(signal, limit, *, unit=None):
    """``signal >= limit``: margin ``signal - limit`` at each point."""
    return Above(signal, check_number(limit), unit=_unit(signal, unit))


def within(signal, limit, *, of=0.0, unit=None):
    """``|signal - of| <= limit``; `of` a number or a signal's name."""
    of = of if isinstance(of, str) else check_number(of, 'of')
    return Within(signal, check_number(limit), of, _unit(signal, unit))


class _SparseExtremum:
    """Range minimum (or maximum) of an array in O(1) a query."""

    def __init__(self, x, reduce):
        self.levels, self.reduce = [x], reduce
        width = 1
        while 2 * width <= x.size:
            last = self.levels[-1]
            self.levels.append(reduce(last[:-width], last[width:]))
            width *= 2

    def query(self, lo, hi, empty):
        """Reduction over ``x[lo:hi]`` for index arrays; `empty` if none."""
        count = hi - lo
        out = np.full(lo.shape, empty)
        some = count > 0
        level = np.zeros(lo.shape, dtype=int)
        level[some] = np.floor(np.log2(count[some])).astype(int)
        for k in np.unique(level[some]):
            rows = some & (level == k)
            table = self.levels[k]
            out[rows] = self.reduce(table[lo[rows]],
                                    table[hi[rows] - 2**k])
        return out


@dataclass(frozen=True)
class Temporal(OnFormula):
    """A formula over the window ``[t + start, t + end]`` of each point
    (`Always`, `Eventually`).

    A subclass gives `word` (its name), `reduce` (over the window) and
    `empty` (the value of a window with no point in it).
    """

    formula: Requirement
    start: float
    end: float

    word = reduce = empty = extreme = None

    @property
    def name(self):
        window = '' if (self.start, self.end) == (0.0, math.inf) else \
            f'[{self.start:g}, {self.end:g}]'
        return f'{self.word}{window}({self.formula.name})'

    def found_at_peaks(self, extreme=None):
        """At the first point, where its formula's `extreme` over the
        window is; nested in another window, not declared (its edges
        there are not the first point's)."""
        return extreme is None and self.formula.found_at_peaks(self.extreme)

    def edges(self, t, signals):
        """Its window's edges at the first point, and its formula's."""
        own = np.array([t[0] + self.start, t[0] + self.end])
        return np.concatenate([own[np.isfinite(own)],
                               self.formula.edges(t, signals)])

    def trace(self, t, signals):
        x = np.asarray(self.formula.trace(t, signals), dtype=float)
        x = np.broadcast_to(x, t.shape)
        lo = np.arange(t.size) if self.start == 0 else \
            np.searchsorted(t, t + self.start - EDGE_TOLERANCE, 'left')
        if self.end == math.inf:            # to the end: a running extremum
            tail = np.append(self.reduce.accumulate(x[::-1])[::-1],
                             self.empty)
            return tail[lo]
        hi = np.searchsorted(t, t + self.end + EDGE_TOLERANCE, 'right')
        return _SparseExtremum(x, self.reduce).query(lo, hi, self.empty)


class Always(Temporal):
    """The formula holds at every point of the window: its least margin
    there (``+inf`` for an empty window)."""

    word, reduce, empty = 'always', np.minimum, np.inf
    extreme = 'min'


class Eventually(Temporal):
    """The formula holds at some point of the window: its largest margin
    there (``-inf`` for an empty window)."""

    word, reduce, empty = 'eventually', np.maximum, -np.inf
    extreme = 'max'


def _window(start, end):
    start, end = check_number(start, 'start'), check_number(end, 'end')
    if not (0 <= start <= end):
        raise ValueError(f"a window needs 0 <= start <= end, got "
                         f"[{start}, {end}]")
    return start, end


def always(formula, start=0.0, end=math.inf):
    """`formula` holds at every point of ``[t + start, t + end]``."""
    return Always(formula, *_window(start, end))


def eventually(formula, start=0.0, end=math.inf):
    """`formula` holds at some point of ``[t + start, t + end]``."""
    return Eventually(formula, *_window(start, end))


@dataclass(frozen=True)
class Combination(Requirement):
    """Formulas combined point by point (`Both`, `Either`).

    A subclass gives `word` (between the names) and `reduce`.
    """

    formulas: tuple

    word = reduce = None

    #: The extreme of its formulas it takes point by point ('min', 'max').
    extreme = None

    @property
    def name(self):
        return '(' + self.word.join(f.name for f in self.formulas) + ')'

    def found_at_peaks(self, extreme=None):
        """Over a window, the same extreme of its point-by-point extreme
        is the extreme of its formulas' own; the other one (the least of
        `either`) is where two of them cross, not at a peak."""
        return extreme in (None, self.extreme) and all(
            f.found_at_peaks(extreme) for f in self.formulas)

    @property
    def unit(self):
        return self.formulas[0].unit

    def signals(self):
        return set().union(*(f.signals() for f in self.formulas))

    def edges(self, t, signals):
        return np.concatenate([f.edges(t, signals) for f in self.formulas])

    def trace(self, t, signals):
        out = self.formulas[0].trace(t, signals)
        for formula in self.formulas[1:]:
            out = self.reduce(out, formula.trace(t, signals))
        return np.broadcast_to(out, t.shape)


class Both(Combination):
    """All formulas hold: the least of their margins."""

    word, reduce = ' and ', np.minimum
    extreme = 'min'


class Either(Combination):
    """One formula holds: the largest of their margins."""

    word, reduce = ' or ', np.maximum
    extreme = 'max'


def _combination(formulas, kind):
    if not formulas or not all(isinstance(f, Requirement)
                               for f in formulas):
        raise TypeError(f"{kind.__name__.lower()}() takes one or more "
                        "requirements")
    units = sorted({f.unit for f in formulas})
    if len(units) > 1:
        raise ValueError(
            f"{kind.__name__.lower()}() of margins in "
            f"{' and '.join(map(repr, units))} "
            "would compare numbers of different units: check them as "
            "separate requirements (systems.verify takes several)")
    return kind(tuple(formulas))


def both(*formulas):
    """All formulas hold: the least of their margins (same unit)."""
    return _combination(formulas, Both)


def either(*formulas):
    """One formula holds: the largest of their margins (same unit)."""
    return _combination(formulas, Either)
