"""Figures of the simulation section: one function per figure.

Each function takes closed-loop responses (`TimeResponseData` from
`systems.simulate`) and returns a `matplotlib.figure.Figure` with a title,
axis labels with units and a legend.  Figures 1-6 are the seed paper's
(its figures did not survive the text; their captions did); figures 7 and
8 compare the adaptive loop with the PID baseline and show the Lyapunov
function V2 with and without the ideal-current assumption.
`paper_figures` makes all eight.

The figures are made with `matplotlib.pyplot`, so that a notebook shows
them; a script saving many of them should close each one
(``plt.close(fig)``) after saving it.
"""

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from blocks import observer_p0

from .parameters import NOMINAL_GAINS, NOMINAL_PLANT

__all__ = ['plot_tracking', 'plot_tracking_error', 'plot_current',
           'plot_voltage', 'plot_observer_error', 'plot_estimates',
           'plot_comparison', 'plot_lyapunov', 'paper_figures',
           'FIGURE_NAMES']

#: File stems of the figures of `paper_figures`, in order.
FIGURE_NAMES = ('1_tracking', '2_tracking_error', '3_current', '4_voltage',
                '5_observer_error', '6_estimates', '7_adaptive_vs_pid',
                '8_lyapunov')

_TIME_LABEL = 'time $t$ [s]'
_SETPOINT_STYLE = {'color': '0.55', 'linestyle': ':', 'linewidth': 1.2}
_REFERENCE_STYLE = {'color': 'k', 'linestyle': '--', 'linewidth': 1.0}
_TRUE_STYLE = {'color': 'k', 'linestyle': '--', 'linewidth': 1.2}
#: Plain-language names and units of the estimated parameters (eq. (11):
#: eta2' = b0*i - a1*eta2 - a2*sin(eta1)).
_ESTIMATES = (
    ('a1', 'a1_hat', '$a_1$ (viscous friction)', '1/s'),
    ('a2', 'a2_hat', '$a_2$ (gravity)', '1/s$^2$'),
    ('b0', 'b0_hat', '$b_0$ (acceleration per current)', 'rad/(A s$^2$)'),
    ('p', 'p_hat', '$p = 1/b_0$', 'A s$^2$/rad'),
)


def _signal(resp, name):
    """Output `name` of `resp`, with a message saying what is missing."""
    if name not in resp.output_labels:
        raise ValueError(
            f"the response has no output '{name}' (it has "
            f"{', '.join(resp.output_labels)}); plot a loop that has it")
    return np.asarray(resp.outputs[name])


def _figure(title, nrows=1, ncols=1, height=3.6, width=8.0, sharex=True):
    """A figure with a title and a grid of axes sharing the time axis."""
    fig, axes = plt.subplots(nrows, ncols, sharex=sharex, squeeze=False,
                             figsize=(width, height * nrows),
                             layout='constrained')
    fig.suptitle(title)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    for ax in axes[-1] if sharex else axes.flat:
        ax.set_xlabel(_TIME_LABEL)
    return fig, axes


def _finish(ax, ylabel, resp, legend=True, loc='best'):
    """Label an axis, fit it to the record's time span, add the legend."""
    ax.set_ylabel(ylabel)
    ax.set_xlim(resp.time[0], resp.time[-1])
    if legend:
        ax.legend(loc=loc, fontsize='small')


def _setpoint(ax, resp, label='set-point $v$'):
    v = np.broadcast_to(resp.inputs['v'], np.shape(resp.time))
    ax.plot(resp.time, v, label=label, **_SETPOINT_STYLE)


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
    """Figure 3: the armature current and its command.

    Parameters
    ----------
    resp : TimeResponseData
        Response with outputs ``i`` and ``i_ref``.

    Returns
    -------
    Figure
        Current [A] against time [s]: the command ``i_ref`` of the position
        controller and the armature current ``i`` that the PI current loop
        makes follow it.
    """
    fig, axes = _figure('Motor armature current')
    ax = axes[0, 0]
    ax.plot(resp.time, _signal(resp, 'i_ref'),
            label=r'current command $i_{ref}$ (controller output)',
            **_REFERENCE_STYLE)
    ax.plot(resp.time, _signal(resp, 'i'), label='armature current $i$',
            linewidth=1.6, alpha=0.8)
    ax.axhline(0, color='k', linewidth=0.6)
    _finish(ax, 'current [A]', resp)
    return fig


