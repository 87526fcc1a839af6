"""The loops' signals: one vocabulary of names, units and meanings.

Every signal a loop of the toolbox carries, with its unit and meaning
(`SIGNALS`, a `Signal` each); the requirements' margins, the CSV files'
side files and the figures' axes read their units here.  `signals_of` is
the one way a response is read: its time points and each output, and
the set-point ``v``, as arrays by name; `signal` reads one output;
`moves` finds the set-point's moves in them.
"""

from typing import NamedTuple

import numpy as np

__all__ = ['Signal', 'SIGNALS', 'SIGNAL_UNITS', 'signals_of', 'signal',
           'unit_of', 'Signals', 'Move', 'moves', 'STEPS_ATTRIBUTE',
           'SLOPES_ATTRIBUTE', 'Slopes', 'LeftLimits', 'slopes_of']

#: The attribute of a response that holds its set-point where it was
#: given as steps (`systems.simulate` sets it): ``{'v': Steps}``.
STEPS_ATTRIBUTE = 'input_steps'

#: The attribute of a response reported at its solver's steps that holds
#: the signals' slopes there (a `Slopes`; `systems.simulate` sets it with
#: ``resolve_extremes`` on a route that reports its steps).
SLOPES_ATTRIBUTE = 'signal_slopes'


class LeftLimits(NamedTuple):
    """The signals just before each instant where a run restarts (a
    sample, a set-point's jump), which the response reports just after.

    Attributes
    ----------
    time : ndarray (k,)
        The instants.
    values, slopes : dict
        Signal name -> its value and its slope [unit/s] just before
        each instant (arrays of shape (k,)).
    """

    time: np.ndarray
    values: dict
    slopes: dict


class Slopes(NamedTuple):
    """The slopes of a response's signals at its time points.

    Attributes
    ----------
    slopes : dict
        Signal name (outputs and ``v``) -> its slope [unit/s] at each
        time point, from the right (after a jump at its instant).
    left : LeftLimits
        The signals just before each restart of the run.
    kinks : LeftLimits
        The signals' slopes just before each time point where an input
        given as samples turns (its ramp changes slope; the values are
        those at the point).
    resolution : float or None
        The run's ``resolve_extremes`` [s]: the spacing at which a
        requirement whose margin is not found at the peaks alone reads
        the signals' cubics (`systems.requirements.extremes`).
    """

    slopes: dict
    left: LeftLimits
    kinks: LeftLimits
    resolution: float = None


def slopes_of(resp):
    """The `Slopes` of a response reported at its solver's steps, or
    None for a response without them."""
    return getattr(resp, SLOPES_ATTRIBUTE, None)


class Signals(dict):
    """A response's signals by name, and where its inputs jump.

    Attributes
    ----------
    jumps : dict
        Input name -> the times its steps jump within the record (an
        input given as samples has none: it ramps between them).
    """

    def __init__(self, values, jumps=None):
        super().__init__(values)
        self.jumps = dict(jumps or {})


class Signal(NamedTuple):
    """A signal's name, unit and meaning.

    Attributes
    ----------
    name : str
        Its name in the loops (``'theta'``).
    unit : str
        Its unit (``'rad'``; '' where it has none).
    meaning : str
        What it is, in a few words.
    heading : str
        Its column heading in a CSV file: the name, but where the name
        could mislead (the Lyapunov function ``V`` beside the voltage
        ``u``).
    """

    name: str
    unit: str
    meaning: str
    heading: str = ''

    @property
    def column(self):
        """The CSV heading (`heading`, or the name)."""
        return self.heading or self.name


def _signals(*rows):
    return {row[0]: Signal(*row) for row in rows}


