"""Figure 4: the motor voltage, and one set-point step resolved."""

import numpy as np

from systems.figures.style import SETPOINT_STYLE as _SETPOINT_STYLE
from systems.figures.style import figure as _figure
from systems.figures.style import finish as _finish
from systems.figures.style import legend_above as _legend_above
from systems.figures.style import signal as _signal
from systems.loops.signals import STEPS_ATTRIBUTE

__all__ = ['plot_voltage', 'DRIVE_LIMIT']

#: A drive's voltage limit for this arm [V]: the 24 V drive that the
#: README and the notebooks speak of, drawn on figure 4 of
#: `paper_figures` (whose runs have no limit, ``u_max`` infinite).
DRIVE_LIMIT = 24.0


def plot_voltage(resp, detail=None, *, drive_limit=None,
                 limit_simulated=False, spike_factor=1.5):
    """Figure 4: the motor input voltage, and one set-point step resolved.

    Right after a step in the set-point the voltage jumps: the reference
    model's ``yr''`` jumps with ``v``, so does the current command, and the PI
    current controller passes the jump of ``i_ref - i`` straight to ``u``
    through its gain ``kp``.  The current then catches up with its command
    through the current loop's lag (time constant ``L/kp``, 1 ms with the
    nominal gains), and the voltage falls back with it: a decay of a
    millisecond or two, which samples 5 ms apart cannot show. The upper panel
    draws the whole record and marks these spikes; the two lower panels draw
    `detail`, the step simulated again on a fine grid
    (`systems.studies.paper.resolve_step`): the voltage with the set-point
    (a step at its instant where it was given as steps; given as samples,
    a ramp between two of them, as python-control interpolates inputs),
    and the current error, whose decay sets the voltage's.

    Parameters
    ----------
    resp : TimeResponseData
        Response with output ``u`` (a loop with the motor, not an ideal
        current source) and input ``v``.
    detail : systems.studies.paper.StepDetail, optional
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
        Upper panel: voltage [V] against time [s]; with `detail`, two
        panels against the time since the step [ms]: voltage [V] and
        set-point [rad], and the current error ``i_ref - i`` [A] with the
        time it takes to fall to 1/e of its peak.  Legends sit above
        their panels, where they hide no curve.
    """
    t, u = np.asarray(resp.time), _signal(resp, 'u')
    fig, axes = _figure('Motor input voltage',
                        nrows=1 + 2 * (detail is not None), height=3.0,
                        sharex=False)
    whole = axes[0, 0]
    whole.plot(t, u, label='input voltage $u$', linewidth=1.2)
    spikes = _spikes(t, u, _step_starts(resp), spike_factor)
    if spikes.size:
        whole.plot(t[spikes], u[spikes], 'o', markersize=5, mfc='none',
                   color='tab:red', clip_on=False,
                   label='spike right after a set-point step')
        late = t[0] + 0.9 * (t[-1] - t[0])
        for k in spikes:
            # Labels point into the axes, the last tenth's to the left.
            left = t[k] > late
            whole.annotate(f'{u[k]:.0f} V', (t[k], u[k]),
                           xytext=(-6 if left else 6, 0),
                           ha='right' if left else 'left',
                           textcoords='offset points', fontsize='small',
                           color='tab:red', va='center')
    if drive_limit is not None:
        _limit_lines(whole, drive_limit, limit_simulated)
    whole.axhline(0, color='k', linewidth=0.6)
    # Room above and below for the markers and their labels.
    limit = 0.0 if drive_limit is None else drive_limit
    low, high = min(np.min(u), -limit), max(np.max(u), limit)
    span = max(high - low, 1e-12)
    whole.set_ylim(low - 0.08 * span, high + 0.12 * span)
    _finish(whole, 'voltage $u$ [V]', resp, legend=False)
    _legend_above(whole)
    if detail is not None:
        _step_panels(axes[1, 0], axes[2, 0], resp, detail)
    return fig


def _limit_lines(ax, limit, simulated):
    label = (f'drive limit $\\pm${limit:g} V'
             + ('' if simulated else ' (not simulated: this run has none)'))
    for sign in (1, -1):
        ax.axhline(sign * limit, color='tab:orange', linestyle='--',
                   linewidth=1.0, label=label if sign > 0 else None)


def _step_panels(close, lag, resp, detail):
    """The lower panels of figure 4: one step on its fine grid.

    `close` draws the voltage with the set-point (right axis), `lag` the
    current error with the time it takes to fall to 1/e of its peak.
    """
    step, fine = detail
    t, u = np.asarray(fine.time), _signal(fine, 'u')
    ms = 1e3 * (t - step)
    dt_ms = 1e3 * (t[1] - t[0])
    close.plot(ms, u, '.-', markersize=2.5, linewidth=1.0,
               label=f'$u$, simulated every {dt_ms:g} ms')
    coarse = (resp.time >= t[0]) & (resp.time <= t[-1])
    close.plot(1e3 * (resp.time[coarse] - step), _signal(resp, 'u')[coarse],
               'o', mfc='none', color='0.3', markersize=6, clip_on=False,
               label=f'the record\'s samples, '
               f'{1e3 * (resp.time[1] - resp.time[0]):g} ms apart')
    close.axhline(0, color='k', linewidth=0.6)
    close.set_xlim(ms[0], ms[-1])
    close.set_ylabel('voltage $u$ [V]')
    since = f'time since the set-point step at t = {step:g} s [ms]'
    close.set_xlabel(since)
    ramp = close.twinx()
    stepped = getattr(fine, STEPS_ATTRIBUTE, None) is not None
    ramp.plot(ms, np.broadcast_to(fine.inputs['v'], t.shape),
              label='set-point $v$ (right axis)' + (
                  ', a step' if stepped else ': its step is a ramp '
                  'between two samples'), **_SETPOINT_STYLE)
    ramp.set_ylabel('set-point $v$ [rad]')
    _legend_above(close, [h for ax in (close, ramp)
                          for h in ax.get_legend_handles_labels()[0]])

    error = _signal(fine, 'i_ref') - _signal(fine, 'i')
    lag.sharex(close)
    lag.plot(ms, error, color='tab:purple',
             label=r'current error $i_{ref} - i$')
    peak = int(np.argmax(np.abs(error)))
    level = np.abs(error[peak]) / np.e
    below = np.flatnonzero(np.abs(error[peak:]) <= level)
    if below.size:
        decay = ms[peak + below[0]] - ms[peak]
        lag.axvspan(ms[peak], ms[peak + below[0]], color='tab:green',
                    alpha=0.15, label=f'falls from its peak to 1/e of it '
                    f'in {decay:.1f} ms (the current loop\'s time '
                    f'constant $L/k_p$)')
        signed = np.sign(error[peak]) * level
        lag.axhline(signed, color='tab:green', linestyle=':', linewidth=1.0,
                    label=f'1/e of the peak, {signed:.3g} A')
    lag.axhline(0, color='k', linewidth=0.6)
    lag.set_xlabel(since)
    lag.set_ylabel(r'$i_{ref} - i$ [A]')
    _legend_above(lag)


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
