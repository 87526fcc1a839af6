"""Figures of the simulation section: one function per figure.

Each function takes closed-loop responses (`TimeResponseData` from
`systems.simulate`) and returns a `matplotlib.figure.Figure` with a title,
axis labels with units and a legend.  Figures 1-6 are the seed paper's
(its figures did not survive the text; their captions did); figures 7 and
8 compare the adaptive loop with the PID baseline and show the Lyapunov
function V2 with and without the ideal-current assumption.
`paper_figures` makes all eight (figure 8, `plot_lyapunov`, lives in
`systems.lyapunov_figure`; the shared styles and axes in `systems.plotting`).

The figures are made with `matplotlib.pyplot`, so that a notebook shows
them; a script saving many of them should close each one
(``plt.close(fig)``) after saving it.
"""

import numpy as np

from .lyapunov_figure import plot_lyapunov
from .parameters import NOMINAL_PLANT
from .plotting import REFERENCE_STYLE as _REFERENCE_STYLE
from .plotting import SETPOINT_STYLE as _SETPOINT_STYLE
from .plotting import TRUE_STYLE as _TRUE_STYLE
from .plotting import figure as _figure
from .plotting import finish as _finish
from .plotting import setpoint as _setpoint
from .plotting import signal as _signal

__all__ = ['plot_tracking', 'plot_tracking_error', 'plot_current',
           'plot_voltage', 'plot_observer_error', 'plot_estimates',
           'plot_comparison', 'plot_lyapunov', 'paper_figures',
           'FIGURE_NAMES', 'DRIVE_LIMIT']

#: File stems of the figures of `paper_figures`, in order.
FIGURE_NAMES = ('1_tracking', '2_tracking_error', '3_current', '4_voltage',
                '5_observer_error', '6_estimates', '7_adaptive_vs_pid',
                '8_lyapunov')

#: A drive's voltage limit for this arm [V]: the 24 V drive that the
#: README and the notebooks speak of, drawn on figure 4 of
#: `paper_figures` (whose runs have no limit, ``u_max`` infinite).
DRIVE_LIMIT = 24.0

