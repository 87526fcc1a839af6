"""Figures 1, 2, 3, 5 and 7: responses over time, one function each.

Figures 1-3 and 5 are the seed paper's (its figures did not survive the
text; their captions did): the tracking, its error, the current and the
observer error; figure 7 compares loops (adaptive against the PID).
"""

import numpy as np

from systems.figures.style import REFERENCE_STYLE as _REFERENCE_STYLE
from systems.figures.style import figure as _figure
from systems.figures.style import finish as _finish
from systems.figures.style import setpoint as _setpoint
from systems.figures.style import signal as _signal

__all__ = ['plot_tracking', 'plot_tracking_error', 'plot_current',
           'plot_observer_error', 'plot_comparison']


def plot_tracking(resp):
    """Figure 1: the arm angle, the reference trajectory and the set-point.

    Parameters
    ----------
    resp : TimeResponseData
        Response of a loop with outputs ``theta`` and ``yr`` and input
        ``v``.

    Returns
    -------
    Figure
        Angle [rad] against time [s]: set-point ``v``, the reference
        model's trajectory ``yr`` and the arm angle ``theta``; dash-dotted
        lines mark the horizontal arm (``theta = +-pi/2``, those within
        half the curves' span of them), past which gravity pulls the
        other way.
    """
    fig, axes = _figure('Trajectory tracking: arm angle against the '
                        'reference trajectory')
    ax = axes[0, 0]
    _setpoint(ax, resp)
    ax.plot(resp.time, _signal(resp, 'yr'),
            label='reference trajectory $y_r$', **_REFERENCE_STYLE)
    ax.plot(resp.time, _signal(resp, 'theta'), label=r'arm angle $\theta$',
            linewidth=1.8, alpha=0.8)
    _horizontal_lines(ax)
    _finish(ax, 'angle [rad]', resp)
    return fig


def _horizontal_lines(ax):
    """Dotted lines at the horizontal arm, ``theta = +-pi/2``, in view.

    A line near the curves' range is drawn inside the axes, with a margin
    (never on the frame): the limits widen to hold it.  One farther than
    half the curves' span from them is left out.
    """
    low, high = ax.dataLim.y0, ax.dataLim.y1
    span = max(high - low, 1e-12)
    shown = [level for level in (np.pi / 2, -np.pi / 2)
             if low - 0.5 * span <= level <= high + 0.5 * span]
    for k, level in enumerate(shown):
        ax.axhline(level, color='tab:red', linewidth=0.8, linestyle='-.',
                   label=(r'arm horizontal ($\theta = \pm\pi/2$)'
                          if k == 0 else None))
    low, high = min([low, *shown]), max([high, *shown])
    margin = 0.06 * (high - low)
    ax.set_ylim(low - margin, high + margin)


def plot_tracking_error(resp):
    """Figure 2: the tracking error ``theta - yr``.

    Parameters
    ----------
    resp : TimeResponseData
        Response with outputs ``theta`` and ``yr``.

    Returns
    -------
    Figure
        Tracking error ``z1 = theta - yr`` [rad] against time [s].
    """
    fig, axes = _figure(r'Trajectory tracking error $z_1 = \theta - y_r$')
    ax = axes[0, 0]
    ax.plot(resp.time, _signal(resp, 'theta') - _signal(resp, 'yr'),
            label=r'$\theta - y_r$')
    ax.axhline(0, color='k', linewidth=0.6)
    _finish(ax, 'tracking error [rad]', resp)
    return fig


def plot_current(resp):
    """Figure 3: the armature current, its command and the current error.

    Parameters
    ----------
    resp : TimeResponseData
        Response with outputs ``i`` and ``i_ref``.

    Returns
    -------
    Figure
        Upper panel: current [A] against time [s], the command ``i_ref``
        of the position controller and the armature current ``i`` that
        the PI current loop makes follow it (the two overlap at this
        scale); lower panel: the current error ``i_ref - i`` [A], the PI
        loop's lag, with its largest value marked.
    """
    fig, axes = _figure('Motor armature current and the current loop\'s '
                        'error', nrows=2, height=2.8)
    ax, lag = axes[:, 0]
    ax.plot(resp.time, _signal(resp, 'i_ref'),
            label=r'current command $i_{ref}$ (controller output)',
            **_REFERENCE_STYLE)
    ax.plot(resp.time, _signal(resp, 'i'), label='armature current $i$',
            linewidth=1.6, alpha=0.8)
    ax.axhline(0, color='k', linewidth=0.6)
    _finish(ax, 'current [A]', resp)
    error = _signal(resp, 'i_ref') - _signal(resp, 'i')
    lag.plot(resp.time, error, color='tab:purple',
             label=r'current error $i_{ref} - i$')
    k = int(np.argmax(np.abs(error)))
    lag.plot(resp.time[k], error[k], 'o', mfc='none', color='tab:red',
             clip_on=False,
             label=f'largest: {error[k]:.2f} A at t = {resp.time[k]:g} s')
    lag.axhline(0, color='k', linewidth=0.6)
    _finish(lag, r'$i_{ref} - i$ [A]', resp)
    return fig


def plot_observer_error(resp):
    """Figure 5: the observer error ``eps2``.

    Parameters
    ----------
    resp : TimeResponseData
        Response of the adaptive loop with its monitor (output ``eps2``).

    Returns
    -------
    Figure
        Second component of the observer error ``eps = x - xhat`` of
        eq. (2) [rad/s] against time [s]; ``x2 = omega + a1*theta``
        (eq. (12)) and ``xhat`` is built from the filters of eq. (15).
    """
    fig, axes = _figure(r'Observer error $\varepsilon_2 = x_2 - \hat x_2$ '
                        r'(state $x_2 = \omega + a_1\theta$)')
    ax = axes[0, 0]
    ax.plot(resp.time, _signal(resp, 'eps2'), label=r'$\varepsilon_2$')
    ax.axhline(0, color='k', linewidth=0.6)
    _finish(ax, r'observer error $\varepsilon_2$ [rad/s]', resp)
    return fig


def plot_comparison(responses):
    """Figure 7: several loops on the same scenario, side by side.

    Parameters
    ----------
    responses : dict
        Legend label -> `TimeResponseData`, all on the same set-point and
        reference model (the reference trajectory is taken from the first).

    Returns
    -------
    Figure
        Three panels against time [s]: angle [rad] with the reference
        trajectory, tracking error ``theta - yr`` [rad] and armature
        current [A], one line per loop.
    """
    first = next(iter(responses.values()))
    fig, axes = _figure(' vs '.join(responses) + ': same set-points, '
                        'same reference trajectory', nrows=3, height=2.6)
    angle, error, current = axes[:, 0]
    _setpoint(angle, first)
    angle.plot(first.time, _signal(first, 'yr'),
               label='reference trajectory $y_r$', **_REFERENCE_STYLE)
    for name, resp in responses.items():
        theta = _signal(resp, 'theta')
        angle.plot(resp.time, theta, label=rf'$\theta$, {name}', alpha=0.8)
        error.plot(resp.time, theta - _signal(resp, 'yr'), label=name)
        current.plot(resp.time, _signal(resp, 'i'), label=name, alpha=0.8)
    for ax in (error, current):
        ax.axhline(0, color='k', linewidth=0.6)
    _finish(angle, 'angle [rad]', first)
    _finish(error, r'tracking error $\theta - y_r$ [rad]', first)
    _finish(current, 'armature current $i$ [A]', first)
    return fig