#: Every signal of the toolbox's loops by name.  The monitor's Lyapunov
#: function ``V`` is written as ``V2_lyapunov`` in CSV files, so that
#: nobody reads it as a voltage beside ``u``; V2 sums squares of errors of
#: different units (z1 in rad, z2 in A s, ...) and has none.
SIGNALS = _signals(
    ('time', 's', 'time'),
    ('v', 'rad', 'set-point'),
    ('theta', 'rad', 'arm angle'),
    ('theta_meas', 'rad', 'arm angle as the angle sensor measures it '
     '(blocks.angle_sensor)'),
    ('omega', 'rad/s', 'arm speed'),
    ('yr', 'rad', 'reference trajectory (eq. 16)'),
    ('yr_dot', 'rad/s', 'its first derivative'),
    ('yr_ddot', 'rad/s^2', 'its second derivative'),
    ('i_ref', 'A', "current command (the paper's u_c)"),
    ('i_ref_computed', 'A', 'current command as a digital controller '
     'computed it, one period before its computation delay applies it'),
    ('i', 'A', 'armature current'),
    ('u', 'V', 'motor input voltage'),
    ('a1_hat', '1/s', 'estimate of a1 (viscous friction)'),
    ('a2_hat', '1/s^2', 'estimate of a2 (gravity)'),
    ('b0_hat', 'rad/(A s^2)', 'estimate of b0'),
    ('p_hat', 'A s^2/rad', 'estimate of p = 1/b0'),
    ('eps1', 'rad', 'observer error of x1 = theta (eq. 2)'),
    ('eps2', 'rad/s', 'observer error of x2 = omega + a1*theta'),
    ('z1', 'rad', 'tracking error theta - yr'),
    ('z2', 'A s', 'second error coordinate v02 - alpha1'),
    ('V', '', 'Lyapunov function V2 (eq. 5; a sum of squares of errors '
     'of different units, no unit)', 'V2_lyapunov'),
    ('dissipation_rate', '1/s', 'V2 per second: c1*z1^2 + c2*z2^2 + '
     '|eps|^2/d1, the decrease of V2 with an ideal current'),
    ('dissipated', '', 'integral of the dissipation rate (as V2, no '
     'unit)'),
)

#: The unit of each signal by name (from `SIGNALS`).
SIGNAL_UNITS = {name: s.unit for name, s in SIGNALS.items()}


def unit_of(name):
    """The unit of signal `name` ('' for a signal `SIGNALS` lacks)."""
    known = SIGNALS.get(name)
    return known.unit if known is not None else ''


def signals_of(resp):
    """The time points and signals (outputs and ``v``) of a response.

    Returns
    -------
    t : ndarray
    signals : Signals
        Each output by its label, and the input ``v`` where the response
        has one, each with the shape of `t`; its ``jumps`` say where a
        set-point given as steps jumps.
    """
    t = np.asarray(resp.time, dtype=float)
    # The raw arrays, read once (each ``resp.outputs`` builds them anew).
    y = np.asarray(resp.y, dtype=float).reshape(len(resp.output_labels), -1)
    signals = dict(zip(resp.output_labels, y, strict=True))
    if 'v' in resp.input_labels:
        u = np.asarray(resp.u, dtype=float).reshape(
            len(resp.input_labels), -1)
        v = u[list(resp.input_labels).index('v')]
        signals['v'] = np.broadcast_to(v, t.shape)
    steps = getattr(resp, STEPS_ATTRIBUTE, None) or {}
    jumps = {name: given.jumps(t[0], t[-1]) for name, given in steps.items()}
    return t, Signals(signals, jumps)


class Move(NamedTuple):
    """A set-point move: samples ``first`` to ``stop`` (excluded)."""

    first: int
    stop: int
    origin: float
    target: float


def moves(t, v, theta, jumps=None):
    """The set-point moves of a record.

    The record's start is the first move, from the arm's initial angle
    ``theta[0]`` to ``v[0]``; each move lasts until the next starts.
    Given as steps (`jumps`, their times), a move starts at its jump's
    instant (the first sample there or after); given as samples, at the
    sample before ``v`` changes (python-control ramps between samples: a
    run of consecutive changing samples is one move).
    """
    if jumps is not None:
        firsts = np.unique(np.searchsorted(t, np.asarray(jumps) - 1e-9 * (
            1.0 + np.abs(np.asarray(jumps)))))
        firsts = firsts[(firsts > 0) & (firsts < t.size)]
        origins = [theta[0], *v[firsts - 1]]
        targets = [v[0], *v[firsts]]
    else:
        changes = np.flatnonzero(np.diff(v) != 0)
        breaks = np.flatnonzero(np.diff(changes) != 1)
        firsts = changes[np.concatenate([[0], breaks + 1])] \
            if changes.size else changes
        lasts = changes[np.concatenate([breaks, [changes.size - 1]])] \
            if changes.size else changes
        origins = [theta[0], *v[firsts]]
        targets = [v[0], *v[lasts + 1]]
    starts = [0, *firsts.tolist()]
    stops = [*firsts.tolist(), t.size]
    return [Move(*move) for move in zip(starts, stops, origins, targets,
                                        strict=True)]


def signal(resp, name):
    """Output `name` of `resp`, with a message saying what is missing."""
    if name not in resp.output_labels:
        raise ValueError(
            f"the response has no output '{name}' (it has "
            f"{', '.join(resp.output_labels)}); plot a loop that has it")
    y = np.asarray(resp.y, dtype=float).reshape(len(resp.output_labels), -1)
    return y[list(resp.output_labels).index(name)]