#: Plain-language names and units of the estimated parameters (eq. (11):
#: eta2' = b0*i - a1*eta2 - a2*sin(eta1)).
_ESTIMATES = (
    ('a1', 'a1_hat', '$a_1$ (viscous friction)', '1/s'),
    ('a2', 'a2_hat', '$a_2$ (gravity)', '1/s$^2$'),
    ('b0', 'b0_hat', '$b_0$ (acceleration per current)', 'rad/(A s$^2$)'),
    ('p', 'p_hat', '$p = 1/b_0$', 'A s$^2$/rad'),
)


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
        model's trajectory ``yr`` and the arm angle ``theta``; a dotted
        line marks the horizontal arm (``theta = pi/2``), past which
        gravity pulls the other way.
    """
    fig, axes = _figure('Trajectory tracking: arm angle against the '
                        'reference trajectory')
    ax = axes[0, 0]
    _setpoint(ax, resp)
    ax.plot(resp.time, _signal(resp, 'yr'),
            label='reference trajectory $y_r$', **_REFERENCE_STYLE)
    ax.plot(resp.time, _signal(resp, 'theta'), label=r'arm angle $\theta$',
            linewidth=1.8, alpha=0.8)
    ax.axhline(np.pi / 2, color='tab:red', linewidth=0.8, linestyle='-.',
               label=r'arm horizontal ($\theta = \pi/2$)')
    _finish(ax, 'angle [rad]', resp)
    return fig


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


def plot_voltage(resp, detail=None, *, drive_limit=None,
                 limit_simulated=False, spike_factor=1.5):
    """Figure 4: the motor input voltage, and one set-point step resolved.

    Right after a step in the set-point the voltage jumps: the reference
    model's ``yr''`` jumps with ``v``, so does the current command, and
    the PI current controller passes the jump of ``i_ref - i`` straight
    to ``u`` through its gain ``kp``.  The current then catches up with
    its command through the current loop's lag (time constant ``L/kp``,
    1 ms with the nominal gains), and the voltage falls back with it: a
    decay of a millisecond or two, which samples 5 ms apart cannot show.
    The upper panel draws the whole record and marks these spikes; the
    lower panel draws `detail`, the step simulated again on a fine grid
    (`systems.paper.resolve_step`), with the set-point, whose step is a
    ramp between two samples (python-control interpolates inputs).

    Parameters
    ----------
    resp : TimeResponseData
        Response with output ``u`` (a loop with the motor, not an ideal
        current source) and input ``v``.
    detail : systems.paper.StepDetail, optional
        The step on a fine grid; without it the figure has one panel.
    drive_limit : float, optional
        A drive's voltage limit [V], drawn at ``+-drive_limit``.
    limit_simulated : bool, optional
        Whether the run had that limit (``u_max``); the legend says so.
    spike_factor : float, optional
        Samples within 25 ms after a step whose ``|u|`` exceeds
        `spike_factor` times the largest ``|u|`` elsewhere are marked.

    Returns
    -------
    Figure
        Upper panel: voltage [V] against time [s]; lower panel (with
        `detail`): voltage [V] and set-point [rad] against the time since
        the step [ms], with the time the current error takes to fall to
        1/e of its peak.
    """
    t, u = np.asarray(resp.time), _signal(resp, 'u')
    fig, axes = _figure('Motor input voltage', nrows=1 + (detail is not None),
                        height=3.0, sharex=False)
    whole = axes[0, 0]
    whole.plot(t, u, label='input voltage $u$', linewidth=1.2)
    spikes = _spikes(t, u, _step_starts(resp), spike_factor)
    if spikes.size:
        whole.plot(t[spikes], u[spikes], 'o', markersize=5, mfc='none',
                   color='tab:red',
                   label='spike right after a set-point step')
        for k in spikes:
            whole.annotate(f'{u[k]:.0f} V', (t[k], u[k]), xytext=(6, 0),
                           textcoords='offset points', fontsize='small',
                           color='tab:red', va='center')
    if drive_limit is not None:
        _limit_lines(whole, drive_limit, limit_simulated)
    whole.axhline(0, color='k', linewidth=0.6)
    _finish(whole, 'voltage $u$ [V]', resp, loc='upper right')
    if detail is not None:
        _step_panel(axes[1, 0], resp, detail)
    return fig


def _limit_lines(ax, limit, simulated):
    label = (f'drive limit $\\pm${limit:g} V'
             + ('' if simulated else ' (not simulated: this run has none)'))
    for sign in (1, -1):
        ax.axhline(sign * limit, color='tab:orange', linestyle='--',
                   linewidth=1.0, label=label if sign > 0 else None)


def _step_panel(close, resp, detail):
    """The lower panel of figure 4: one step on its fine grid."""
    step, fine = detail
    t, u = np.asarray(fine.time), _signal(fine, 'u')
    ms = 1e3 * (t - step)
    dt_ms = 1e3 * (t[1] - t[0])
    close.plot(ms, u, '.-', markersize=2.5, linewidth=1.0,
               label=f'$u$, simulated every {dt_ms:g} ms')
    coarse = (resp.time >= t[0]) & (resp.time <= t[-1])
    close.plot(1e3 * (resp.time[coarse] - step), _signal(resp, 'u')[coarse],
               'o', mfc='none', color='0.3', markersize=6,
               label=f'the record\'s samples, '
               f'{1e3 * (resp.time[1] - resp.time[0]):g} ms apart')
    error = _signal(fine, 'i_ref') - _signal(fine, 'i')
    peak = int(np.argmax(np.abs(error)))
    below = np.flatnonzero(np.abs(error[peak:]) <= np.abs(error[peak])
                           / np.e)
    if below.size:
        decay = ms[peak + below[0]] - ms[peak]
        close.axvspan(ms[peak], ms[peak + below[0]], color='tab:green',
                      alpha=0.15, label=f'current error $i_{{ref}} - i$ '
                      f'falls to 1/e in {decay:.1f} ms\n(the current loop\'s '
                      f'time constant $L/k_p$ sets the decay)')
    close.axhline(0, color='k', linewidth=0.6)
    close.set_xlim(ms[0], ms[-1])
    close.set_xlabel(f'time since the set-point step at t = {step:g} s [ms]')
    close.set_ylabel('voltage $u$ [V]')
    ramp = close.twinx()
    ramp.plot(ms, np.broadcast_to(fine.inputs['v'], t.shape),
              label='set-point $v$ (right axis): its step is a ramp '
              'between two samples', **_SETPOINT_STYLE)
    ramp.set_ylabel('set-point $v$ [rad]')
    handles = [h for ax in (close, ramp)
               for h in ax.get_legend_handles_labels()[0]]
    close.legend(handles=handles, fontsize='small', loc='upper right')


def _step_starts(resp):
    """Indices of the first sample at each new set-point, and 0."""
    v = np.broadcast_to(resp.inputs['v'], np.shape(resp.time))
    return np.concatenate([[0], np.flatnonzero(np.diff(v) != 0) + 1])


def _spikes(t, u, starts, spike_factor):
    """Indices of large |u| samples within 25 ms after a step."""
    near = np.zeros(t.shape, dtype=bool)
    for k in starts:
        near |= (t >= t[k]) & (t < t[k] + 0.025)
    if near.all():
        return np.array([], dtype=int)
    level = np.max(np.abs(u[~near]))
    return np.flatnonzero(near & (np.abs(u) > spike_factor * level))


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


def plot_estimates(resp, truth=None):
    """Figure 6: the parameter estimates against the true values.

    Parameters
    ----------
    resp : TimeResponseData
        Response of the adaptive loop (outputs ``a1_hat, a2_hat, b0_hat,
        p_hat``).
    truth : dict, optional
        True ``a1, a2, b0`` of the simulated plant (default
        `NOMINAL_PLANT`); the true ``p`` is ``1/b0``.

    Returns
    -------
    Figure
        Four panels (a1, a2, b0 and p = 1/b0), each with the estimate and
        the true value; the legend gives the estimate's start and end
        values and the true value in numbers.  A line under the title says
        why flat estimates far from the true values are expected: a few
        set-point steps are not persistently exciting, and the design
        makes the tracking error vanish, not the parameter error.
    """
    truth = NOMINAL_PLANT if truth is None else truth
    true = {'a1': truth['a1'], 'a2': truth['a2'], 'b0': truth['b0'],
            'p': 1 / truth['b0']}
    fig, axes = _figure('Parameter estimates against the true values',
                        nrows=2, ncols=2, height=3.2, width=10.0)
    fig.supxlabel(
        'Flat and far from the true values, as expected: a few set-point '
        'steps are not persistently exciting (they do not separate\n'
        'friction, gravity and torque constant), and the design needs the '
        'estimates only to make the tracking error vanish, not to '
        'converge.', fontsize='medium', color='0.25')
    for ax, (key, signal, label, unit) in zip(axes.flat, _ESTIMATES,
                                              strict=True):
        estimate = _signal(resp, signal)
        ax.plot(resp.time, estimate, linewidth=1.6,
                label=f'estimate: {estimate[0]:.4g} at start, '
                f'{estimate[-1]:.4g} at end')
        ax.axhline(true[key], label=f'true value {true[key]:.4g}',
                   **_TRUE_STYLE)
        ax.set_title(label, fontsize='medium')
        low = min(np.min(estimate), true[key])
        high = max(np.max(estimate), true[key])
        # Room above the curves for the legend; some span if all is flat.
        span = max(high - low, 0.05 * max(abs(high), abs(low), 1e-12))
        ax.set_ylim(low - 0.1 * span, high + 0.45 * span)
        _finish(ax, f'{label.split(" (")[0]} [{unit}]', resp, loc='best')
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
        A step of `adaptive` on a fine grid, for figure 4's lower panel.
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
