"""Figures of the simulation section: one function per figure.

Each function takes closed-loop responses (`TimeResponseData` from
`systems.simulate`) and returns a `matplotlib.figure.Figure` with a title,
axis labels with units and a legend.  Figures 1-6 are the seed paper's
(its figures did not survive the text; their captions did); figures 7 and
8 compare the adaptive loop with the PID baseline and show the Lyapunov
function V2 with and without the ideal-current assumption.
`paper_figures` makes all eight (figure 4, `plot_voltage`, lives in
`systems.voltage_figure`, figure 6, `plot_estimates` and its caption
from the data, in `systems.estimates_figure`, figure 8, `plot_lyapunov`,
in `systems.lyapunov_figure`; the shared styles and axes in
`systems.plotting`).

The figures are made with `matplotlib.pyplot`, so that a notebook shows
them; a script saving many of them should close each one
(``plt.close(fig)``) after saving it.
"""

import numpy as np

from .estimates_figure import (
    AT_TRUTH,
    BARELY,
    CONVERGED,
    EstimateTravel,
    estimate_travel,
    estimates_caption,
    plot_estimates,
)
from .lyapunov_figure import plot_lyapunov
from .plotting import REFERENCE_STYLE as _REFERENCE_STYLE
from .plotting import figure as _figure
from .plotting import finish as _finish
from .plotting import setpoint as _setpoint
from .plotting import signal as _signal
from .voltage_figure import DRIVE_LIMIT, plot_voltage

__all__ = ['plot_tracking', 'plot_tracking_error', 'plot_current',
           'plot_voltage', 'plot_observer_error', 'plot_estimates',
           'plot_comparison', 'plot_lyapunov', 'paper_figures',
           'estimates_caption', 'estimate_travel', 'EstimateTravel',
           'FIGURE_NAMES', 'DRIVE_LIMIT', 'AT_TRUTH', 'CONVERGED',
           'BARELY']

#: File stems of the figures of `paper_figures`, in order.
FIGURE_NAMES = ('1_tracking', '2_tracking_error', '3_current', '4_voltage',
                '5_observer_error', '6_estimates', '7_adaptive_vs_pid',
                '8_lyapunov')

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


def paper_figures(adaptive, pid, adaptive_ideal, step_detail=None,
                  truth=None, drive_limit=DRIVE_LIMIT):
    """All eight figures of the simulation section.

    Parameters
    ----------
    adaptive : TimeResponseData
        The adaptive loop with the motor and PI current loop, and its
        monitor (`systems.adaptive_loop()`), without a voltage limit.
    pid : TimeResponseData
        The PID baseline on the same scenario (`systems.pid_loop()`).
    adaptive_ideal : TimeResponseData
        The adaptive loop with an ideal current
        (`systems.adaptive_loop(ideal_current=True)`).
    step_detail : systems.paper.StepDetail, optional
        A step of `adaptive` on a fine grid, for figure 4's lower panels.
    truth : dict, optional
        True ``a1, a2, b0`` (default `NOMINAL_PLANT`).
    drive_limit : float or None, optional
        The voltage limit drawn on figure 4 (not simulated), default
        `DRIVE_LIMIT`; None draws none.

    Returns
    -------
    dict
        `FIGURE_NAMES` -> Figure, in order: figures 1-6 of the paper
        (tracking, tracking error, current, voltage, observer error,
        estimates) for `adaptive`, 7 `adaptive` against `pid`, 8 V2 of
        `adaptive_ideal` and `adaptive`.  ``systems.paper.PaperRuns``
        holds the arguments: ``paper_figures(**runs._asdict())``.
    """
    figures = [
        plot_tracking(adaptive), plot_tracking_error(adaptive),
        plot_current(adaptive),
        plot_voltage(adaptive, step_detail, drive_limit=drive_limit),
        plot_observer_error(adaptive), plot_estimates(adaptive, truth),
        plot_comparison({'adaptive': adaptive, 'PID': pid}),
        plot_lyapunov({'ideal current (design assumption)': adaptive_ideal,
                       'motor and PI current loop': adaptive}),
    ]
    return dict(zip(FIGURE_NAMES, figures, strict=True))
