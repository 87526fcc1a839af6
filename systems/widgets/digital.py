"""The explorers of notebook 06 (going digital): period and delay.

Both run the digital adaptive loop (without its monitor) and the digital
PID: `systems.adaptive_loop` and `systems.pid_loop` with
``digital=blocks.Digital(period, delay=...)``, the controller's blocks
and the reference model sampled (forward Euler of their own equations
once a sample, the command held in between).  The scenario is `LEVELS`
(1 rad, then back to 0, `HOLD` s each) reported every `GRID` s, so that
what happens within a sample shows.  Dashed lines are what each digital
loop is compared with.

The tracking error drawn and measured is ``theta - yr`` with ``yr`` the
reference the controller tracks, at its sample instants and joined by
straight lines (`sampled_reference`).  A digital loop's output ``yr`` is
its sampled reference model's, held between samples (a staircase), and
``theta - yr`` with it (what `systems.metrics` and the requirements read)
swings by about ``yr_dot * T`` within each sample even where the arm is
exactly where the controller wants it.

* `sample_period_explorer`: the sample period, the continuous loops
  dashed;
* `computation_delay_explorer`: a computation delay of one period (or
  none) at a chosen period, the loops without delay dashed.

Unlike the lessons' sliders (`systems.widgets.lessons`), whose ranges
stop where a run would fail, these sweep through the periods where a
loop goes unstable: that is their lesson.  A run that diverges
(`systems.DivergenceError`, or any `systems.SimulationError`) has its
lines emptied and its title says where it stopped; the other loop is
drawn as usual.
"""


import numpy as np
from scipy.integrate import trapezoid

import blocks
from systems.errors import SimulationError
from systems.loops.builders import adaptive_loop, pid_loop
from systems.loops.scenarios import setpoint_steps
from systems.loops.signals import signals_of
from systems.simulation.simulator import simulate
from systems.widgets.base import Slider, drawn_explorer, rescale, stacked_axes

__all__ = ['sample_period_explorer', 'computation_delay_explorer',
           'LEVELS', 'HOLD', 'GRID', 'digital_loops',
           'sampled_reference', 'tracking_error']

#: The digital explorers' set-points [rad], each held `HOLD` s, reported
#: every `GRID` s (the resolution `systems.verify` measures margins at).
LEVELS, HOLD, GRID = (1.0, 0.0), 2.0, 0.5e-3

#: Colours of the two loops (the continuous or undelayed ones in grey).
_COLOURS = {'adaptive': 'tab:blue', 'PID': 'tab:orange'}


def digital_loops(period=None, delay=False):
    """The adaptive loop (no monitor) and the PID, digital at `period`.

    ``{'adaptive': loop, 'PID': loop}``; continuous for ``period=None``,
    with a computation delay of one period for `delay`.
    """
    digital = None if period is None else blocks.Digital(period,
                                                         delay=bool(delay))
    return {'adaptive': adaptive_loop(monitor=False, digital=digital),
            'PID': pid_loop(digital=digital)}


def sampled_reference(resp, period=None, phase=0.0):
    """The reference ``yr`` of a response as its controller tracks it.

    A continuous loop's ``yr`` as it is; a digital loop's (sampled every
    `period` s from `phase` on, its ``yr`` held between samples) at its
    sample instants, joined by straight lines: the staircase without its
    steps.  The samples are read where the response reports them (every
    point holds the last sample's value); a period shorter than the
    response's spacing skips the samples in between.

    Returns
    -------
    ndarray
        On the response's time points.
    """
    t, o = signals_of(resp)
    yr = np.asarray(o['yr'], dtype=float)
    if period is None:
        return yr
    # The sample each point holds (1e-9: a point at a sample instant
    # holds that sample, whatever the rounding of t / period).
    k = np.floor((t - phase) / period + 1e-9)
    first = np.r_[True, k[1:] != k[:-1]]
    return np.interp(t, phase + k[first] * period, yr[first])


def _run(loop, timepts, v):
    """The response, or the error of a run that failed."""
    try:
        return simulate(loop, timepts, v)
    except SimulationError as error:
        return error


def _failure(error):
    """What a title says of a run that failed."""
    when = getattr(error, 'time', None)
    if when is not None:
        return f'diverged at t = {when:.2f} s'
    return f'failed ({type(error).__name__})'


def tracking_error(resp, period=None):
    """``theta - yr`` of a response, ``yr`` its `sampled_reference`."""
    return signals_of(resp)[1]['theta'] - sampled_reference(resp, period)


def _summary(resp, period):
    """IAE [rad s] and largest |theta - yr| [rad] (`tracking_error`), and
    peak |u| [V], of a run."""
    t, o = signals_of(resp)
    error = np.abs(tracking_error(resp, period))
    return (float(trapezoid(error, t)), float(np.max(error)),
            float(np.max(np.abs(o['u']))))