def plot_voltage(resp, spike_factor=1.5, zoom=0.06):
    """Figure 4: the motor input voltage, with a zoom on each step.

    Right after a step in the set-point the voltage jumps for about one
    sample: the reference model's ``yr''`` jumps with ``v``, so does the
    current command, and the PI current controller passes the jump of
    ``i_ref - i`` straight to ``u`` through its gain ``kp``.  Such spikes
    are drawn in full and marked with their value; the lower panel shows
    the samples just after each step.

    Parameters
    ----------
    resp : TimeResponseData
        Response with output ``u`` (a loop with the motor, not an ideal
        current source) and input ``v``.
    spike_factor : float, optional
        Samples within 25 ms after a step whose ``|u|`` exceeds
        `spike_factor` times the largest ``|u|`` elsewhere are marked.
    zoom : float, optional
        Length of the record shown after each step in the lower panel [s].

    Returns
    -------
    Figure
        Upper panel: voltage [V] against time [s]; lower panel: voltage
        against the time since each set-point step [ms].
    """
    t, u = np.asarray(resp.time), _signal(resp, 'u')
    fig, axes = _figure('Motor input voltage', nrows=2, height=3.0,
                        sharex=False)
    whole, close = axes[:, 0]
    whole.plot(t, u, label='input voltage $u$', linewidth=1.2)
    starts = _step_starts(resp)
    spikes = _spikes(t, u, starts, spike_factor)
    if spikes.size:
        whole.plot(t[spikes], u[spikes], 'o', markersize=5, mfc='none',
                   color='tab:red',
                   label='spike right after a set-point step')
        for k in spikes:
            whole.annotate(f'{u[k]:.0f} V', (t[k], u[k]), xytext=(6, 0),
                           textcoords='offset points', fontsize='small',
                           color='tab:red', va='center')
    whole.axhline(0, color='k', linewidth=0.6)
    _finish(whole, 'voltage $u$ [V]', resp, loc='lower left')

    v = np.broadcast_to(resp.inputs['v'], t.shape)
    dt_ms = 1000 * (t[1] - t[0])
    for k in starts:
        dt = t[1] - t[0]
        window = (t >= t[k] - 2.5 * dt) & (t <= t[k] + zoom + dt / 2)
        label = (f'step at t = {t[k]:g} s: $v$ = {v[k - 1]:g} -> {v[k]:g}'
                 f' rad' if k > 0 else f'start: $v$ = {v[0]:g} rad, '
                 rf'$\theta$ = {_signal(resp, "theta")[0]:g} rad')
        close.plot(1000 * (t[window] - t[k]), u[window], '.-',
                   markersize=5, linewidth=1, label=label)
    close.axhline(0, color='k', linewidth=0.6)
    close.axvline(0, color='0.5', linewidth=0.8, linestyle=':')
    close.set_xlabel(f'time since the set-point step [ms] '
                     f'(one dot per {dt_ms:g} ms sample)')
    close.set_ylabel('voltage $u$ [V]')
    close.set_xlim(-2 * dt_ms, 1000 * zoom)
    close.legend(fontsize='small', loc='best', ncols=2)
    return fig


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
        values and the true value in numbers.
    """
    truth = NOMINAL_PLANT if truth is None else truth
    true = {'a1': truth['a1'], 'a2': truth['a2'], 'b0': truth['b0'],
            'p': 1 / truth['b0']}
    fig, axes = _figure('Parameter estimates against the true values',
                        nrows=2, ncols=2, height=3.2, width=10.0)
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


def plot_lyapunov(responses, gains=None):
    """Figure 8: the Lyapunov function V2 of the interlaced design.

    With the current equal to its command (the design's assumption) V2 can
    only decrease, by exactly what it dissipates (text after eq. (10))::

        V2' = -(c1*z1^2 + c2*z2^2 + |eps|^2/d1)

    With the motor and the PI current loop in between neither is
    guaranteed.  V2 is the sum of a parameter-error part (``thetatilde'
    Gamma^-1 thetatilde/2 + |b0|/(2 gamma_p) ptilde^2``) and a tracking
    and observer part (``z1^2/2 + z2^2/2 + eps' P0 eps/(2 d1)``); both are
    drawn, since the first can dwarf the second.

    Parameters
    ----------
    responses : dict
        Legend label -> `TimeResponseData` of adaptive loops with their
        monitor (outputs ``V, dissipated, z1, z2, eps1, eps2``).
    gains : dict, optional
        ``k1, k2, d1`` of the loops (default `NOMINAL_GAINS`), for P0 and
        the tracking and observer part.

    Returns
    -------
    Figure
        Three panels against time [s]: V2 and its tracking and observer
        part on a log scale; the change ``V2(t) - V2(0)``; and the residual
        of the identity, ``V2(t) - V2(0) + integral of (c1*z1^2 + c2*z2^2
        + |eps|^2/d1)``, zero when the design's assumption holds.
    """
    gains = {**NOMINAL_GAINS, **(gains or {})}
    P0 = observer_p0(gains['k1'], gains['k2'])
    fig, axes = _figure('Lyapunov function $V_2$ of the interlaced design',
                        nrows=3, height=2.8)
    level, change, residual = axes[:, 0]
    # The loops' curves may coincide: the first is drawn widest.
    widths = np.linspace(2.8, 1.2, max(2, len(responses)))
    for (name, resp), color, width in zip(responses.items(), _colors(),
                                          widths, strict=False):
        V = _signal(resp, 'V')
        eps = np.vstack([_signal(resp, 'eps1'), _signal(resp, 'eps2')])
        signals = (_signal(resp, 'z1')**2 + _signal(resp, 'z2')**2) / 2 \
            + np.einsum('it,ij,jt->t', eps, P0, eps) / (2 * gains['d1'])
        style = {'color': color, 'linewidth': width, 'alpha': 0.8}
        level.plot(resp.time, V, label=name, **style)
        level.plot(resp.time, signals, linestyle='--', **style)
        change.plot(resp.time, V - V[0], label=name, **style)
        residual.plot(resp.time, V - V[0] + _signal(resp, 'dissipated'),
                      label=name, **style)
    level.set_yscale('log', nonpositive='mask')
    low, high = level.get_ylim()
    level.set_ylim(low, high * 1e5)           # room for the legend
    first = next(iter(responses.values()))
    _finish(level, '$V_2$ and its parts (log scale)', first, legend=False)
    # Colours name the loops; the line style names the part of V2.
    handles, _ = level.get_legend_handles_labels()
    handles += [
        Line2D([], [], color='k', label='$V_2$ = parameter-error part + '
               'tracking and observer part'),
        Line2D([], [], color='k', linestyle='--',
               label=r'tracking and observer part $z_1^2/2 + z_2^2/2 + '
               r'\varepsilon^T P_0 \varepsilon/(2 d_1)$')]
    level.legend(handles=handles, loc='upper center', ncols=2,
                 fontsize='small')
    for ax in (change, residual):
        ax.axhline(0, color='k', linewidth=0.6)
    _finish(change, '$V_2(t) - V_2(0)$', first)
    _finish(residual, 'identity residual\n$V_2(t) - V_2(0)$ + dissipated',
            first)
    return fig


def _colors():
    return plt.rcParams['axes.prop_cycle'].by_key()['color']


def paper_figures(adaptive, pid, adaptive_ideal, truth=None):
    """All eight figures of the simulation section.

    Parameters
    ----------
    adaptive : TimeResponseData
        The adaptive loop with the motor and PI current loop, and its
        monitor (`systems.adaptive_loop()`).
    pid : TimeResponseData
        The PID baseline on the same scenario (`systems.pid_loop()`).
    adaptive_ideal : TimeResponseData
        The adaptive loop with an ideal current
        (`systems.adaptive_loop(ideal_current=True)`).
    truth : dict, optional
        True ``a1, a2, b0`` (default `NOMINAL_PLANT`).

    Returns
    -------
    dict
        `FIGURE_NAMES` -> Figure, in order: figures 1-6 of the paper
        (tracking, tracking error, current, voltage, observer error,
        estimates) for `adaptive`, 7 `adaptive` against `pid`, 8 V2 of
        `adaptive_ideal` and `adaptive`.
    """
    figures = [
        plot_tracking(adaptive), plot_tracking_error(adaptive),
        plot_current(adaptive), plot_voltage(adaptive),
        plot_observer_error(adaptive), plot_estimates(adaptive, truth),
        plot_comparison({'adaptive': adaptive, 'PID': pid}),
        plot_lyapunov({'ideal current (design assumption)': adaptive_ideal,
                       'motor and PI current loop': adaptive}),
    ]
    return dict(zip(FIGURE_NAMES, figures, strict=True))
