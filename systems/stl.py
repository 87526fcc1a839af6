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
from dataclasses import dataclass

import numpy as np

from .errors import UnknownNameError

__all__ = ['Requirement', 'OnFormula', 'Predicate', 'Temporal',
           'Combination', 'below', 'above', 'within', 'always', 'eventually',
           'both', 'either', 'signals_of', 'check_number', 'SIGNAL_UNITS',
           'EDGE_TOLERANCE']

#: Units of the loops' signals, for the margins of predicates on them.
SIGNAL_UNITS = {'theta': 'rad', 'omega': 'rad/s', 'yr': 'rad',
                'yr_dot': 'rad/s', 'yr_ddot': 'rad/s^2', 'v': 'rad',
                'i_ref': 'A', 'i': 'A', 'u': 'V'}

#: Window edges closer than this to a time point include it [s].
EDGE_TOLERANCE = 1e-9


def signals_of(resp):
    """The time points and signals (outputs and ``v``) of a response."""
    t = np.asarray(resp.time, dtype=float)
    # The raw arrays, read once (each ``resp.outputs`` builds them anew).
    y = np.asarray(resp.y, dtype=float).reshape(len(resp.output_labels), -1)
    signals = dict(zip(resp.output_labels, y, strict=True))
    if 'v' in resp.input_labels:
        u = np.asarray(resp.u, dtype=float).reshape(
            len(resp.input_labels), -1)
        v = u[list(resp.input_labels).index('v')]
        signals['v'] = np.broadcast_to(v, t.shape)
    return t, signals


class Requirement:
    """A formula whose robustness at each time point is a signed margin.

    Subclasses give ``name``, ``unit``, `signals` and `trace`.
    """

    def margin(self, resp):
        """The margin of the requirement on a response, in `unit`.

        The robustness at the response's first time point.

        Raises
        ------
        UnknownNameError
            For a signal the response does not have.
        ValueError
            For a signal with values that are not finite.
        """
        t, signals = signals_of(resp)
        return self.margin_of(t, signals)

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
    """A requirement on one formula (``formula``): its unit and signals."""

    @property
    def unit(self):
        return self.formula.unit

    def signals(self):
        return self.formula.signals()


def _unit(signal, unit):
    return SIGNAL_UNITS.get(signal, '') if unit is None else unit


@dataclass(frozen=True)
class Predicate(Requirement):
    """``sign * (x - of) + limit`` or ``limit - |x - of|`` (`within`)."""

    signal: str
    limit: float
    kind: str                   # 'below', 'above' or 'within'
    of: object = 0.0            # a number or another signal's name
    unit: str = ''

    @property
    def name(self):
        x = self.signal if self.of == 0.0 else f'{self.signal} - {self.of}'
        sign = {'below': f'{x} <= ', 'above': f'{x} >= ',
                'within': f'|{x}| <= '}[self.kind]
        return f'{sign}{self.limit:g} {self.unit}'.rstrip()

    def signals(self):
        return {self.signal} | ({self.of} if isinstance(self.of, str)
                                else set())

    def trace(self, t, signals):
        of = signals[self.of] if isinstance(self.of, str) else self.of
        x = signals[self.signal] - of
        if self.kind == 'below':
            return self.limit - x
        if self.kind == 'above':
            return x - self.limit
        return self.limit - np.abs(x)


def check_number(limit, what='limit'):
    limit = float(limit)
    if math.isnan(limit):
        raise ValueError(f"{what} must be a number, got nan")
    return limit


def below(signal, limit, *, unit=None):
    """``signal <= limit``: margin ``limit - signal`` at each point."""
    return Predicate(signal, check_number(limit), 'below',
                     unit=_unit(signal, unit))


def above(signal, limit, *, unit=None):
    """``signal >= limit``: margin ``signal - limit`` at each point."""
    return Predicate(signal, check_number(limit), 'above',
                     unit=_unit(signal, unit))


def within(signal, limit, *, of=0.0, unit=None):
    """``|signal - of| <= limit``; `of` a number or a signal's name."""
    of = of if isinstance(of, str) else check_number(of, 'of')
    return Predicate(signal, check_number(limit), 'within', of,
                     _unit(signal, unit))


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
    """`always` or `eventually` of a formula over ``[t + start, t + end]``."""

    formula: Requirement
    start: float
    end: float
    kind: str                   # 'always' or 'eventually'

    @property
    def name(self):
        window = '' if (self.start, self.end) == (0.0, math.inf) else \
            f'[{self.start:g}, {self.end:g}]'
        return f'{self.kind}{window}({self.formula.name})'

    def trace(self, t, signals):
        x = np.asarray(self.formula.trace(t, signals), dtype=float)
        x = np.broadcast_to(x, t.shape)
        reduce, empty = (np.minimum, np.inf) if self.kind == 'always' \
            else (np.maximum, -np.inf)
        lo = np.arange(t.size) if self.start == 0 else \
            np.searchsorted(t, t + self.start - EDGE_TOLERANCE, 'left')
        if self.end == math.inf:            # to the end: a running extremum
            tail = np.append(reduce.accumulate(x[::-1])[::-1], empty)
            return tail[lo]
        hi = np.searchsorted(t, t + self.end + EDGE_TOLERANCE, 'right')
        return _SparseExtremum(x, reduce).query(lo, hi, empty)


def _window(start, end):
    start, end = check_number(start, 'start'), check_number(end, 'end')
    if not (0 <= start <= end):
        raise ValueError(f"a window needs 0 <= start <= end, got "
                         f"[{start}, {end}]")
    return start, end


def always(formula, start=0.0, end=math.inf):
    """`formula` holds at every point of ``[t + start, t + end]``."""
    return Temporal(formula, *_window(start, end), 'always')


def eventually(formula, start=0.0, end=math.inf):
    """`formula` holds at some point of ``[t + start, t + end]``."""
    return Temporal(formula, *_window(start, end), 'eventually')


@dataclass(frozen=True)
class Combination(Requirement):
    """`both` (the least margin) or `either` (the largest) of formulas."""

    formulas: tuple
    kind: str                   # 'both' or 'either'

    @property
    def name(self):
        word = ' and ' if self.kind == 'both' else ' or '
        return '(' + word.join(f.name for f in self.formulas) + ')'

    @property
    def unit(self):
        return self.formulas[0].unit

    def signals(self):
        return set().union(*(f.signals() for f in self.formulas))

    def trace(self, t, signals):
        reduce = np.minimum if self.kind == 'both' else np.maximum
        out = self.formulas[0].trace(t, signals)
        for formula in self.formulas[1:]:
            out = reduce(out, formula.trace(t, signals))
        return np.broadcast_to(out, t.shape)


def _combination(formulas, kind):
    if not formulas or not all(isinstance(f, Requirement)
                               for f in formulas):
        raise TypeError(f"{kind}() takes one or more requirements")
    units = sorted({f.unit for f in formulas})
    if len(units) > 1:
        raise ValueError(
            f"{kind}() of margins in {' and '.join(map(repr, units))} "
            "would compare numbers of different units: check them as "
            "separate requirements (systems.verify takes several)")
    return Combination(tuple(formulas), kind)


def both(*formulas):
    """All formulas hold: the least of their margins (same unit)."""
    return _combination(formulas, 'both')


def either(*formulas):
    """One formula holds: the largest of their margins (same unit)."""
    return _combination(formulas, 'either')