class _Panels:
    """Two error axes (adaptive, PID) and one voltage axes; per loop a
    solid line (the run drawn) and a dashed one (its comparison)."""

    def __init__(self, title, dashed_label, solid_label):
        self.timepts, self.v = setpoint_steps(LEVELS, HOLD, GRID)
        self.fig, axes = stacked_axes(3, height=2.3, title=title)
        self.errors = dict(zip(_COLOURS, axes[:2], strict=True))
        self.voltage = axes[2]
        self.solid, self.dashed = {}, {}
        for name, colour in _COLOURS.items():
            ax = self.errors[name]
            self.dashed[name, 'e'], = ax.plot([], [], '--', color='0.45',
                                              linewidth=1.0,
                                              label=dashed_label)
            self.solid[name, 'e'], = ax.plot([], [], color=colour,
                                             linewidth=1.0,
                                             label=solid_label)
            self.dashed[name, 'u'], = self.voltage.plot(
                [], [], '--', color='0.45', linewidth=0.8,
                label=dashed_label if name == 'PID' else None)
            self.solid[name, 'u'], = self.voltage.plot(
                [], [], color=colour, linewidth=0.8, alpha=0.85,
                label=f'{name}, {solid_label}')
            ax.set_ylabel(f'{name}:\n' + r'$\theta - y_r$ [rad]')
            ax.legend(loc='upper right', fontsize='small')
        self.voltage.set_ylabel('voltage $u$ [V]')
        self.voltage.legend(
            handles=[self.solid[name, 'u'] for name in _COLOURS]
            + [self.dashed['PID', 'u']], loc='upper right',
            fontsize='small')

    def run(self, loops, period):
        return {name: _run(loop, self.timepts, self.v)
                for name, loop in loops.items()}

    def show(self, lines, runs, period):
        """Set `lines` (solid or dashed) to `runs` sampled every `period`
        (None: continuous); a failed run empties its lines."""
        for name, resp in runs.items():
            if isinstance(resp, Exception):
                lines[name, 'e'].set_data([], [])
                lines[name, 'u'].set_data([], [])
                continue
            t, o = signals_of(resp)
            lines[name, 'e'].set_data(t, tracking_error(resp, period))
            lines[name, 'u'].set_data(t, o['u'])

    def titles(self, heading, runs, period, compared, compared_period,
               what):
        """Each error axes: the run's IAE against its comparison's (`what`)
        and its largest error; the voltage axes: the peaks."""
        peaks = []
        for name, resp in runs.items():
            other = compared[name]
            versus = (f'{what}: {_failure(other)}'
                      if isinstance(other, Exception) else
                      f'{what} IAE '
                      f'{_summary(other, compared_period)[0]:.4f} rad s')
            if isinstance(resp, Exception):
                text = f'{name}, {heading}: {_failure(resp)} ({versus})'
                peaks.append(f'{name} diverged')
            else:
                iae, largest, peak = _summary(resp, period)
                text = (f'{name}, {heading}: IAE {iae:.4f} rad s, largest '
                        f'{largest:.4f} rad ({versus})')
                peaks.append(f'{name} {peak:.1f} V')
            self.errors[name].set_title(text, fontsize='medium')
        self.voltage.set_title('peak |u| of the digital loops: '
                               + ', '.join(peaks), fontsize='medium')
        rescale(*self.errors.values(), self.voltage)


def sample_period_explorer():
    """Notebook 06: the sample period against the continuous loops.

    The digital adaptive loop and the digital PID (`digital_loops`) on
    `LEVELS`; the slider sets the sample period ``T`` [ms] from 0.1 ms
    (10 kHz) to 20 ms (50 Hz).  Dashed: the continuous loops.  The
    digital PID diverges from about 4 ms on (forward Euler of its 2 ms
    derivative filter is unstable beyond twice the filter's time
    constant); its lines are then emptied.
    """
    panels = _Panels('Sample period: digital controllers against their '
                     'continuous versions (dashed)', 'continuous',
                     'digital')
    continuous = panels.run(digital_loops(None), None)
    panels.show(panels.dashed, continuous, None)

    def draw(period_ms):
        period = period_ms * 1e-3
        runs = panels.run(digital_loops(period), period)
        panels.show(panels.solid, runs, period)
        panels.titles(f'T = {period_ms:g} ms ({1 / period:.5g} Hz)', runs,
                      period, continuous, None, 'continuous')

    return drawn_explorer(panels.fig, Slider('sample period T [ms]', 0.1,
                                             20.0, 0.1, 1.0), draw)


def computation_delay_explorer(period=0.004):
    """Notebook 06: a computation delay of one period, at `period`.

    The digital adaptive loop and the digital PID (`digital_loops`) at
    the sample period `period` [s] on `LEVELS`; the slider sets the
    computation delay on the command ``i_ref`` in periods, 0 or 1.
    Dashed: the same loops without delay.  At the default 4 ms the PID
    is stable without delay and diverges with it (its forward-Euler
    derivative filter sits at its stability limit there, a mode that
    alternates sign every sample, and the delay tips it over); the
    adaptive loop keeps its tracking there.

    Parameters
    ----------
    period : float, optional
        The sample period [s].
    """
    panels = _Panels(f'Computation delay at T = {1e3 * period:g} ms: '
                     'the loops without delay dashed', 'no delay',
                     'the slider\'s delay')
    undelayed = panels.run(digital_loops(period), period)
    panels.show(panels.dashed, undelayed, period)

    def draw(delay):
        runs = panels.run(digital_loops(period, delay=delay >= 0.5),
                          period)
        panels.show(panels.solid, runs, period)
        heading = 'one period of delay' if delay >= 0.5 else 'no delay'
        panels.titles(heading, runs, period, undelayed, period,
                      'no delay')

    return drawn_explorer(panels.fig, Slider(
        'computation delay [periods]', 0.0, 1.0, 1.0, 0.0), draw)
