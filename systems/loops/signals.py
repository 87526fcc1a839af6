"""The loops' signals: one vocabulary of names, units and meanings.

Every signal a loop of the toolbox carries, with its unit and meaning
(`SIGNALS`, a `Signal` each); the requirements' margins, the CSV files'
side files and the figures' axes read their units here.  `signals_of` is
the one way a response is read: its time points and each output, and
the set-point ``v``, as arrays by name; `signal` reads one output.
"""

from typing import NamedTuple

import numpy as np

__all__ = ['Signal', 'SIGNALS', 'SIGNAL_UNITS', 'signals_of', 'signal',
           'unit_of']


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
    ('omega', 'rad/s', 'arm speed'),
    ('yr', 'rad', 'reference trajectory (eq. 16)'),
    ('yr_dot', 'rad/s', 'its first derivative'),
    ('yr_ddot', 'rad/s^2', 'its second derivative'),
    ('i_ref', 'A', "current command (the paper's u_c)"),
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
    signals : dict of ndarray
        Each output by its label, and the input ``v`` where the response
        has one, each with the shape of `t`.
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
    return t, signals


def signal(resp, name):
    """Output `name` of `resp`, with a message saying what is missing."""
    if name not in resp.output_labels:
        raise ValueError(
            f"the response has no output '{name}' (it has "
            f"{', '.join(resp.output_labels)}); plot a loop that has it")
    y = np.asarray(resp.y, dtype=float).reshape(len(resp.output_labels), -1)
    return y[list(resp.output_labels).index(name)]
