"""How the adaptive law's estimates travel, and what that shows in words.

`estimate_travel` measures each estimate's distance from its true value
at the start and the end of a run and its largest excursion;
`estimates_caption` says in words what these numbers show (figure 6's
caption, `systems.figures.estimates`).
"""

import textwrap
from typing import NamedTuple

import numpy as np

from systems.loops.parameters import NOMINAL_PLANT
from systems.loops.signals import signal as _signal

__all__ = ['estimates_caption', 'estimate_travel', 'true_values',
           'EstimateTravel', 'ESTIMATES', 'AT_TRUTH', 'CONVERGED', 'BARELY']


#: Plain-language names and units of the estimated parameters (eq. (11):
#: eta2' = b0*i - a1*eta2 - a2*sin(eta1)).
ESTIMATES = (
    ('a1', 'a1_hat', '$a_1$ (viscous friction)', '1/s'),
    ('a2', 'a2_hat', '$a_2$ (gravity)', '1/s$^2$'),
    ('b0', 'b0_hat', '$b_0$ (acceleration per current)', 'rad/(A s$^2$)'),
    ('p', 'p_hat', '$p = 1/b_0$', 'A s$^2$/rad'),
)


#: An estimate within this fraction of the true value is "at" it.
AT_TRUTH = 0.01


#: An estimate that ends within this fraction of the true value has
#: converged (for `estimates_caption`).
CONVERGED = 0.05


#: An estimate whose largest excursion from its start is below this
#: fraction of its initial distance to the truth "barely moves".
BARELY = 0.1


class EstimateTravel(NamedTuple):
    """How an estimate moved, relative to its true value.

    Attributes
    ----------
    name : str
        ``'a1'``, ``'a2'``, ``'b0'`` or ``'p'``.
    start, end : float
        Distance from the true value at the start and at the end, as a
        fraction of the true value.
    excursion : float
        Largest distance from the estimate's start value during the run,
        as a fraction of the true value.
    """

    name: str
    start: float
    end: float
    excursion: float


def estimate_travel(resp, truth=None):
    """`EstimateTravel` of ``a1, a2, b0, p``, from a response's estimates.

    Parameters
    ----------
    resp : TimeResponseData
        Response of the adaptive loop (outputs ``a1_hat, a2_hat, b0_hat,
        p_hat``).
    truth : dict, optional
        True ``a1, a2, b0`` (default `NOMINAL_PLANT`); the true ``p`` is
        ``1/b0``.

    Returns
    -------
    list of EstimateTravel
    """
    true = true_values(truth)
    travel = []
    for key, signal, _, _ in ESTIMATES:
        estimate, scale = _signal(resp, signal), abs(true[key])
        travel.append(EstimateTravel(
            key, abs(estimate[0] - true[key]) / scale,
            abs(estimate[-1] - true[key]) / scale,
            float(np.max(np.abs(estimate - estimate[0]))) / scale))
    return travel


def true_values(truth=None):
    """The true ``a1, a2, b0, p`` of `truth` (default `NOMINAL_PLANT`)."""
    truth = NOMINAL_PLANT if truth is None else truth
    return {'a1': truth['a1'], 'a2': truth['a2'], 'b0': truth['b0'],
            'p': 1 / truth['b0']}


def _percent(fraction):
    value = 100 * fraction
    return f'{value:.3g} %' if value >= 1 else f'{value:.2g} %'


def _verb(travel, singular, plural):
    return singular if len(travel) == 1 else plural


def _names(travel):
    names = [t.name for t in travel]
    return names[0] if len(names) == 1 else (', '.join(names[:-1])
                                             + ' and ' + names[-1])


def estimates_caption(resp, truth=None):
    """The caption of figure 6, written from the estimates it shows.

    It gives each estimate's distance from the true value at the start
    and at the end, and its largest excursion (`estimate_travel`), then
    says what the numbers show: estimates that start at the true values
    and stay there; estimates that converge (end within `CONVERGED`);
    estimates that barely move (excursion below `BARELY` of their
    initial distance: the adaptation gains are small against these
    parameters); estimates that move but end about as far as they started
    (the set-point moves are not persistently exciting).  Each cause is
    named only where an estimate shows it.

    Parameters
    ----------
    resp, truth
        As for `estimate_travel`.

    Returns
    -------
    str
        Lines of text, the first the numbers.
    """
    travel = estimate_travel(resp, truth)
    numbers = ('Distance from the true value, at start -> at end '
               '(largest excursion from the start): ' + '; '.join(
                   f'{t.name} {_percent(t.start)} -> {_percent(t.end)} '
                   f'({_percent(t.excursion)})' for t in travel) + '.')
    if all(t.start <= AT_TRUTH for t in travel):
        worst = max(travel, key=lambda t: t.end)
        moved = max(travel, key=lambda t: t.excursion)
        verdict = [
            f'The estimates start at the true values and end within '
            f'{_percent(worst.end)} of them (largest excursion: '
            f'{moved.name}, {_percent(moved.excursion)}): with the true '
            f'values there is nothing to learn, and the law leaves them '
            f'close.']
        return '\n'.join(textwrap.wrap(numbers, 125)
                          + textwrap.wrap(' '.join(verdict), 125))
    wrong = [t for t in travel if t.start > AT_TRUTH]
    converged = [t for t in wrong if t.end <= CONVERGED]
    slow = [t for t in wrong if t.end > CONVERGED
            and t.excursion < BARELY * t.start]
    wander = [t for t in wrong if t.end > CONVERGED
              and t.excursion >= BARELY * t.start
              and t.end > 0.5 * t.start]
    verdict = []
    if converged:
        verdict.append(f'{_names(converged)} '
                       f'{_verb(converged, "converges", "converge")}, to '
                       f'within {_percent(max(t.end for t in converged))}.')
    if slow:
        verdict.append(
            f'{_names(slow)} {_verb(slow, "barely moves", "barely move")} '
            f'(by at most '
            f'{_percent(max(t.excursion for t in slow))} of the true '
            f'value): the update law moves an estimate at a rate set by '
            f'its adaptation gain (Gamma, gamma_p) and the tracking '
            f'errors, and these gains are small against the parameters.')
    if wander:
        verdict.append(
            f'{_names(wander)} {_verb(wander, "moves", "move")} (by up to '
            f'{_percent(max(t.excursion for t in wander))}) but '
            f'{_verb(wander, "ends", "end")} about as far from the true '
            f'{_verb(wander, "value as it", "values as they")} started: '
            f'a few set-point moves are not persistently exciting (they '
            f'do not separate friction, gravity and torque constant).')
    if len(converged) < len(wrong):
        verdict.append('The design needs the estimates only to make the '
                       'tracking error vanish, not to converge.')
    return '\n'.join(textwrap.wrap(numbers, 125)
                      + textwrap.wrap(' '.join(verdict), 125))
